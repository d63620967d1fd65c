"""
What the ROS graph says about a node's inputs: who else writes them.

Two plants on one ROS domain (a second simulator, another stack's robot, a test's nodes) publish
the same ``joint_states``; the controller sees its stamps jump back and forth and resets on each
jump. The graph names the writers, so the log can say why.
"""

from __future__ import annotations

from rclpy.node import Node


def other_writers(node: Node, topic: str) -> str:
    """
    Return a note naming the publishers of ``topic`` when there are several, else ``""``.

    ``topic`` as the node subscribed it (relative names resolve in the node's namespace).
    """
    name = node.resolve_topic_name(topic)
    infos = node.get_publishers_info_by_topic(name)
    if len(infos) < 2:
        return ""
    writers = sorted(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos)
    return (f"{len(infos)} publishers on {name} ({', '.join(writers)}): two plants on one ROS "
            "domain mix their states")
