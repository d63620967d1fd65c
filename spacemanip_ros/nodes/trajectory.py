"""
Trajectory node: publishes the desired output state on ``/ee/reference`` (one-point
``MultiDOFJointTrajectory``: pose, body twist, body acceleration; stamp = the time it is for)
and ``/ee/desired_pose`` for every ``/clock`` message (simulation time).

The trajectory is the scenario's (from the output pose at the initial state), or a hold of that
pose. A ``/ee/goal`` pose starts a smooth feasible SE(3) move from the current reference
(:func:`spacemanip_ros.plan_pose_move`). A clock that jumps back (simulator reset) before the
start of the current move restores the scenario's trajectory.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from rclpy.node import Node
from trajectory_msgs.msg import MultiDOFJointTrajectory

import spacemanip_ros as sm
from spacemanip_ros.core.trajectory import Hold, Reference, Trajectory, plan_pose_move

from .common import (ERROR, OK, QOS_STREAM, WAIT_FOR_RECORDER, WARN, plumbing,
                     run_node)
from .convert import (WORLD_FRAME, InputError, ns_to_s, pose_from_msg, pose_stamped,
                      reference_msg, time_to_ns)
from .params import Param
from .setup_model import (MODEL_PARAMS, initial_state, initial_state_params,
                          load_scenario_param, load_model, masses_param)

GOAL_TOPIC = "/ee/goal"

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
    WAIT_FOR_RECORDER,
]


class TrajectoryNode(Node):
    """Samples the current trajectory at each ``/clock`` time."""

    def __init__(self) -> None:
        super().__init__("trajectory")
        self.params, self.out, self.diag = plumbing(self, PARAMS, "spacemanip_ros: trajectory")
        scen = load_scenario_param(self.params.values)
        robot = load_model(self.params.values, scen, "controller_masses", "controller")
        phi0, _ = initial_state(self.params.values, robot, scen)
        self.frame = robot.output_frame
        g_start = sm.forward_kinematics(robot, phi0)
        self.base_traj: Trajectory = scen.make_trajectory(g_start) if scen else Hold(g_start)
        self.traj, self.origin_ns, self.now_ns = self.base_traj, 0, 0
        self.pub_ref = self.out.publisher(MultiDOFJointTrajectory, "/ee/reference", QOS_STREAM)
        self.pub_desired = self.out.publisher(PoseStamped, "/ee/desired_pose", QOS_STREAM)
        self.create_subscription(Clock, "/clock", self._on_clock, QOS_STREAM)
        self.create_subscription(PoseStamped, GOAL_TOPIC, self._on_goal, QOS_STREAM)
        self.create_timer(1.0, self.diag.tick)
        self.diag.set(OK, "waiting for /clock", trajectory=type(self.base_traj).__name__)
        self.get_logger().info(f"ready: {type(self.base_traj).__name__} of '{self.frame}', "
                               f"{self.base_traj.duration:.3f} s")

    def _sample(self, stamp_ns: int) -> Reference:
        return self.traj.sample(ns_to_s(stamp_ns - self.origin_ns))

    def _on_clock(self, msg: Clock) -> None:
        if not self.out.ready():
            return  # the simulator re-sends an unanswered state (and its clock)
        stamp_ns = time_to_ns(msg.clock)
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
        self.pub_ref.publish(reference_msg(ref, self.frame, stamp_ns))
        self.pub_desired.publish(pose_stamped(ref.pose, stamp_ns))
        self.diag.stamp_ns = stamp_ns
        if self.diag.level == WARN or self.diag.message.startswith("waiting"):
            self.diag.set(OK, "publishing")

    def _on_goal(self, msg: PoseStamped) -> None:
        try:
            if msg.header.frame_id not in ("", WORLD_FRAME):
                raise InputError(f"{GOAL_TOPIC}: field header.frame_id '{msg.header.frame_id}'"
                                 f" is not '{WORLD_FRAME}'")
            g_goal = pose_from_msg(msg.pose, GOAL_TOPIC, "pose")
        except InputError as exc:
            self.get_logger().error(f"goal rejected: {exc}")
            self.diag.set(WARN, f"goal rejected: {exc}")
            return
        p = self.params
        ref_now = self._sample(self.now_ns)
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
