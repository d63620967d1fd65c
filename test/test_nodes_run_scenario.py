"""The launcher runs a (shortened) scenario end to end with the recorder; nothing is lost.

It returns its run directory; the bag holds exactly what every node published, topic by topic.
"""

from __future__ import annotations

import os
import re
import subprocess

import numpy as np
import pytest
import yaml
from test_nodes_support import PY, ROOT, dds_env, log_dir

from spacemanip_ros.bag.reader import read_bag

pytestmark = pytest.mark.dds


def test_run_scenario_records_a_lockstep_run() -> None:
    out = os.path.join(log_dir("run_scenario"), "run")
    proc = subprocess.run([PY, "-m", "spacemanip_ros.tools.run_scenario", "trapezoid",
                           "--output", out, "--duration", "0.3"], cwd=ROOT, env=dds_env(106),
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
