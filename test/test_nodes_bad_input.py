"""
Acceptance (4): bad and stale input over the wire.

A probe process plays simulator and trajectory node for the controller process; every bad
message gives a log line naming the problem, an ERROR diagnostic and a zero-torque command
(never NaN), and good input recovers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_nodes_support import Probe, log_dir, node

import spacemanip_ros as sm

pytestmark = pytest.mark.dds

DT_NS = 10_000_000
CMD = "/effort_controller/commands"


@pytest.fixture(scope="module")
def rig():
    scen = sm.load_scenario("trapezoid")
    robot = scen.controller_robot()
    d = log_dir("bad_input")
    probe = Probe(104, d, [CMD, "/diagnostics", "/rosout"])
    ctrl = None
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        ctrl = node("controller", 104, d, scenario="trapezoid", input_timeout=0.5)
        probe.send({"op": "wait_matched", "pubs": ["js", "odom", "ref"]})
        probe.wait_for(lambda e: e.get("event") == "matched", 60.0, "controller matched")
        yield probe, scen, robot
    finally:
        if ctrl is not None:
            ctrl.stop()
        probe.stop()


def good_messages(scen: sm.Scenario, robot, k: int) -> dict:
    phi, dphi = scen.phi0, scen.dphi0
    g = sm.base_pose(robot, phi[:6])
    V = sm.base_body_twist(robot, phi[:6], dphi[:6])
    q = sm.core.lie.quat_from_rot(g[:3, :3])
    ref = scen.make_trajectory(sm.forward_kinematics(robot, phi)).sample(k * 0.01)
    stamp = k * DT_NS
    return {
        "js": {"op": "js", "stamp": stamp, "name": list(robot.arm_joint_names),
               "position": list(phi[6:]), "velocity": list(dphi[6:])},
        "odom": {"op": "odom", "stamp": stamp, "p": list(g[:3, 3]), "q": list(q),
                 "v": list(V)},
        "ref": {"op": "ref", "stamp": stamp, "p": list(ref.pose[:3, 3]),
                "q": list(sm.core.lie.quat_from_rot(ref.pose[:3, :3])),
                "v": list(ref.twist), "a": list(ref.accel)},
    }


def command_for(probe: Probe, stamp: int, since: int, timeout: float = 20.0) -> list:
    ev = probe.wait_for(lambda e: e.get("topic") == CMD and e.get("stamp") == stamp, timeout,
                        f"the command for stamp {stamp}", since)
    assert all(math.isfinite(v) for v in ev["data"]), "a command must never carry NaN/Inf"
    return ev["data"]


def controller_error(probe: Probe, words: list[str], since: int) -> None:
    probe.wait_for(lambda e: e.get("topic") == "/diagnostics" and any(
        s["level"] == 2 and s["name"].endswith("controller") for s in e["status"]), 20.0,
        "an ERROR diagnostic of the controller", since)
    probe.wait_for(lambda e: e.get("topic") == "/rosout" and e["name"] == "controller"
                   and all(w in e["msg"] for w in words), 20.0,
                   f"a controller log naming {words}", since)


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
