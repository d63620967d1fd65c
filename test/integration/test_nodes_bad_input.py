"""
Acceptance (4): bad and stale input over the wire.

A probe process plays simulator and trajectory node for the controller process; every bad
message gives a log line naming the problem, an ERROR diagnostic and a zero-torque command
(never NaN), and good input recovers.
"""

from __future__ import annotations

import numpy as np
import pytest
from support_controller_io import CMD, DT_NS, command_for, controller_error, good_messages
from support_nodes import Probe, log_dir, node

import spacemanip_ros as sm

pytestmark = pytest.mark.dds


@pytest.fixture(scope="module")
def rig(module_domain: int):
    scen = sm.load_scenario("trapezoid")
    robot = scen.controller_robot()
    d = log_dir("bad_input")
    probe = Probe(module_domain, d, [CMD, "/diagnostics", "/rosout"])
    ctrl = None
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        ctrl = node("controller", module_domain, d, scenario="trapezoid", input_timeout=0.5)
        probe.send({"op": "wait_matched", "pubs": ["js", "odom", "ref"]})
        probe.wait_for(lambda e: e.get("event") == "matched", 60.0, "controller matched")
        yield probe, scen, robot
    finally:
        if ctrl is not None:
            ctrl.stop()
        probe.stop()


def corrupt_js(name: str, msg: dict) -> dict:
    msg = dict(msg)
    if name == "unknown_joint":
        msg["name"] = ["bogus_joint", *msg["name"][1:]]
    elif name == "missing_joint":
        msg["name"], msg["position"], msg["velocity"] = (msg["name"][:-1], msg["position"][:-1],
                                                         msg["velocity"][:-1])
    elif name == "short_velocity":
        msg["velocity"] = msg["velocity"][:-2]
    elif name == "nan_position":
        msg["position"] = [*msg["position"][:2], float("nan"), *msg["position"][3:]]
    elif name == "inf_velocity":
        msg["velocity"] = [float("inf"), *msg["velocity"][1:]]
    return msg


CASES = [
    # An unknown name is ignored (extra joints are allowed): the arm joint it replaced is missing.
    ("js", "unknown_joint", ["/joint_states", "missing", "shoulder_z"]),
    ("js", "missing_joint", ["/joint_states", "missing", "wrist_x"]),
    ("js", "short_velocity", ["/joint_states", "velocity"]),
    ("js", "nan_position", ["/joint_states", "position", "shoulder_x"]),
    ("js", "inf_velocity", ["/joint_states", "velocity", "shoulder_z"]),
    ("odom", "non_unit_quaternion", ["/base/odom", "orientation", "unit quaternion"]),
    # Another stack's odometry (REP 105 odom -> base_footprint): no transform is attempted.
    ("odom", "odom_frame", ["/base/odom", "header.frame_id is 'odom', expected 'world'"]),
    ("odom", "base_footprint", ["/base/odom", "child_frame_id is 'base_footprint', expected "
                                "'base_link'"]),
    ("ref", "nan_twist", ["/ee/reference", "velocities"]),
]


def test_bad_inputs_rejected_and_recovered(rig) -> None:
    probe, scen, robot = rig
    k = 1
    for topic, case, words in CASES:
        # Good triple first: a real (non-zero) command.
        mark = probe.mark()
        for msg in good_messages(scen, robot, k).values():
            probe.send(msg)
        assert np.max(np.abs(command_for(probe, k * DT_NS, mark))) > 1.0
        k += 1
        msgs = good_messages(scen, robot, k)
        if topic == "js":
            msgs["js"] = corrupt_js(case, msgs["js"])
        elif case == "odom_frame":
            msgs["odom"]["frame"] = "odom"
        elif case == "base_footprint":
            msgs["odom"]["child"] = "base_footprint"
        elif topic == "odom":
            msgs["odom"]["q"] = [2.0 * v for v in msgs["odom"]["q"]]
        else:
            msgs["ref"]["v"] = [float("nan"), *msgs["ref"]["v"][1:]]
        mark = probe.mark()
        for msg in msgs.values():
            probe.send(msg)
        assert command_for(probe, k * DT_NS, mark) == [0.0] * robot.n_arm, f"{case}: zero torque"
        controller_error(probe, words, mark)
        k += 1
    # Recovery: good input again computes real torques.
    mark = probe.mark()
    for msg in good_messages(scen, robot, k).values():
        probe.send(msg)
    assert np.max(np.abs(command_for(probe, k * DT_NS, mark))) > 1.0


def test_stale_reference_gives_zero_torque_then_recovers(rig) -> None:
    probe, scen, robot = rig
    k = 500
    msgs = good_messages(scen, robot, k)
    mark = probe.mark()
    probe.send(msgs["js"])
    probe.send(msgs["odom"])  # no reference for this state: stale after input_timeout
    assert command_for(probe, k * DT_NS, mark) == [0.0] * robot.n_arm
    controller_error(probe, ["stale", "/ee/reference"], mark)
    k += 1
    mark = probe.mark()
    for msg in good_messages(scen, robot, k).values():
        probe.send(msg)
    assert np.max(np.abs(command_for(probe, k * DT_NS, mark))) > 1.0
    probe.wait_for(lambda e: e.get("topic") == "/diagnostics" and any(
        s["level"] < 2 and s["name"].endswith("controller") for s in e["status"]), 20.0,
        "the controller's diagnostic back below ERROR", mark)
