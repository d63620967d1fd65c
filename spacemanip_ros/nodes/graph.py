"""
What the ROS graph says about a node's inputs: who else writes them.

Two plants on one ROS domain (a second simulator, another stack's robot, a test's nodes) publish
the same ``joint_states``; the controller sees its stamps jump back and forth and resets on each
jump. The graph names the writers, so the log can say why.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the module imports no rclpy: its naming rule is tested in process
    from rclpy.node import Node


#: The node name rmw gives an endpoint whose participant's node list is not discovered yet.
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
#: How the note names such a writer.
UNNAMED_WRITER = "a node not named in the graph yet"


def writer_name(node_namespace: str, node_name: str) -> str:
    """Return a publisher's node as a person reads it (``/ns/name``, or :data:`UNNAMED_WRITER`)."""
    if node_name == UNKNOWN_NODE:
        return UNNAMED_WRITER
    return f"{node_namespace.rstrip('/')}/{node_name}"


def other_writers(node: Node, topic: str) -> str:
    """
    Return a note naming the publishers of ``topic`` when there are several, else ``""``.

    ``topic`` as the node subscribed it (relative names resolve in the node's namespace).
    Discovery can show a publisher before its node's name (rmw then says
    ``_NODE_NAME_UNKNOWN_``): such a writer is counted and called :data:`UNNAMED_WRITER`.
    """
    name = node.resolve_topic_name(topic)
    infos = node.get_publishers_info_by_topic(name)
    if len(infos) < 2:
        return ""
    writers = sorted(writer_name(i.node_namespace, i.node_name) for i in infos)
    return (f"{len(infos)} publishers on {name} ({', '.join(writers)}): two plants on one ROS "
            "domain mix their states")
