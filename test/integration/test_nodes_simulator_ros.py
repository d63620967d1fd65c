"""
Start-up, sim time, realtime diagnostics and ``limit_action`` over real DDS, as follows.

- the README commands (the three nodes with ``--params-file config/params/trapezoid.yaml``)
  run to the end without a recorder, under a namespace too (the ``/**`` keys apply), and the
  simulator logs what its start waits for;
- the simulator ignores ``use_sim_time:=true`` with one log line and still runs; alone in
  lockstep it reports that it waits for a command;
- realtime: deadline misses are not counted for ticks on time, and "waiting for a command"
  clears once commands flow; in a closed loop (``wait_for_subscribers``) the clock starts at
  the first command, so the first step is controlled even when the controller publishes late;
- ``limit_action``: an unbounded run without scenario brakes (zero torque, ERROR, keeps
  running) when a joint exceeds its velocity limit; ``limit_action:=stop`` ends the run.
"""

from __future__ import annotations

import os
import time

import pytest
from support_nodes import ROOT, Probe, log_dir, node
from support_scenarios import hold_scenario

pytestmark = pytest.mark.dds

PARAMS = os.path.join(ROOT, "config", "params", "trapezoid.yaml")


def _sim_status(ev: dict) -> dict | None:
    if ev.get("topic") != "/diagnostics":
        return None
    return next((s for s in ev["status"] if s["name"].endswith("simulator")), None)


def test_readme_commands_with_shipped_params_under_a_namespace(domain: int) -> None:
    d = log_dir("readme_params")
    procs = []
    try:
        sim = node("simulator", domain, d, ns="/robot1", params_file=PARAMS)
        procs.append(sim)
        assert sim.wait_log("waiting for 2 subscriber nodes on /robot1/joint_states", 120.0), \
            sim.log()
        for name in ("controller", "trajectory"):
            procs.append(node(name, domain, d, ns="/robot1", params_file=PARAMS))
        assert sim.popen.wait(600.0) == 0, sim.log()
        assert "finished: 345 steps" in sim.log(), sim.log()  # the trapezoid scenario's
    finally:
        for p in reversed(procs):
            p.stop()


def test_simulator_ignores_use_sim_time_and_says_it_waits_for_a_command(domain: int) -> None:
    d = log_dir("sim_alone")
    probe = Probe(domain, d, ["/joint_states", "/diagnostics"])
    procs = [probe]
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        sim = node("simulator", domain, d, scenario="trapezoid", use_sim_time=True,
                   resend_period=0.1)
        procs.append(sim)
        probe.wait_for(lambda e: e.get("topic") == "/joint_states", 120.0, "a state")
        st = probe.wait_for(lambda e: (_sim_status(e) or {}).get("message", "").startswith(
            "waiting for a command"), 60.0, "the simulator waiting for a command")
        assert _sim_status(st)["level"] == 1  # WARN
        assert sim.log().count("use_sim_time:=true ignored") == 1, sim.log()
    finally:
        for p in reversed(procs):
            p.stop()


def test_realtime_diagnostics_tell_the_truth(domain: int) -> None:
    d = log_dir("rt_diag")
    probe = Probe(domain, d, ["/diagnostics", "/effort_controller/commands"])
    procs = [probe]
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        hold = hold_scenario(d, 1000.0, spin=False)  # at rest: no fast motion in real time
        procs.append(node("controller", domain, d, scenario=hold, sync="latest"))
        procs.append(node("trajectory", domain, d, scenario=hold))
        procs.append(node("simulator", domain, d, scenario=hold, mode="realtime",
                          wait_for_subscribers=2))
        probe.wait_for(lambda e: e.get("topic") == "/effort_controller/commands", 180.0,
                       "commands")
        samples = []
        for step in (100, 300):
            ev = probe.wait_for(lambda e, step=step: (s := _sim_status(e)) is not None
                                and int(s["values"].get("step", 0)) >= step, 120.0,
                                f"step {step}")
            samples.append((time.monotonic(), _sim_status(ev)))
        (w1, s1), (w2, st) = samples
        print("simulator status:", st)
        assert not st["message"].startswith("waiting for a command"), st
        steps = int(st["values"]["step"]) - int(s1["values"]["step"])
        missed = int(st["values"]["missed_deadlines"]) - int(s1["values"]["missed_deadlines"])
        if steps / (w2 - w1) < 80.0:  # ticks really were late: nothing to tell apart
            pytest.skip(f"machine too loaded for real time ({steps / (w2 - w1):.0f} Hz)")
        assert missed < steps / 2, (missed, steps)  # main counted every tick
    finally:
        for p in reversed(procs):
            p.stop()


def test_realtime_clock_starts_at_the_first_command(domain: int) -> None:
    """
    Re-send the state at t = 0 until the controller answers it, then step in real time.

    The controller publishes nothing until a node named ``probe`` subscribes to each of its
    outputs (``wait_for_recorder``); that probe starts only once the simulator waits.
    """
    d = log_dir("rt_first")
    listener = Probe(domain, d, ["/joint_states"])  # named probe, but not on the outputs
    procs = [listener]
    try:
        listener.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        hold = hold_scenario(d, 1000.0, spin=False)
        procs.append(node("controller", domain, d, scenario=hold, sync="latest",
                          wait_for_recorder="probe"))
        procs.append(node("trajectory", domain, d, scenario=hold))
        sim = node("simulator", domain, d, scenario=hold, mode="realtime", wait_for_subscribers=2,
                   resend_period=0.1)
        procs.append(sim)
        assert sim.wait_log("the clock starts at the first command", 120.0), sim.log()
        for _ in range(2):  # re-sent, still at t = 0
            listener.wait_for(lambda e: e.get("topic") == "/joint_states", 60.0, "a state")
        assert {e["stamp"] for e in listener.seen if "stamp" in e} == {0}
        procs.append(Probe(domain, d, ["/effort_controller/commands", "/ee/pose",
                                    "/controller/telemetry", "/diagnostics"]))
        first = listener.wait_for(lambda e: e.get("topic") == "/joint_states"
                                  and e["stamp"] > 0, 120.0, "a step")
        assert sim.wait_log("first command: stepping", 10.0), sim.log()
        assert first["stamp"] == 10_000_000, first  # the first step, and it was controlled:
        assert max(map(abs, first["effort"])) > 0.0, first
    finally:
        for p in reversed(procs):
            p.stop()


@pytest.mark.parametrize("action", ["", "stop"])
def test_velocity_limit_brakes_unbounded_runs(action: str, domain: int) -> None:
    d = log_dir("limit_" + (action or "default"))
    probe = Probe(domain, d, ["/joint_states", "/diagnostics"])
    procs = [probe]
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        extra = {"limit_action": action} if action else {}
        sim = node("simulator", domain, d, mode="realtime",
                   arm_rate=[11.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], **extra)
        procs.append(sim)
        if action == "stop":
            assert sim.popen.wait(120.0) == 0, sim.log()
            assert "stopped early: joint velocity limit exceeded" in sim.log()
            return
        st = probe.wait_for(lambda e: (s := _sim_status(e)) is not None and s["level"] == 2,
                            120.0, "an ERROR diagnostic")
        assert _sim_status(st)["message"].startswith("braking: joint velocity limit"), st
        assert sim.wait_log("braking (zero torque", 10.0), sim.log()
        first = next(ln for ln in sim.log().splitlines() if "braking (zero torque" in ln)
        assert "shoulder_z" in first, first  # the joint that started at 11 rad/s
        js = probe.wait_for(lambda e: e.get("topic") == "/joint_states"
                            and e["stamp"] >= 500_000_000, 60.0, "the run going on")
        assert all(v == 0.0 for v in js["effort"]), "zero torque while braking"
        assert sim.popen.poll() is None, "keeps running"
        assert "braking" in sim.log()
    finally:
        for p in reversed(procs):
            p.stop()
