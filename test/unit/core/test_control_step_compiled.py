"""
The compiled controller period (core/control_step_numba) against the Python step it replaces.

A numba-route controller runs :meth:`step` as one compiled call; its twin runs the same inputs
through ``_step_python`` (the numpy and paper routes' step: the same model, the numpy law).
Driven along one closed loop, the two agree step by step on torques, telemetry, the integral,
the observer and the faults. The laws differ only in rounding (1e-12), so every difference
above 1e-8 is a wrong sign, gain, order or state update of the period. 10.2.2's run enters and
leaves the damping (S3–S4, the Jacobian's re-evaluation), saturates and freezes the integral.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest
from support_paths import ROOT

import spacemanip_ros as sm
from spacemanip_ros.core.control_layout import JACOBIANS

pytest.importorskip("numba")

#: Controller configurations: every branch of the period.
CONFIGS = {
    "default": {},
    "paper law": {"safety": "off"},
    "paper law, integral hold": {"safety": "off", "integral_hold": True},
    "literal feedforward": {"feedforward": "paper"},
    "no observer, no posture": {"guards": {"observer_time_constant": 0.0, "posture_gain": 0.0,
                                           "posture_damping": 0.0}},
    "R3": {"guards": {"allocation_weight": 0.5}},
    "R4": {"guards": {"latency_steps": 2}},
    "no ascent": {"guards": {"manipulability_gain": 0.0}},
}
#: Measured periods of the steps, in control periods: on time, late, a gap, early.
PERIODS = (1.0, 1.0, 2.0, 1.0, 3.0, 1.0, 0.5)

SCALARS = ("psi", "lyapunov", "manipulability", "damping", "position_error", "sigma_min",
           "self_motion_speed", "torque_demand_max", "posture_error", "disturbance_max",
           "joint_damping")
FLAGS = ("error_clamped", "integral_frozen", "out_of_reach", "saturated_count")


def _pair(scenario: str, **kw: object) -> tuple:
    scen = sm.load_scenario(scenario)
    ctrl, twin = (scen.make_controller(**kw) for _ in range(2))
    assert ctrl.compiled is not None
    traj = scen.make_trajectory(sm.forward_kinematics(scen.controller_robot(), scen.phi0))
    plant = sm.Plant(scen.plant_robot(), scen.phi0, scen.dphi0, scen.substep)
    return scen, ctrl, twin, traj, plant


def _assert_same(info: dict, other: dict, k: int) -> None:
    assert info["fault"] == other["fault"], k
    assert info["saturated"] == other["saturated"], k
    for f in FLAGS:
        assert info[f] == other[f], (k, f)
    for f in SCALARS:
        assert abs(info[f] - other[f]) <= 1e-8 * (1.0 + abs(other[f])), (k, f)
    for f in ("tau_demand", "U", "V_e", "g_out", "V_out", "mu", "disturbance"):
        np.testing.assert_allclose(info[f], other[f], rtol=1e-9, atol=1e-8, err_msg=f"{k} {f}")


@pytest.mark.parametrize("config", CONFIGS)
def test_compiled_period_equals_the_python_step(config):
    scen, ctrl, twin, traj, plant = _pair("singularity", **CONFIGS[config])
    damped = frozen = jacobians = 0
    for k in range(240):
        ref = traj.sample(k * scen.dt)
        period = PERIODS[k % len(PERIODS)] * scen.dt
        tau, info = ctrl.step(plant.phi, plant.dphi, ref, period)
        tau_t, info_t = twin._step_python(plant.phi, plant.dphi, ref, period)
        np.testing.assert_allclose(tau, tau_t, rtol=1e-9, atol=1e-8, err_msg=str(k))
        _assert_same(info, info_t, k)
        np.testing.assert_allclose(ctrl.F_i, twin.F_i, rtol=1e-9, atol=1e-9, err_msg=str(k))
        assert ctrl._was_damped == twin._was_damped, k
        if ctrl.observer is not None:
            assert ctrl.observer.paired == twin.observer.paired, k
            np.testing.assert_allclose(ctrl.observer.estimate, twin.observer.estimate,
                                       rtol=1e-9, atol=1e-8)
        damped += info["damping"] > 0.0
        frozen += info["integral_frozen"] > 0.0
        jacobians += ctrl.compiled.flags[JACOBIANS]
        plant.step(tau, scen.dt)
        if plant.out_of_range():  # the paper's law does not survive 10.2.2 (its section 10)
            break
    assert k > 150 and 20 < damped < k - 20  # both sides of the damping were exercised
    if ctrl.guards is not None:
        assert frozen > 0 and (jacobians > 0) == (ctrl.guards.manipulability_gain > 0.0)
    np.testing.assert_array_equal(ctrl.posture is None, twin.posture is None)
    if ctrl.posture is not None:
        np.testing.assert_array_equal(ctrl.posture, twin.posture)


def test_fixed_momentum_equals_the_python_step():
    """``momentum=`` takes the level set of the given ``mu`` (``_control`` not measured)."""
    scen, ctrl, twin, traj, plant = _pair("trapezoid", momentum=np.array(
        [0.5, -0.2, 0.1, 0.0, 0.3, -0.1]))
    for k in range(60):
        ref = traj.sample(k * scen.dt)
        tau, info = ctrl.step(plant.phi, plant.dphi, ref)
        tau_t, info_t = twin._step_python(plant.phi, plant.dphi, ref, scen.dt)
        np.testing.assert_allclose(tau, tau_t, rtol=1e-9, atol=1e-8)
        _assert_same(info, info_t, k)
        np.testing.assert_array_equal(info["mu"], ctrl.fixed_mu)
        plant.step(tau, scen.dt)


@pytest.mark.parametrize("bad", ["nan state", "inf reference", "singular base"])
def test_faults_equal_the_python_step_and_keep_the_state(bad):
    """A faulted period gives the Python step's reason and changes neither F_i nor d_hat."""
    scen, ctrl, twin, traj, plant = _pair("trapezoid")
    for k in range(30):  # a remembered period, a nonzero integral and estimate
        ref = traj.sample(k * scen.dt)
        tau, _ = ctrl.step(plant.phi, plant.dphi, ref)
        twin._step_python(plant.phi, plant.dphi, ref, scen.dt)
        plant.step(tau, scen.dt)
    phi, dphi, ref = plant.phi.copy(), plant.dphi.copy(), traj.sample(30 * scen.dt)
    if bad == "nan state":
        dphi[8] = np.nan
    elif bad == "inf reference":
        ref = sm.Reference(ref.pose, np.array([np.inf, 0, 0, 0, 0, 0.0]), ref.accel)
    else:
        phi[scen.controller_robot().base_rot_index] = np.pi / 2
    F_i, d_hat = ctrl.F_i.copy(), ctrl.observer.estimate.copy()
    tau, info = ctrl.step(phi, dphi, ref)
    tau_t, info_t = twin._step_python(phi, dphi, ref, scen.dt)
    assert info["fault"] == info_t["fault"] and info["fault"]
    assert not tau.any() and np.isnan(info["psi"])
    np.testing.assert_array_equal(ctrl.F_i, F_i)
    np.testing.assert_array_equal(ctrl.observer.estimate, d_hat)
    assert ctrl.observer.paired is False  # nothing is paired across a faulted step


@pytest.mark.parametrize("safety", ["off", "on"])
def test_the_period_allocates_only_the_recursions_small_vectors(safety, monkeypatch):
    """
    One compiled period at a damped state allocates its arguments' boxing and 10 or 12 arrays.

    Those are the 3- and 6-vector temporaries of the recursions (CRBA 4 with its kinematics,
    RNEA 6; S4's Jacobian, evaluated at this state, 2 more for its kinematics): the control
    terms, the Jacobian's product, the law, the observer and the integral write into
    caller-owned arrays (before, the terms alone returned ~50 fresh arrays). Passing the
    temporaries in too costs more than allocating them (7 % of a campaign run, measured: each
    array argument is reference-counted at every call). Counted as test_safety.py counts the
    safe kernel's.
    """
    from numba.core.runtime import _nrt_python as nrt  # noqa: PLC0415 - numba optional

    monkeypatch.setenv("NUMBA_NRT_STATS", "1")
    monkeypatch.setattr(sys, "path", [os.path.join(ROOT, "benchmarks"), *sys.path])
    from bench_controller import period_allocations  # noqa: PLC0415 - benchmarks/ on sys.path

    was_on = nrt.memsys_stats_enabled()
    nrt.memsys_enable_stats()
    try:
        allocations, boxed = period_allocations(sm.load_robot(), safety)
    finally:
        if not was_on:
            nrt.memsys_disable_stats()
    assert boxed > 50  # every array argument, tuples' members included, is boxed once
    assert allocations - boxed == (10 if safety == "off" else 12)
