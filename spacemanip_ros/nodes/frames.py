"""
Frames of a robot on the ROS graph (REP 103/105): the ``world_frame`` and ``frame_prefix``
parameters, and the TF tree of the URDF chain as the simulator publishes it — what
robot_state_publisher would publish, which cannot place a floating base from /joint_states.

``world_frame -> <prefix>base_link`` is the base link's pose, then one transform per URDF joint
(parent link -> child link); fixed joints go on ``/tf_static`` once, the others on ``/tf`` with
every state, stamped with the state's time.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

import spacemanip_ros as sm
from spacemanip_ros.core.robot import RobotModel

from .convert import pose_stamped
from .params import Param

#: tf2's broadcaster profiles (tf2_ros::DynamicBroadcasterQoS / StaticBroadcasterQoS).
QOS_TF = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
QOS_TF_STATIC = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


def namespace_prefix(namespace: str) -> str:
    """Return the frame prefix of a node namespace: ``/robot1`` -> ``robot1/``, ``/`` -> ``''``."""
    ns = namespace.strip("/")
    return f"{ns}/" if ns else ""


def frame_params(node: Node) -> list[Param]:
    """Return the ``world_frame`` and ``frame_prefix`` parameters (prefix default: namespace)."""
    return [
        Param("world_frame", "world", "Inertial frame: frame_id of poses, odometry, goals, "
              "references and the TF root (not prefixed)", read_only=True),
        Param("frame_prefix", namespace_prefix(node.get_namespace()), "Prefix of this robot's "
              "frames (base_link, links, ee_output, ee_desired); default: the node namespace "
              "('robot1/' under /robot1, empty without one)", read_only=True),
    ]


class TfTree:
    """
    The URDF chain as TF edges.

    :param robot: The model (its links are the tree's nodes).
    :param urdf_xml: The URDF text the model was loaded from (for the joint tree).
    :param prefix: Prepended to every link name.
    """

    def __init__(self, robot: RobotModel, urdf_xml: str, prefix: str) -> None:
        self.robot, self.prefix = robot, prefix
        self.edges: list[tuple[str, str]] = []  # moving joints: (parent, child)
        self.fixed: list[tuple[str, str]] = []
        has_parent = set()
        for joint in ET.fromstring(urdf_xml).findall("joint"):
            parent = joint.find("parent").get("link")
            child = joint.find("child").get("link")
            if parent in robot.links and child in robot.links:
                has_parent.add(child)
                (self.fixed if joint.get("type") == "fixed" else self.edges).append(
                    (parent, child))
        roots = [n for n in robot.links if n not in has_parent]
        self.base = roots[0]

    def _relative(self, poses: dict, edges: list[tuple[str, str]], stamp_ns: int
                  ) -> list[TransformStamped]:
        p = self.prefix
        return [pose_transform(pose_stamped(np.linalg.solve(poses[a], poses[b]), stamp_ns, p + a),
                               p + b) for a, b in edges]

    def dynamic(self, phi: np.ndarray, world: str, stamp_ns: int) -> list[TransformStamped]:
        """Return ``world -> base`` and every moving joint's transform at ``phi``."""
        poses = sm.link_poses(self.robot, phi)
        base = pose_stamped(poses[self.base], stamp_ns, world)
        return [pose_transform(base, self.prefix + self.base),
                *self._relative(poses, self.edges, stamp_ns)]

    def static(self, stamp_ns: int) -> list[TransformStamped]:
        """Return every fixed joint's transform (constant)."""
        return self._relative(sm.link_poses(self.robot, np.zeros(self.robot.n_dof)), self.fixed,
                              stamp_ns)


def pose_transform(pose: PoseStamped, child: str) -> TransformStamped:
    """Return the transform ``pose.header.frame_id -> child`` placing ``child`` at ``pose``."""
    t = TransformStamped()
    t.header = pose.header
    t.child_frame_id = child
    p = pose.pose.position
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = p.x, p.y, p.z
    t.transform.rotation = pose.pose.orientation
    return t


def tf_message_type() -> type | None:
    """Return ``tf2_msgs/msg/TFMessage``, or None where tf2_msgs is not importable."""
    try:
        from tf2_msgs.msg import TFMessage  # noqa: PLC0415 - optional (scripts/build_interfaces.sh)
    except ImportError:
        return None
    return TFMessage
