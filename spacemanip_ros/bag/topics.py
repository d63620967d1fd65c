"""The default topics to record, name -> type: the topic contract (docs/nodes.md)."""

from __future__ import annotations

#: Every topic of the contract table, ``/clock``, TF and the URDF included, with its message type.
CONTRACT_TOPICS: dict[str, str] = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/base/odom": "nav_msgs/msg/Odometry",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/ee/reference": "trajectory_msgs/msg/MultiDOFJointTrajectory",
    "/ee/desired_pose": "geometry_msgs/msg/PoseStamped",
    "/ee/goal": "geometry_msgs/msg/PoseStamped",
    "/ee/pose": "geometry_msgs/msg/PoseStamped",
    "/effort_controller/commands": "std_msgs/msg/Float64MultiArray",
    "/controller/telemetry": "std_msgs/msg/Float64MultiArray",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
    "/robot/markers": "visualization_msgs/msg/MarkerArray",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/robot_description": "std_msgs/msg/String",
}
#: The contract topics published latched (transient local): recorded with a transient-local
#: reader, which also gets the sample published before the recorder subscribed.
LATCHED_TOPICS = frozenset({"/tf_static", "/robot_description"})


def parse_topic_arg(arg: str) -> tuple[str, str | None]:
    """
    Parse a ``--topics`` entry: ``/name`` or ``/name:pkg/msg/Type``.

    :param arg: Command-line entry.
    :returns: (topic, type or None); a contract topic without a type gets its contract type,
        any other topic None (its type is discovered from the graph).
    """
    topic, _, type_name = arg.partition(":")
    if not topic.startswith("/"):
        topic = "/" + topic
    return topic, (type_name or CONTRACT_TOPICS.get(topic))
