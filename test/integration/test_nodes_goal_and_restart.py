"""
Acceptance (3) and (5) over real DDS, in lockstep on a hold scenario.

The hold scenario is the 10.2.1 set-up with its spinning base, holding the initial output pose.
The cases are as follows.

(3) a goal published on ``/ee/goal`` by a separate plain rclpy process (the probe) mid-run is
    reached within 1 mm and 1 mrad, :data:`SETTLE` simulated seconds after the end of the move;
(5) killing the controller mid-run: the simulator keeps stepping with zero torque after its
    own timeout (reported), and a restarted controller takes over.
"""

from __future__ import annotations

import math
import re
import signal

import numpy as np
import pytest
from support_nodes import Probe, log_dir, node
from support_scenarios import hold_scenario

import spacemanip_ros as sm
from spacemanip_ros.core.lie import exp_so3, quat_from_rot, rot_from_quat

pytestmark = pytest.mark.dds

#: Simulated seconds after the end of a goal move at which the output must be at the goal.
SETTLE = 2.5


def _pose(ev: dict) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3] = rot_from_quat(np.asarray(ev["pose"][1]))
    g[:3, 3] = ev["pose"][0]
    return g


def test_goal_reached(request: pytest.FixtureRequest, domain: int) -> None:
    d = log_dir("goal")
    # Longer than the test needs (it stops the run): in lockstep the run goes as fast as the
    # machine, so the simulated time at which the goal arrives depends on the load; the check
    # is timed from the goal's acceptance instead of at a fixed end of the run.
    scen_path = hold_scenario(d, 600.0, spin=False)
    scen = sm.load_scenario(scen_path)
    g0 = sm.forward_kinematics(scen.controller_robot(), scen.phi0)
    g_goal = np.eye(4)
    g_goal[:3, :3] = exp_so3(np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0), 0.05) @ g0[:3, :3]
    g_goal[:3, 3] = g0[:3, 3] + [0.05, -0.04, 0.03]
    probe = Probe(domain, d, ["/joint_states", "/ee/pose", "/ee/desired_pose"])
    procs = [probe]
    request.addfinalizer(lambda: [p.stop() for p in reversed(procs)])
    probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
    procs.append(node("controller", domain, d, scenario=scen_path))
    traj = node("trajectory", domain, d, scenario=scen_path)
    procs.append(traj)
    # Before the run starts: the goal publisher is matched with the trajectory node and the
    # probe hears the controller and the trajectory node (a lockstep run can outpace discovery).
    probe.send({"op": "wait_matched", "pubs": ["goal"]})
    probe.wait_for(lambda e: e.get("event") == "matched", 60.0, "trajectory node on /ee/goal")
    probe.send({"op": "wait_subscribed", "topics": ["/ee/pose", "/ee/desired_pose"]})
    probe.wait_for(lambda e: e.get("event") == "subscribed", 60.0, "probe hears the nodes")
    procs.append(node("simulator", domain, d, scenario=scen_path, wait_for_subscribers=3,
                      command_timeout=120.0))
    probe.wait_for(lambda e: e.get("topic") == "/joint_states" and e["stamp"] >= 200_000_000,
                   120.0, "t = 0.2 s")
    probe.send({"op": "goal", "p": list(g_goal[:3, 3]), "q": list(quat_from_rot(g_goal[:3, :3]))})
    assert traj.wait_log("goal accepted", 60.0), traj.log()
    t_goal, t_move = map(float, re.search(r"goal accepted at t=(\S+) s: move of (\S+) s",
                                          traj.log()).groups())
    k, dt_ns = math.ceil(round((t_goal + t_move + SETTLE) / scen.dt, 6)), round(scen.dt * 1e9)
    ev = probe.wait_for(lambda e: e.get("topic") == "/ee/pose" and e["stamp"] == k * dt_ns,
                        300.0, f"the output pose {SETTLE} s after the end of the move", since=0)
    desired = probe.wait_for(lambda e: e.get("topic") == "/ee/desired_pose", 1.0,
                             "a desired pose", since=0)
    assert desired["stamp"] == 0, "the probe heard the run from its start"
    assert np.linalg.norm(_pose(desired)[:3, 3] - g0[:3, 3]) < 1e-9, "starts holding g0"
    g = _pose(ev)
    pos_err = float(np.linalg.norm(g[:3, 3] - g_goal[:3, 3]))
    R_e = g_goal[:3, :3].T @ g[:3, :3]
    rot_err = float(np.arccos(np.clip((np.trace(R_e) - 1.0) / 2.0, -1.0, 1.0)))
    print(f"goal accepted at t={t_goal:.2f} s, move of {t_move:.3f} s; error at "
          f"t={k * scen.dt:.2f} s: {pos_err * 1e3:.2e} mm, {rot_err * 1e3:.2e} mrad")
    assert pos_err < 1e-3 and rot_err < 1e-3


@pytest.mark.parametrize("plant_arm_deg", [None, [0.0, 10.0, 50.0, -80.0, 0.0, 0.0, 0.0]])
def test_nodes_without_parameters_reach_a_goal(request: pytest.FixtureRequest,
                                               plant_arm_deg: list | None,
                                               domain: int) -> None:
    """
    ``ros2 run`` of the three nodes with no model, scenario or state parameters.

    Before, the arm started straight (zero configuration: singular at full reach), the safe
    law folded it and the output settled 17 cm from its hold reference; a 2 cm goal was never
    reached. Now the paper's arm starts in its section-10 posture, and the trajectory node
    holds the pose the plant is measured in (second case: a plant started elsewhere; before,
    its first reference was the assumed start, far from it). Only the start-up knobs of a
    closed loop are set (``wait_for_subscribers``, ``command_timeout``), as above.
    """
    d = log_dir("goal_no_params")
    robot = sm.load_robot()
    arm = np.radians(plant_arm_deg or [0, 0, 60, -90, 0, 0, 0])
    g0 = sm.forward_kinematics(robot, np.concatenate([np.zeros(6), arm]))
    g_goal = g0.copy()
    g_goal[:3, 3] += [0.02, 0.0, 0.0]
    probe = Probe(domain, d, ["/joint_states", "/ee/pose", "/ee/desired_pose"])
    procs = [probe]
    request.addfinalizer(lambda: [p.stop() for p in reversed(procs)])
    probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
    procs.append(node("controller", domain, d))
    traj = node("trajectory", domain, d)
    procs.append(traj)
    probe.send({"op": "wait_matched", "pubs": ["goal"]})
    probe.wait_for(lambda e: e.get("event") == "matched", 60.0, "trajectory node on /ee/goal")
    probe.send({"op": "wait_subscribed", "topics": ["/ee/pose", "/ee/desired_pose"]})
    probe.wait_for(lambda e: e.get("event") == "subscribed", 60.0, "probe hears the nodes")
    plant_params = {} if plant_arm_deg is None else {"arm_deg": plant_arm_deg}
    procs.append(node("simulator", domain, d, wait_for_subscribers=3, command_timeout=120.0,
                      **plant_params))
    probe.wait_for(lambda e: e.get("topic") == "/joint_states" and e["stamp"] >= 200_000_000,
                   120.0, "t = 0.2 s")
    desired = probe.wait_for(lambda e: e.get("topic") == "/ee/desired_pose", 1.0,
                             "a desired pose", since=0)
    assert np.linalg.norm(_pose(desired)[:3, 3] - g0[:3, 3]) < 1e-9, "holds the start pose"
    # A goal 10 m away is refused at once (before: accepted as a 180 s move), naming the span.
    far = g0[:3, 3] + [10.0, 0.0, 0.0]
    probe.send({"op": "goal", "p": list(far), "q": list(quat_from_rot(g0[:3, :3]))})
    assert traj.wait_log("out of reach", 60.0), traj.log()
    assert "goal rejected" in traj.log() and "span 8.560 m" in traj.log()
    probe.send({"op": "goal", "p": list(g_goal[:3, 3]), "q": list(quat_from_rot(g_goal[:3, :3]))})
    assert traj.wait_log("goal accepted", 60.0), traj.log()
    t_goal, t_move = map(float, re.search(r"goal accepted at t=(\S+) s: move of (\S+) s",
                                          traj.log()).groups())
    k = math.ceil(round((t_goal + t_move + SETTLE) / 0.01, 6))
    ev = probe.wait_for(lambda e: e.get("topic") == "/ee/pose" and e["stamp"] == k * 10_000_000,
                        300.0, f"the output pose {SETTLE} s after the end of the move", since=0)
    g = _pose(ev)
    pos_err = float(np.linalg.norm(g[:3, 3] - g_goal[:3, 3]))
    rot_err = float(np.linalg.norm(sm.core.lie.log_so3(g_goal[:3, :3].T @ g[:3, :3])))
    print(f"no parameters: error {pos_err * 1e3:.3g} mm, {rot_err * 1e3:.3g} mrad")
    assert pos_err < 1e-3 and rot_err < 1e-3


def test_controller_killed_and_restarted(request: pytest.FixtureRequest,
                                        domain: int) -> None:
    d = log_dir("restart")
    scen_path = hold_scenario(d, 20.0, spin=True)
    probe = Probe(domain, d, ["/joint_states", "/effort_controller/commands", "/diagnostics"])
    procs = [probe]
    request.addfinalizer(lambda: [p.stop() for p in reversed(procs)])
    probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
    ctrl = node("controller", domain, d, scenario=scen_path)
    procs.append(ctrl)
    procs.append(node("trajectory", domain, d, scenario=scen_path))
    sim = node("simulator", domain, d, scenario=scen_path, wait_for_subscribers=3,
               command_timeout=1.0)
    procs.append(sim)
    probe.wait_for(lambda e: e.get("topic") == "/joint_states" and e["stamp"] >= 200_000_000
                   and max(map(abs, e["effort"])) > 0.0, 120.0, "controlled motion")

    def sim_diag(pred):
        return lambda e: e.get("topic") == "/diagnostics" and any(
            s["name"].endswith("simulator") and pred(s) for s in e["status"])

    ctrl.stop(signal.SIGKILL)
    procs.remove(ctrl)
    probe.wait_for(sim_diag(lambda s: s["level"] == 2 and "timeout" in s["message"]), 30.0,
                   "the simulator's ERROR on the command timeout")
    ev = probe.wait_for(lambda e: e.get("topic") == "/joint_states" and max(
        map(abs, e["effort"])) == 0.0, 30.0, "a step with zero torque")
    stamp_dead = ev["stamp"]
    probe.wait_for(lambda e: e.get("topic") == "/joint_states"
                   and e["stamp"] >= stamp_dead + 3 * 10_000_000, 30.0,
                   "the simulator stepping on without a controller")
    mark = probe.mark()
    procs.append(node("controller", domain, d, scenario=scen_path))
    probe.wait_for(lambda e: e.get("topic") == "/effort_controller/commands"
                   and e.get("stamp") is not None and max(map(abs, e["data"])) > 0.0, 60.0,
                   "commands of the restarted controller", mark)
    probe.wait_for(lambda e: e.get("topic") == "/joint_states" and max(
        map(abs, e["effort"])) > 0.0, 30.0, "torque applied again", mark)
    probe.wait_for(sim_diag(lambda s: s["level"] == 0), 60.0, "the simulator back to OK", mark)
    assert sim.popen.poll() is None, "the simulator kept running"
