"""
Trajectory node: publishes the desired output state for every new stamp of its time source.

Outputs are ``ee/reference`` (one-point ``MultiDOFJointTrajectory``: pose, body twist, body
acceleration; stamp = the time it is for), ``ee/desired_pose`` and the TF
``world_frame -> <prefix>ee_desired``. The stamps are those of its robot's ``joint_states``
(``time_source: joint_states``, default: two robots in one domain each follow their own
simulator) or of ``/clock`` (``time_source: clock``). ``ee/goal`` must be in ``world_frame``.
Robot topics are relative (``__ns`` moves them).

The trajectory is the scenario's (from the output pose at the initial state), or a hold of that
pose. A ``/ee/goal`` pose starts a smooth feasible SE(3) move from the current reference
(:func:`spacemanip_ros.plan_pose_move`). A clock that jumps back (simulator reset) before the
start of the current move restores the scenario's trajectory.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

import spacemanip_ros as sm
from spacemanip_ros.core.input_assembly import keep_newest
from spacemanip_ros.core.kinematics import arm_reach
from spacemanip_ros.core.trajectory import Hold, Reference, Trajectory, plan_pose_move

from .convert import (
    InputError,
    check_frame,
    ns_to_s,
    parse_joint_state,
    parse_odom,
    pose_from_msg,
    pose_stamped,
    reference_msg,
    time_to_ns,
)
from .frames import pose_transform, tf_message_type
from .outputs import ERROR, OK, WARN, plumbing
from .param_tables import TRAJECTORY_PARAMS
from .process import run_node
from .qos import QOS_NEWEST, QOS_STREAM, QOS_TF
from .setup_model import initial_state, load_model, load_scenario_param

#: The desired output frame's TF name (after the robot's frame prefix).
DESIRED_FRAME = "ee_desired"

#: Initial-state parameters: any of them set pins the start pose (as a scenario does).
STATE_PARAMS = ("arm_deg", "arm", "arm_rate_deg", "arm_rate", "base", "base_rate")
#: The parameter table (``param_tables.py``; ``--help`` prints it).
PARAMS = TRAJECTORY_PARAMS


class TrajectoryNode(Node):
    """Samples the current trajectory at each ``/clock`` time."""

    def __init__(self) -> None:
        super().__init__("trajectory")
        self.params, self.out, self.diag = plumbing(self, PARAMS, "spacemanip_ros: trajectory")
        self.world, self.prefix = self.params["world_frame"], self.params["frame_prefix"]
        scen = load_scenario_param(self.params.values)
        robot = load_model(self.params.values, scen, "controller_masses", "controller")
        phi0, _ = initial_state(self.params.values, robot, scen)
        self.frame = robot.output_frame
        self.index = {n: i for i, n in enumerate(robot.arm_joint_names)}
        #: No goal farther than this from the current reference can be reached (twice the
        #: arm's reach from its first joint): refused at once.
        self.span = 2.0 * arm_reach(robot)
        self.robot = robot
        pinned = scen is not None or any(self.params[k] for k in STATE_PARAMS)
        g_start = sm.forward_kinematics(robot, phi0)
        #: None until the plant's first state gives the start pose (no scenario, no state
        #: parameters: hold the pose the plant is in, not an assumed one).
        self.base_traj: Trajectory | None = (
            (scen.make_trajectory(g_start) if scen else Hold(g_start)) if pinned else None)
        self.traj, self.origin_ns, self.now_ns = self.base_traj, 0, 0
        self._seen_q: dict[int, np.ndarray] = {}
        self._seen_theta: dict[int, np.ndarray] = {}
        self.pub_ref = self.out.publisher(MultiDOFJointTrajectory, "ee/reference", QOS_STREAM)
        self.pub_desired = self.out.publisher(PoseStamped, "ee/desired_pose", QOS_STREAM)
        tf_type = tf_message_type() if self.params["publish_tf"] else None
        self.tf_type = tf_type
        self.pub_tf = self.create_publisher(tf_type, "/tf", QOS_TF) if tf_type else None
        # The newest time only (QOS_NEWEST): a reliable reader holds every later state behind
        # a lost one until the writer repairs it, seconds after a partition heals, while the
        # controller goes on with a stale reference; in lockstep the simulator re-sends a state
        # whose answer it did not get.
        clock = self.params["time_source"] == "clock"
        if clock:
            src = self.create_subscription(Clock, "/clock", lambda m: self._on_time(m.clock),
                                           QOS_NEWEST)
        if not clock or self.base_traj is None:
            js = self.create_subscription(JointState, "joint_states", self._on_joint_state,
                                          QOS_NEWEST)
            src = src if clock else js
        self._odom_sub = (None if self.base_traj is not None else self.create_subscription(
            Odometry, "base/odom", self._on_odom, QOS_NEWEST))
        self.goal_sub = self.create_subscription(PoseStamped, "ee/goal", self._on_goal,
                                                 QOS_STREAM)
        self.create_timer(1.0, self.diag.tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        if self.base_traj is None:
            self.diag.set(OK, "waiting for the plant's first state (the start pose)")
            self.get_logger().info(f"ready: Hold of '{self.frame}' at the plant's first "
                                   "measured pose (no scenario or state parameters)")
        else:
            self.diag.set(OK, f"waiting for {src.topic_name}",
                          trajectory=type(self.base_traj).__name__)
            self.get_logger().info(f"ready: {type(self.base_traj).__name__} of "
                                   f"'{self.frame}', {self.base_traj.duration:.3f} s")

    def _sample(self, stamp_ns: int) -> Reference:
        return self.traj.sample(ns_to_s(stamp_ns - self.origin_ns))

    def _on_joint_state(self, msg: JointState) -> None:
        """Take the plant's time from a valid joint state only (a stray one moves no clock)."""
        try:
            q, _ = parse_joint_state(msg, self.index, "joint_states")
        except InputError as exc:
            self.get_logger().warn(f"ignored: {exc}", throttle_duration_sec=1.0)
            return
        if self.base_traj is None:
            keep_newest(self._seen_q, time_to_ns(msg.header.stamp), q)
            if not self._measure_start():
                return
        if self.params["time_source"] != "clock":
            self._on_time(msg.header.stamp)

    def _on_odom(self, msg: Odometry) -> None:
        """Until the start pose is measured: the plant's base pose, to pair with its joints."""
        try:
            g_s0, _ = parse_odom(msg, "base/odom", self.world, self.robot.body_groups[0][0],
                                 self.prefix)
            theta = sm.base_coordinates_from_pose(self.robot, g_s0)
        except (InputError, sm.SingularBaseError) as exc:
            self.get_logger().warn(f"ignored: {exc}", throttle_duration_sec=1.0)
            return
        keep_newest(self._seen_theta, time_to_ns(msg.header.stamp), theta)
        if self._measure_start() and self.params["time_source"] != "clock":
            self._on_time(msg.header.stamp)

    def _measure_start(self) -> bool:
        """Hold the output pose of the plant's state (joints and base of one stamp), once."""
        common = set(self._seen_q) & set(self._seen_theta)
        if self.base_traj is not None or not common:
            return self.base_traj is not None
        stamp = max(common)
        phi = np.concatenate([self._seen_theta[stamp], self._seen_q[stamp]])
        g = sm.forward_kinematics(self.robot, phi)
        self.base_traj = self.traj = Hold(g)
        self.origin_ns = 0
        self.get_logger().info(f"start pose measured from the plant at t={ns_to_s(stamp):.3f} "
                               f"s: holding p={np.round(g[:3, 3], 4)}")
        self.destroy_subscription(self._odom_sub)
        self._seen_q, self._seen_theta = {}, {}
        return True

    def _on_time(self, stamp: Time) -> None:
        if self.traj is None:
            return  # the start pose is not measured yet
        if not self.out.ready():
            return  # the simulator re-sends an unanswered state (and its clock)
        stamp_ns = time_to_ns(stamp)
        if stamp_ns < self.origin_ns:
            self.get_logger().info("clock jumped back before the current move: scenario "
                                   "trajectory restored")
            self.traj, self.origin_ns = self.base_traj, 0
        self.now_ns = stamp_ns
        ref = self._sample(stamp_ns)
        if not (np.all(np.isfinite(ref.pose)) and np.all(np.isfinite(ref.twist))
                and np.all(np.isfinite(ref.accel))):
            self.get_logger().error(f"non-finite reference at t={ns_to_s(stamp_ns):.3f} s: "
                                    "not published", throttle_duration_sec=1.0)
            self.diag.set(ERROR, "non-finite reference")
            return
        self.pub_ref.publish(reference_msg(ref, self.frame, stamp_ns, self.world))
        desired = pose_stamped(ref.pose, stamp_ns, self.world)
        self.pub_desired.publish(desired)
        if self.pub_tf is not None:
            self.pub_tf.publish(self.tf_type(transforms=[pose_transform(
                desired, self.prefix + DESIRED_FRAME)]))
        self.diag.stamp_ns = stamp_ns
        if self.diag.level == WARN or self.diag.message.startswith("waiting"):
            self.diag.set(OK, "publishing")

    def _on_goal(self, msg: PoseStamped) -> None:
        topic = self.goal_sub.topic_name
        try:
            check_frame(topic, "header.frame_id", msg.header.frame_id, self.world)
            g_goal = pose_from_msg(msg.pose, topic, "pose")
        except InputError as exc:
            self.get_logger().error(f"goal rejected: {exc}")
            self.diag.set(WARN, f"goal rejected: {exc}")
            return
        if self.traj is None:
            self.get_logger().error("goal rejected: the plant's pose is not known yet")
            return
        p = self.params
        ref_now = self._sample(self.now_ns)
        distance = float(np.linalg.norm(g_goal[:3, 3] - ref_now.pose[:3, 3]))
        if distance > self.span:
            reason = (f"{topic}: goal p={np.round(g_goal[:3, 3], 4)} is {distance:.3f} m from "
                      f"the current reference, beyond the arm's span {self.span:.3f} m (twice "
                      "its reach from the first joint): out of reach")
            self.get_logger().error(f"goal rejected: {reason}")
            self.diag.set(WARN, f"goal rejected: {reason}")
            return
        self.traj = plan_pose_move(ref_now, g_goal, v_max=p["v_max"], a_max=p["a_max"],
                                   w_max=p["w_max"], alpha_max=p["alpha_max"])
        self.origin_ns = self.now_ns
        self.get_logger().info(f"goal accepted at t={ns_to_s(self.now_ns):.3f} s: move of "
                               f"{self.traj.duration:.3f} s to p={np.round(g_goal[:3, 3], 4)}")
        self.diag.set(OK, "moving to goal", goal_time=f"{self.traj.duration:.3f}")


def main(args: list[str] | None = None) -> int:
    """Run the trajectory node (``ros2 run spacemanip_ros trajectory``)."""
    return run_node(TrajectoryNode, args, PARAMS, "trajectory")


if __name__ == "__main__":
    raise SystemExit(main())
