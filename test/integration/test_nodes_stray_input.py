"""
A stray message resets nothing (DDS, separate processes).

A hand-typed ``ros2 topic pub /joint_states ...`` carries stamp 0 and, typically, values the
controller refuses. Before the fix the controller took its stamp as a simulator reset
("time jumped back ... controller reset") and the trajectory node as a clock jump that dropped
the user's goal. Now only a validated message of the plant moves either node's time: the
stray message is refused, the goal move goes on, and the next state is answered as before.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support_controller_io import CMD, DT_NS
from support_nodes import Probe, log_dir, node

import spacemanip_ros as sm
from spacemanip_ros.core.lie import quat_from_rot


@pytest.mark.dds
def test_stray_joint_state_resets_neither_controller_nor_goal(domain: int) -> None:
    scen = sm.load_scenario("trapezoid")
    robot = scen.controller_robot()
    phi, dphi = scen.phi0, scen.dphi0
    g_base = sm.base_pose(robot, phi[:6])
    odom = {"op": "odom", "p": list(g_base[:3, 3]), "q": list(quat_from_rot(g_base[:3, :3])),
            "v": list(sm.base_body_twist(robot, phi[:6], dphi[:6]))}
    js = {"op": "js", "name": list(robot.arm_joint_names), "position": list(phi[6:]),
          "velocity": list(dphi[6:])}
    d = log_dir("stray_input")
    probe = Probe(domain, d, [CMD, "/rosout"])
    procs = []
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        procs = [node("trajectory", domain, d, scenario="trapezoid"),
                 node("controller", domain, d, scenario="trapezoid")]
        probe.send({"op": "wait_matched", "pubs": ["js", "odom", "goal"]})
        probe.wait_for(lambda e: e.get("event") == "matched", 60.0, "nodes matched")

        def step(k: int) -> list:
            mark = probe.mark()
            probe.send({**odom, "stamp": k * DT_NS})
            probe.send({**js, "stamp": k * DT_NS})
            ev = probe.wait_for(lambda e: e.get("topic") == CMD and e.get("stamp") == k * DT_NS,
                                30.0, f"the command for step {k}", mark)
            return ev["data"]

        for k in (1, 2, 3):
            step(k)
        g0 = sm.forward_kinematics(robot, phi)
        probe.send({"op": "goal", "p": list(g0[:3, 3] + [0.01, 0.0, 0.0]),
                    "q": list(quat_from_rot(g0[:3, :3]))})
        assert procs[0].wait_log("goal accepted", 30.0), procs[0].log()
        for k in (4, 5):
            step(k)
        mark = probe.mark()
        stray = {**js, "stamp": 0, "position": [float("nan")] * robot.n_arm}
        probe.send(stray)
        probe.wait_for(lambda e: e.get("topic") == "/rosout" and e["name"] == "controller"
                       and "rejected" in e["msg"], 20.0, "the controller refusing it", mark)
        tau = step(6)
        assert all(math.isfinite(v) for v in tau) and np.max(np.abs(tau)) > 0.0
        logs = [e["msg"] for e in probe.seen[mark:] if e.get("topic") == "/rosout"]
        assert not [m for m in logs if "jumped back" in m], logs
        assert "jumped back" not in procs[0].log() + procs[1].log()
        assert "scenario trajectory restored" not in procs[0].log()
    finally:
        for p in procs:
            p.stop()
        probe.stop()
