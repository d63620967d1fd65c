"""
Replay a bag: republish its messages' raw CDR on their topics with the recorded timing.

``python -m spacemanip_ros.bag.replay BAGDIR [--rate 2.0] [--start-offset 1.5] [--loop]
[--topics /a /b] [--clock auto|log|none] [--wait-for-subscribers 5.0]``

- Messages go out in log-time order, message k at ``t0 + (log_time_k - start) / rate`` on the
  monotonic clock (``start`` = first log time + ``start_offset``); publishers offer the recorded
  reliability/durability when all offers agree (rosbag2's rule), keep_last(10).
- ``/clock``: ``auto`` republishes a recorded ``/clock`` topic (the simulator's time, the time
  base of the messages' stamps), also when ``--topics`` leaves it out, and, when the
  bag has none, publishes ``rosgraph_msgs/Clock`` = each message's log time just before it;
  ``log`` always does the latter (dropping a recorded ``/clock``); ``none`` publishes no clock.
- The payload is published unchanged (``Publisher.publish(bytes)``); the type support package
  of each type must be importable, as for ``ros2 bag play``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import rclpy
import rclpy.utilities
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile

from ..nodes.process import teardown_deadline
from .errors import BagError
from .metadata import TopicInfo
from .msgdef import message_class
from .qos import playback_qos
from .source import RawMessage, bag_topics, iter_raw

CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"
CLOCK_MODES = ("auto", "log", "none")


def schedule(messages: Iterable[RawMessage], rate: float, start_ns: int) -> Iterator[
        tuple[int, RawMessage]]:
    """
    Attach to each message its offset from the start of playback.

    :param messages: Messages in log-time order.
    :param rate: Playback rate factor (2.0 = twice as fast).
    :param start_ns: Log time that plays at offset 0; earlier messages are skipped.
    :returns: (offset ns on the playback clock, message) pairs.
    """
    for msg in messages:
        if msg.log_time >= start_ns:
            yield int((msg.log_time - start_ns) / rate), msg


def sleep_until(deadline_ns: int) -> None:
    """Sleep until ``time.monotonic_ns()`` reaches ``deadline_ns`` (coarse sleep, then spin)."""
    while True:
        left = deadline_ns - time.monotonic_ns()
        if left <= 0:
            return
        time.sleep(left * 1e-9 - 0.0005 if left > 2_000_000 else 0)


class Player(Node):
    """
    Publishers for a bag's topics (plus ``/clock``) and the timed publish loop.

    :param topics: Topics to publish (from :func:`.source.bag_topics`).
    :param clock_mode: ``auto``, ``log`` or ``none`` (see the module docstring).
    """

    def __init__(self, topics: list[TopicInfo], clock_mode: str = "auto",
                 node_name: str = "replay") -> None:
        super().__init__(node_name)
        names = {t.name for t in topics}
        self.synthetic_clock = clock_mode == "log" or (
            clock_mode == "auto" and CLOCK_TOPIC not in names)
        if clock_mode == "none":
            self.synthetic_clock = False
        self._pubs: dict[str, Any] = {}
        for info in topics:
            if info.name == CLOCK_TOPIC and clock_mode == "log":
                continue
            self._pubs[info.name] = self.create_publisher(
                message_class(info.type), info.name, playback_qos(info.offered_qos_profiles))
        self._clock_pub = None
        if self.synthetic_clock:
            self._clock_cls = message_class(CLOCK_TYPE)
            self._clock_pub = self.create_publisher(self._clock_cls, CLOCK_TOPIC,
                                                    QoSProfile(depth=10))
        self.published = 0

    @property
    def topics(self) -> list[str]:
        """Topics this player publishes (without a synthetic ``/clock``)."""
        return list(self._pubs)

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """
        Wait until every publisher (the synthetic ``/clock`` one too) has a matched subscription.

        :param timeout_s: Seconds to wait at most.
        :returns: Whether all matched in time.
        """
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            pubs = [*self._pubs.values(), *([self._clock_pub] if self._clock_pub else [])]
            if all(p.get_subscription_count() > 0 for p in pubs):
                return True
            time.sleep(0.02)
        return False

    def publish_raw(self, msg: RawMessage) -> None:
        """Publish one stored message (and the synthetic clock first, when enabled)."""
        pub = self._pubs.get(msg.topic)
        if pub is None:
            return
        if self._clock_pub is not None:
            clock = self._clock_cls()
            clock.clock.sec, clock.clock.nanosec = divmod(msg.log_time, 1_000_000_000)
            self._clock_pub.publish(clock)
        pub.publish(msg.data)
        self.published += 1

    def play(self, messages: Iterable[RawMessage], rate: float, start_ns: int) -> int:
        """
        Publish messages at their recorded spacing divided by ``rate``.

        :returns: Number of messages published.
        """
        t0 = time.monotonic_ns()
        count = 0
        for offset, msg in schedule(messages, rate, start_ns):
            sleep_until(t0 + offset)
            self.publish_raw(msg)
            count += 1
        return count

    def wait_for_acks(self, timeout_s: float) -> None:
        """Give reliable subscribers time to acknowledge everything before exit."""
        for pub in self._pubs.values():
            pub.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse the command line (ROS arguments removed)."""
    parser = argparse.ArgumentParser(prog="replay", description="Republish a bag's messages.")
    parser.add_argument("bag", help="bag directory (bags/<run>) or .mcap file")
    parser.add_argument("--rate", "-r", type=float, default=1.0, help="rate factor (> 0)")
    parser.add_argument("--start-offset", type=float, default=0.0,
                        help="seconds of the bag to skip")
    parser.add_argument("--loop", "-l", action="store_true", help="play again and again")
    parser.add_argument("--topics", nargs="+", default=None, help="topics to play (default all)")
    parser.add_argument("--clock", choices=CLOCK_MODES, default="auto")
    parser.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="SECONDS",
                        help="before playing, wait up to this long for every topic to match")
    return parser.parse_args(rclpy.utilities.remove_ros_args(list(argv or sys.argv[1:])))


def select_topics(bag: str | os.PathLike, wanted: Sequence[str] | None) -> list[TopicInfo]:
    """
    Return the bag's topics, only the ``wanted`` ones unless it is None.

    :returns: The bag's topics, filtered.
    :raises BagError: If a wanted topic is not in the bag.
    """
    infos = bag_topics(bag)
    if wanted is None:
        return infos
    missing = set(wanted) - {i.name for i in infos}
    if missing:
        raise BagError(str(bag), "topics", f"{sorted(missing)} not in bag")
    return [i for i in infos if i.name in set(wanted)]


def with_recorded_clock(bag: str | os.PathLike, topics: list[TopicInfo]) -> list[TopicInfo]:
    """Return ``topics`` plus the bag's recorded ``/clock`` when it has one.

    This is ``--clock auto``: a filtered replay keeps the messages' own time base, e.g.
    simulation time.
    """
    if any(t.name == CLOCK_TOPIC for t in topics):
        return topics
    return topics + [i for i in bag_topics(bag) if i.name == CLOCK_TOPIC]


def main(argv: Sequence[str] | None = None) -> int:
    """
    Replay until the bag ends (or forever with ``--loop``, until SIGINT).

    :returns: Process exit code.
    """
    args = parse_args(argv)
    if not args.rate > 0:
        print(f"replay: --rate {args.rate} must be > 0", file=sys.stderr)
        return 2
    topics = select_topics(args.bag, args.topics)
    if args.clock == "auto":
        topics = with_recorded_clock(args.bag, topics)
    names = [t.name for t in topics]
    rclpy.init(args=list(argv or sys.argv))
    node = None
    try:
        node = Player(topics, clock_mode=args.clock)
        if args.wait_for_subscribers > 0 and not node.wait_for_subscribers(
                args.wait_for_subscribers):
            node.get_logger().warn("not every topic has a subscriber; playing anyway")
        first = next(iter_raw(args.bag, names), None)
        if first is not None:
            start_ns = first.log_time + int(args.start_offset * 1e9)
            while True:
                node.play(iter_raw(args.bag, names), args.rate, start_ns)
                if not args.loop:
                    break
        node.wait_for_acks(2.0)
        print(f"replay done: {node.published} messages", flush=True)
    except KeyboardInterrupt:
        pass
    finally:
        with teardown_deadline("replay", 0):
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
