"""
Plumbing shared by the nodes: QoS profiles, the diagnostics reporter, the Jazzy ``main()``
skeleton and the lifecycle autostart.
"""

from __future__ import annotations

import time
from typing import Callable

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from .convert import diag_status, ns_to_time

#: State, reference and command topics: reliable, keep the last few, volatile.
QOS_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Goals and viewers' latched topics: a late subscriber still gets the last one.
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR

#: The diagnostic level names used in logs.
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}


class Diagnostics:
    """
    One node's health, published on ``/diagnostics``: a level, a message and key/values.

    A change of level or message is published at once; otherwise every ``period`` seconds
    (wall clock), from :meth:`tick`.

    :param node: The node publishing.
    :param name: Status name (e.g. ``"spacemanip_ros: controller"``).
    :param period: Seconds between repeated publications.
    """

    def __init__(self, node: Node, name: str, period: float = 1.0) -> None:
        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", QOS_STREAM)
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
        """Publish the current status."""
        msg = DiagnosticArray()
        msg.header.stamp = ns_to_time(self.stamp_ns)
        msg.status = [diag_status(self.name, self._node.get_fully_qualified_name(), self.level,
                                  self.message, self.values)]
        self._pub.publish(msg)
        self._last_pub = time.monotonic()


def run_node(make_node: Callable[[], Node], args: list[str] | None = None) -> None:
    """
    Jazzy ``main()`` body: init, build the node, spin until shutdown or ``node.done``.

    A node with a ``done`` attribute (an :class:`rclpy.task.Future`) ends the process when it
    completes (e.g. the simulator at the end of its duration).
    """
    rclpy.init(args=args)
    node = None
    executor = SingleThreadedExecutor()
    try:
        node = make_node()
        executor.add_node(node)
        done: Future | None = getattr(node, "done", None)
        if done is not None:
            executor.spin_until_future_complete(done)
        else:
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
