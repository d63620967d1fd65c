"""
The safe law (``safety="on"``, docs/safety.md).

Each guard term against an independent computation, the reduction to the paper's law where
nothing is guarded, the guard parameters' validation, and the out-and-back trajectory of
``singularity_return``.
"""

import inspect
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support_numerics import central_difference
from support_paths import ROOT

import spacemanip_ros as sm
from spacemanip_ros.core import control as C
from spacemanip_ros.core import control_layout as L
from spacemanip_ros.core.control_defaults import ROBUST_TERMS_OFF, Guards, guards_from
from spacemanip_ros.core.control_layout import JACOBIANS
from spacemanip_ros.core.kinematics import Kinematics
from spacemanip_ros.core.lie import exp_se3_general
from spacemanip_ros.core.reduction import control_terms_paper

GAINS = {"kp": 60.0, "kd": 15.0, "ki": 10.0}


def _state(seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.8, 0.8, 13), rng.normal(0.0, 0.3, 13)


@pytest.mark.parametrize("seed", range(3))
def test_manipulability_gradient_equals_finite_differences(robot, seed):
    """D w_a / d q of eq. (S4) from the bracket formula equals central differences of w_a."""
    phi, _ = _state(seed)

    def w_arm(q):
        p = phi.copy()
        p[6:] = q
        return C.manipulability(Kinematics(robot, p).J_out[:, 6:])

    fd = np.array([central_difference(w_arm, phi[6:], e) for e in np.eye(7)])
    grad = C.manipulability_gradient(Kinematics(robot, phi).J_out[:, 6:])
    assert np.allclose(grad, fd, rtol=1e-6, atol=1e-6)
    assert np.abs(grad).max() > 1e-2  # not trivially zero


def test_self_motion_speed_and_sigma_min(robot):
    """sigma_min equals the SVD's, and the self-motion speed measures the null-space motion.

    The self-motion speed is |dq| for a null-space dq, 0 in the row space.
    """
    phi, _ = _state(4)
    J = control_terms_paper(robot, phi, np.zeros(7), np.zeros(6)).J_star
    U, s, Vt = np.linalg.svd(J)
    null = Vt[-1]
    s_min, v = C.self_motion(J, 0.7 * null)
    assert np.isclose(s_min, s[-1], rtol=1e-10) and np.isclose(v, 0.7, rtol=1e-9)
    assert C.self_motion(J, J.T @ np.ones(6))[1] < 1e-6


def _step_pair(robot, phi, dphi, ref, **on_kw):
    on = sm.WorkspaceController(robot, **GAINS, **on_kw)
    off = sm.WorkspaceController(robot, **GAINS, safety="off")
    return on.step(phi, dphi, ref), off.step(phi, dphi, ref)


@pytest.mark.parametrize("posture", ["first measured", "given"])
@pytest.mark.parametrize("weight", [0.0, 0.25, 1.0])
def test_undamped_unclamped_safe_law_is_the_papers_plus_null_space_terms(robot, posture, weight):
    """
    Lambda = 0, error below the clamp: the default law is the paper's, weighted, plus more.

    The paper's output acceleration, allocated by the inertia-weighted inverse, plus
    null-space terms:
    tau_on - tau_off = M ((J_W - J^+) x + N_W z) with J_W = W^-1 J^T (J W^-1 J^T)^-1 (eq. R3;
    W = 1 and J_W = J^+ for p = 0), W = diag(M_jj / m)^p, N_W = 1 - J_W J, x = U - out_bias
    and z = -(k_q0 + d_c) dq - k_c (q - q_c) (eqs. S3 and R1): the joint damping and the
    posture task. The posture q_c is the first measured q by default (no stiffness term at the
    first step) or given; the output acceleration J* ddq is the paper's. The observer (R2) has
    no previous period at a first step: it adds nothing.
    """
    phi = np.zeros(13)
    phi[8], phi[9] = np.deg2rad(60.0), np.deg2rad(-90.0)
    dphi = np.random.default_rng(2).normal(0.0, 0.2, 13)
    g = sm.forward_kinematics(robot, phi)
    ref = sm.Reference(g @ exp_se3_general(np.full(6, 0.005)), np.full(6, 0.02), np.zeros(6))
    q_c = phi[6:] + np.deg2rad(np.linspace(-20.0, 20.0, 7)) if posture == "given" else None
    (tau_on, i_on), (tau_off, i_off) = _step_pair(robot, phi, dphi, ref, posture=q_c,
                                                  guards={"allocation_weight": weight})
    assert i_on["damping"] == 0.0 and i_on["error_clamped"] == 0.0 and not i_on["saturated"]
    T = sm.WorkspaceController(robot, **GAINS).model.control_terms_measured(phi, dphi)[1]
    d = np.diag(T.M)
    W_inv = np.diag((d / np.exp(np.log(d).mean())) ** -weight)
    J = T.J_star
    J_W = W_inv @ J.T @ np.linalg.inv(J @ W_inv @ J.T)
    N = np.eye(7) - J_W @ J
    G = Guards()
    z = -(G.joint_damping + G.posture_damping) * dphi[6:]
    if q_c is not None:
        z -= G.posture_gain * (phi[6:] - q_c)
    x = i_off["U"] - T.out_bias
    expected = T.M @ ((J_W - np.linalg.pinv(J)) @ x + N @ z)
    assert np.abs(T.M @ N @ z).max() > 1e-4  # the always-on terms are not nothing
    assert np.allclose(tau_on - tau_off, expected, atol=1e-9)
    ddq = np.linalg.solve(T.M, tau_on - T.h)
    assert np.allclose(T.J_star @ ddq + T.out_bias, i_off["U"], atol=1e-9)
    assert i_on["joint_damping"] == G.joint_damping and i_off["joint_damping"] == 0.0
    assert i_on["posture_error"] == (0.0 if q_c is None
                                     else pytest.approx(np.linalg.norm(phi[6:] - q_c)))
    assert i_on["disturbance_max"] == 0.0 and i_off["posture_error"] == 0.0


def test_weighted_inverse_is_the_least_weighted_norm_solution():
    """Eq. (R3): J_W x solves J ddq = x with the least ddq^T W ddq, W = S^-2; p = 0: J^+ x.

    A null-space step n changes ddq^T W ddq to first order by 2 ddq^T W n, which must vanish;
    it does not for the minimum-norm solution (so the weight is not silently 1), nor with the
    weight inverted. The scales do not depend on the inertias' units.
    """
    rng = np.random.default_rng(4)
    J, x = rng.normal(size=(6, 7)), rng.normal(size=6)
    M = np.diag([6.8, 1.9, 3.0, 1.5, 2.4e-4, 1.2e-3, 5e-4])
    s = C.allocation_scales(M, 0.5)
    assert np.allclose(C.allocation_scales(1e3 * M, 0.5), s, rtol=1e-12)
    assert np.allclose(C.allocation_scales(M, 0.0), 1.0)
    assert s[4] > s[0]  # the light wrist takes more than the heavy shoulder
    W = np.diag(s ** -2.0)
    null = np.linalg.svd(J)[2][-1]
    y = C.sr_inverse_apply(J, 0.0, x, s)
    assert np.allclose(J @ y, x, atol=1e-12)
    assert abs(y @ W @ null) < 1e-10 * np.linalg.norm(y) * np.linalg.norm(W)
    y0 = C.sr_inverse_apply(J, 0.0, x)
    assert np.allclose(y0, np.linalg.pinv(J) @ x) and abs(y0 @ W @ null) > 1e-3
    y_inv = C.sr_inverse_apply(J, 0.0, x, 1.0 / s)
    assert abs(y_inv @ W @ null) > 1e-3
    damped = C.sr_inverse_apply(J, 5.0, x, s)  # damped: W^-1 J^T (J W^-1 J^T + lambda 1)^-1 x
    W_inv = np.diag(s ** 2)
    want = W_inv @ J.T @ np.linalg.solve(J @ W_inv @ J.T + 5.0 * np.eye(6), x)
    assert np.allclose(damped, want)


def test_error_clamp_keeps_the_direction_and_freezes_the_integral(robot):
    """A 0.5 m error: the P term acts on e_p = 5 cm along the same direction (S1).

    F_i is frozen (S2) and bleeds off at the leak rate; the paper's law integrates.
    """
    phi = np.zeros(13)
    phi[8], phi[9] = np.deg2rad(60.0), np.deg2rad(-90.0)
    dphi = np.zeros(13)
    g = sm.forward_kinematics(robot, phi)
    off_pose = g.copy()
    off_pose[:3, 3] += np.array([0.3, -0.4, 0.0])
    ref = sm.Reference(off_pose, np.zeros(6), np.zeros(6))
    on = sm.WorkspaceController(robot, **GAINS)
    on.F_i = np.full(6, 0.1)
    tau, info = on.step(phi, dphi, ref)
    assert info["error_clamped"] == 1.0 and info["integral_frozen"] == 1.0
    assert np.allclose(on.F_i, 0.1 * (1.0 - 0.01 * Guards().integral_leak))
    # U = -Kp c grad - Ki F_i(before) + 0 (at rest, reference at rest): c grad has |.| = e_p
    c_grad = -(info["U"] + GAINS["ki"] * 0.1) / GAINS["kp"]
    grad = C.error_gradient(C.pose_error(off_pose, g))
    assert np.isclose(np.linalg.norm(c_grad[:3]), Guards().clamp_position, rtol=1e-9)
    assert np.allclose(np.cross(c_grad[:3], grad[:3]), 0.0, atol=1e-12)
    off = sm.WorkspaceController(robot, **GAINS, safety="off")
    off.step(phi, dphi, ref)
    assert off.F_i[0] != 0.0


def test_damped_step_damps_joint_speed_and_flags_out_of_reach(robot):
    """Near the straight elbow with a far target: the step is damped and flagged out of reach.

    lambda > 0, the joint damping has ramped up, and out_of_reach = damped and clamped.
    """
    phi = np.zeros(13)
    phi[8], phi[9] = np.deg2rad(10.0), np.deg2rad(-3.0)
    dphi = np.zeros(13)
    dphi[6:] = 0.5
    g = sm.forward_kinematics(robot, phi)
    far = g.copy()
    far[:3, 3] *= 1.5
    tau, info = sm.WorkspaceController(robot, **GAINS).step(phi, dphi, sm.Reference(
        far, np.zeros(6), np.zeros(6)))
    lam = info["damping"]
    assert lam > 0.0 and info["out_of_reach"] == 1.0 and info["integral_frozen"] == 1.0
    gd = Guards()
    assert np.isclose(info["joint_damping"], gd.joint_damping + (gd.joint_damping_max
                                                                 - gd.joint_damping) * lam / 200.0)


@pytest.mark.parametrize("dynamics", ["numba", "numpy"])
def test_arm_jacobian_evaluated_only_while_damped_changes_nothing(dynamics):
    """S4 needs the arm's Jacobian only while damped; the step skips it otherwise.

    10.2.2 enters and leaves the damping. A controller forced to evaluate the Jacobian at
    every step (as before the skip) gives the same torques bit for bit, and the skip is real:
    the Jacobian is evaluated on fewer steps than there are.
    """
    scen = sm.load_scenario("singularity")
    g0 = sm.forward_kinematics(scen.controller_robot(), scen.phi0)
    traj = scen.make_trajectory(g0)
    lazy, eager = (scen.make_controller(dynamics=dynamics) for _ in range(2))
    calls = []
    jac = lazy.model.output_jacobian
    lazy.model.output_jacobian = lambda phi: (calls.append(1), jac(phi))[1]  # the Python step
    plant = sm.Plant(scen.plant_robot(), scen.phi0, scen.dphi0, scen.substep)
    damped = 0
    for k in range(260):
        ref = traj.sample(k * scen.dt)
        eager._was_damped = True
        tau, info = lazy.step(plant.phi, plant.dphi, ref)
        if lazy.compiled is not None:  # the compiled period counts its evaluations
            calls.extend([1] * int(lazy.compiled.flags[JACOBIANS]))
        tau_e, _ = eager.step(plant.phi, plant.dphi, ref)
        assert np.array_equal(tau, tau_e), k
        damped += info["damping"] > 0.0
        plant.step(tau, scen.dt)
    assert damped > 20 and damped < len(calls) + 20 and len(calls) < 260 - 20


@pytest.mark.parametrize("values, pattern", [
    ({"joint_damping": -1.0}, "joint_damping must be >= 0"),
    ({"clamp_position": 0.0}, "clamp_position must be > 0"),
    ({"joint_damping": 5.0, "joint_damping_max": 1.0}, "joint_damping_max"),
    ({"integral_leak": float("nan")}, "finite"),
    ({"nonsense": 1.0}, "unknown guard"),
])
def test_bad_guards_are_refused(values, pattern):
    with pytest.raises(sm.GainError, match=pattern):
        guards_from(values)


def test_bad_safety_and_leak_refused(robot):
    with pytest.raises(sm.GainError, match="safety must be"):
        sm.WorkspaceController(robot, **GAINS, safety="maybe")
    with pytest.raises(sm.GainError, match="integral_leak"):
        sm.WorkspaceController(robot, **GAINS, dt=0.5, guards={"integral_leak": 3.0})


def test_scenario_safety_and_guards_fields(tmp_path):
    src = Path(sm.load_scenario("singularity_return").source_path).read_text()
    scen = sm.load_scenario("singularity_return")
    assert scen.safety == "on" and scen.guards == Guards()
    bad = tmp_path / "bad.yaml"
    bad.write_text(src.replace('safety: "on"', 'safety: sometimes'))
    with pytest.raises(sm.ScenarioError, match="controller.safety"):
        sm.load_scenario(str(bad))
    bad.write_text(src.replace('safety: "on"', 'safety: off\n  guards: {clamp_position: -1}'))
    with pytest.raises(sm.ScenarioError, match="controller.guards.*clamp_position"):
        sm.load_scenario(str(bad))
    ok = tmp_path / "ok.yaml"
    ok.write_text(src.replace('safety: "on"', 'safety: off\n  guards: {joint_damping: 0.25}'))
    scen = sm.load_scenario(str(ok))
    assert scen.safety == "off" and scen.guards.joint_damping == 0.25
    assert scen.make_controller().guards is None


def test_out_and_back_trajectory_returns_exactly_and_is_consistent():
    """The reversed path returns exactly to the start and is consistent with its derivatives.

    Back at the start pose at rest at return_time + duration; its twist and acceleration are the
    derivatives of its pose (numerical differentiation).
    """
    scen = sm.load_scenario("singularity_return")
    g0 = sm.forward_kinematics(scen.controller_robot(), scen.phi0)
    traj = scen.make_trajectory(g0)
    assert np.isclose(traj.duration, 5.75)
    end = traj.sample(5.75)
    assert np.array_equal(end.pose, g0) and not end.twist.any() and not end.accel.any()
    mid = traj.sample(2.9).pose[:3, 3] - g0[:3, 3]
    assert np.allclose(mid, -0.4 * 1.5 * 1.25 * np.ones(3))  # at rest at the far end
    for t in (0.6, 3.6, 4.4, 5.2):  # out, then back through accelerate / cruise / decelerate
        h = 1e-6
        p = lambda s: traj.sample(s).pose[:3, 3]  # noqa: E731
        v_s = (p(t + h) - p(t - h)) / (2 * h)
        ref = traj.sample(t)
        assert np.allclose(ref.pose[:3, :3] @ ref.twist[:3], v_s, atol=1e-6)
        a_s = (traj.sample(t + h).twist[:3] - traj.sample(t - h).twist[:3]) / (2 * h)
        assert np.allclose(ref.accel[:3], a_s, atol=1e-5)
    assert traj.sample(3.6).twist[:3] @ traj.sample(0.6).twist[:3] < 0.0  # going back


def test_time_scale_scales_times_and_accelerations():
    scen = sm.load_scenario("singularity_return")
    g0 = sm.forward_kinematics(scen.controller_robot(), scen.phi0)
    base = scen.make_trajectory(g0)
    scen.trajectory["time_scale"] = 1.5
    fast = scen.make_trajectory(g0)
    assert np.isclose(fast.duration, base.duration / 1.5)
    for t in (0.3, 1.1, 2.5, 4.0):
        assert np.allclose(fast.sample(t / 1.5).pose, base.sample(t).pose, atol=1e-12)
        assert np.allclose(fast.sample(t / 1.5).accel, 2.25 * base.sample(t).accel, atol=1e-12)
    with pytest.raises(ValueError, match="return_time"):
        sm.Trapezoid(g0, [0.1] * 3, [0.0] * 3, 1.0, 0.0, 0.5, return_time=1.0)


def test_return_time_before_the_end_of_the_path_is_refused(tmp_path):
    src = Path(sm.load_scenario("singularity_return").source_path).read_text()
    bad = tmp_path / "early.yaml"
    bad.write_text(src.replace("return_time: 3.0", "return_time: 2.5"))
    with pytest.raises(sm.ScenarioError, match="trajectory.return_time.*2.75"):
        sm.load_scenario(str(bad))


def test_safe_kernel_body_allocates_nothing(monkeypatch):
    """The safe law's hot path allocates no memory per step.

    Numba's runtime counts one wrapper per array argument of a call (22 for the safe kernel)
    and nothing more. Counted in this process: the statistics NUMBA_NRT_STATS=1 switches on at
    start-up are switched on for the measurement only (as numba's own tests do), instead of in
    a child Python that imports numba and loads every kernel again.
    """
    pytest.importorskip("numba")
    from numba.core.runtime import _nrt_python as nrt  # noqa: PLC0415 - numba optional

    from spacemanip_ros.core.control_safe_numba import safe_law_kernel  # noqa: PLC0415 - numba optional

    monkeypatch.setenv("NUMBA_NRT_STATS", "1")  # the benchmark's module-level default
    monkeypatch.setattr(sys, "path", [os.path.join(ROOT, "benchmarks"), *sys.path])
    from bench_controller import law_allocations  # noqa: PLC0415 - benchmarks/ is on sys.path here

    was_on = nrt.memsys_stats_enabled()
    nrt.memsys_enable_stats()
    try:
        allocations, boxed = law_allocations(sm.load_robot(), "on")
    finally:
        if not was_on:
            nrt.memsys_disable_stats()
    n_args = len(inspect.signature(safe_law_kernel.py_func).parameters)
    n_scalars = 3  # w_t, lambda0, literal
    assert boxed == n_args - n_scalars
    assert allocations == boxed  # the law itself allocates nothing


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.floats(-0.3, 0.3), st.floats(0.0, 2.0))
def test_compiled_safe_law_equals_numpy_near_the_straight_elbow(robot, seed, elbow, reach):
    """Near the straight elbow (w -> 0) the allocation-free kernel equals the numpy reference.

    Random states around the straight elbow and targets up to 2 m away: the allocation-free
    kernel (Jacobi decomposition) equals the numpy reference (LAPACK).
    """
    pytest.importorskip("numba")
    from spacemanip_ros.core.control_safe_numba import Scratch, safe_law_kernel  # noqa: PLC0415 - numba optional

    rng = np.random.default_rng(seed)
    phi = rng.uniform(-0.5, 0.5, 13)
    phi[9] = elbow
    dphi = rng.normal(0.0, 0.5, 13)
    T = control_terms_paper(robot, phi, dphi[6:], rng.normal(size=6))
    J_arm = Kinematics(robot, phi).J_out[:, 6:]
    g = T.g_out @ exp_se3_general(np.concatenate([reach * rng.normal(size=3),
                                                  rng.normal(0.0, 0.5, 3)]))
    ref = sm.Reference(g, rng.normal(size=6), rng.normal(size=6))
    F_i, kp = rng.normal(size=6), 60.0 * np.eye(6)
    kd, ki = 15.0 * np.eye(6), 10.0 * np.eye(6)
    a, b, w = np.empty(L.size(7)), np.empty(L.size(7)), Scratch(7)
    z_posture = rng.normal(0.0, 0.5, 7)  # the posture task's acceleration (R1)
    C.control_law(T, dphi[6:], J_arm, ref, F_i, kp, kd, ki, np.linalg.inv(kp), 10 ** 0.5,
                  200.0, False, Guards(), a, z_posture)
    safe_law_kernel(T.g_out, T.V_out, T.J_star, T.M, T.h, T.out_bias, dphi[6:], J_arm,
                    z_posture, ref.pose, ref.twist, ref.accel, F_i, kp, kd, ki,
                    np.linalg.inv(kp), 10 ** 0.5, 200.0, False, np.array(Guards().kernel_vector()),
                    w.m6, w.v6, w.vn, w.m6n, b)
    assert np.all(np.isfinite(b))
    assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(a).max()))


def test_law_terms_names_the_terms_in_use():
    """What a campaign summary says: each robust term named only when it is on."""
    assert C.law_terms("off", Guards()) == "the paper's law (eqs. 95-128)"
    default = C.law_terms("on", Guards())
    assert "R1" in default and "R2" in default and "R3" not in default
    weighted = C.law_terms("on", Guards(allocation_weight=0.25))
    assert weighted.endswith("inertia-weighted allocation R3 (p 0.25)")
    assert C.law_terms("on", guards_from({**ROBUST_TERMS_OFF})) == "the paper's law + guards S1-S5"


def test_allocation_weight_is_validated():
    with pytest.raises(sm.GainError, match="allocation_weight must be in"):
        Guards(allocation_weight=1.5)
    with pytest.raises(sm.GainError, match="allocation_weight must be >= 0"):
        Guards(allocation_weight=-0.1)
