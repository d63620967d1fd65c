"""
Plumbing shared by the nodes: QoS profiles, the diagnostics reporter, the Jazzy ``main()``
skeleton and the lifecycle autostart.
"""

from __future__ import annotations

import os
import time
from typing import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from .convert import diag_status, ns_to_time
from .params import Param, ParamTable

#: State, reference and command topics: reliable, volatile, and a deep writer history: a
#: reliable writer drops samples a slow reader (a recorder, a logger) has not acknowledged once
#: its history is full, so 1000 samples (10 s at 100 Hz) keep recordings whole.
QOS_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Goals and viewers' latched topics: a late subscriber still gets the last one.
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

#: Parameter of every node: publish nothing until this subscriber node (the recorder) is matched.
WAIT_FOR_RECORDER = Param("wait_for_recorder", "", "Publish nothing until this node (e.g. the "
                          "recorder) subscribes to every output topic and all subscriptions are "
                          "matched ('': no wait)", read_only=True)

#: The diagnostic level names used in logs.
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}


class CountingPublisher:
    """A publisher that counts what it published (for the recorder's "nothing lost" check)."""

    def __init__(self, pub: Publisher) -> None:
        self.pub = pub
        self.count = 0

    @property
    def topic_name(self) -> str:
        """The publisher's topic."""
        return self.pub.topic_name

    def publish(self, msg: object) -> None:
        """Publish ``msg`` and count it."""
        self.pub.publish(msg)
        self.count += 1

    def get_subscription_count(self) -> int:
        """Number of matched subscriptions."""
        return self.pub.get_subscription_count()


class Outputs:
    """
    A node's publishers, counted, and gated on a recorder: with ``wait_for`` set (a node
    name, e.g. ``recorder``), :meth:`ready` is False until that node subscribes to every output
    topic and every subscription the graph shows is matched — so a recorded run loses nothing.
    Once ready it stays ready. Nodes publish nothing while not ready.
    """

    def __init__(self, node: Node, wait_for: str = "") -> None:
        self._node = node
        self._wait_for = wait_for
        self._ready = not wait_for
        self.pubs: list[CountingPublisher] = []
        self._retired: dict[str, int] = {}  # counts of removed publishers, by topic

    def publisher(self, msg_type: type, topic: str, qos: QoSProfile) -> CountingPublisher:
        """Create a counted publisher."""
        pub = CountingPublisher(self._node.create_publisher(msg_type, topic, qos))
        self.pubs.append(pub)
        return pub

    def ready(self) -> bool:
        """True once every output topic is matched with the awaited subscriber node."""
        if self._ready:
            return True
        for pub in self.pubs:
            infos = self._node.get_subscriptions_info_by_topic(pub.topic_name)
            if self._wait_for not in {i.node_name for i in infos}:
                return False
            if pub.get_subscription_count() < len(infos):
                return False  # discovered but not matched yet
        self._ready = True
        self._node.get_logger().info(f"outputs matched with '{self._wait_for}'")
        return True

    def remove(self, *pubs: CountingPublisher) -> None:
        """Destroy these publishers (their counts are kept in the totals)."""
        for pub in pubs:
            self._retired[pub.topic_name] = self._retired.get(pub.topic_name, 0) + pub.count
            self._node.destroy_publisher(pub.pub)
            self.pubs.remove(pub)

    def counts(self) -> str:
        """``topic=count`` of every publisher, for the final log line."""
        totals = dict(self._retired)
        for pub in self.pubs:
            totals[pub.topic_name] = totals.get(pub.topic_name, 0) + pub.count
        return " ".join(f"{t}={n}" for t, n in sorted(totals.items()))


class Diagnostics:
    """
    One node's health, published on ``/diagnostics``: a level, a message and key/values.

    A change of level or message is published at once; otherwise every ``period`` seconds
    (wall clock), from :meth:`tick`.

    :param node: The node publishing.
    :param name: Status name (e.g. ``"spacemanip_ros: controller"``).
    :param period: Seconds between repeated publications.
    """

    def __init__(self, node: Node, name: str, outputs: Outputs, period: float = 1.0) -> None:
        self._node = node
        self._outputs = outputs
        self._pub = outputs.publisher(DiagnosticArray, "/diagnostics", QOS_STREAM)
        self.name = name
        self.period = period
        self.level = OK
        self.message = "starting"
        self.values: dict[str, object] = {}
        self.stamp_ns = 0
        self._last_pub = 0.0

    def set(self, level: bytes, message: str, **values: object) -> None:
        """Set the status; publish now when level or message changed."""
        changed = level != self.level or message != self.message
        self.level, self.message = level, message
        self.values.update(values)
        if changed:
            self.publish()

    def tick(self) -> None:
        """Publish if ``period`` seconds passed since the last publication."""
        if time.monotonic() - self._last_pub >= self.period:
            self.publish()

    def publish(self) -> None:
        """Publish the current status (once the node's outputs are ready)."""
        if not self._outputs.ready():
            return
        msg = DiagnosticArray()
        msg.header.stamp = ns_to_time(self.stamp_ns)
        msg.status = [diag_status(self.name, self._node.get_fully_qualified_name(), self.level,
                                  self.message, self.values)]
        self._pub.publish(msg)
        self._last_pub = time.monotonic()


def plumbing(node: Node, params: list[Param],
             label: str) -> tuple[ParamTable, "Outputs", "Diagnostics"]:
    """
    Declare a node's parameters (``params`` must include :data:`WAIT_FOR_RECORDER`) and create
    its counted, recorder-gated outputs and its diagnostics reporter.
    """
    table = ParamTable(node, params)
    outputs = Outputs(node, table["wait_for_recorder"])
    return table, outputs, Diagnostics(node, label, outputs)


def make_executor() -> Executor:
    """
    Return rclpy's C++ ``EventsExecutor`` (``rclpy.experimental`` in Jazzy), or the
    ``SingleThreadedExecutor`` where it is missing or ``SPACEMANIP_EXECUTOR=single``.

    The events executor dispatches each message without rebuilding a wait set of every entity
    (a lifecycle node has ~15 services) for each callback.
    """
    if os.environ.get("SPACEMANIP_EXECUTOR", "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor  # noqa: PLC0415 - rclpy >= 7.1
        except ImportError:
            pass
        else:
            return EventsExecutor()
    return SingleThreadedExecutor()


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """
    Jazzy ``main()`` body: init, build the node, spin until shutdown or ``node.done``.

    A node with a ``done`` attribute (an :class:`rclpy.task.Future`) ends the process when it
    completes (e.g. the simulator at the end of its duration); a result of False gives exit
    status 1. Returns the exit status.
    """
    rclpy.init(args=args)
    node = None
    status = 0
    executor = make_executor()
    try:
        node = make_node()
        executor.add_node(node)
        done: Future | None = getattr(node, "done", None)
        # spin_once in a loop: the EventsExecutor's spin() of rclpy 7.1 never fires timers.
        while rclpy.ok() and not (done is not None and done.done()):
            executor.spin_once(timeout_sec=0.1)
        if done is not None and done.done():
            status = 0 if done.result() is not False else 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        if node is not None:
            outputs = getattr(node, "out", None)
            if outputs is not None:
                node.get_logger().info(f"published: {outputs.counts()}")
            node.destroy_node()
        rclpy.try_shutdown()
    return status
