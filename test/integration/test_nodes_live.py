"""
A live system (``config/params/live.yaml``): no end time, quiet, and a lost plant said once.

The three nodes run with the shipped live parameters over DDS; a probe plays viewer. The
simulator must still publish past the scenario's duration (simulated time), log no progress
lines, and once it is gone the controller must say once that its inputs went stale (its
diagnostic keeps saying it) while it keeps answering with zero torque once per input_timeout.
"""

from __future__ import annotations

import os

import pytest
from support_controller_io import CMD
from support_nodes import ROOT, Probe, log_dir, node

import spacemanip_ros as sm

pytestmark = pytest.mark.dds

LIVE = os.path.join(ROOT, "config", "params", "live.yaml")


def test_live_params_run_past_the_scenario_duration_and_stale_input_is_said_once(
        domain: int) -> None:
    past_ns = int((sm.load_scenario("trapezoid").duration + 0.5) * 1e9)
    d = log_dir("live")
    probe = Probe(domain, d, ["/joint_states", CMD, "/diagnostics"])
    procs = []
    try:
        probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
        procs += [node(n, domain, d, params_file=LIVE, **extra) for n, extra in (
            ("controller", {"input_timeout": 0.3}), ("trajectory", {}))]
        sim = node("simulator", domain, d, params_file=LIVE)
        procs.append(sim)
        probe.wait_for(lambda e: e.get("topic") == "/joint_states" and e["stamp"] > past_ns,
                       120.0, f"a joint state past t = {past_ns * 1e-9} s")
        assert sim.popen.poll() is None, sim.log()
        assert "] t = " not in sim.log(), "progress lines"  # progress_period 0
        assert sim.stop() == 0
        mark = probe.mark()
        for _ in range(3):  # stale: a zero torque per input_timeout, three timeouts
            probe.wait_for(lambda e: e.get("topic") == CMD and not any(e["data"]), 30.0,
                           "a stale-input zero torque", since=mark)
            mark = probe.mark()
        ctrl_log = procs[0].log()
        assert ctrl_log.count("stale input") == 1, ctrl_log[-3000:]
        assert "[ERROR]" in next(ln for ln in ctrl_log.splitlines() if "stale input" in ln)
        last = [s for e in probe.seen if e.get("topic") == "/diagnostics"
                for s in e["status"] if s["name"].endswith("controller")][-1]
        assert last["level"] == 2 and last["message"].startswith("stale input"), last
    finally:
        for proc in procs:
            proc.stop()
        probe.stop()
