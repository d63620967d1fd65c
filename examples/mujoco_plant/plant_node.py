"""
An outside plant for spacemanip_ros: the paper's robot in MuJoCo behind the plant contract.

Publishes ``joint_states`` and ``base/odom``, subscribes ``effort_controller/commands``
(``docs/plant_contract.md``). Two modes:

- ``lockstep``: publish the state at t_k stamped t_k, wait for the command labelled
  ``stamp_ns=t_k``, hold it for one period, step; re-send an unanswered state every 0.25 s
  (run the controller with ``sync: exact``);
- ``realtime``: a 100 Hz wall-clock timer steps with the newest command held (run the
  controller with ``sync: latest``). The state at t = 0 is re-sent until a first command comes,
  so the clock starts when the loop is closed.

At the end it prints ``mujoco_plant done {json}``: the steps, re-sends, and the output frame's
pose at the last instant as MuJoCo computes it. Run from the repository root::

    python examples/mujoco_plant/plant_node.py --mode lockstep
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys

import numpy as np
import rclpy
from mjcf_plant import MujocoPlant, Scenario, load_scenario
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
QOS_STATE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
QOS_NEWEST = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
STAMP_LABEL = re.compile(r"stamp_ns=(-?\d+)")


def command_stamp(msg: Float64MultiArray) -> int | None:
    """Return the ``stamp_ns`` a command's label carries (the state it answers), or None."""
    match = STAMP_LABEL.search(msg.layout.dim[0].label) if msg.layout.dim else None
    return int(match.group(1)) if match else None


def set_stamp(header: Header, t_ns: int) -> None:
    """Set a header's stamp to ``t_ns`` nanoseconds."""
    header.stamp.sec, header.stamp.nanosec = divmod(t_ns, 1_000_000_000)


class PlantNode(Node):
    """
    The MuJoCo plant on the contract's topics.

    :param plant: The model, in its initial state.
    :param mode: ``lockstep`` or ``realtime``.
    :param dt: Control period [s] (zero-order hold).
    :param n_steps: Periods to run; the state after the last is published, then ``done``.
    :param resend_period: Wall seconds before an unanswered state is sent again.
    """

    def __init__(self, plant: MujocoPlant, mode: str, dt: float, n_steps: int,
                 resend_period: float = 0.25) -> None:
        super().__init__("mujoco_plant")
        self.plant, self.mode, self.dt, self.n_steps = plant, mode, dt, n_steps
        self.k, self.resent, self.done = 0, 0, False
        self.tau = np.zeros(len(plant.joint_names))
        self.tau_stamp_ns: int | None = None  # the state the held command answers
        self.ages: list[int] = []  # per step: periods between that state and the current one
        self.started = mode == "lockstep"
        self.js_pub = self.create_publisher(JointState, "joint_states", QOS_STATE)
        self.odom_pub = self.create_publisher(Odometry, "base/odom", QOS_STATE)
        self.create_subscription(Float64MultiArray, "effort_controller/commands",
                                 self.on_command,
                                 QOS_STATE if mode == "lockstep" else QOS_NEWEST)
        self.resend_timer = self.create_timer(resend_period, self.resend)
        self.tick_timer = None
        self.messages = self.state_messages()
        self.publish()

    def stamp_ns(self) -> int:
        """Return the stamp of the current state, t_k = k dt, in nanoseconds."""
        return round(self.k * self.dt * 1e9)

    def state_messages(self) -> tuple[Odometry, JointState]:
        """Return the odometry and joint state of the current state."""
        t_ns = self.stamp_ns()
        odom = Odometry()
        set_stamp(odom.header, t_ns)
        odom.header.frame_id, odom.child_frame_id = "world", "base_link"
        p, quat = self.plant.base_pose()
        pose, twist = odom.pose.pose, odom.twist.twist
        pose.position.x, pose.position.y, pose.position.z = (float(v) for v in p)
        o = pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        V = self.plant.base_twist()
        twist.linear.x, twist.linear.y, twist.linear.z = (float(v) for v in V[:3])
        twist.angular.x, twist.angular.y, twist.angular.z = (float(v) for v in V[3:])
        js = JointState()
        set_stamp(js.header, t_ns)
        q, dq = self.plant.arm_state()
        js.name = list(self.plant.joint_names)
        js.position, js.velocity = q.tolist(), dq.tolist()
        js.effort = self.tau.tolist()
        return odom, js

    def publish(self) -> None:
        """Publish the current state: odometry first, so it is there when the joint state is."""
        odom, js = self.messages
        self.odom_pub.publish(odom)
        self.js_pub.publish(js)
        self.resend_timer.reset()

    def resend(self) -> None:
        """Send the current state again: lockstep's unanswered state, realtime's t = 0."""
        if not self.done and not (self.mode == "realtime" and self.started):
            self.resent += 1
            self.publish()

    def on_command(self, msg: Float64MultiArray) -> None:
        """Take a command; in lockstep, step when it answers the current state."""
        if self.done or len(msg.data) != len(self.tau) or not np.all(np.isfinite(msg.data)):
            return
        if self.mode == "realtime":
            self.tau, self.tau_stamp_ns = np.array(msg.data), command_stamp(msg)
            if not self.started:
                self.started = True
                self.tick_timer = self.create_timer(self.dt, self.advance)
        elif command_stamp(msg) == self.stamp_ns():
            self.tau, self.tau_stamp_ns = np.array(msg.data), self.stamp_ns()
            self.advance()

    def advance(self) -> None:
        """Step one period holding the command, publish the new state; stop after the last."""
        if self.done:
            return
        if self.tau_stamp_ns is not None:
            self.ages.append(round((self.stamp_ns() - self.tau_stamp_ns) / (self.dt * 1e9)))
        self.plant.step(self.tau, self.dt)
        self.k += 1
        self.messages = self.state_messages()
        self.publish()
        self.done = self.k >= self.n_steps

    def summary(self) -> dict:
        """
        Return what the run did and the output frame's final pose (MuJoCo's).

        ``command_age_steps[a]`` counts the steps that held a command answering the state of
        ``a`` periods before (lockstep: all 0; realtime: 0 when the controller answered within
        the period, more when it, DDS or this process fell behind).
        """
        g = self.plant.site_pose("ee_output")
        ages = np.bincount(self.ages) if self.ages else np.zeros(1, dtype=int)
        return {"mode": self.mode, "t": self.plant.time, "steps": self.k, "resent": self.resent,
                "command_age_steps": ages.tolist(),
                "ee_position": g[:3, 3].tolist(), "ee_rotation": g[:3, :3].tolist()}


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """Return the command line's options."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    ap.add_argument("--scenario", default=os.path.join(REPO, "config", "scenarios",
                                                       "trapezoid.yaml"),
                    help="package scenario file: robot, plant masses, period, initial state")
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated seconds (default: the scenario's)")
    ap.add_argument("--timestep", type=float, default=0.0005, help="MuJoCo RK4 step [s]")
    return ap.parse_args(argv)


def make_node(scenario: Scenario, args: argparse.Namespace) -> PlantNode:
    """Build the plant in the scenario's initial state and its node."""
    plant = MujocoPlant(scenario.urdf_path, scenario.masses, args.timestep)
    plant.set_state(scenario.initial)
    duration = scenario.duration if args.duration is None else args.duration
    return PlantNode(plant, args.mode, scenario.dt, round(duration / scenario.dt))


def main(argv: list[str] | None = None) -> int:
    """Run the plant until its duration is simulated; print the summary; 1 if stopped early."""
    args = parse_args(argv)
    scenario = load_scenario(args.scenario)
    rclpy.init()
    node = make_node(scenario, args)
    print(f"mujoco_plant ready: {args.mode}, {node.n_steps} steps of {scenario.dt} s",
          flush=True)
    try:
        while rclpy.ok() and not node.done:
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print("mujoco_plant done " + json.dumps(node.summary()), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if node.done else 1


if __name__ == "__main__":
    sys.exit(main())
