"""
A node's outputs.

Counted publishers gated on the recorder, the diagnostics reporter, and ``plumbing``
(parameters, outputs and diagnostics of one node).
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile

from .convert import diag_status, ns_to_time
from .params import Param, ParamTable
from .qos import QOS_STREAM

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
#: The diagnostic levels by name (as the ROS-free node logic returns them).
LEVELS = {"OK": OK, "WARN": WARN, "ERROR": ERROR}
#: The log severity of a status at each level (``logger.info`` etc.).
SEVERITY = {"OK": "info", "WARN": "warn", "ERROR": "error"}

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
        """Return the number of matched subscriptions."""
        return self.pub.get_subscription_count()


class Outputs:
    """
    A node's publishers, counted, and gated on a recorder.

    With ``wait_for`` set (a node name, e.g. ``recorder``), :meth:`ready` is False until that
    node subscribes to every output topic and every subscription the graph shows is matched — so
    a recorded run loses nothing. Once ready it stays ready. Nodes publish nothing while not
    ready.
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

    def unmatched(self) -> list[str]:
        """
        Return the output topics still awaited: not subscribed by the awaited node, or not matched.

        A subscription the graph shows but the publisher has not matched yet counts as
        unmatched (discovery still running).
        """
        late = []
        for pub in self.pubs:
            infos = self._node.get_subscriptions_info_by_topic(pub.topic_name)
            if (self._wait_for not in {i.node_name for i in infos}
                    or pub.get_subscription_count() < len(infos)):
                late.append(pub.topic_name)
        return late

    def ready(self) -> bool:
        """Return True once every output topic is matched with the awaited subscriber node."""
        if self._ready:
            return True
        if self.unmatched():
            return False
        self._ready = True
        self._node.get_logger().info(f"outputs matched with '{self._wait_for}'")
        return True

    def remove(self, *pubs: CountingPublisher) -> None:
        """Destroy these publishers (their counts are kept in the totals)."""
        for pub in pubs:
            self._retired[pub.topic_name] = self._retired.get(pub.topic_name, 0) + pub.count
            self._node.destroy_publisher(pub.pub)
            self.pubs.remove(pub)

    def flush(self, timeout: float) -> list[str]:
        """
        Wait (at most ``timeout`` s) until every reliable subscriber acknowledged all.

        Return the topics not acknowledged yet by every matched reliable subscriber. A node
        that ends right after its last publications (the simulator at the end of its run)
        destroys its writers with them still in flight: a recorder would lose them.
        """
        end = time.monotonic() + timeout
        late = []
        for pub in self.pubs:
            left = Duration(nanoseconds=max(0, round((end - time.monotonic()) * 1e9)))
            if not pub.pub.wait_for_all_acked(left):
                late.append(pub.topic_name)
        return late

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
             label: str) -> tuple[ParamTable, Outputs, Diagnostics]:
    """
    Declare a node's parameters and create its outputs and its diagnostics reporter.

    ``params`` must include ``param_tables.WAIT_FOR_RECORDER``; the outputs are counted and
    gated on the recorder.
    """
    table = ParamTable(node, params)
    outputs = Outputs(node, table["wait_for_recorder"])
    return table, outputs, Diagnostics(node, label, outputs)
