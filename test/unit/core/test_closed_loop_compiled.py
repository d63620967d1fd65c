"""
The offline loop's compiled steps (core/closed_loop_numba) against its Python steps.

The compiled loop runs the same kernels in the same order as the Python loop (controller
period, then the plant's sub-steps), so a run is the same bits either way: every array, the
telemetry, the stop and its time. The Python loop is what ``run_closed_loop`` runs when the
plant offers no compiled sub-steps (``Plant.compiled_substeps`` None, patched here; the plant
still steps compiled inside ``Plant.step``). Each way a step can leave the compiled loop is
run: a controller fault in mid-run (taken over, then the compiled loop resumes), a joint over
its velocity limit, a plant that stops at the base singularity.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core import closed_loop, fast
from spacemanip_ros.core.closed_loop import run_closed_loop, sample_run
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.trajectory import References

pytest.importorskip("numba")


def _run(scen: sm.Scenario, refs: References, python: bool, monkeypatch: pytest.MonkeyPatch,
         phi0: np.ndarray | None = None, dphi0: np.ndarray | None = None,
         **kw: object) -> closed_loop.ClosedLoopResult:
    plant = Plant(scen.plant_robot(), scen.phi0 if phi0 is None else phi0,
                  scen.dphi0 if dphi0 is None else dphi0, scen.substep)
    ctrl = scen.make_controller(**kw)
    with monkeypatch.context() as m:
        if python:
            m.setattr(Plant, "compiled_substeps", property(lambda self: None))
        calls = []
        inner = closed_loop._compiled_steps
        m.setattr(closed_loop, "_compiled_steps", lambda *a: (calls.append(1), inner(*a))[1])
        res = run_closed_loop(plant, ctrl, refs, scen.dt, len(refs), scen.name)
    assert bool(calls) != python  # the way asked for was the way taken
    res.compiled_calls = len(calls)
    return res


def _refs(scen: sm.Scenario) -> References:
    g0 = sm.forward_kinematics(scen.controller_robot(), scen.phi0)
    return sample_run(scen.make_trajectory(g0), scen.dt, scen.n_steps)


def _assert_identical(a: closed_loop.ClosedLoopResult, b: closed_loop.ClosedLoopResult) -> None:
    assert a.stopped == b.stopped
    np.testing.assert_array_equal(a.stopped_at, b.stopped_at)
    for f in dataclasses.fields(a):
        val = getattr(a, f.name)
        if isinstance(val, np.ndarray):
            np.testing.assert_array_equal(val, getattr(b, f.name), err_msg=f.name)
    assert a.telemetry.keys() == b.telemetry.keys()
    for key, val in a.telemetry.items():
        np.testing.assert_array_equal(val, b.telemetry[key], err_msg=key)


@pytest.mark.parametrize("scenario, kw", [
    ("trapezoid", {}), ("trapezoid", {"safety": "off"}), ("singularity_return", {}),
    ("trapezoid_geared", {}), ("trapezoid", {"guards": {"allocation_weight": 0.5}}),
])
def test_compiled_loop_is_the_python_loop_bit_for_bit(scenario, kw, monkeypatch):
    scen = sm.load_scenario(scenario)
    refs = _refs(scen)
    compiled, stepped = (_run(scen, refs, python, monkeypatch, **kw) for python in (False, True))
    _assert_identical(compiled, stepped)
    assert compiled.stopped == "" and compiled.compiled_calls == 1  # one call ran the whole run


def test_a_controller_fault_is_taken_over_and_the_compiled_loop_resumes(monkeypatch):
    scen = sm.load_scenario("trapezoid")
    refs = _refs(scen)
    refs.twist[50, 2] = np.nan  # a corrupt reference sample: that step faults (zero torque)
    compiled, stepped = (_run(scen, refs, python, monkeypatch) for python in (False, True))
    _assert_identical(compiled, stepped)
    assert np.isnan(compiled.telemetry["psi"][50]) and not compiled.tau[50].any()
    assert np.isfinite(compiled.telemetry["psi"][51:]).all() and compiled.compiled_calls == 2


def test_a_velocity_limit_stop_is_the_python_loops(monkeypatch):
    """The paper's law on 10.2.2 spins the wrist past its limit at 1.87 s (section 10)."""
    scen = sm.load_scenario("singularity")
    refs = _refs(scen)
    compiled, stepped = (_run(scen, refs, python, monkeypatch, safety="off")
                         for python in (False, True))
    _assert_identical(compiled, stepped)
    assert compiled.stopped.startswith("joint velocity limit exceeded at t = 1.87 s")


def test_a_plant_stopped_at_the_base_singularity_is_the_python_loops(monkeypatch):
    """
    The base pitching into the singular band: the plant's sub-steps stop, Plant.step says why.

    The band is widened to ``|cos phi[4]| < 0.5`` (as test_plant_substeps does), so that a
    sub-step ends in it (the true band, 1e-6, is stepped over).
    """
    monkeypatch.setattr(fast, "BASE_SINGULARITY_COS", 0.5)
    scen = sm.load_scenario("trapezoid")
    robot = scen.plant_robot()
    phi0, dphi0 = scen.phi0.copy(), np.zeros(robot.n_dof)
    phi0[robot.base_rot_index] = 1.0
    dphi0[robot.base_rot_index] = 0.5  # reaches pi/3 within a few steps
    refs = _refs(scen)
    compiled, stepped = (_run(scen, refs, python, monkeypatch, phi0=phi0, dphi0=dphi0)
                  for python in (False, True))
    _assert_identical(compiled, stepped)
    assert compiled.stopped.startswith("plant diverged at t = ") and "singular" in compiled.stopped
