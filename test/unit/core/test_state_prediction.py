"""Latency compensation of the measured state (eq. R4): the model, the plant, the loop."""

from __future__ import annotations

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.closed_loop import run_closed_loop
from spacemanip_ros.core.control import law_terms
from spacemanip_ros.core.control_defaults import Guards
from spacemanip_ros.core.errors import GainError
from spacemanip_ros.core.kinematics import forward_kinematics
from spacemanip_ros.core.measurement import SensorActuator, SensorActuatorModel
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.state_prediction import PREDICTION_SUBSTEP, StatePredictor


def _moving_start():
    """10.2.1's scenario and its start with the arm moving at zero momentum (eq. 68)."""
    scen = sm.load_scenario("trapezoid")
    ctrl = scen.make_controller()
    dq0 = np.array([0.3, -0.2, 0.1, 0.4, -0.5, 0.6, -0.3])
    S, _ = ctrl.model.momentum_map(scen.phi0, np.zeros(6))
    return scen, np.concatenate([-S @ dq0, dq0])


SENT = np.array([[20.0, -15.0, 10.0, 12.0, 0.2, -0.1, 0.05],
                 [-10.0, 18.0, -5.0, 8.0, -0.1, 0.15, 0.1]])


def test_prediction_is_the_model_over_the_torques_in_their_order():
    """On the controller's own model, (R4) is the state after the torques sent, in order.

    The predictor from the state two periods old equals the model stepped with tau_{k-2} +
    d_hat, then tau_{k-1} + d_hat (the same integrator: to rounding), and differs from the
    torques swapped or d_hat left out. Before two torques are known, and after forget(), it
    returns the measured state.
    """
    scen, dphi0 = _moving_start()
    robot = scen.controller_robot()
    d_hat = np.array([0.5, -0.3, 0.2, 0.1, 0.01, -0.02, 0.005])
    pred = StatePredictor(robot, scen.dt, 2)
    assert pred.predict(scen.phi0, dphi0, d_hat)[1] is dphi0
    for _ in SENT:
        pred.remember(np.zeros(7))  # older torques leave the ring
    for tau in SENT:
        pred.remember(tau)
    phi, dphi = pred.predict(scen.phi0, dphi0, d_hat)

    def model(order, d):
        p = Plant(robot, scen.phi0, dphi0, PREDICTION_SUBSTEP)
        for tau in order:
            p.step(tau + d, scen.dt)
        return p.phi, p.dphi

    want = model(SENT, d_hat)
    np.testing.assert_allclose(phi, want[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(dphi, want[1], rtol=0, atol=1e-12)
    assert np.abs(dphi - model(SENT[::-1], d_hat)[1]).max() > 1e-3
    assert np.abs(dphi - model(SENT, 0.0)[1]).max() > 1e-3
    pred.forget()
    assert pred.predict(scen.phi0, dphi0, d_hat)[1] is dphi0
    with pytest.raises(ValueError, match="latency steps"):
        StatePredictor(robot, scen.dt, 0)


def test_prediction_follows_the_true_plant():
    """On the plant with the true masses (Table 3; the model has Table 2), (R4) is 4x closer.

    From a moving start, two periods of large torques: the state two periods old misses the
    change of the rates entirely (5.6 rad/s on a light wrist); the model's prediction recovers
    all but the model error's share (0.77 rad/s measured: the tables' wrist inertias differ).
    """
    scen, dphi0 = _moving_start()
    plant = Plant(scen.plant_robot(), scen.phi0, dphi0, scen.substep)
    for tau in SENT:
        plant.step(tau, scen.dt)
    pred = StatePredictor(scen.controller_robot(), scen.dt, 2)
    for tau in SENT:
        pred.remember(tau)
    phi, dphi = pred.predict(scen.phi0, dphi0, None)
    stale = np.abs(dphi0[6:] - plant.dphi[6:]).max()
    err = np.abs(dphi[6:] - plant.dphi[6:]).max()
    assert stale > 0.5 and err < 0.25 * stale, (stale, err)
    assert np.abs(phi - plant.phi).max() < 0.25 * np.abs(scen.phi0 - plant.phi).max()


def _delayed_gain_error_run(latency_steps: int) -> sm.ClosedLoopResult:
    """10.2.1 measured 2 periods late, shoulder_y's actuator at 0.918 of its command."""
    scen = sm.load_scenario("trapezoid")
    robot = scen.plant_robot()
    scale = [1.0] * robot.n_arm
    scale[robot.arm_joint_names.index("shoulder_y")] = 0.918
    sensor = SensorActuator(SensorActuatorModel(delay_steps=2, torque_scale=tuple(scale)),
                            robot)
    plant = Plant(robot, scen.phi0, scen.dphi0, scen.substep, dynamics=scen.plant_dynamics)
    ctrl = scen.make_controller(guards={**scen.guards.as_dict(), "latency_steps": latency_steps})
    traj = scen.make_trajectory(forward_kinematics(scen.controller_robot(), scen.phi0))
    return run_closed_loop(plant, ctrl, traj, scen.dt, scen.n_steps, scen.name, sensor)


def test_latency_compensation_settles_the_hand_under_delay_and_gain_error():
    """2 periods of delay and a 8 % gain error on shoulder_y: R4 ends on target, without not.

    The case of the robust-terms study (docs/studies/robust_terms.md): the default law's hand
    rotation rings and ends tens of mrad off; with the delay compensated it ends within the
    campaigns' 5 mrad. A wrong sign or a missing latency factor in (R4) leaves it ringing.
    """
    without = _delayed_gain_error_run(0).telemetry["rotation_error"]
    with_r4 = _delayed_gain_error_run(2).telemetry["rotation_error"]
    assert without[-50:].max() > 0.02, without[-50:].max()
    assert with_r4[-50:].max() < 5e-3 and with_r4[-50:].max() < 0.1 * without[-50:].max()


def test_latency_steps_is_validated_and_named():
    """latency_steps is an integer number of periods in [0, 10], named among the law's terms."""
    for bad in (1.5, -1.0, 11.0):
        with pytest.raises(GainError, match="latency_steps"):
            Guards(latency_steps=bad)
    assert "latency compensation R4 (2 periods)" in law_terms("on", Guards(latency_steps=2))
    assert "R4" not in law_terms("on", Guards())
    scen = sm.load_scenario("trapezoid")  # what the controller node logs at configure
    on = scen.make_controller(guards={**scen.guards.as_dict(), "latency_steps": 1})
    assert on.terms == law_terms("on", on.guards) and on.terms.endswith("R4 (1 period)")
