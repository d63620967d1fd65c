"""
Recorder node: subscribe to topics with ``raw=True`` and write the wire CDR into a bag.

``python -m spacemanip_ros.bag.recorder --output bags/run1 [--topics /a /b:pkg/msg/T ...]``

- Default topics: the contract table (docs/nodes.md, "Node set and topic contract"):
  ``/clock``, ``/tf``, ``/tf_static`` and ``robot_description`` included
  (:data:`.topics.CONTRACT_TOPICS`); their subscriptions exist before ``recorder ready`` is
  printed (stdout, flushed), which a launcher waits for. Topics of unknown type are subscribed
  when the graph shows them (polled).
- Subscriptions are reliable, volatile, KEEP_ALL: in a lockstep run nothing is dropped. When a
  topic gets a best-effort publisher (which a reliable reader cannot match), its subscription is
  recreated best-effort. Latched topics (:data:`.topics.LATCHED_TOPICS`, and a discovered topic
  whose publishers all offer transient local) get a transient-local reader, so the sample
  published before the recorder subscribed is recorded too. A topic is subscribed on discovery
  once it has a publisher (its offers decide the durability). The first message of each topic
  is logged.
- ``log_time`` = middleware receive time, ``publish_time`` = source time (as rosbag2 Jazzy). The
  channel is registered at the first message, with the offered QoS of its publishers as the
  graph shows them then or last did (waiting up to :data:`OFFER_WAIT` for the graph to show one).
- SIGINT/SIGTERM stop spinning, drain the messages already received by DDS, then close the bag
  (summary, footer, metadata.yaml). The open chunk is flushed every ``--flush-period`` seconds, so
  a SIGKILL loses at most that much (recover with ``bag_recover``).
- ``--max-bag-size`` (bytes) / ``--max-bag-duration`` (s) split the bag as rosbag2 does
  (``<run>_0.mcap``, ``<run>_1.mcap``, ...; see :mod:`.writer`).
- When the storage refuses a write (disk full, file-size limit), the recorder logs one ERROR
  naming the file and how much was written, stops recording, closes the file and exits with
  code 1 (:data:`EXIT_WRITE_FAILED`); the finished chunks stay readable after ``bag_recover``.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import rclpy
import rclpy.executors
import rclpy.utilities
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from ..nodes.process import teardown_deadline
from .errors import MessageTypeError
from .msgdef import message_class
from .qos import profile_from_rclpy
from .topics import CONTRACT_TOPICS, LATCHED_TOPICS, parse_topic_arg
from .writer import DEFAULT_CHUNK_SIZE, BagWriteError, BagWriter

READY_LINE = "recorder ready"
#: Exit code of a recording that the storage cut short.
EXIT_WRITE_FAILED = 1
#: Seconds, over the whole recording, that first messages may wait for the graph to show their
#: topic's publishers: DDS can deliver a publisher's first message before discovery has put the
#: publisher in the graph (more than 1 s later, once, at load 3 on two cores). The wait blocks
#: the recorder (DDS keeps what arrives meanwhile), hence one budget for all topics.
OFFER_WAIT = 5.0


def subscription_qos(best_effort: bool = False, latched: bool = False) -> QoSProfile:
    """
    Return the QoS profile of the recorder's readers.

    :param best_effort: Match best-effort publishers too (reliable readers cannot).
    :param latched: Transient local: also receive what the publishers keep for late joiners
        (a transient-local reader does not match volatile publishers).
    :returns: KEEP_ALL, volatile (or transient-local), reliable (or best-effort) QoS.
    """
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL, depth=1,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def offers_latched(infos: list) -> bool:
    """Return whether publishers (graph endpoint infos) exist and all offer transient local."""
    return bool(infos) and all(
        e.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for e in infos)


class Recorder(Node):
    """
    Record topics into an open :class:`~.writer.BagWriter`.

    :param bag: Open bag writer; the caller closes it.
    :param topics: Topic -> type name, or None to discover the type from the graph.
    :param record_all: Also record every other topic that appears in the graph.
    :param flush_period: Seconds between chunk flushes (0 disables).
    :param discovery_period: Seconds between graph polls.
    """

    def __init__(self, bag: BagWriter, topics: dict[str, str | None], record_all: bool = False,
                 flush_period: float = 1.0, discovery_period: float = 0.25,
                 node_name: str = "recorder") -> None:
        super().__init__(node_name)
        self._bag = bag
        self._wanted = dict(topics)
        self._record_all = record_all
        self._subs: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self._best_effort: set[str] = set()
        self._latched: set[str] = set()  # topics with a transient-local reader
        self._offer_budget = OFFER_WAIT  # seconds left for first messages to wait (_offers)
        self._offered: dict[str, list] = {}  # topic -> its publishers' QoS, as last seen
        self.received = 0
        self.failure: BagWriteError | None = None
        self._unflushed = 0
        for topic, type_name in self._wanted.items():
            if type_name:
                try:
                    self._subscribe(topic, type_name, latched=topic in LATCHED_TOPICS)
                except MessageTypeError as err:  # e.g. /tf without tf2_msgs
                    self.get_logger().warn(f"not recording {topic}: {err}")
        self.create_timer(discovery_period, self._discover)
        if flush_period > 0:
            self.create_timer(flush_period, self._flush)

    # ------------------------------------------------------------------------- subscriptions
    def _subscribe(self, topic: str, type_name: str, best_effort: bool = False,
                   latched: bool = False) -> None:
        msg_type = message_class(type_name)
        self._types[topic] = type_name
        old = self._subs.pop(topic, None)
        if old is not None:
            self.destroy_subscription(old)
        self._subs[topic] = self.create_subscription(
            msg_type, topic, self._callback_for(topic, type_name),
            subscription_qos(best_effort, latched), raw=True)
        if best_effort:
            self._best_effort.add(topic)
        if latched:
            self._latched.add(topic)

    def _callback_for(self, topic: str, type_name: str) -> Callable[[bytes, Any], None]:
        def callback(data: bytes, info: Any) -> None:
            self._record(topic, type_name, data, info)
        return callback

    def _record(self, topic: str, type_name: str, data: bytes, info: Any) -> None:
        if self.failure is not None:
            return
        with self._storage():
            if not self._bag.has_topic(topic):
                self._bag.add_topic(topic, type_name, self._offers(topic))
                self.get_logger().info(f"{topic}: first message ({type_name})")
            log_time = int(info.get("received_timestamp") or 0) or time.time_ns()
            publish_time = int(info.get("source_timestamp") or 0) or log_time
            self._bag.write(topic, data, log_time, publish_time)
            self.received += 1
            self._unflushed += 1

    def _remember_offers(self) -> dict[str, list]:
        """
        Keep the offered QoS of every subscribed topic's publishers that the graph shows.

        :returns: Topic -> the graph's publisher infos now (possibly empty).
        """
        graph = {topic: self.get_publishers_info_by_topic(topic) for topic in self._subs}
        for topic, infos in graph.items():
            if infos:
                self._offered[topic] = [profile_from_rclpy(e.qos_profile) for e in infos]
        return graph

    def _offers(self, topic: str) -> list:
        """
        Return the offered QoS of ``topic``'s publishers: as the graph shows them, or last did.

        A first message can be taken after its publisher has left the graph (a short-lived
        publisher, a recorder behind on its queue): the QoS last seen for it is used, from the
        discovery poll or from another topic's first message. It can also arrive before
        discovery shows the publisher: the recorder waits for the graph (:data:`OFFER_WAIT`).
        """
        start = time.monotonic()
        while True:
            self._remember_offers()
            waited = time.monotonic() - start
            if topic in self._offered or waited >= self._offer_budget:
                self._offer_budget = max(0.0, self._offer_budget - waited)
                if topic not in self._offered:
                    self.get_logger().warn(
                        f"{topic}: no publisher in the graph {waited:.1f} s after its first "
                        "message; recorded with no offered_qos_profiles")
                return self._offered.get(topic, [])
            time.sleep(0.01)

    @contextmanager
    def _storage(self) -> Iterator[None]:
        """Turn the first write failure into one ERROR and the end of the recording."""
        try:
            yield
        except BagWriteError as err:
            if self.failure is None:
                self.failure = err
                self.get_logger().error(write_failure_text(self._bag, err))

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if types and topic not in self._subs and (topic in self._wanted or self._record_all):
                infos = self.get_publishers_info_by_topic(topic)
                if not infos:  # nothing to record yet; its publishers decide the durability
                    continue
                latched = offers_latched(infos)
                self.get_logger().info(f"subscribing to {topic} ({types[0]}"
                                       + (", transient local)" if latched else ")"))
                self._subscribe(topic, types[0], latched=latched)
        for topic, infos in self._remember_offers().items():
            if topic in self._best_effort:
                continue
            if any(e.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for e in infos):
                self.get_logger().warn(f"{topic}: best-effort publisher; recording best-effort")
                self._subscribe(topic, self._types[topic], best_effort=True,
                                latched=topic in self._latched)

    def _flush(self) -> None:
        if self._unflushed and self.failure is None:
            with self._storage():
                self._bag.flush()
                self._unflushed = 0

    # ------------------------------------------------------------------------- shutdown
    def drain(self, executor: Any, quiet_s: float = 0.2, limit_s: float = 3.0) -> None:
        """
        Process the messages DDS already holds, until none arrived for ``quiet_s``.

        It stops after ``limit_s`` at most.

        :param executor: Executor the node is added to.
        """
        deadline = time.monotonic() + limit_s
        last, quiet_since = self.received, time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - quiet_since < quiet_s:
            executor.spin_once(timeout_sec=0.02)
            if self.received != last:
                last, quiet_since = self.received, time.monotonic()


def write_failure_text(bag: BagWriter, err: BagWriteError) -> str:
    """Return the one ERROR line of a recording the storage cut short."""
    return (f"bag incomplete: {err}; {bag.message_count} messages written "
            f"into {len(bag.files)} file(s) ({bag.bytes_on_disk} bytes on disk)")


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse the command line (ROS arguments removed)."""
    parser = argparse.ArgumentParser(
        prog="recorder", description="Record topics into a rosbag2-layout MCAP bag directory.")
    parser.add_argument("--output", "-o", required=True, help="bag directory, e.g. bags/run1")
    parser.add_argument("--topics", nargs="+", default=None, metavar="TOPIC[:TYPE]",
                        help="topics to record (default: the contract topics, /clock and TF "
                             "included)")
    parser.add_argument("--all", action="store_true", help="record every topic that appears")
    parser.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, help="bytes")
    parser.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd")
    parser.add_argument("--max-bag-size", type=int, default=0,
                        help="split the bag when a file reaches this many bytes (0: never)")
    parser.add_argument("--max-bag-duration", type=float, default=0.0,
                        help="split the bag when a file spans this many seconds (0: never)")
    parser.add_argument("--flush-period", type=float, default=1.0,
                        help="seconds between chunk flushes (bounds loss on a crash; 0: never)")
    return parser.parse_args(rclpy.utilities.remove_ros_args(list(argv or sys.argv[1:])))


def main(argv: Sequence[str] | None = None) -> int:
    """
    Run the recorder until SIGINT/SIGTERM, then finish the bag.

    :returns: Process exit code.
    """
    args = parse_args(argv)
    topics = (dict(parse_topic_arg(t) for t in args.topics) if args.topics
              else dict(CONTRACT_TOPICS))
    stop = []

    def on_signal(signum: int, _frame: Any) -> None:
        stop.append(signum)

    rclpy.init(args=list(argv or sys.argv), signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    bag = BagWriter(args.output, chunk_size=args.chunk_size, compression=args.compression,
                    max_bag_size=args.max_bag_size, max_bag_duration=args.max_bag_duration)
    node = None
    failure: BagWriteError | None = None
    try:
        bag.open()
        node = Recorder(bag, topics, record_all=args.all, flush_period=args.flush_period)
        executor = rclpy.executors.SingleThreadedExecutor()
        executor.add_node(node)
        print(READY_LINE, flush=True)
        while not stop and rclpy.ok() and node.failure is None:
            executor.spin_once(timeout_sec=0.1)
        if node.failure is None:
            node.drain(executor)
        failure = node.failure
    except BagWriteError as err:  # the header did not fit: nothing was recorded
        failure = err
    finally:
        try:
            bag.close()
        except BagWriteError as err:  # finishing the last file hit the limit
            failure = failure or err
        if failure is not None and (node is None or node.failure is None):
            print(f"[ERROR] [recorder]: {write_failure_text(bag, failure)}", file=sys.stderr,
                  flush=True)
        if node is not None:
            state = "INCOMPLETE (run bag_recover)" if failure else "finished"
            counts = " ".join(f"{t.name}={t.message_count}" for t in bag.topics)
            print(f"recorded {bag.message_count} messages on {len(bag.topics)} topics into "
                  f"{len(bag.files)} file(s) in {bag.bag_dir}: {state}; {counts}", flush=True)
        status = EXIT_WRITE_FAILED if failure is not None else 0
        with teardown_deadline("recorder", status):
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
