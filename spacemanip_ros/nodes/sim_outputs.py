"""
The simulator's outputs: its publishers and the messages of a state (no run logic here).

``/clock``, ``joint_states``, ``base/odom`` and ``/tf`` with every state, stamped with its time;
``/tf_static`` and the latched ``robot_description`` once (not gated on a recorder: a late
subscriber gets them); ``robot/markers`` every ``marker_period`` simulated seconds: a CUBE per
URDF link with a visual box and ARROW triads of the actual (``ns: actual``) and desired
(``ns: desired``) output frames, all in the world frame (viewers need no TF).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from visualization_msgs.msg import Marker, MarkerArray

import spacemanip_ros as sm
from spacemanip_ros.core.robot import RobotModel

from .convert import joint_state_msg, ns_to_time, odom_msg, pose_to_msg, s_to_ns
from .frames import TfTree, tf_message_type
from .outputs import Outputs
from .qos import QOS_LATCHED, QOS_STREAM, QOS_TF, QOS_TF_STATIC
from .sim_run import Output

TRIAD_LENGTH = 0.3
TRIAD_COLOURS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def box_links(robot: RobotModel) -> list[str]:
    """Return the links of ``robot`` with a visual box (one CUBE each)."""
    return [n for n, li in robot.links.items() if li.box_size is not None]


def robot_markers(robot: RobotModel, boxes: list[str], phi: np.ndarray,
                  g_desired: np.ndarray | None, world: str, stamp_ns: int) -> MarkerArray:
    """
    Return the markers of the state ``phi`` stamped ``stamp_ns`` in frame ``world``.

    :param boxes: The links drawn (:func:`box_links`).
    :param g_desired: The desired output pose (None: no desired triad).
    """
    stamp = ns_to_time(stamp_ns)
    poses = sm.link_poses(robot, phi)
    out = MarkerArray()
    for i, name in enumerate(boxes):
        info = robot.links[name]
        m = Marker(ns="links", id=i, type=Marker.CUBE, action=Marker.ADD)
        m.header.frame_id, m.header.stamp = world, stamp
        pose_to_msg(poses[name] @ info.g_link_visual, m.pose)
        m.scale.x, m.scale.y, m.scale.z = (float(s) for s in info.box_size)
        m.color.r, m.color.g, m.color.b, m.color.a = 0.7, 0.7, 0.75, 0.8
        out.markers.append(m)
    frames = [("actual", poses[robot.output_frame])]
    if g_desired is not None:
        frames.append(("desired", g_desired))
    for ns, g in frames:
        for axis, colour in enumerate(TRIAD_COLOURS):
            m = Marker(ns=ns, id=axis, type=Marker.ARROW, action=Marker.ADD)
            m.header.frame_id, m.header.stamp = world, stamp
            m.pose.orientation.w = 1.0
            tip = g[:3, 3] + TRIAD_LENGTH * g[:3, axis]
            m.points = [Point(x=float(g[0, 3]), y=float(g[1, 3]), z=float(g[2, 3])),
                        Point(x=float(tip[0]), y=float(tip[1]), z=float(tip[2]))]
            m.scale.x, m.scale.y, m.scale.z = 0.02, 0.04, 0.06
            m.color.r, m.color.g, m.color.b = colour
            m.color.a = 1.0 if ns == "actual" else 0.5
            out.markers.append(m)
    return out


class SimulatorOutputs:
    """
    The simulator's publishers (module docstring), created on ``node`` at configure.

    :param node: The simulator node.
    :param outputs: Its counted outputs, gated on the recorder (the state's topics).
    :param robot: The plant's model.
    :param urdf: The URDF in use (``robot_description``).
    :param values: The node's parameter values (frames, ``publish_clock``, ``publish_tf``).
    """

    def __init__(self, node: Node, outputs: Outputs, robot: RobotModel, urdf: str,
                 values: dict) -> None:
        self._node, self._out, self.robot = node, outputs, robot
        self.world, self.prefix = values["world_frame"], values["frame_prefix"]
        self.names = list(robot.arm_joint_names)
        self.boxes = box_links(robot)
        self.next_marker_ns = 0
        self.pub_clock = (outputs.publisher(Clock, "/clock", QOS_STREAM)
                          if values["publish_clock"] else None)
        self.pub_js = outputs.publisher(JointState, "joint_states", QOS_STREAM)
        self.pub_odom = outputs.publisher(Odometry, "base/odom", QOS_STREAM)
        self.pub_markers = outputs.publisher(MarkerArray, "robot/markers", QOS_STREAM)
        self.pub_description = node.create_publisher(String, "robot_description", QOS_LATCHED)
        self.pub_description.publish(String(data=urdf))
        self.pub_tf = self.pub_tf_static = None
        self.base_frame = self.prefix + robot.body_groups[0][0]
        self.tf_type = tf_message_type() if values["publish_tf"] else None
        if self.tf_type is None:
            if values["publish_tf"]:
                node.get_logger().warn("tf2_msgs not importable: no /tf (run scripts/"
                                       "build_interfaces.sh, or install ros-jazzy-tf2-msgs)")
            return
        try:
            self.tf_tree = TfTree(robot, self.prefix, self.world)
        except ValueError as exc:
            node.get_logger().warn(f"no /tf: {exc}")
            return
        self.pub_tf = node.create_publisher(self.tf_type, "/tf", QOS_TF)
        self.pub_tf_static = node.create_publisher(self.tf_type, "/tf_static", QOS_TF_STATIC)
        self.pub_tf_static.publish(self.tf_type(transforms=self.tf_tree.static(0)))

    def state(self, stamp_ns: int, phi: np.ndarray, dphi: np.ndarray,
              tau: np.ndarray) -> str | None:
        """Publish the state ``phi, dphi`` (``tau``: applied); return why it cannot be, or None."""
        try:
            g_s0 = sm.base_pose(self.robot, phi[:6])
            V_b = sm.base_body_twist(self.robot, phi[:6], dphi[:6])
        except sm.SingularBaseError as exc:
            return f"base coordinates singular: {exc}"
        if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(dphi))
                and np.all(np.isfinite(g_s0)) and np.all(np.isfinite(V_b))):
            return "non-finite plant state"
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=ns_to_time(stamp_ns)))
        self.pub_js.publish(joint_state_msg(self.names, phi[6:], dphi[6:], tau, stamp_ns))
        self.pub_odom.publish(odom_msg(g_s0, V_b, stamp_ns, self.world, self.base_frame))
        if self.pub_tf is not None:
            self.pub_tf.publish(self.tf_type(transforms=self.tf_tree.dynamic(g_s0, phi[6:],
                                                                             stamp_ns)))
        return None

    def markers(self, stamp_ns: int, phi: np.ndarray, g_desired: np.ndarray | None,
                period: float) -> None:
        """Publish the markers of ``phi`` when ``period`` (s, 0: never) has passed."""
        if period > 0.0 and stamp_ns >= self.next_marker_ns:
            self.next_marker_ns = stamp_ns + s_to_ns(period)
            self.pub_markers.publish(robot_markers(self.robot, self.boxes, phi, g_desired,
                                                   self.world, stamp_ns))

    def step_outputs(self) -> list[Output]:
        """
        Return the state's topics as the graph shows them (for the start's wait).

        Every output of a step a subscriber already asked for (a TF viewer, a test's probe)
        counts: volatile topics, so what is published before the match is lost to it.
        """
        return [Output(pub.topic_name, pub.get_subscription_count(), tuple(
            f"{i.node_namespace.rstrip('/')}/{i.node_name}"
            for i in self._node.get_subscriptions_info_by_topic(pub.topic_name)))
            for pub in (self.pub_js, self.pub_odom, self.pub_tf) if pub is not None]

    def destroy(self) -> None:
        """Destroy every publisher (the counted ones keep their counts)."""
        self._out.remove(*(p for p in (self.pub_clock, self.pub_js, self.pub_odom,
                                       self.pub_markers) if p is not None))
        for pub in (self.pub_description, self.pub_tf, self.pub_tf_static):
            if pub is not None:
                self._node.destroy_publisher(pub)
