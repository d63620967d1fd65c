"""
The plain rclpy peers of the DDS bag tests: a publisher and a subscriber process.

A support module, not a test module. Run as a script it is the peer process itself:

- ``python support_bag_peers.py publish --n N [--period S] --topics /t[=/contract_topic] ...``
  publishes N contract messages (:func:`support_bags.contract_message`) per topic on reliable
  publishers once every topic has a subscription, waits until all are acknowledged and prints
  ``published N`` (:func:`publisher` starts it);
- ``python support_bag_peers.py subscribe --expect K --out rx.json --topics ...`` subscribes
  raw, writes what it received as JSON and prints ``subscriber done K``
  (:func:`run_replay` starts it, then the replay process).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import rclpy
import support_bags as sup
from rclpy.duration import Duration
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from support_nodes import PY, Proc

from spacemanip_ros.bag.msgdef import message_class
from spacemanip_ros.bag.topics import CONTRACT_TOPICS


def publisher(domain_id: int, n: int, topics: list[str], period: float = 0.0,
              linger: bool = False) -> Proc:
    """Start the publisher process (this file as a script); ``linger``: stay until killed."""
    return Proc([PY, str(Path(__file__).resolve()), "publish", "--n", str(n), "--period",
                 str(period), "--topics", *topics, *(["--linger"] if linger else [])],
                domain_id)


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


# ---- the peer processes (rclpy initialized only here, in a child with dds_env) -------------
def publish_main(argv: list[str]) -> int:
    """
    Run the publisher process.

    Its command line is ``publish --n N [--period S] --topics /t[=/contract_topic] ...``.
    """
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, required=True)
    parser.add_argument("--period", type=float, default=0.0)
    parser.add_argument("--topics", nargs="+", required=True)
    parser.add_argument("--linger", action="store_true", help="stay in the graph until killed")
    args = parser.parse_args(argv)

    rclpy.init()
    try:
        node = rclpy.create_node("bag_test_publisher")
        qos = QoSProfile(depth=max(args.n, 10), reliability=ReliabilityPolicy.RELIABLE)
        pubs = []
        for entry in args.topics:
            name, _, contract = entry.partition("=")
            contract = contract or name
            pubs.append((node.create_publisher(message_class(CONTRACT_TOPICS[contract]), name,
                                               qos), contract))
        deadline = time.monotonic() + 20
        while any(p.get_subscription_count() < 1 for p, _ in pubs):
            if time.monotonic() > deadline:
                print("no subscriber", flush=True)
                return 1
            time.sleep(0.02)
        for i in range(args.n):
            for pub, contract in pubs:
                pub.publish(sup.contract_message(contract, i))
            if args.period:
                time.sleep(args.period)
        for pub, _ in pubs:
            if not pub.wait_for_all_acked(Duration(seconds=15)):
                print("not acknowledged", flush=True)
                return 1
        print(f"published {args.n}", flush=True)
        while args.linger:
            time.sleep(0.1)
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0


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
    if len(sys.argv) > 1 and sys.argv[1] == "publish":
        sys.exit(publish_main(sys.argv[2:]))
    if len(sys.argv) > 1 and sys.argv[1] == "subscribe":
        sys.exit(subscribe_main(sys.argv[2:]))
    sys.exit(f"usage: {sys.argv[0]} publish|subscribe ...")
