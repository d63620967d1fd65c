"""
Killed processes during a recorded realtime run: each node and the recorder, one after another.

Each of simulator, controller, trajectory and recorder gets SIGKILL at a seeded random time, one
after the other.

What must hold: the others keep running; no non-finite or over-limit command is ever published
(checked on every command and every applied effort the probe saw); a restarted process takes
over (fresh states, non-zero commands, references, a new recording); the killed recorder's bag
holds, after ``bag_recover``, exactly the messages of its finished chunks.
"""

from __future__ import annotations

import os
import queue
import random
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from support_bags import chunk_message_counts
from support_nodes import PY, Probe, Proc, log_dir, node
from support_scenarios import hold_scenario

import spacemanip_ros as sm
from spacemanip_ros.bag.reader import read_bag
from spacemanip_ros.bag.recover import recover_bag

pytestmark = [pytest.mark.dds, pytest.mark.slow]

SEED = 12
VICTIMS = ("simulator", "controller", "trajectory", "recorder")


def start_recorder(bag_dir: Path, logs: str, domain: int) -> Proc:
    """Start the recorder (contract topics, small chunks flushed every 0.2 s); wait until ready."""
    proc = Proc([PY, "-m", "spacemanip_ros.bag.recorder", "--output", str(bag_dir),
                 "--chunk-size", "4096", "--flush-period", "0.2"], domain,
                os.path.join(logs, f"recorder-{time.monotonic_ns()}.log"))
    end = time.monotonic() + 60
    while time.monotonic() < end:
        try:
            line = proc.lines.get(timeout=0.5)
        except queue.Empty:
            continue
        if "recorder ready" in line:
            return proc
        assert line, "recorder exited:\n" + proc.log()
    raise AssertionError("recorder not ready:\n" + proc.log())


def test_sigkill_each_process_at_random_times(request: pytest.FixtureRequest,
                                              tmp_path: Path, domain: int) -> None:
    rng = random.Random(SEED)
    d = log_dir("kill")
    scen_path = hold_scenario(d, 1000.0, spin=True)  # spinning base: real torques
    limits = sm.load_scenario(scen_path).controller_robot().effort_limits
    probe = Probe(domain, d, ["/joint_states", "/effort_controller/commands",
                              "/ee/desired_pose"])
    procs: dict[str, Proc] = {}
    request.addfinalizer(lambda: [p.stop() for p in [*procs.values(), probe]])
    probe.wait_for(lambda e: e.get("event") == "ready", 60.0, "probe ready")
    params = {
        "simulator": {"scenario": scen_path, "mode": "realtime", "command_timeout": 0.5,
                          "wait_for_subscribers": 0},
        "controller": {"scenario": scen_path, "sync": "latest", "input_timeout": 0.5},
        "trajectory": {"scenario": scen_path},
    }
    bags = [tmp_path / "bag0"]

    def start(name: str) -> None:
        if name == "recorder":
            procs[name] = start_recorder(bags[-1], d, domain)
        else:
            procs[name] = node(name, domain, d, **params[name])

    for name in ("recorder", "controller", "trajectory", "simulator"):
        start(name)

    def js(pred=lambda e: True):
        return lambda e: e.get("topic") == "/joint_states" and pred(e)

    def cmd_nonzero(e: dict) -> bool:
        return (e.get("topic") == "/effort_controller/commands"
                and max(map(abs, e["data"]), default=0.0) > 0.0)

    probe.wait_for(cmd_nonzero, 180.0, "the controller commanding")
    kill_log = []
    for victim in rng.sample(VICTIMS, len(VICTIMS)):
        wait = rng.uniform(1.0, 3.0)
        time.sleep(wait)
        mark = probe.mark()
        procs[victim].stop(signal.SIGKILL)
        kill_log.append(f"{victim} after {wait:.2f} s")
        survivors = [n for n in procs if n != victim]
        time.sleep(1.0)
        for name in survivors:
            assert procs[name].popen.poll() is None, f"{name} died when {victim} was killed"
        if victim != "simulator":  # the loop goes on without it (zero torque at worst)
            probe.wait_for(js(), 30.0, f"states while {victim} is dead", mark)
        if victim == "recorder":
            path = bags[-1] / "bag0_0.mcap"
            chunks_at_kill = sum(c for _, c in chunk_message_counts(path))
            bags.append(tmp_path / "bag1")
        mark = probe.mark()
        start(victim)
        if victim == "simulator":
            probe.wait_for(js(lambda e: max(map(abs, e["effort"])) > 0.0), 90.0,
                           "the restarted simulator driven by the controller", mark)
        elif victim == "controller":
            probe.wait_for(cmd_nonzero, 90.0, "commands of the restarted controller", mark)
            probe.wait_for(js(lambda e: max(map(abs, e["effort"])) > 0.0), 30.0,
                           "torque applied again", mark)
        elif victim == "trajectory":
            probe.wait_for(lambda e: e.get("topic") == "/ee/desired_pose", 90.0,
                           "references of the restarted trajectory node", mark)
        elif victim == "recorder":  # recording again (once, under three test workers, the
            # restarted recorder took no message in the ~15 s left: bag1 empty, cause not found)
            assert procs[victim].wait_log("first message", 60.0), \
                "\n".join(procs[victim].output) + procs[victim].log()
        probe.wait_for(cmd_nonzero, 90.0, f"control after {victim} restarted", mark)
    time.sleep(1.0)
    rc = {name: procs.pop(name).stop(signal.SIGINT, timeout=30.0) for name in list(procs)}
    while probe.next(0.5) is not None:  # every event the probe printed, into probe.seen
        pass
    assert rc["recorder"] == 0, rc
    # Never a non-finite or over-limit command, nor applied effort, in all the probe saw.
    cmds = [e["data"] for e in probe.seen if e.get("topic") == "/effort_controller/commands"]
    applied = [e["effort"] for e in probe.seen if e.get("topic") == "/joint_states"]
    for rows, what in ((cmds, "command"), (applied, "applied effort")):
        arr = np.asarray([r for r in rows if r], dtype=float)
        assert arr.size and np.isfinite(arr).all(), what
        assert (np.abs(arr) <= limits + 1e-9).all(), (what, np.abs(arr).max(axis=0), limits)
    # The killed recorder's bag: after recovery, exactly the messages of its finished chunks.
    report = recover_bag(bags[0])
    kept = sum(r.messages for r in report)
    assert kept == chunks_at_kill > 0
    assert sum(len(t) for t in read_bag(bags[0], keep_messages=False).values()) == kept
    restarted = sum(len(t) for t in read_bag(bags[1], keep_messages=False).values())
    assert restarted > 0
    print(f"kills (seed {SEED}): {', '.join(kill_log)}; {len(cmds)} commands checked, max |tau| "
          f"{np.abs(np.asarray(cmds)).max():.3g} Nm (limits {limits.min():.3g}.."
          f"{limits.max():.3g}); killed recorder's bag: {kept} messages salvaged; "
          f"restarted recorder: {restarted}")
