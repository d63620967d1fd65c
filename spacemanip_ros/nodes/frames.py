"""
Frames of a robot on the ROS graph (REP 103/105).

The ``world_frame`` and ``frame_prefix`` parameters, and the TF tree of the URDF chain as the
simulator publishes it — what robot_state_publisher would publish, which cannot place a floating
base from /joint_states.

``world_frame -> <prefix>base_link`` is the base link's pose, then one transform per URDF joint
(parent link -> child link); fixed joints go on ``/tf_static`` once, the others on ``/tf`` with
every state, stamped with the state's time. The transforms are reused between states (only
their values change): building messages is most of what TF costs.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import PoseStamped, TransformStamped

from spacemanip_ros.core.kinematics import link_poses
from spacemanip_ros.core.lie import inv_se3, quat_from_rot
from spacemanip_ros.core.robot import RobotModel

from .convert import ns_to_time


def namespace_prefix(namespace: str) -> str:
    """Return the frame prefix of a node namespace: ``/robot1`` -> ``robot1/``, ``/`` -> ``''``."""
    ns = namespace.strip("/")
    return f"{ns}/" if ns else ""


def _quat_mul(a: tuple, b: tuple) -> tuple:
    """Hamilton product of quaternions (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


class TfTree:
    """
    The URDF chain as TF edges, computed as robot_state_publisher does, from the model.

    Each joint's transform is its origin (the child link's pose in the parent's at the zero
    configuration, from :func:`~spacemanip_ros.core.kinematics.link_poses`) followed by the
    motion about (along) its axis by the joint value (the axis from the model's joint twist,
    eq. 130's ``xi``); no second reading of the URDF.

    :param robot: The model (its links are the tree's nodes, with their URDF parents).
    :param prefix: Prepended to every link name.
    :param world: The TF root (``world_frame``), parent of ``<prefix><base link>``.
    """

    def __init__(self, robot: RobotModel, prefix: str, world: str) -> None:
        coordinate = {n: 6 + i for i, n in enumerate(robot.arm_joint_names)}
        g0 = link_poses(robot, np.zeros(robot.n_dof))
        self.moving: list[tuple] = []  # (transform, joint index, prismatic, axis, p, quat)
        self.fixed: list[TransformStamped] = []
        for name, info in robot.links.items():
            if info.parent is None or info.parent not in robot.links:
                continue
            g_pc = inv_se3(g0[info.parent]) @ g0[name]
            p, quat = g_pc[:3, 3], tuple(float(v) for v in quat_from_rot(g_pc[:3, :3]))
            t = TransformStamped()
            t.header.frame_id, t.child_frame_id = prefix + info.parent, prefix + name
            i = coordinate.get(info.joint)
            if i is None:
                _set(t, p, quat)
                self.fixed.append(t)
                continue
            w, v = robot.xi[i, 3:], robot.xi[i, :3]
            prismatic = not np.linalg.norm(w) > 1e-12
            # Revolute: the axis in the child frame (URDF's joint frame); prismatic: the
            # direction of travel in the parent frame.
            axis = (g0[info.parent][:3, :3].T @ v if prismatic else g0[name][:3, :3].T @ w)
            self.moving.append((t, i - 6, prismatic, axis / np.linalg.norm(axis), p, quat))
        self.base = next(n for n, info in robot.links.items()
                         if info.parent is None or info.parent not in robot.links)
        self.g_body_base = robot.links[self.base].g_body_link
        self.base_tf = TransformStamped()
        self.base_tf.header.frame_id = world
        self.base_tf.child_frame_id = prefix + self.base

    def dynamic(self, g_s0: np.ndarray, q: np.ndarray, stamp_ns: int) -> list[TransformStamped]:
        """
        Return ``world -> base`` and every moving joint's transform.

        :param g_s0: Pose of the base body (its centre of mass), as on ``base/odom``.
        :param q: Arm joint values (model order).
        """
        stamp = ns_to_time(stamp_ns)
        g = g_s0 @ self.g_body_base
        _set(self.base_tf, g[:3, 3], tuple(float(v) for v in quat_from_rot(g[:3, :3])))
        self.base_tf.header.stamp = stamp
        out = [self.base_tf]
        for t, j, prismatic, axis, p, quat in self.moving:
            v = float(q[j])
            if prismatic:
                _set(t, p + v * axis, quat)
            else:
                s = math.sin(0.5 * v)
                _set(t, p, _quat_mul(quat, (axis[0] * s, axis[1] * s, axis[2] * s,
                                            math.cos(0.5 * v))))
            t.header.stamp = stamp
            out.append(t)
        return out

    def static(self, stamp_ns: int) -> list[TransformStamped]:
        """Return every fixed joint's transform (constant)."""
        for t in self.fixed:
            t.header.stamp = ns_to_time(stamp_ns)
        return list(self.fixed)


def _set(t: TransformStamped, p: np.ndarray, quat: tuple) -> None:
    tr, rot = t.transform.translation, t.transform.rotation
    tr.x, tr.y, tr.z = float(p[0]), float(p[1]), float(p[2])
    rot.x, rot.y, rot.z, rot.w = quat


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
