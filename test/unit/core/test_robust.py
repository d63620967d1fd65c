"""
The robust law's terms (docs/robustness.md) in closed loops: observer (R2) and posture task (R1).

The formula of R1 against the projector is in ``test_safety.py``.

Each test fails when its term's sign or gain is wrong: the observer must converge to the torque
error the plant really has (not its negative, not a multiple), and the posture task must pull
the self-motion back to its posture.
"""

from __future__ import annotations

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.closed_loop import run_closed_loop
from spacemanip_ros.core.control import posture_acceleration
from spacemanip_ros.core.control_defaults import ROBUST_TERMS_OFF, Guards
from spacemanip_ros.core.control_safe_numba import posture_kernel
from spacemanip_ros.core.errors import GainError
from spacemanip_ros.core.kinematics import forward_kinematics
from spacemanip_ros.core.lie import exp_se3_general
from spacemanip_ros.core.measurement import SensorActuator, SensorActuatorModel
from spacemanip_ros.core.observer import TorqueObserver
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.trajectory import Hold


def test_observer_first_order_response_to_a_constant_torque_error():
    """On M ddq = tau + d (h = 0) the estimate follows d_hat_k = d (1 - (1 - alpha)^k) (R2c).

    Exactly the discrete first-order step response, with d's sign and size, then clipped to the
    limits; a reset forgets it and a gap pairs no sample across it.
    """
    rng = np.random.default_rng(3)
    n, dt, T_o = 4, 0.01, 0.03
    A = rng.normal(size=(n, n))
    M = A @ A.T + n * np.eye(n)
    d = np.array([0.3, -0.02, 1.5, -4.0])
    limits = np.array([10.0, 10.0, 10.0, 2.0])
    obs = TorqueObserver(n, dt, T_o)
    alpha = dt / (T_o + dt)
    dq = np.zeros(n)
    for k in range(60):
        est = obs.update(dq, limits).copy()
        want = np.clip(d * (1.0 - (1.0 - alpha) ** k), -limits, limits)
        assert np.allclose(est, want, rtol=1e-9, atol=1e-12), k
        tau = rng.normal(size=n)
        obs.remember(dq, M, np.zeros(n), tau)
        dq = dq + dt * np.linalg.solve(M, tau + d)  # the plant over one period (ZOH, h = 0)
    assert est[3] == -2.0 and np.allclose(est[:3], d[:3], rtol=1e-6)  # clipped to the limit
    obs.forget_previous()
    assert np.array_equal(obs.update(dq + 100.0, limits), est)  # no sample across a gap
    obs.reset()
    assert not obs.update(dq, limits).any()
    with pytest.raises(ValueError, match="time constant"):
        TorqueObserver(n, dt, 0.0)


def _hold_run(bias: np.ndarray, guards: dict, steps: int = 150, dq0: np.ndarray | None = None):
    """
    Hold the start pose of 10.2.1 on the controller's own model (no model error).

    With an actuator offset ``bias`` and, if given, joint rates ``dq0`` at zero momentum (None:
    the scenario's state): only the terms under test act.
    """
    scen = sm.load_scenario("trapezoid")
    robot = scen.controller_robot()
    dphi0 = scen.dphi0.copy()
    ctrl = scen.make_controller(guards={**scen.guards.as_dict(), **guards})
    if dq0 is not None:  # joint rates dq0 at zero momentum (eq. 68): the base does not drift
        S, _ = ctrl.model.momentum_map(scen.phi0, np.zeros(6))
        dphi0 = np.concatenate([-S @ dq0, dq0])
    plant = Plant(robot, scen.phi0, dphi0, scen.substep)
    sensor = SensorActuator(SensorActuatorModel(torque_bias=tuple(bias)), robot)
    traj = Hold(forward_kinematics(robot, scen.phi0))
    infos = []
    step = ctrl.step

    def recording_step(phi, dphi, ref):
        tau, info = step(phi, dphi, ref)
        infos.append(info)
        return tau, info

    ctrl.step = recording_step
    return run_closed_loop(plant, ctrl, traj, scen.dt, steps, "hold", sensor), infos


def test_observer_passes_rate_noise_as_the_stated_gain():
    """White joint-rate noise enters d_hat with std ``alpha sqrt(2 / (2 - alpha)) M sigma / dt``.

    The residual (R2b) differences the rates, so the filter (R2c) sees ``M (n_k - n_{k-1}) /
    dt``; its variance through the first-order filter is ``2 alpha^2 / (2 - alpha)`` times
    ``(M sigma / dt)^2``. The formula is in the observer's docstring and docs/robustness.md;
    a filter that passed white noise (``sqrt(2 alpha / (2 - alpha))``) is 2.2x off.
    """
    dt, T_o, sigma, m = 0.01, 0.04, 0.01, 5.0
    obs = TorqueObserver(1, dt, T_o, compiled=False)
    rng = np.random.default_rng(3)
    limits, zero, M = np.full(1, 1e9), np.zeros(1), np.full((1, 1), m)
    est = np.empty(40000)
    for k in range(est.size):
        dq = rng.normal(0.0, sigma, 1)
        est[k] = obs.update(dq, limits)[0]
        obs.remember(dq, M, zero, zero)
    alpha = dt / (T_o + dt)
    expected = alpha * np.sqrt(2.0 / (2.0 - alpha)) * m * sigma / dt
    assert est[100:].std() == pytest.approx(expected, rel=0.03)


def test_a_gap_in_the_steps_is_neither_integrated_nor_paired():
    """After an input outage the integral advances by one dt, the observer takes no sample.

    The period measured across an outage (1 s) is not a control period: integrating the error
    over it (eq. 109) winds the integral up by 100 periods at once, which the safe law then
    freezes (S2) and pushes the arm away with; pairing the rates across it (R2b) charges the
    observer with torques the plant never had. A period of 2 dt (one late state) still counts.
    """
    scen = sm.load_scenario("trapezoid")
    robot = scen.controller_robot()
    g0 = forward_kinematics(robot, scen.phi0)
    ref = sm.Reference(g0 @ exp_se3_general(np.array([0.01, 0, 0, 0, 0, 0.01])), np.zeros(6),
                       np.zeros(6))
    dphi = scen.dphi0.copy()

    def after(period):
        ctrl = scen.make_controller()
        ctrl.step(scen.phi0, scen.dphi0, ref)
        F_1, d_1 = ctrl.F_i.copy(), ctrl.observer.estimate.copy()
        dphi[6:] = scen.dphi0[6:] + 0.05
        _, info = ctrl.step(scen.phi0, dphi, ref, period)
        return ctrl.F_i - F_1, info["disturbance"] - d_1

    dF_dt, dd_dt = after(scen.dt)
    dF_gap, dd_gap = after(1.0)
    dF_late, dd_late = after(2.0 * scen.dt)
    assert np.abs(dF_dt).max() > 0.0 and np.abs(dd_dt).max() > 0.0
    assert np.allclose(dF_gap, dF_dt, rtol=1e-12, atol=0.0) and not dd_gap.any()
    assert np.allclose(dF_late, 2.0 * dF_dt, rtol=1e-12) and np.abs(dd_late).max() > 0.0


def test_compiled_posture_task_equals_the_numpy_one():
    """The compiled posture term (eq. R1) writes what the numpy reference writes, bit for bit."""
    rng = np.random.default_rng(5)
    for _ in range(50):
        q, q_c, dq = rng.normal(size=(3, 7))
        k_c, d_c = rng.uniform(0.0, 20.0, 2)
        out = [np.empty((2, 7)) for _ in range(2)]
        posture_acceleration(q, q_c, dq, k_c, d_c, *out[0])
        posture_kernel(q, q_c, dq, k_c, d_c, *out[1])
        assert np.array_equal(out[0], out[1])
        assert np.array_equal(out[0][1], -k_c * (q - q_c) - d_c * dq)


def test_compiled_observer_step_equals_the_numpy_step():
    """The compiled step (numba) and the numpy step of eqs. (R2b)-(R2c) agree to rounding."""
    pytest.importorskip("numba")
    rng = np.random.default_rng(4)
    n, limits = 7, np.full(7, 2.0)
    compiled, numpy_ = (TorqueObserver(n, 0.01, 0.04, compiled=c) for c in (True, False))
    assert compiled._step is not numpy_._step
    for _ in range(50):  # large residuals too, so the clipping acts
        A = rng.standard_normal((n, n))
        M, h, tau, dq = A @ A.T + np.eye(n), rng.standard_normal(n), rng.standard_normal(n), \
            rng.standard_normal(n)
        for obs in (compiled, numpy_):
            obs.update(dq, limits)
            obs.remember(dq, M, h, tau)
        np.testing.assert_allclose(compiled.estimate, numpy_.estimate, rtol=0, atol=1e-12)
    assert np.abs(compiled.estimate).max() == 2.0  # clipped at the limit at the end


def test_observer_estimates_an_actuator_offset_and_cancels_it():
    """A wrist offset of 2 mNm (and 0.2 Nm on the shoulder): the estimate converges to it.

    The plant gets tau + b, so the torque error of eq. (R2a) is +b; after 1.5 s the estimate is
    b to 2 %, the output holds to 0.1 mm, and without the observer the same offset drifts the
    wrists (the comparison fails for a wrong sign, which doubles the error instead).
    """
    bias = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 2e-3, 0.0])
    res, infos = _hold_run(bias, {}, dq0=np.zeros(7))
    est = infos[-1]["disturbance"]
    assert np.allclose(est, bias, rtol=0.02, atol=1e-3), est
    assert abs(est[5] - bias[5]) < 0.05 * bias[5]
    assert res.telemetry["position_error"][-1] < 1e-4
    off, _ = _hold_run(bias, {"observer_time_constant": 0.0}, dq0=np.zeros(7))
    q_drift = np.abs(res.phi[-1, 6:] - res.phi[0, 6:]).max()
    q_drift_off = np.abs(off.phi[-1, 6:] - off.phi[0, 6:]).max()
    assert q_drift < 0.1 * q_drift_off, (q_drift, q_drift_off)


def test_posture_task_returns_the_self_motion_to_the_posture():
    """A start velocity along the self-motion: the posture task brings q back to its posture.

    The null direction of J* at the start (at rest otherwise), at 0.5 rad/s: with the posture
    task (R1, k_c = 1/s^2, critically damped: displacement v0 t exp(-t), peak v0 / e at 1 s)
    the joints return to q_c (below 5 % of the peak after 6 s); without it only the joint
    damping k_q0 acts and the self-motion stays displaced by about v0 / k_q0.
    """
    scen = sm.load_scenario("trapezoid")
    model = scen.make_controller().model
    T = model.control_terms_measured(scen.phi0, np.zeros(13))[1]
    null = np.linalg.svd(T.J_star)[2][-1]
    no_obs = {"observer_time_constant": 0.0}
    res, _ = _hold_run(np.zeros(7), no_obs, steps=600, dq0=0.5 * null)
    err = res.telemetry["posture_error"]
    assert 0.1 < err.max() < 0.3 and err[-1] < 0.05 * err.max(), (err.max(), err[-1])
    off, _ = _hold_run(np.zeros(7), {**no_obs, "posture_gain": 0.0, "posture_damping": 0.0},
                       steps=600, dq0=0.5 * null)
    q0 = scen.phi0[6:]
    assert np.linalg.norm(off.phi[-1, 6:] - q0) > 0.5 * err.max()


def test_robust_terms_off_is_the_safe_law_and_gains_are_validated():
    """With R1–R2 off the default law is the safe law exactly; bad gains and postures refused."""
    scen = sm.load_scenario("trapezoid")
    scen.duration = 0.5
    robust = sm.run_scenario(scen)
    safe = sm.run_scenario(scen, guards={**scen.guards.as_dict(), **ROBUST_TERMS_OFF})
    assert not safe.telemetry["disturbance_max"].any()
    assert not safe.telemetry["posture_error"].any()
    assert np.abs(robust.tau - safe.tau)[1:].max() > 1e-3  # the terms do act
    for bad in ({"posture_gain": -1.0}, {"observer_time_constant": float("nan")}):
        with pytest.raises(GainError, match=next(iter(bad))):
            Guards(**bad)
    with pytest.raises(GainError, match="posture"):
        scen.make_controller(posture=np.zeros(3))


def test_scenario_plant_armature_reaches_the_plant_only(tmp_path):
    """``plant.armature`` gives the plant's rotor inertia; the controller's model has none."""
    src = sm.load_scenario("trapezoid").source_path
    with open(src, encoding="utf-8") as f:
        text = f.read()
    good, bad = tmp_path / "good.yaml", tmp_path / "bad.yaml"
    for path, arm in ((good, "{wrist_y: 0.05, elbow_x: 0.1}"), (bad, "{elbo: 0.1}")):
        path.write_text(text.replace("plant:\n", f"plant:\n  armature: {arm}\n", 1),
                        encoding="utf-8")
    scen = sm.load_scenario(str(good))
    names = list(scen.plant_robot().arm_joint_names)
    arm = scen.plant_robot().joint_armature
    assert arm[names.index("wrist_y")] == 0.05 and arm[names.index("elbow_x")] == 0.1
    assert arm.sum() == pytest.approx(0.15) and not scen.controller_robot().joint_armature.any()
    with pytest.raises(sm.ScenarioError, match="plant.armature.*elbo"):
        sm.load_scenario(str(bad))


def test_scenario_controller_armature_reaches_the_controller_model(tmp_path):
    """``controller.armature`` is the model's estimate; trapezoid_geared has it on both sides."""
    geared = sm.load_scenario("trapezoid_geared")
    plant, model = geared.plant_robot(), geared.controller_robot()
    np.testing.assert_array_equal(plant.joint_armature, model.joint_armature)
    assert plant.joint_armature.min() == 0.02 and plant.joint_armature.max() == 0.14
    with open(sm.load_scenario("trapezoid").source_path, encoding="utf-8") as f:
        text = f.read()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("controller:\n", "controller:\n  armature: {wrst: 0.1}\n", 1),
                   encoding="utf-8")
    with pytest.raises(sm.ScenarioError, match="controller.armature.*wrst"):
        sm.load_scenario(str(bad))


def test_scenario_posture_key_sets_the_posture_task(tmp_path):
    """``controller.posture_deg`` is the posture the task pulls to, not the first joints."""
    with open(sm.load_scenario("trapezoid").source_path, encoding="utf-8") as f:
        text = f.read()
    path = tmp_path / "posture.yaml"
    path.write_text(text.replace("controller:\n", "controller:\n  posture_deg: [0, 0, 50, "
                                 "-80, 0, 0, 0]\n", 1), encoding="utf-8")
    scen = sm.load_scenario(str(path))
    np.testing.assert_allclose(scen.posture, np.radians([0, 0, 50, -80, 0, 0, 0]))
    ctrl = scen.make_controller()
    ref = scen.make_trajectory(forward_kinematics(scen.controller_robot(), scen.phi0)).sample(0)
    _, info = ctrl.step(scen.phi0, scen.dphi0, ref)
    expect = np.linalg.norm(scen.phi0[6:] - scen.posture)  # 10 degrees on two joints
    assert info["posture_error"] == pytest.approx(expect) and expect > 0.2
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("controller:\n", "controller:\n  posture_deg: [0, 0]\n", 1),
                   encoding="utf-8")
    with pytest.raises(sm.ScenarioError, match="controller.posture_deg"):
        sm.load_scenario(str(bad))
