"""
The probe as the controller's peers: its input messages and what it must answer.

A support module, not a test module. A probe (:class:`support_nodes.Probe`) plays simulator and
trajectory node for a controller process: :func:`good_messages` builds the probe commands of one
valid step, :func:`command_for` waits for the command of a stamp, :func:`controller_error` for
the controller's report of bad input.
"""

from __future__ import annotations

import math

from support_nodes import Probe

import spacemanip_ros as sm

#: Step of the messages the probe plays [ns] (the trapezoid's 100 Hz).
DT_NS = 10_000_000
#: The controller's command topic.
CMD = "/effort_controller/commands"


def good_messages(scen: sm.Scenario, robot, k: int) -> dict:
    """Return the probe commands (js, odom, ref) of step ``k`` of ``scen`` at its initial state."""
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
    """Wait for the controller's command of ``stamp`` (never NaN/Inf); return its torques."""
    ev = probe.wait_for(lambda e: e.get("topic") == CMD and e.get("stamp") == stamp, timeout,
                        f"the command for stamp {stamp}", since)
    assert all(math.isfinite(v) for v in ev["data"]), "a command must never carry NaN/Inf"
    return ev["data"]


def controller_error(probe: Probe, words: list[str], since: int) -> None:
    """Wait for an ERROR diagnostic of the controller and a log line naming all ``words``."""
    probe.wait_for(lambda e: e.get("topic") == "/diagnostics" and any(
        s["level"] == 2 and s["name"].endswith("controller") for s in e["status"]), 20.0,
        "an ERROR diagnostic of the controller", since)
    probe.wait_for(lambda e: e.get("topic") == "/rosout" and e["name"] == "controller"
                   and all(w in e["msg"] for w in words), 20.0,
                   f"a controller log naming {words}", since)
