"""SE(3) trajectories (pose, body twist and acceleration consistent) and scenario files."""

import numpy as np
import pytest
from support_numerics import central_difference

import spacemanip_ros as sm
from spacemanip_ros.core.lie import exp_se3_general, inv_se3, vee6

START = exp_se3_general(np.array([0.1, 3.2, 1.4, 0.3, -0.2, 0.5]))


def _trajectories():
    ref = sm.Trapezoid(START, [0.2] * 3, [0.09] * 3, 0.65, 0.1, 0.75).sample(1.2)
    return {
        "trapezoid_10_2_1": sm.Trapezoid(START, [0.2] * 3, [0.09] * 3, 0.65, 0.1, 0.75),
        "linear_10_2_2": sm.Trapezoid(START, [-0.4] * 3, [0.0] * 3, 1.25, 0.0, 0.25),
        "hold": sm.Hold(START),
        "pose_move": sm.plan_pose_move(ref, START @ exp_se3_general(
            np.array([0.2, -0.1, 0.05, 0.3, 0.2, -0.4]))),
    }


@pytest.mark.parametrize("name", list(_trajectories()))
def test_twist_and_acceleration_are_derivatives_of_the_pose(name):
    traj = _trajectories()[name]
    T = max(traj.duration, 1.0)
    count = 0
    for t in np.linspace(0.013, T - 0.013, 23):
        r = traj.sample(t)
        dg = central_difference(lambda s: traj.sample(s[0]).pose, np.array([t]), np.ones(1), 1e-6)
        dV = central_difference(lambda s: traj.sample(s[0]).twist, np.array([t]), np.ones(1), 1e-6)
        assert np.allclose(vee6(inv_se3(r.pose) @ dg), r.twist, atol=1e-8), t
        assert np.allclose(dV, r.accel, atol=1e-6), t
        count += 1
    assert count == 23


def test_trapezoid_of_10_2_1_reading():
    """2.25 s; about 36 cm and about 0.1 rad about every axis (section 10.2.1's text)."""
    traj = _trajectories()["trapezoid_10_2_1"]
    assert np.isclose(traj.duration, 2.25)
    end = traj.sample(5.0)
    d = end.pose[:3, 3] - START[:3, 3]
    assert np.allclose(d, d[0]) and np.isclose(np.linalg.norm(d), 0.3757, atol=5e-4)
    rot = sm.core.lie.log_so3(end.pose[:3, :3] @ START[:3, :3].T)
    assert np.allclose(rot, 0.0976, atol=5e-4)
    assert np.allclose(end.twist, 0.0) and np.allclose(end.accel, 0.0)
    mid = traj.sample(1.1)  # cruise: 0.7 a per axis in the spatial frame
    assert np.allclose(mid.pose[:3, :3] @ mid.twist[:3], 0.14)
    assert np.allclose(mid.pose[:3, :3] @ mid.twist[3:], 0.063)
    assert np.allclose(traj.sample(0.0).accel[:3], START[:3, :3].T @ np.full(3, 0.2))


def test_linear_trapezoid_of_10_2_2_reading():
    traj = _trajectories()["linear_10_2_2"]
    assert np.isclose(traj.duration, 2.75)
    end = traj.sample(3.0)
    assert np.allclose(end.pose[:3, 3] - START[:3, 3], -0.75)
    assert np.allclose(end.pose[:3, :3], START[:3, :3])


def test_pose_move_reaches_goal_within_bounds():
    traj = _trajectories()["pose_move"]
    goal = traj.goal
    assert np.allclose(traj.sample(traj.duration).pose, goal, atol=1e-12)
    ts = np.linspace(0.0, traj.duration, 400)
    v = [np.linalg.norm(traj.sample(t).pose[:3, :3] @ traj.sample(t).twist[:3]) for t in ts]
    w = [np.linalg.norm(traj.sample(t).twist[3:]) for t in ts]
    v0 = np.linalg.norm(traj.sample(0.0).twist[:3])
    assert max(v) <= max(0.1, v0) * 1.02 and max(w) <= 0.2 * 1.02
    with pytest.raises(ValueError, match="v_max"):
        sm.plan_pose_move(traj.sample(0.0), goal, v_max=0.0)


def test_scenarios_load():
    tr = sm.load_scenario("trapezoid")
    assert tr.n_steps == 345 and tr.dt == 0.01 and tr.plant_masses == "table3"
    assert np.isclose(tr.phi0[8], np.pi / 3) and np.isclose(tr.phi0[9], -np.pi / 2)
    assert np.isclose(tr.dphi0[3], 0.2) and np.allclose(np.delete(tr.dphi0, 3), 0.0)
    assert np.allclose(tr.kp, 60 * np.eye(6)) and np.allclose(tr.ki, 10 * np.eye(6))
    sg = sm.load_scenario("singularity")
    assert np.allclose(np.rad2deg(sg.phi0), [0, 0, 0, -28, 20, 15, 90, 20, -25, -60, 0, 0, 0])
    assert np.allclose(sg.dphi0, 0.0)


BASE = """
controller: {dt: 0.01, kp: 60, kd: 15, ki: 10}
initial_state: {arm_deg: [0, 0, 60, -90, 0, 0, 0]}
trajectory: {type: hold}
duration: 1.0
"""


@pytest.mark.parametrize("change, field", [
    ("duration: -1", "duration"),
    ("controller: {dt: 0.01, kp: 60, kd: 5, ki: 10}",
     "controller.kp, controller.kd, controller.ki: Kd - Ki is not positive definite"),
    ("controller: {dt: 0, kp: 60, kd: 15, ki: 10}", "controller.dt"),
    ("initial_state: {arm_deg: [0, 0, 60]}", "initial_state.arm_deg"),
    ("initial_state: {arm: [0, 0, 0, 0, 0, 0, 0], arm_deg: [0, 0, 0, 0, 0, 0, 0]}",
     "initial_state.arm"),
    ("trajectory: {type: spiral}", "trajectory.type"),
    ("trajectory: {type: trapezoid, linear_accel: [1, 2]}", "trajectory.linear_accel"),
    ("plant: {masses: heavy}", "plant.masses"),
])
def test_bad_scenario_names_file_and_field(tmp_path, change, field):
    key = change.split(":")[0]
    lines = [ln for ln in BASE.strip().splitlines() if not ln.startswith(key + ":")]
    path = tmp_path / "bad.yaml"
    path.write_text("\n".join(lines + [change]) + "\n")
    with pytest.raises(sm.ScenarioError) as err:
        sm.load_scenario(str(path))
    assert str(path) in str(err.value) and field in str(err.value), str(err.value)


def test_missing_scenario():
    with pytest.raises(sm.ScenarioError, match="no such scenario"):
        sm.load_scenario("does_not_exist")
