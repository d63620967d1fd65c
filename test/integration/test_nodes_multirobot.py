"""
ROS 2 integration acceptance over real DDS: two complete robots in one domain.

The robots are ``__ns:=/robot1`` and ``/robot2`` (lockstep; the second simulator with
``publish_clock:=false``), tested as follows.

- goals sent to ``/robot1/ee/goal`` and ``/robot2/ee/goal`` (different) are each reached within
  1 mm / 1 mrad, with no cross-talk (no "time jumped back" on either controller);
- the graph holds no un-namespaced robot topic, and each robot's topics under its namespace;
- ``world -> robot1/ee_output`` composed from /tf (+ /tf_static) equals ``/robot1/ee/pose`` of
  the same stamp to 1e-9; the desired frame ``robot1/ee_desired`` equals ``ee/desired_pose``;
- ``robot1/robot_description`` (latched) reaches a subscriber started after the run.
"""

from __future__ import annotations

import numpy as np
import pytest
from support_nodes import Probe, log_dir, node
from support_scenarios import hold_scenario

import spacemanip_ros as sm
from spacemanip_ros.core.lie import exp_so3, quat_from_rot, rot_from_quat

pytestmark = [pytest.mark.dds, pytest.mark.slow]

DURATION = 4.0
#: Robot topics (relative names): none may exist without a namespace.
ROBOT_TOPICS = ("joint_states", "base/odom", "ee/reference", "ee/goal", "ee/pose",
                "ee/desired_pose", "effort_controller/commands", "controller/telemetry",
                "robot/markers", "robot_description")


def _g(p, q) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3] = rot_from_quat(np.asarray(q, dtype=float))
    g[:3, 3] = p
    return g


def _errors(g: np.ndarray, g_ref: np.ndarray) -> tuple[float, float]:
    R_e = g_ref[:3, :3].T @ g[:3, :3]
    return (float(np.linalg.norm(g[:3, 3] - g_ref[:3, 3])),
            float(np.arccos(np.clip((np.trace(R_e) - 1.0) / 2.0, -1.0, 1.0))))


@pytest.fixture(scope="module")
def session(module_domain: int):
    d = log_dir("multirobot")
    scen_path = hold_scenario(d, DURATION, spin=False)
    scen = sm.load_scenario(scen_path)
    g0 = sm.forward_kinematics(scen.controller_robot(), scen.phi0)
    goals = {}
    for ns, dp, axis in (("/robot1", [0.05, -0.04, 0.03], [1.0, 1.0, 0.0]),
                         ("/robot2", [-0.03, 0.05, -0.02], [0.0, 1.0, 1.0])):
        g = np.eye(4)
        g[:3, :3] = exp_so3(np.asarray(axis) / np.linalg.norm(axis), 0.04) @ g0[:3, :3]
        g[:3, 3] = g0[:3, 3] + dp
        goals[ns] = g
    probes = {
        "/robot1": Probe(module_domain, d, ["/robot1/joint_states", "/robot1/ee/pose",
                                     "/robot1/ee/desired_pose", "/tf", "/tf_static"],
                         ns="/robot1"),
        "/robot2": Probe(module_domain, d, ["/robot2/joint_states", "/robot2/ee/pose"],
                         ns="/robot2"),
    }
    procs = list(probes.values())
    ctrls, trajs, sims = {}, {}, {}
    try:
        for p in procs:
            p.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        for ns in probes:
            ctrls[ns] = node("controller", module_domain, d, ns=ns, scenario=scen_path)
            trajs[ns] = node("trajectory", module_domain, d, ns=ns, scenario=scen_path)
            procs += [ctrls[ns], trajs[ns]]
        for ns, probe in probes.items():
            probe.send({"op": "wait_matched", "pubs": ["goal"]})
            probe.wait_for(lambda e: e.get("event") == "matched", 120.0, f"{ns}/ee/goal matched")
            g = goals[ns]  # before the run: a lockstep robot may finish before the test looks
            probe.send({"op": "goal", "p": list(g[:3, 3]), "q": list(quat_from_rot(g[:3, :3]))})
        for traj in trajs.values():
            assert traj.wait_log("goal accepted", 60.0), traj.log()
        # The probes hear the controllers and trajectory nodes before the runs start (a
        # lockstep run can end before discovery completes); each simulator then waits for
        # its probe on its state and TF topics itself.
        for ns, probe in probes.items():
            probe.send({"op": "wait_subscribed", "topics": [f"{ns}/ee/pose"] + (
                [f"{ns}/ee/desired_pose"] if ns == "/robot1" else [])})
            probe.wait_for(lambda e: e.get("event") == "subscribed", 60.0,
                           f"{ns} probe hears its controller")
        for ns in probes:
            sims[ns] = node("simulator", module_domain, d, ns=ns, scenario=scen_path,
                            wait_for_subscribers=3, command_timeout=120.0,  # + the probe
                            publish_clock=ns == "/robot1", exit_at_end=False)
            procs.append(sims[ns])
        for ns, probe in probes.items():
            probe.wait_for(lambda e, ns=ns: e.get("topic") == f"{ns}/joint_states"
                           and e["stamp"] >= 200_000_000, 300.0, f"{ns} at t = 0.2 s")
        # The graph as robot1's probe sees it once every robot topic of both is discovered.
        probes["/robot1"].send({"op": "graph", "expect": [
            f"{ns}/{rel}" for ns in probes for rel in ROBOT_TOPICS]})
        graph = probes["/robot1"].wait_for(lambda e: e.get("event") == "graph", 60.0, "graph")
        late = Probe(module_domain, d, ["/robot1/robot_description"])  # long after its publication
        procs.append(late)
        description = late.wait_for(lambda e: e.get("topic") == "/robot1/robot_description",
                                    60.0, "robot_description for a late subscriber")
        last = {}
        for ns, probe in probes.items():
            last[ns] = probe.wait_for(
                lambda e, ns=ns: e.get("topic") == f"{ns}/ee/pose"
                and e["stamp"] == (scen.n_steps - 1) * 10_000_000, 600.0, f"{ns} last pose",
                since=0)  # it may have come while the test waited for the graph
        for ns in probes:
            assert sims[ns].wait_log("finished: 400 steps", 60.0), sims[ns].log()
        # Latched: delivered once the probe's subscription matched, in any order with the rest.
        probes["/robot1"].wait_for(lambda e: e.get("topic") == "/tf_static" and any(
            t["child"] == "robot1/ee_output" for t in e["transforms"]), 60.0,
            "/tf_static of robot1", since=0)
        yield {"goals": goals, "last": last, "graph": graph, "probes": probes, "ctrls": ctrls,
                   "description": description, "scen": scen}
    finally:
        for p in reversed(procs):
            p.stop()


def test_two_robots_reach_their_goals(session) -> None:
    for ns, g_goal in session["goals"].items():
        pos, rot = _errors(_g(*session["last"][ns]["pose"]), g_goal)
        print(f"{ns}: goal error {pos * 1e3:.3e} mm, {rot * 1e3:.3e} mrad")
        assert pos < 1e-3 and rot < 1e-3, ns
    a, b = session["goals"].values()
    assert np.linalg.norm(a[:3, 3] - b[:3, 3]) > 0.05, "the goals differ"


def test_no_cross_talk(session) -> None:
    for ns, ctrl in session["ctrls"].items():
        assert "time jumped back" not in ctrl.log(), f"{ns} controller saw the other robot"
        assert "rejected" not in ctrl.log(), ctrl.log()


def test_graph_has_no_unnamespaced_robot_topic(session) -> None:
    names = {n for n, _ in session["graph"]["topics"]}
    print("graph:", sorted(names))
    for rel in ROBOT_TOPICS:
        assert "/" + rel not in names, f"un-namespaced robot topic /{rel}"
        for ns in ("/robot1", "/robot2"):
            assert f"{ns}/{rel}" in names, f"{ns}/{rel} missing"
    assert {"/clock", "/tf", "/tf_static", "/diagnostics"} <= names


def _tf_chain(transforms: dict, child: str, root: str) -> np.ndarray:
    g = np.eye(4)
    while child != root:
        parent, g_pc = transforms[child]
        g = g_pc @ g
        child = parent
    return g


def test_tf_equals_pose_topic(session) -> None:
    probe = session["probes"]["/robot1"]
    static = {}
    for ev in probe.seen:
        if ev.get("topic") == "/tf_static":
            static.update({t["child"]: (t["parent"], _g(t["p"], t["q"]))
                           for t in ev["transforms"] if t["child"].startswith("robot1/")})
    assert "robot1/ee_output" in static, "ee_output hangs on fixed joints (/tf_static)"
    dynamic: dict[int, dict] = {}
    for ev in probe.seen:
        if ev.get("topic") == "/tf":
            for t in ev["transforms"]:
                dynamic.setdefault(t["stamp"], {})[t["child"]] = (t["parent"],
                                                                   _g(t["p"], t["q"]))
    poses = {ev["stamp"]: ev for ev in probe.seen if ev.get("topic") == "/robot1/ee/pose"}
    desired = {ev["stamp"]: ev for ev in probe.seen
               if ev.get("topic") == "/robot1/ee/desired_pose"}
    stamps = sorted(set(poses) & {s for s, tf in dynamic.items() if "robot1/base_link" in tf})
    assert len(stamps) > 100
    worst = worst_desired = 0.0
    for s in stamps:
        g_tf = _tf_chain({**static, **dynamic[s]}, "robot1/ee_output", "world")
        # Entry-wise (arccos of the trace is only good to ~1e-8 near the identity).
        worst = max(worst, float(np.abs(g_tf - _g(*poses[s]["pose"])).max()))
        if s in desired and "robot1/ee_desired" in dynamic[s]:
            g_d = _tf_chain(dynamic[s], "robot1/ee_desired", "world")
            worst_desired = max(worst_desired, float(np.abs(g_d - _g(*desired[s]["pose"])).max()))
    print(f"TF vs /robot1/ee/pose over {len(stamps)} stamps: {worst:.2e}; desired "
          f"{worst_desired:.2e}")
    assert worst < 1e-9 and worst_desired < 1e-12
    # The robots' trees are separate: a robot's frames hang on its own frames or on world.
    for tf in dynamic.values():
        for child, (parent, _) in tf.items():
            robot = child.split("/")[0]
            assert parent == "world" or parent.startswith(robot + "/"), (parent, child)


def test_robot_description_latched(session) -> None:
    urdf = session["description"]["data"]
    assert urdf.lstrip().startswith("<?xml") and "<robot" in urdf and "ee_output" in urdf
