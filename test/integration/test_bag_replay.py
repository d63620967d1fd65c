"""
Replay over real DDS: a bag republished by the replay process, received by another process.

The receiver is a separate plain rclpy subscriber process (``support_bag_peers.run_replay``
starts it, then the replay), which checks every payload byte for byte, the
order and the /clock (inter-arrival timing is wall time: printed here, measured by
benchmarks/bench_replay.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support_bag_peers import run_replay
from support_bags import JS_PERIOD, N_JS, T0, intervals_ms, make_bag


@pytest.mark.dds
def test_replay_every_message_in_order_at_rate(tmp_path: Path, domain: int) -> None:
    bag_dir = tmp_path / "play1"
    rows = make_bag(bag_dir)
    rate = 2.0
    got = run_replay(bag_dir, domain, len(rows) * 2, ["/joint_states", "/ee/pose", "/clock"],
                     ["--rate", str(rate)], tmp_path / "rx1.json")
    data = [r for r in got if r["topic"] != "/clock"]
    clock = [r for r in got if r["topic"] == "/clock"]
    for topic in ("/joint_states", "/ee/pose"):  # every payload unchanged, in order
        sent = [d.hex() for t, _, d in rows if t == topic]
        assert [r["data"] for r in data if r["topic"] == topic] == sent, topic
    # No /clock in the bag, so the player publishes each message's log time before it.
    assert [r["clock_ns"] for r in clock] == [t for _, t, _ in rows]
    # Timing (40 ms in the bag -> 20 ms at rate 2) is wall time: printed, not asserted (the
    # machine is shared); benchmarks/bench_replay.py measures it.
    expected = JS_PERIOD * 1e-6 / rate
    gaps = intervals_ms(data, "/joint_states")
    assert len(gaps) == N_JS - 1
    print(f"rate {rate}: /joint_states median gap {np.median(gaps):.1f} ms "
          f"(expected {expected:.1f}), span {gaps.sum():.0f} ms")


@pytest.mark.dds
def test_replay_start_offset_topic_filter_no_clock(tmp_path: Path, domain: int) -> None:
    bag_dir = tmp_path / "play2"
    rows = make_bag(bag_dir)
    offset_s = 0.6
    kept = [(t, lt, d) for t, lt, d in rows
            if t == "/joint_states" and lt >= T0 + int(offset_s * 1e9)]
    assert len(kept) == 15
    got = run_replay(bag_dir, domain, len(kept), ["/joint_states", "/ee/pose", "/clock"],
                     ["--start-offset", str(offset_s), "--topics", "/joint_states",
                      "--clock", "none"], tmp_path / "rx2.json")
    assert [r["topic"] for r in got] == ["/joint_states"] * len(kept)  # no /ee/pose, no clock
    assert [r["data"] for r in got] == [d.hex() for _, _, d in kept]
