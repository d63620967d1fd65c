"""
Replay timing over DDS: inter-arrival times of a replayed bag against its schedule.

A 30-message bag (40 ms apart) is replayed at rate 1 and 2 and received by a separate subscriber
process; prints the median and total inter-arrival time against the schedule. The wall-time
figures the replay tests print but do not assert (shared machine).

``python benchmarks/bench_replay.py`` (after ``source scripts/ros_env.sh``); nothing is asserted.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [ROOT, os.path.join(ROOT, "test", "support")]

from support_bag_peers import run_replay  # noqa: E402
from support_bags import JS_PERIOD, intervals_ms, make_bag  # noqa: E402


def main() -> None:
    """Replay the test bag at rates 1 and 2; print what the subscriber measured."""
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        rows = make_bag(bag)
        for k, rate in enumerate((1.0, 2.0)):
            got = run_replay(bag, 190 + k, len(rows), ["/joint_states", "/ee/pose"],
                             ["--rate", str(rate), "--clock", "none"], Path(tmp) / f"rx{k}.json")
            gaps = intervals_ms(got, "/joint_states")
            expected = JS_PERIOD * 1e-6 / rate
            print(f"rate {rate:g}: /joint_states median gap {np.median(gaps):.1f} ms (schedule "
                  f"{expected:.1f}), span {gaps.sum():.0f} ms (schedule "
                  f"{expected * len(gaps):.0f}), p95 {np.percentile(gaps, 95):.1f} ms")


if __name__ == "__main__":
    main()
