"""
Acceptance (1) and (2): the three nodes in lockstep equal the offline closed loop, repeatably.

Each node is its own process over real DDS; they run the 10.2.1 scenario in lockstep; the run
equals the offline closed loop to 1e-9, and a second run gives bit-identical numbers.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from support_nodes import Probe, log_dir, node

import spacemanip_ros as sm

pytestmark = pytest.mark.dds

TOPICS = ["/joint_states", "/base/odom", "/effort_controller/commands", "/ee/pose",
          "/controller/telemetry"]


def run_lockstep(domain_id: int, log_dir: str, n_steps: int, duration: float | None = None
                 ) -> dict:
    """Run trapezoid in lockstep with a probe; return the first message of each stamp."""
    probe = Probe(domain_id, log_dir, TOPICS)
    procs = [probe]
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        procs.append(node("controller", domain_id, log_dir, scenario="trapezoid"))
        procs.append(node("trajectory", domain_id, log_dir, scenario="trapezoid"))
        # The probe must hear the controller before the run starts (a short run can end
        # before discovery completes); the simulator then waits for the probe itself.
        probe.send({"op": "wait_subscribed", "topics": TOPICS[2:]})
        probe.wait_for(lambda e: e.get("event") == "subscribed", 60.0, "probe hears controller")
        extra = {"duration": duration} if duration else {}
        # A long command timeout: a loaded machine must not turn a slow answer into a
        # zero-torque step (that would be correct behaviour, but not the offline run).
        sim = node("simulator", domain_id, log_dir, scenario="trapezoid",
                   wait_for_subscribers=3, command_timeout=120.0, **extra)
        procs.append(sim)
        last_s = (n_steps - 1) * 0.01 - 1e-6

        def have_last() -> bool:
            return any(e.get("topic") == "/controller/telemetry" and e["data"][0] >= last_s
                       for e in probe.seen[-50:])

        end = time.monotonic() + 300.0
        while sim.popen.poll() is None or not have_last():
            assert time.monotonic() < end, ("lockstep run did not finish:\n" + sim.log() + str(
                [e for e in probe.seen if e.get("topic") == "/controller/telemetry"][-2:]))
            probe.next(0.2)
        assert sim.popen.returncode == 0, sim.log()
    finally:
        for p in reversed(procs):
            p.stop()
    first: dict = {t: {} for t in TOPICS}
    for ev in probe.seen:
        if "topic" in ev and ev.get("stamp") is not None:
            first[ev["topic"]].setdefault(ev["stamp"], ev)
        elif ev.get("topic") == "/controller/telemetry":
            first[ev["topic"]].setdefault(round(ev["data"][0] * 1e9), ev)
    return first


def _arrays(first: dict, K: int, dt_ns: int) -> dict:
    stamps = [k * dt_ns for k in range(K)]
    for topic in TOPICS:
        missing = [s for s in stamps if s not in first[topic]]
        assert not missing, f"{topic}: no message for {len(missing)} stamps, e.g. {missing[:3]}"
    js = [first["/joint_states"][s] for s in stamps]
    return {
        "q": np.array([e["position"] for e in js]),
        "dq": np.array([e["velocity"] for e in js]),
        "tau": np.array([first["/effort_controller/commands"][s]["data"] for s in stamps]),
        "p_base": np.array([first["/base/odom"][s]["pose"][0] for s in stamps]),
        "q_base": np.array([first["/base/odom"][s]["pose"][1] for s in stamps]),
        "V_base": np.array([first["/base/odom"][s]["twist"] for s in stamps]),
        "p_ee": np.array([first["/ee/pose"][s]["pose"][0] for s in stamps]),
        "q_ee": np.array([first["/ee/pose"][s]["pose"][1] for s in stamps]),
        "telemetry": {lab: np.array([first["/controller/telemetry"][s]["data"][i]
                                     for s in stamps])
                      for i, lab in enumerate(first["/controller/telemetry"][0]["labels"])},
    }


@pytest.fixture(scope="module")
def scenario() -> sm.Scenario:
    return sm.load_scenario("trapezoid")


@pytest.fixture(scope="module")
def offline(scenario: sm.Scenario) -> sm.ClosedLoopResult:
    return sm.run_scenario(scenario)


@pytest.fixture(scope="module")
def first_run(scenario: sm.Scenario, module_domain: int) -> dict:
    return run_lockstep(module_domain, log_dir("lockstep1"), scenario.n_steps)


def test_lockstep_equals_offline(first_run: dict, offline: sm.ClosedLoopResult,
                                 scenario: sm.Scenario) -> None:
    K, dt_ns = scenario.n_steps, round(scenario.dt * 1e9)
    assert len(first_run["/joint_states"]) == K, "one state per control instant"
    a = _arrays(first_run, K, dt_ns)
    plant = scenario.plant_robot()
    g_base = np.array([sm.base_pose(plant, th) for th in offline.phi[:, :6]])
    V_base = np.array([sm.base_body_twist(plant, th, dth)
                       for th, dth in zip(offline.phi[:, :6], offline.dphi[:, :6], strict=True)])
    q_base_off = np.array([sm.core.lie.quat_from_rot(g[:3, :3]) for g in g_base])
    q_ee_off = np.array([sm.core.lie.quat_from_rot(g[:3, :3]) for g in offline.ee_pose])
    errors = {
        "q": np.max(np.abs(a["q"] - offline.phi[:, 6:])),
        "dq": np.max(np.abs(a["dq"] - offline.dphi[:, 6:])),
        "tau": np.max(np.abs(a["tau"] - offline.tau)),
        "base position": np.max(np.abs(a["p_base"] - g_base[:, :3, 3])),
        "base quaternion": np.max(np.abs(a["q_base"] - q_base_off)),
        "base twist": np.max(np.abs(a["V_base"] - V_base)),
        "ee position": np.max(np.abs(a["p_ee"] - offline.ee_pose[:, :3, 3])),
        "ee quaternion": np.max(np.abs(a["q_ee"] - q_ee_off)),
        **{f"telemetry {f}": np.max(np.abs(a["telemetry"][f] - offline.telemetry[f]))
           for f in ("manipulability", "damping", "psi", "lyapunov")},
    }
    print("lockstep vs offline, max abs error:",
          ", ".join(f"{k} {v:.2e}" for k, v in errors.items()))
    for what, err in errors.items():
        assert err <= 1e-9, f"{what}: lockstep differs from offline by {err:.3e}"
    # The observer's estimate per joint follows the fields, named by joint (R2).
    per_joint = np.array([a["telemetry"][f"disturbance.{j}"] for j in plant.arm_joint_names])
    assert np.array_equal(np.abs(per_joint).max(axis=0), a["telemetry"]["disturbance_max"])
    assert np.abs(per_joint).max() > 0.0
    assert np.max(np.abs(offline.tau)) > 1.0, "the run must actually move the arm"


def test_two_lockstep_runs_identical(first_run: dict, scenario: sm.Scenario,
                                     domain: int) -> None:
    K = 60
    second = run_lockstep(domain, log_dir("lockstep2"), K, duration=K * scenario.dt)
    dt_ns = round(scenario.dt * 1e9)
    a, b = _arrays(first_run, K, dt_ns), _arrays(second, K, dt_ns)
    for key in ("q", "dq", "tau", "p_base", "q_base", "V_base", "p_ee", "q_ee"):
        assert np.array_equal(a[key], b[key]), f"{key} differs between two lockstep runs"
