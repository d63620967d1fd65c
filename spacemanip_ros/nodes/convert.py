"""
Message conversions of the topic contract: numpy <-> ROS messages.

The contract is docs/nodes.md, "Node set and topic contract".

Every incoming field is checked. A bad message raises :class:`InputError` whose text names the
topic, the field and (for joint states) the joint, so a node can log it and publish a
diagnostic.

Poses are 4x4 matrices here and position + quaternion (x, y, z, w) on the wire; twists are
``[v; w]`` (linear first). Stamps are integer nanoseconds of simulation time.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseStamped, Transform, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from spacemanip_ros.core.lie import quat_from_rot, rot_from_quat
from spacemanip_ros.core.trajectory import Reference

#: World (inertial) frame and base centre-of-mass frame names.
WORLD_FRAME = "world"
BASE_FRAME = "base_link"
#: Tolerance on | |q| - 1 | of an incoming quaternion: within it the quaternion is normalised
#: (a 4-digit quaternion has norm 1 +- 1e-4), beyond it the message is rejected.
QUAT_TOL = 1e-3
#: Label prefix of the command's layout dimension; the suffix carries the stamp (ns) of the
#: state the command was computed from, so a lockstep simulator can pair them. Consumers of the
#: ros2_control convention ignore the layout.
COMMAND_LABEL = "effort"
_STAMP_KEY = " stamp_ns="


class InputError(ValueError):
    """An incoming message is unusable; the text names topic, field and joint."""


def ns_to_time(ns: int) -> Time:
    """Return a ``builtin_interfaces/Time`` of ``ns`` nanoseconds."""
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def time_to_ns(t: Time) -> int:
    """Return the nanoseconds of a ``builtin_interfaces/Time``."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def ns_to_s(ns: int) -> float:
    """Return seconds of integer nanoseconds."""
    return ns / 1e9


def s_to_ns(t: float) -> int:
    """Return integer nanoseconds of seconds (rounded to the nearest)."""
    return int(round(t * 1e9))


def _finite(values: Sequence[float], topic: str, what: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise InputError(f"{topic}: field {what}[{bad[0]}] = {arr[bad[0]]} is not finite")
    return arr


def pose_to_msg(g: np.ndarray, out: Pose | None = None) -> Pose:
    """Return a ``geometry_msgs/Pose`` of the 4x4 pose ``g``."""
    msg = out if out is not None else Pose()
    msg.position.x, msg.position.y, msg.position.z = (float(v) for v in g[:3, 3])
    qx, qy, qz, qw = quat_from_rot(g[:3, :3])
    msg.orientation.x, msg.orientation.y = float(qx), float(qy)
    msg.orientation.z, msg.orientation.w = float(qz), float(qw)
    return msg


def _pose_from(p: Sequence[float], q: Sequence[float], topic: str, what: str) -> np.ndarray:
    pos = _finite(p, topic, what + ".position")
    quat = _finite(q, topic, what + ".orientation")
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > QUAT_TOL:
        raise InputError(f"{topic}: field {what}.orientation is not a unit quaternion "
                         f"(norm {norm:.9g}, tolerance {QUAT_TOL})")
    g = np.eye(4)
    g[:3, :3] = rot_from_quat(quat / norm)
    g[:3, 3] = pos
    return g


def pose_from_msg(msg: Pose, topic: str, what: str = "pose") -> np.ndarray:
    """Return the 4x4 pose of a ``geometry_msgs/Pose``, checked (else ``InputError``)."""
    o = msg.orientation
    return _pose_from((msg.position.x, msg.position.y, msg.position.z), (o.x, o.y, o.z, o.w),
                      topic, what)


def transform_from_msg(msg: Transform, topic: str, what: str) -> np.ndarray:
    """Return the 4x4 pose of a ``geometry_msgs/Transform``, checked (else ``InputError``)."""
    r, t = msg.rotation, msg.translation
    return _pose_from((t.x, t.y, t.z), (r.x, r.y, r.z, r.w), topic, what)


def twist_to_msg(V: np.ndarray, out: Twist | None = None) -> Twist:
    """Return a ``geometry_msgs/Twist`` of ``V = [v; w]``."""
    msg = out if out is not None else Twist()
    msg.linear.x, msg.linear.y, msg.linear.z = (float(v) for v in V[:3])
    msg.angular.x, msg.angular.y, msg.angular.z = (float(v) for v in V[3:6])
    return msg


def twist_from_msg(msg: Twist, topic: str, what: str) -> np.ndarray:
    """Return ``[v; w]`` of a ``geometry_msgs/Twist``, checked (else ``InputError``)."""
    lin, ang = msg.linear, msg.angular
    return _finite((lin.x, lin.y, lin.z, ang.x, ang.y, ang.z), topic, what)


def pose_stamped(g: np.ndarray, stamp_ns: int, frame: str = WORLD_FRAME) -> PoseStamped:
    """Return a ``PoseStamped`` of ``g`` in ``frame``."""
    msg = PoseStamped()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame
    pose_to_msg(g, msg.pose)
    return msg


def joint_state_msg(names: Sequence[str], q: np.ndarray, dq: np.ndarray, tau: np.ndarray,
                    stamp_ns: int) -> JointState:
    """Return a ``JointState`` (position, velocity, applied effort) stamped ``stamp_ns``."""
    msg = JointState()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.name = list(names)
    msg.position = [float(v) for v in q]
    msg.velocity = [float(v) for v in dq]
    msg.effort = [float(v) for v in tau]
    return msg


def parse_joint_state(msg: JointState, index: dict[str, int], topic: str
                      ) -> tuple[np.ndarray, np.ndarray]:
    """
    Return arm positions and velocities in model order, matched by joint NAME.

    Joints not in ``index`` (a gripper, another robot's joints: joint_state_broadcaster
    publishes every joint) are ignored; only the arm joints' values are checked.

    :param index: Joint name -> model index of every arm joint.
    :returns: ``(q, dq)``, each shape (len(index),).
    :raises InputError: Duplicate or missing arm joints, wrong array lengths, NaN/Inf.
    """
    names = list(msg.name)
    for field_name in ("position", "velocity"):
        n = len(getattr(msg, field_name))
        if n != len(names):
            raise InputError(f"{topic}: field {field_name} has {n} entries for {len(names)} "
                             "names")
    q = np.full(len(index), np.nan)
    dq = np.full(len(index), np.nan)
    for i, name in enumerate(names):
        j = index.get(name)
        if j is None:
            continue
        if not np.isnan(q[j]):
            raise InputError(f"{topic}: field name[{i}]: joint '{name}' given twice")
        q[j], dq[j] = msg.position[i], msg.velocity[i]
        for field_name, v in (("position", q[j]), ("velocity", dq[j])):
            if not np.isfinite(v):
                raise InputError(f"{topic}: field {field_name}[{i}] of joint '{name}' = {v} "
                                 "is not finite")
    missing = [n for n, j in index.items() if np.isnan(q[j])]
    if missing:
        raise InputError(f"{topic}: field name: missing joint(s) " + ", ".join(missing))
    return q, dq


def odom_msg(g_s0: np.ndarray, V_b: np.ndarray, stamp_ns: int, frame: str = WORLD_FRAME,
             child: str = BASE_FRAME) -> Odometry:
    """Return ``Odometry``: base CoM pose in ``frame``, body twist in ``child`` (REP 105)."""
    msg = Odometry()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame
    msg.child_frame_id = child
    pose_to_msg(g_s0, msg.pose.pose)
    twist_to_msg(V_b, msg.twist.twist)
    return msg


def parse_odom(msg: Odometry, topic: str, world: str = WORLD_FRAME, base: str | None = None,
               prefix: str = "") -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(g_s0 (4, 4), V_b (6,))`` of an ``Odometry`` (else ``InputError``).

    The pose is checked to be in frame ``world`` and, when ``base`` is given, the twist in the
    base frame ``base`` (bare or with the robot's ``prefix``), as :func:`parse_reference` checks
    its frames.
    """
    check_frame(topic, "header.frame_id", msg.header.frame_id, world)
    if base is not None:
        check_frame(topic, "child_frame_id", msg.child_frame_id, base, prefix)
    return (pose_from_msg(msg.pose.pose, topic, "pose.pose"),
            twist_from_msg(msg.twist.twist, topic, "twist.twist"))


def reference_msg(ref: Reference, frame: str, stamp_ns: int, world: str = WORLD_FRAME
                  ) -> MultiDOFJointTrajectory:
    """Return the one-point ``MultiDOFJointTrajectory`` of a reference (pose, twist, accel)."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = world
    msg.joint_names = [frame]
    pt = MultiDOFJointTrajectoryPoint()
    tr = Transform()
    pose = pose_to_msg(ref.pose)
    tr.translation.x, tr.translation.y, tr.translation.z = (
        pose.position.x, pose.position.y, pose.position.z)
    tr.rotation = pose.orientation
    pt.transforms = [tr]
    pt.velocities = [twist_to_msg(ref.twist)]
    pt.accelerations = [twist_to_msg(ref.accel)]
    msg.points = [pt]
    return msg


def check_frame(topic: str, field: str, given: str, expected: str, prefix: str = "") -> None:
    """
    Check that a message's frame names ``expected``; else raise ``InputError``.

    The name may be bare or carry the robot's ``prefix``; an empty ``header.frame_id`` counts as
    the expected frame.
    """
    if field == "header.frame_id" and not given:
        return
    if given not in (expected, prefix + expected):
        raise InputError(f"{topic}: field {field} is '{given}', expected '{prefix + expected}'"
                         + (f" or '{expected}'" if prefix else "")
                         + " (no transform between frames is done)")


def parse_reference(msg: MultiDOFJointTrajectory, topic: str, world: str = WORLD_FRAME,
                    output: str | None = None, prefix: str = "") -> Reference:
    """
    Return the :class:`Reference` of the first point of a reference message.

    The point is checked to be in frame ``world`` and for the joint (frame) ``output`` when
    given; else ``InputError`` is raised.
    """
    check_frame(topic, "header.frame_id", msg.header.frame_id, world)
    if output is not None:
        if len(msg.joint_names) != 1:
            raise InputError(f"{topic}: field joint_names has {len(msg.joint_names)} entries, "
                             f"expected one: '{output}'")
        check_frame(topic, "joint_names[0]", msg.joint_names[0], output, prefix)
    if len(msg.points) < 1:
        raise InputError(f"{topic}: field points is empty")
    pt = msg.points[0]
    for name in ("transforms", "velocities", "accelerations"):
        if len(getattr(pt, name)) < 1:
            raise InputError(f"{topic}: field points[0].{name} is empty")
    return Reference(transform_from_msg(pt.transforms[0], topic, "points[0].transforms[0]"),
                     twist_from_msg(pt.velocities[0], topic, "points[0].velocities[0]"),
                     twist_from_msg(pt.accelerations[0], topic, "points[0].accelerations[0]"))


def command_msg(tau: np.ndarray, stamp_ns: int | None) -> Float64MultiArray:
    """Return the effort command; the layout label carries the source state's stamp."""
    label = COMMAND_LABEL if stamp_ns is None else f"{COMMAND_LABEL}{_STAMP_KEY}{stamp_ns}"
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(tau), stride=len(tau))]
    msg.data = [float(v) for v in tau]
    return msg


def parse_command(msg: Float64MultiArray, n: int, topic: str) -> tuple[np.ndarray, int | None]:
    """
    Return ``(tau (n,), stamp_ns or None)`` of an effort command.

    :raises InputError: Wrong length or NaN/Inf.
    """
    if len(msg.data) != n:
        raise InputError(f"{topic}: field data has {len(msg.data)} entries, expected {n}")
    tau = _finite(msg.data, topic, "data")
    stamp = None
    if msg.layout.dim:
        label = msg.layout.dim[0].label
        if _STAMP_KEY in label:
            try:
                stamp = int(label.split(_STAMP_KEY, 1)[1])
            except ValueError:
                stamp = None
    return tau, stamp


def labelled_array(labels: Sequence[str], values: Sequence[float]) -> Float64MultiArray:
    """Return a ``Float64MultiArray`` with one ``layout.dim`` (label, size 1) per entry."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=lab, size=1, stride=1) for lab in labels]
    msg.data = [float(v) for v in values]
    return msg


def diag_status(name: str, hardware_id: str, level: bytes, message: str,
                values: dict[str, object]) -> DiagnosticStatus:
    """Return a ``DiagnosticStatus`` with key/value pairs."""
    st = DiagnosticStatus()
    st.name, st.hardware_id, st.level, st.message = name, hardware_id, level, message
    st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return st
