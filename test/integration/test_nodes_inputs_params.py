"""
Inputs from other stacks and parameter handling over DDS; a probe plays the other nodes.

The controller process runs with ``use_sim_time:=true`` and no /clock is ever published: its
watchdog must still run on wall time.

- inputs: extra joints in /joint_states are ignored, a 4-digit quaternion is normalised, a
  quaternion beyond 1e-3 is refused naming its norm, a reference in a frame other than
  ``world`` or for another joint is refused naming frame and expected frame, a reference
  ignored by ``sync: exact`` is logged once with the fix; a goal in ``base_link`` is refused
  by the trajectory node naming both frames;
- parameters: integer gains at start (``kp:=60``, an integer list), ``ros2 param get`` shows the
  gains in use, a run-time set is applied at the next step (the torque equals a fresh
  controller with the new gains), a set violating Theorem 1 is refused naming the condition.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from support_controller_io import CMD, DT_NS, command_for, good_messages
from support_nodes import Probe, log_dir, node

import spacemanip_ros as sm
from spacemanip_ros.nodes.setup_model import initial_state

pytestmark = pytest.mark.dds

@pytest.fixture(scope="module")
def rig(module_domain: int):
    scen = sm.load_scenario("trapezoid")
    robot = scen.controller_robot()
    d = log_dir("inputs_params")
    probe = Probe(module_domain, d, [CMD])
    procs = [probe]
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        ctrl = node("controller", module_domain, d, scenario="trapezoid", input_timeout=0.5,
                    use_sim_time=True, kp=60, kd=[15, 15, 15, 15, 15, 15], ki=10.0)
        # Paced by /clock, which nobody publishes here: it never answers the probe's states.
        traj = node("trajectory", module_domain, d, scenario="trapezoid", time_source="clock")
        procs += [ctrl, traj]
        probe.send({"op": "wait_matched", "pubs": ["js", "odom", "ref", "goal"]})
        probe.wait_for(lambda e: e.get("event") == "matched", 120.0, "controller matched")
        assert ctrl.wait_log("configured", 120.0), ctrl.log()
        yield probe, scen, robot, ctrl, traj
    finally:
        for p in reversed(procs):
            p.stop()


def param(probe: Probe, op: str, name: str, **extra) -> dict:
    mark = probe.mark()
    probe.send({"op": op, "node": "/controller", "name": name, **extra})
    return probe.wait_for(lambda e: e.get("event") == op and e["name"] == name, 30.0,
                          f"{op} {name}", mark)


def send(probe: Probe, msgs: dict) -> int:
    mark = probe.mark()
    for msg in msgs.values():
        probe.send(msg)
    return mark


def test_int_gains_accepted_and_shown(rig) -> None:
    probe, *_ = rig
    assert param(probe, "get_param", "kp")["value"] == [60.0] * 6  # the diagonal in use
    assert param(probe, "get_param", "kd")["value"] == [15.0] * 6
    assert param(probe, "get_param", "w_t")["value"] == pytest.approx(10 ** 0.5)
    assert param(probe, "get_param", "lambda0")["value"] == 200.0


def test_gain_set_applied_at_next_step_and_theorem1_refusal(rig) -> None:
    probe, scen, robot, ctrl, _ = rig
    res = param(probe, "set_param", "ki", value=[20.0])  # Kd = 15 < Ki: Theorem 1 fails
    assert not res["successful"] and "Kd - Ki" in res["reason"], res
    assert param(probe, "get_param", "ki")["value"] == [10.0] * 6
    res = param(probe, "set_param", "kp", value=90)  # an integer, at run time
    assert res["successful"], res
    # It stays the double list it is declared as (before: an integer from then on).
    assert param(probe, "get_param", "kp")["value"] == [90.0]
    k = 3
    mark = send(probe, good_messages(scen, robot, k))
    tau = np.array(command_for(probe, k * DT_NS, mark))
    assert ctrl.wait_log("parameters applied at this step: kp=[90.0]", 10.0)
    msgs = good_messages(scen, robot, k)
    phi, dphi = scen.phi0, scen.dphi0
    ref = scen.make_trajectory(sm.forward_kinematics(robot, phi)).sample(k * 0.01)
    fresh = scen.make_controller(kp=90.0)
    expected, _ = fresh.step(phi, dphi, ref)
    old, _ = scen.make_controller().step(phi, dphi, ref)
    assert msgs  # the same inputs the probe sent
    print(f"new gains: |tau - tau(kp=90)| = {np.abs(tau - expected).max():.2e}, "
          f"|tau - tau(kp=60)| = {np.abs(tau - old).max():.2e}")
    assert np.abs(tau - expected).max() < 1e-6 * max(1.0, np.abs(expected).max())
    assert np.abs(tau - old).max() > 1e-3
    assert param(probe, "set_param", "kp", value=[60.0])["successful"]


def test_extra_joint_ignored_and_quaternion_tolerance(rig) -> None:
    probe, scen, robot, ctrl, _ = rig
    k = 10
    msgs = good_messages(scen, robot, k)
    js = msgs["js"]
    js["name"] = [*js["name"], "gripper_joint"]
    js["position"] = [*js["position"], 0.3]
    js["velocity"] = [*js["velocity"], 0.0]
    msgs["odom"]["q"] = [0.99997 * v for v in msgs["odom"]["q"]]  # as a 4-digit quaternion
    mark = send(probe, msgs)
    assert np.abs(command_for(probe, k * DT_NS, mark)).max() > 1.0, "real torque"
    k += 1
    msgs = good_messages(scen, robot, k)
    msgs["odom"]["q"] = [1.01 * v for v in msgs["odom"]["q"]]
    mark = send(probe, msgs)
    assert command_for(probe, k * DT_NS, mark) == [0.0] * robot.n_arm
    assert ctrl.wait_log("tolerance 0.001)", 10.0), ctrl.log()[-2000:]
    assert "not a unit quaternion (norm 1.0" in ctrl.log()


@pytest.mark.parametrize("field,value,words", [
    ("frame", "base_link", ["header.frame_id is 'base_link', expected 'world'"]),
    ("joint", "tool0", ["joint_names[0] is 'tool0', expected 'ee_output'"]),
])
def test_reference_in_other_frame_rejected(rig, field, value, words) -> None:
    probe, scen, robot, ctrl, _ = rig
    k = 20 if field == "frame" else 22
    msgs = good_messages(scen, robot, k)
    msgs["ref"][field] = value
    mark = send(probe, msgs)
    assert command_for(probe, k * DT_NS, mark) == [0.0] * robot.n_arm
    for w in words:
        assert ctrl.wait_log(w, 10.0), ctrl.log()[-2000:]
    mark = send(probe, good_messages(scen, robot, k + 1))  # recovers
    assert np.abs(command_for(probe, (k + 1) * DT_NS, mark)).max() > 1.0


def test_goal_in_other_frame_rejected(rig) -> None:
    probe, *_, traj = rig
    probe.send({"op": "goal", "frame": "base_link", "p": [0.0, 4.0, 0.6], "q": [0, 0, 0, 1.0]})
    assert traj.wait_log("header.frame_id is 'base_link', expected 'world'", 20.0), traj.log()


def test_sync_exact_ignored_reference_logged_once_with_fix(rig) -> None:
    probe, scen, robot, ctrl, _ = rig
    k = 40
    msgs = good_messages(scen, robot, k)
    msgs["ref"]["stamp"] = 1_797_000_000 * 10 ** 9  # a wall-clock stamp
    mark = send(probe, msgs)
    # No /clock is ever published and use_sim_time is true: the watchdog still fires.
    assert command_for(probe, k * DT_NS, mark) == [0.0] * robot.n_arm
    assert ctrl.wait_log("set sync:=latest", 10.0), ctrl.log()[-2000:]
    mark = send(probe, {"js": {**msgs["js"], "stamp": (k + 1) * DT_NS},
                        "odom": {**msgs["odom"], "stamp": (k + 1) * DT_NS}})
    command_for(probe, (k + 1) * DT_NS, mark)
    assert ctrl.log().count("set sync:=latest") == 1


def test_initial_state_parameters_override_the_scenario_before_its_size_is_checked():
    """
    A model with an extra joint, the scenario's params and arm/arm_rate of the model's length.

    Before: ``scenario initial state has 13 coordinates, the model 14`` (checked before the
    overrides). Now the parameters replace the scenario's arm part; its base part (six numbers)
    still applies; without the arm parameters the error names what to set.
    """
    scen = sm.load_scenario("trapezoid")
    names = (*scen.controller_robot().arm_joint_names, "gripper")
    robot = SimpleNamespace(n_dof=14, n_arm=8, arm_joint_names=names)
    values = {"arm_deg": [10.0] * 8, "arm_rate": [0.0] * 8}
    phi, dphi = initial_state(values, robot, scen)
    assert phi.shape == dphi.shape == (14,)
    np.testing.assert_allclose(phi[6:], np.radians(10.0))
    np.testing.assert_array_equal(dphi[:6], scen.dphi0[:6])  # the scenario's base spin
    with pytest.raises(ValueError, match="13 coordinates, the model 14.*'arm'"):
        initial_state({"arm_rate": [0.0] * 8}, robot, scen)
    # No scenario, no parameters: the paper's arm starts in the section-10 posture.
    phi, _ = initial_state({}, scen.controller_robot(), None)
    np.testing.assert_allclose(phi[6:], np.radians([0, 0, 60, -90, 0, 0, 0]))
