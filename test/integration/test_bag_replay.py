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
import support_bags as sup
from support_bag_peers import run_replay

from spacemanip_ros.bag.qos import make_profile
from spacemanip_ros.bag.topics import CONTRACT_TOPICS
from spacemanip_ros.bag.writer import BagWriter

T0 = 1_700_000_000_000_000_000
JS_PERIOD = 40_000_000   # ns between /joint_states messages in the bag
N_JS, N_POSE = 30, 15    # /ee/pose every 80 ms


def make_bag(bag_dir: Path) -> list[tuple[str, int, bytes]]:
    """Write the bag to replay; return its (topic, log_time, payload) in log-time order."""
    rows = []
    with BagWriter(bag_dir, chunk_size=4096) as bag:
        for topic in ("/joint_states", "/ee/pose"):
            bag.add_topic(topic, CONTRACT_TOPICS[topic], [make_profile()])
        for i in range(N_JS):
            items = [("/joint_states", i, T0 + i * JS_PERIOD)]
            if i % 2 == 0:
                items.append(("/ee/pose", i // 2, T0 + i * JS_PERIOD + 1_000_000))
            for topic, k, t in items:
                data = sup.encode(topic, sup.contract_message(topic, k))
                bag.write(topic, data, t)
                rows.append((topic, t, data))
    return rows


def intervals_ms(received: list[dict], topic: str) -> np.ndarray:
    t = np.array([r["t"] for r in received if r["topic"] == topic], dtype=np.int64)
    return np.diff(t) * 1e-6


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
