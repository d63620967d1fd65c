"""
The outside plant of ``examples/mujoco_plant``: an independent MuJoCo model closes the loop.

The example builds the paper's robot in MuJoCo from the URDF, without the package; here it is
checked against the package's plant open loop (no DDS), then run with the package's controller
and trajectory nodes over DDS: in lockstep it must reproduce the offline closed loop of 10.2.1
(``sm.run_scenario``) to 1e-8 m / 1e-8 rad in the output pose, and at its own 100 Hz wall-clock
rate (controller ``sync: latest``) it must end within 1 mm / 1 mrad of the target.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import json
import os
import sys
from types import ModuleType

import numpy as np
import pytest
from support_nodes import PY, ROOT, Probe, Proc, log_dir, node

import spacemanip_ros as sm
from spacemanip_ros.core.lie import rot_from_quat

pytest.importorskip("mujoco")

EXAMPLE = os.path.join(ROOT, "examples", "mujoco_plant")
PLANT_NODE = os.path.join(EXAMPLE, "plant_node.py")
SCENARIO_FILE = os.path.join(ROOT, "config", "scenarios", "trapezoid.yaml")
TOPICS = ["/ee/pose", "/effort_controller/commands"]


def _example_model() -> ModuleType:
    """Import ``examples/mujoco_plant/mjcf_plant.py`` by its path (it is not a package)."""
    spec = importlib.util.spec_from_file_location("mjcf_plant", os.path.join(EXAMPLE,
                                                                               "mjcf_plant.py"))
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def scenario() -> sm.Scenario:
    return sm.load_scenario("trapezoid")


@pytest.fixture(scope="module")
def offline(scenario: sm.Scenario) -> sm.ClosedLoopResult:
    """Return the offline 10.2.1 with one more instant: the state at the run's end, t = 3.45 s."""
    return sm.run_scenario(dataclasses.replace(scenario,
                                               duration=scenario.duration + scenario.dt))


def test_example_does_not_import_the_package() -> None:
    imported = set()
    for name in os.listdir(EXAMPLE):
        if name.endswith(".py"):
            with open(os.path.join(EXAMPLE, name), encoding="utf-8") as f:
                tree = ast.parse(f.read())
            imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import)
                         for a in n.names}
            imported |= {n.module for n in ast.walk(tree)
                         if isinstance(n, ast.ImportFrom) and n.module}
    assert "mujoco" in imported and "rclpy" in imported, imported
    assert not {m for m in imported if m.split(".")[0] == "spacemanip_ros"}, imported


def test_mujoco_model_matches_the_package_plant_open_loop(scenario: sm.Scenario) -> None:
    """Same start, the same held torques for 0.5 s: MuJoCo and the package's plant agree."""
    mp = _example_model()
    start = mp.load_scenario(SCENARIO_FILE)
    mj = mp.MujocoPlant(start.urdf_path, start.masses, 0.0005)
    mj.set_state(start.initial)
    robot = scenario.plant_robot()
    plant = sm.Plant(robot, scenario.phi0, scenario.dphi0, 0.0005,
                     dynamics=scenario.plant_dynamics)
    assert mj.joint_names == robot.arm_joint_names
    tau = np.array([2.0, -1.5, 3.0, 1.0, 0.05, -0.03, 0.02])
    errors = {"ee pose": [], "arm q": [], "arm dq": [], "base twist": []}
    for _ in range(50):
        errors["ee pose"].append(np.abs(mj.site_pose("ee_output")
                                        - sm.forward_kinematics(robot, plant.phi)).max())
        q, dq = mj.arm_state()
        errors["arm q"].append(np.abs(q - plant.phi[6:]).max())
        errors["arm dq"].append(np.abs(dq - plant.dphi[6:]).max())
        errors["base twist"].append(np.abs(mj.base_twist() - sm.base_body_twist(
            robot, plant.phi[:6], plant.dphi[:6])).max())
        mj.step(tau, 0.01)
        plant.step(tau, 0.01)
    p, quat = mj.base_pose()
    g_base = sm.base_pose(robot, plant.phi[:6])
    worst = {k: max(v) for k, v in errors.items()}
    worst["base pose"] = max(np.abs(p - g_base[:3, 3]).max(),
                             np.abs(rot_from_quat(quat) - g_base[:3, :3]).max())
    print("MuJoCo vs package plant, 0.5 s open loop:",
          ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    assert np.abs(plant.phi[6:] - scenario.phi0[6:]).max() > 0.05, "the torques move the arm"
    for what, err in worst.items():
        assert err < 1e-9, f"{what}: MuJoCo differs from the package plant by {err:.2e}"


def _close_loop(domain_id: int, mode: str, sync: str, probe_topics: list[str]
                ) -> tuple[dict, Probe]:
    """
    Run the controller, the trajectory node and the MuJoCo plant over DDS.

    Return the plant's ``done`` summary and the probe, which heard ``probe_topics`` (the
    controller's) from before the plant started.
    """
    logs = log_dir(f"example_mujoco_{mode}")
    probe = Probe(domain_id, logs, probe_topics)
    procs: list[Proc] = [probe]
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        procs.append(node("controller", domain_id, logs, scenario="trapezoid", sync=sync))
        procs.append(node("trajectory", domain_id, logs, scenario="trapezoid"))
        probe.send({"op": "wait_subscribed", "topics": probe_topics})
        probe.wait_for(lambda e: e.get("event") == "subscribed", 60.0, "probe hears controller")
        plant = Proc([PY, PLANT_NODE, "--mode", mode], domain_id,
                     os.path.join(logs, "mujoco_plant.log"))
        procs.append(plant)
        line = plant.wait_line("mujoco_plant done", timeout=300.0)
        assert plant.popen.wait(30.0) == 0, plant.log()
        summary = json.loads(line.split("done", 1)[1])
        if mode == "lockstep":  # every state is answered: wait for the last answer
            last_ns = round((summary["steps"] - 1) * 0.01 * 1e9)
            for topic in probe_topics:
                probe.wait_for(lambda e, t=topic: e.get("topic") == t and e["stamp"] == last_ns,
                               30.0, f"{topic} of the last state", since=0)
    finally:
        for p in reversed(procs):
            p.stop()
    return summary, probe


def _pose(R: object, p: object) -> np.ndarray:
    """Return the (4, 4) pose of a rotation and a position."""
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = R, p
    return g


def pose_errors(g_ref: np.ndarray, g: np.ndarray) -> tuple[float, float]:
    """
    Return the position distance and the rotation angle between two poses.

    The angle is ``atan2(|skew part|, (tr R_e - 1) / 2)`` of ``R_e = R_ref^T R``: exact near
    zero, where ``acos`` of the trace resolves only ~1.5e-8 rad.
    """
    R_e = g_ref[:3, :3].T @ g[:3, :3]
    skew = 0.5 * np.array([R_e[2, 1] - R_e[1, 2], R_e[0, 2] - R_e[2, 0], R_e[1, 0] - R_e[0, 1]])
    angle = np.arctan2(np.linalg.norm(skew), 0.5 * (np.trace(R_e) - 1.0))
    return float(np.linalg.norm(g[:3, 3] - g_ref[:3, 3])), float(angle)


def _first_by_stamp(probe: Probe, topic: str) -> dict:
    """Return the first message of each stamp the probe heard on ``topic``."""
    first: dict = {}
    for ev in probe.seen:
        if ev.get("topic") == topic and ev.get("stamp") is not None:
            first.setdefault(ev["stamp"], ev)
    return first


@pytest.mark.dds
def test_lockstep_mujoco_plant_reproduces_the_offline_loop(offline: sm.ClosedLoopResult,
                                                           scenario: sm.Scenario,
                                                           domain: int) -> None:
    summary, probe = _close_loop(domain, "lockstep", "exact", TOPICS)
    K = scenario.n_steps
    assert summary["steps"] == K, summary
    stamps = [round(k * scenario.dt * 1e9) for k in range(K)]
    poses, cmds = (_first_by_stamp(probe, t) for t in TOPICS)
    missing = [s for s in stamps if s not in poses or s not in cmds]
    assert not missing, f"no output pose or command for {len(missing)} stamps: {missing[:3]}"
    pos = np.array([poses[s]["pose"][0] for s in stamps])
    rot = np.array([rot_from_quat(np.array(poses[s]["pose"][1])) for s in stamps])
    tau = np.array([cmds[s]["data"] for s in stamps])
    errs = np.array([pose_errors(g, _pose(R, p))
                     for g, R, p in zip(offline.ee_pose[:K], rot, pos, strict=True)])
    err_pos, err_rot = errs.max(axis=0)
    err_tau = np.abs(tau - offline.tau[:K]).max()
    end_pos, end_rot = pose_errors(offline.ee_pose[K],
                                   _pose(summary["ee_rotation"], summary["ee_position"]))
    print(f"MuJoCo lockstep vs offline over {K} steps: output position {err_pos:.2e} m, "
          f"rotation {err_rot:.2e} rad, torque {err_tau:.2e} Nm (max |tau| "
          f"{np.abs(offline.tau).max():.1f} Nm); MuJoCo's own output pose at "
          f"t = {summary['t']:.2f} s: {end_pos:.2e} m, {end_rot:.2e} rad; "
          f"{summary['resent']} states re-sent")
    assert np.abs(offline.tau).max() > 1.0, "the run must move the arm"
    assert err_pos < 1e-8 and err_rot < 1e-8, (err_pos, err_rot)
    assert end_pos < 1e-8 and end_rot < 1e-8, (end_pos, end_rot)


@pytest.mark.dds
def test_realtime_mujoco_plant_ends_on_target(offline: sm.ClosedLoopResult,
                                              scenario: sm.Scenario, domain: int) -> None:
    summary, _ = _close_loop(domain, "realtime", "latest", TOPICS[:1])
    pos, rot = pose_errors(offline.ref_pose[-1],
                           _pose(summary["ee_rotation"], summary["ee_position"]))
    print(f"MuJoCo realtime (100 Hz wall clock, sync latest): t = {summary['t']:.2f} s, "
          f"final {pos * 1e3:.4f} mm, {rot * 1e3:.4f} mrad off target "
          f"(offline: {pose_errors(offline.ref_pose[-1], offline.ee_pose[-1])[0] * 1e3:.4f} mm); "
          f"steps by command age in periods: {summary['command_age_steps']}")
    assert summary["steps"] == scenario.n_steps, summary
    assert pos < 1e-3 and rot < 1e-3, (pos, rot, summary["command_age_steps"])
