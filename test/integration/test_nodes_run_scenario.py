"""The launcher runs a (shortened) scenario end to end with the recorder; nothing is lost.

It returns its run directory; the bag holds exactly what every node published, topic by topic.
"""

from __future__ import annotations

import os
import re
import subprocess
import warnings

import numpy as np
import pytest
import yaml
from support_nodes import PY, ROOT, dds_env, log_dir

from spacemanip_ros.bag.reader import read_bag
from spacemanip_ros.tools.bag_run import run_from_bag
from spacemanip_ros.tools.campaign_report import pose_errors

pytestmark = pytest.mark.dds


def test_run_scenario_records_a_lockstep_run(domain: int) -> None:
    out = os.path.join(log_dir("run_scenario"), "run")
    proc = subprocess.run([PY, "-m", "spacemanip_ros.tools.run_scenario", "trapezoid",
                           "--output", out, "--duration", "0.3"], cwd=ROOT, env=dds_env(domain),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == out
    assert "finished: 30 steps" in proc.stdout
    with open(os.path.join(out, "bag", "metadata.yaml"), encoding="utf-8") as f:
        meta = yaml.safe_load(f)["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in meta["topics_with_message_count"]}
    assert counts["/joint_states"] >= 30
    # Every node logs what it published ("published: /topic=N ..."); the bag must hold exactly
    # that on every topic (the nodes publish nothing before the recorder is matched).
    published: dict = {}
    for node in ("simulator", "controller", "trajectory"):
        with open(os.path.join(out, f"{node}.log"), encoding="utf-8") as f:
            log = f.read()
        lines = [ln for ln in log.splitlines() if "published: " in ln]
        assert len(lines) == 1, (node, lines)
        # Acknowledged before the node ended (its writers heartbeat every 0.1 s).
        assert "not acknowledged" not in log, (node, log)
        for topic, n in re.findall(r"(\S+)=(\d+)", lines[0].split("published: ", 1)[1]):
            published[topic] = published.get(topic, 0) + int(n)
    # At least the 30 answers plus the zero torques (of stale input while the run was being
    # stopped, once per input_timeout, and the one of the controller's shutdown transition);
    # at most one answer per joint-state message (a state the simulator re-sends after
    # resend_period of wall time is answered again, from the cache) plus those zeros. Re-sends
    # depend on wall time: bounds. The run's own torques are never exactly zero.
    tau = read_bag(os.path.join(out, "bag"))["/effort_controller/commands"]["data"]
    zeros = int((np.abs(tau).max(axis=1) == 0.0).sum())
    assert zeros >= 1  # the shutdown transition's
    assert 30 + zeros <= published["/effort_controller/commands"] <= (
        published["/joint_states"] + zeros)
    assert len(published) == 10 and published == {t: counts[t] for t in published}, (
        published, counts)
    # Besides, what a viewer needs on replay (not in the nodes' counts): TF, and the latched
    # static transforms and URDF, published once at configure.
    assert counts["/tf"] > 0 and counts["/tf_static"] == counts["/robot_description"] == 1


def test_realtime_run_ends_on_target_without_mixing_instants(domain: int) -> None:
    """
    10.2.1 with the simulator at its own 100 Hz wall-clock rate (realtime, sync latest).

    The joint state and the odometry are two messages and the reference comes after the state;
    the controller brings them to one instant. Before: 80 % of the steps mixed instants and the
    run ended 11 mm off; here 0.0014 mm. Bound: 1 mm / 1 mrad, and the controller's line says
    no step mixed instants. At its own rate nothing waits for the controller, so what load
    changes is bounded with a loaded machine's margin: of the run's 345 periods 288 reached a
    control step with three test workers on two cores (asked: two thirds, 230, a closed loop
    and not a handful of commands); max |tau| is 48.7 Nm with every period answered (bound 60
    Nm), 71.5 Nm after the controller missed 120 ms at the start, so the torque bound holds
    only for a run with no gap over 3 periods (else a warning says why it was not asked).
    """
    out = os.path.join(log_dir("run_scenario_realtime"), "run")
    proc = subprocess.run([PY, "-m", "spacemanip_ros.tools.run_scenario", "trapezoid",
                           "--output", out, "--mode", "realtime"], cwd=ROOT, env=dds_env(domain),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    line = next(ln for ln in proc.stdout.splitlines() if "controller inputs: " in ln)
    steps, aligned = map(int, re.search(r"inputs: (\d+) control steps, (\d+) with", line).groups())
    assert "none mixing instants" in line and steps >= 230 and aligned > 0, line
    run = run_from_bag(os.path.join(out, "bag"))
    pos, rot = pose_errors(run.ref_pose[-1], run.ee_pose[-1])
    print(f"{line.strip()}; final {pos * 1e3:.4f} mm, {rot * 1e3:.4f} mrad")
    assert run.t[-1] > 3.3 and pos < 1e-3 and rot < 1e-3, (pos, rot)
    gap = float(np.diff(run.t).max())
    if gap <= 0.03 + 1e-9:
        assert np.abs(run.tau).max() <= 60.0
    else:
        warnings.warn(f"realtime run: the controller missed {gap * 1e3:.0f} ms (load): max |tau| "
                      f"{np.abs(run.tau).max():.1f} Nm, its 60 Nm bound not asked", stacklevel=1)
