"""
Replay over real DDS: a bag republished by the replay process, received by another process.

The receiver is a separate plain rclpy subscriber process (this file run as
``python test_bag_replay.py subscribe ...``), which checks every payload byte for byte, the
order and the /clock (inter-arrival timing is wall time: printed here, measured by
benchmarks/bench_replay.py).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import test_bag_writer as sup
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from test_nodes_support import PY, Proc

from spacemanip_ros.bag.msgdef import message_class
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


def run_replay(bag_dir: Path, domain_id: int, expect: int, sub_topics: list[str],
               replay_args: list[str], out: Path) -> dict:
    """Start the subscriber, then the replay; return what the subscriber received."""
    sub = Proc([PY, str(Path(__file__).resolve()), "subscribe", "--expect", str(expect),
                "--out", str(out), "--topics", *sub_topics], domain_id)
    player = None
    try:
        sub.wait_line("subscriber ready")
        player = Proc([PY, "-m", "spacemanip_ros.bag.replay", str(bag_dir),
                       "--wait-for-subscribers", "15", *replay_args], domain_id)
        player.wait_line("replay done", timeout=40)
        assert player.popen.wait(15) == 0
        sub.wait_line("subscriber done", timeout=20)
        assert sub.popen.wait(10) == 0
    finally:
        sub.kill()
        if player is not None:
            player.kill()
    return json.loads(out.read_text())


def intervals_ms(received: list[dict], topic: str) -> np.ndarray:
    t = np.array([r["t"] for r in received if r["topic"] == topic], dtype=np.int64)
    return np.diff(t) * 1e-6


@pytest.mark.dds
def test_replay_every_message_in_order_at_rate(tmp_path: Path) -> None:
    bag_dir = tmp_path / "play1"
    rows = make_bag(bag_dir)
    rate = 2.0
    got = run_replay(bag_dir, 161, len(rows) * 2, ["/joint_states", "/ee/pose", "/clock"],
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
def test_replay_start_offset_topic_filter_no_clock(tmp_path: Path) -> None:
    bag_dir = tmp_path / "play2"
    rows = make_bag(bag_dir)
    offset_s = 0.6
    kept = [(t, lt, d) for t, lt, d in rows
            if t == "/joint_states" and lt >= T0 + int(offset_s * 1e9)]
    assert len(kept) == 15
    got = run_replay(bag_dir, 162, len(kept), ["/joint_states", "/ee/pose", "/clock"],
                     ["--start-offset", str(offset_s), "--topics", "/joint_states",
                      "--clock", "none"], tmp_path / "rx2.json")
    assert [r["topic"] for r in got] == ["/joint_states"] * len(kept)  # no /ee/pose, no clock
    assert [r["data"] for r in got] == [d.hex() for _, _, d in kept]


# ----------------------------------------------------------------------------- subscriber
def subscribe_main(argv: list[str]) -> int:
    """
    Run the subscriber process: raw subscriptions.

    It writes [{topic, t, data|clock_ns}] as JSON.
    """
    parser = argparse.ArgumentParser()
    parser.add_argument("--expect", type=int, required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--topics", nargs="+", required=True)
    parser.add_argument("--timeout", type=float, default=40.0)
    args = parser.parse_args(argv)

    received: list[dict] = []
    clock_cls = message_class("rosgraph_msgs/msg/Clock")

    def callback_for(topic: str):
        def callback(data: bytes) -> None:
            row = {"topic": topic, "t": time.monotonic_ns()}
            if topic == "/clock":
                c = deserialize_message(data, clock_cls).clock
                row["clock_ns"] = c.sec * 1_000_000_000 + c.nanosec
            else:
                row["data"] = bytes(data).hex()
            received.append(row)
        return callback

    rclpy.init()
    try:
        node = rclpy.create_node("bag_test_subscriber")
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        for topic in args.topics:
            node.create_subscription(message_class(CONTRACT_TOPICS[topic]), topic,
                                     callback_for(topic), qos, raw=True)
        print("subscriber ready", flush=True)
        deadline = time.monotonic() + args.timeout
        while len(received) < args.expect and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        linger = time.monotonic() + 0.3  # catch anything beyond what was expected
        while time.monotonic() < linger:
            rclpy.spin_once(node, timeout_sec=0.05)
        Path(args.out).write_text(json.dumps(received))
        print(f"subscriber done {len(received)}", flush=True)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "subscribe":
        sys.exit(subscribe_main(sys.argv[2:]))
