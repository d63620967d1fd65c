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
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

import spacemanip_ros as sm
from spacemanip_ros.core.kinematics import arm_reach
from spacemanip_ros.core.trajectory import Hold, Reference, Trajectory, plan_pose_move

from .common import ERROR, OK, QOS_NEWEST, QOS_STREAM, WAIT_FOR_RECORDER, WARN, plumbing, run_node
from .convert import (
    InputError,
    check_frame,
    ns_to_s,
    parse_joint_state,
    pose_from_msg,
    pose_stamped,
    reference_msg,
    time_to_ns,
)
from .frames import QOS_TF, frame_params, pose_transform, tf_message_type
from .params import Param
from .setup_model import (
    MODEL_PARAMS,
    initial_state,
    initial_state_params,
    load_model,
    load_scenario_param,
    masses_param,
)

#: The desired output frame's TF name (after the robot's frame prefix).
DESIRED_FRAME = "ee_desired"

PARAMS = [
    *MODEL_PARAMS,
    masses_param("controller_masses", "controller"),
    *initial_state_params(),
    Param("v_max", 0.1, "Goal moves: largest linear speed [m/s]", low=1e-6, high=100.0),
    Param("a_max", 0.1, "Goal moves: largest linear acceleration [m/s^2]", low=1e-6,
          high=1000.0),
    Param("w_max", 0.2, "Goal moves: largest angular speed [rad/s]", low=1e-6, high=100.0),
    Param("alpha_max", 0.2, "Goal moves: largest angular acceleration [rad/s^2]", low=1e-6,
          high=1000.0),
    Param("time_source", "joint_states", "Stamps to sample the trajectory at: joint_states "
          "(this robot's states) or clock (/clock)", choices=("joint_states", "clock"),
          read_only=True),
    Param("publish_tf", True, "Publish world_frame -> <prefix>ee_desired on /tf",
          read_only=True),
    WAIT_FOR_RECORDER,
]


class TrajectoryNode(Node):
    """Samples the current trajectory at each ``/clock`` time."""

    def __init__(self) -> None:
        super().__init__("trajectory")
        self.params, self.out, self.diag = plumbing(self, PARAMS + frame_params(self),
                                                    "spacemanip_ros: trajectory")
        self.world, self.prefix = self.params["world_frame"], self.params["frame_prefix"]
        scen = load_scenario_param(self.params.values)
        robot = load_model(self.params.values, scen, "controller_masses", "controller")
        phi0, _ = initial_state(self.params.values, robot, scen)
        self.frame = robot.output_frame
        self.index = {n: i for i, n in enumerate(robot.arm_joint_names)}
        #: No goal farther than this from the current reference can be reached (twice the
        #: arm's reach from its first joint): refused at once.
        self.span = 2.0 * arm_reach(robot)
        g_start = sm.forward_kinematics(robot, phi0)
        self.base_traj: Trajectory = scen.make_trajectory(g_start) if scen else Hold(g_start)
        self.traj, self.origin_ns, self.now_ns = self.base_traj, 0, 0
        self.pub_ref = self.out.publisher(MultiDOFJointTrajectory, "ee/reference", QOS_STREAM)
        self.pub_desired = self.out.publisher(PoseStamped, "ee/desired_pose", QOS_STREAM)
        tf_type = tf_message_type() if self.params["publish_tf"] else None
        self.tf_type = tf_type
        self.pub_tf = self.create_publisher(tf_type, "/tf", QOS_TF) if tf_type else None
        # The newest time only (QOS_NEWEST): a reliable reader holds every later state behind
        # a lost one until the writer repairs it, seconds after a partition heals, while the
        # controller goes on with a stale reference; in lockstep the simulator re-sends a state
        # whose answer it did not get.
        if self.params["time_source"] == "clock":
            src = self.create_subscription(Clock, "/clock", lambda m: self._on_time(m.clock),
                                           QOS_NEWEST)
        else:
            src = self.create_subscription(JointState, "joint_states", self._on_joint_state,
                                           QOS_NEWEST)
        self.goal_sub = self.create_subscription(PoseStamped, "ee/goal", self._on_goal,
                                                 QOS_STREAM)
        self.create_timer(1.0, self.diag.tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.diag.set(OK, f"waiting for {src.topic_name}",
                      trajectory=type(self.base_traj).__name__)
        self.get_logger().info(f"ready: {type(self.base_traj).__name__} of '{self.frame}', "
                               f"{self.base_traj.duration:.3f} s")

    def _sample(self, stamp_ns: int) -> Reference:
        return self.traj.sample(ns_to_s(stamp_ns - self.origin_ns))

    def _on_joint_state(self, msg: JointState) -> None:
        """Take the plant's time from a valid joint state only (a stray one moves no clock)."""
        try:
            parse_joint_state(msg, self.index, "joint_states")
        except InputError as exc:
            self.get_logger().warn(f"ignored as a time source: {exc}", throttle_duration_sec=1.0)
            return
        self._on_time(msg.header.stamp)

    def _on_time(self, stamp: Time) -> None:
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
