"""
Controller node (lifecycle): the paper's workspace controller over the topic contract.

Subscribes ``joint_states`` (matched by joint NAME; other joints ignored), ``base/odom`` and
``ee/reference`` (in ``world_frame``, for the output frame); rebuilds ``phi``/``dphi`` (base
coordinates from the odometry pose, rates from its body twist); runs
:meth:`WorkspaceController.step`; publishes ``effort_controller/commands`` (its layout label
carries the stamp of the state it answers), ``ee/pose``, ``controller/telemetry`` and
``/diagnostics``. Robot topics are relative (``__ns`` moves them).

Gains ``kp``, ``kd``, ``ki``, ``w_t``, ``lambda0`` and ``effort_limits`` may be set at run time
(``ros2 param set``): a set is validated with Theorem 1's conditions (refused naming the
condition), applied at the next control step and logged; after configure the parameters hold
the values in use. Timers and the stale-input watchdog run on wall time (``use_sim_time`` only
affects the node clock).

Input synchronization (``sync``):

* ``exact`` (lockstep): compute once the joint state, odometry and reference of the same stamp
  are all held; a state already answered is answered again with the cached command (the
  simulator re-sends a state whose answer it did not get).
* ``latest``: compute at every joint state with the latest odometry and reference; the
  inputs are read with a short queue (5), so a step that takes longer than a period skips to
  the newest states (no growing backlog, bounded latency).

Bad input (unknown/missing joints, wrong lengths, NaN/Inf, non-unit quaternion, an Euler-
singular base pose) and stale input (``input_timeout``) give a log naming topic and field, an
ERROR diagnostic and a zero-torque command; good input clears them by itself. Deactivating
publishes zero torque once and stops computing.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.qos import qos_policy_name_from_kind
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

import spacemanip_ros as sm
from spacemanip_ros.core.control import TELEMETRY_FIELDS
from spacemanip_ros.core.input_assembly import InputAssembler

from .answers import Answers, step_status
from .convert import (
    InputError,
    command_msg,
    labelled_array,
    ns_to_s,
    parse_joint_state,
    parse_odom,
    parse_reference,
    pose_stamped,
    time_to_ns,
)
from .graph import other_writers
from .node_config import ControllerConfig, LiveGains
from .outputs import ERROR, LEVELS, WARN, plumbing
from .param_tables import CONTROLLER_PARAMS
from .process import configured, run_node
from .qos import QOS_NEWEST, QOS_STREAM, incompatible_qos_hint
from .setup_model import load_model, load_scenario_param

COMMAND_TOPIC = "effort_controller/commands"
#: The parameter table (``param_tables.py``; ``--help`` prints it).
PARAMS = CONTROLLER_PARAMS


def telemetry_labels(joint_names: Sequence[str]) -> list[str]:
    """Return the ``controller/telemetry`` labels: ``t``, the fields, d_hat per joint (R2)."""
    return ["t", *TELEMETRY_FIELDS, *(f"disturbance.{n}" for n in joint_names)]


def telemetry_message(labels: list[str], stamp: int, info: dict) -> Float64MultiArray | None:
    """Return a step's ``controller/telemetry`` message; None when a value is not finite."""
    values = [ns_to_s(stamp), *(info[f] for f in TELEMETRY_FIELDS), *info["disturbance"]]
    return labelled_array(labels, values) if np.all(np.isfinite(values)) else None


class ControllerNode(LifecycleNode):
    """Lifecycle node wrapping :class:`spacemanip_ros.WorkspaceController`."""

    def __init__(self) -> None:
        super().__init__("controller")
        self.params, self.out, self.diag = plumbing(self, PARAMS, "spacemanip_ros: controller")
        self.params.check_all = self._check_live
        self.params.on_change = self._on_params
        self.ctrl = self.gains = self.answers = None
        self._writing_back = self.active = False
        self._subs, self._timer = [], None

    # ---- lifecycle and run-time parameters --------------------------------------------------

    def _check_live(self, v: dict) -> str | None:
        """Why the run-time parameters ``v`` are refused (unconfigured: at configure), or None."""
        return None if self.gains is None else self.gains.refusal(v)

    def _on_params(self, names: set[str]) -> None:
        if self.gains is not None and not self._writing_back:
            self.gains.changed(names)  # applied at the next control step

    def _write_back(self) -> None:
        """Set the live parameters to the values in use (``ros2 param get`` shows them)."""
        self._writing_back = True
        try:
            self.set_parameters_atomically([Parameter(k, value=val)
                                            for k, val in self.gains.in_use().items()])
        finally:
            self._writing_back = False

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the model and gains; create publishers and subscriptions."""
        try:
            scen = load_scenario_param(self.params.values)
            self.robot = load_model(self.params.values, scen, "controller_masses", "controller")
            self.ctrl = ControllerConfig.from_params(self.params.values,
                                                     scen).make_controller(self.robot)
        except (ValueError, OSError) as exc:  # SpacemanipError/GainError are ValueErrors
            self.get_logger().error(f"configure failed: {exc}")
            self.diag.set(ERROR, f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        # The odometry conversion imports scipy on first use: now, not in the first callback.
        sm.base_coordinates_from_pose(self.robot, sm.base_pose(self.robot, np.zeros(6)))
        self.gains = LiveGains(self.ctrl)
        self._write_back()
        p = self.params
        self.world, self.prefix = p["world_frame"], p["frame_prefix"]
        self.index = {n: i for i, n in enumerate(self.robot.arm_joint_names)}
        self.tel_labels = telemetry_labels(self.robot.arm_joint_names)
        self.pub_cmd = self.out.publisher(Float64MultiArray, COMMAND_TOPIC, QOS_STREAM)
        self.pub_pose = self.out.publisher(PoseStamped, "ee/pose", QOS_STREAM)
        self.pub_tel = self.out.publisher(Float64MultiArray, "controller/telemetry", QOS_STREAM)
        # lockstep: every state, reliable; latest: the newest, best effort (any publisher).
        qos = QOS_NEWEST if p["sync"] == "latest" else QOS_STREAM
        self._subs = [self.create_subscription(
            msg_type, topic, callback, qos, event_callbacks=SubscriptionEventCallbacks(
                incompatible_qos=lambda ev, t=topic: self._on_incompatible_qos(t, ev)))
            for msg_type, topic, callback in (
                (JointState, "joint_states", self._on_js), (Odometry, "base/odom", self._on_odom),
                (MultiDOFJointTrajectory, "ee/reference", self._on_ref))]
        self.js_topic, self.odom_topic, self.ref_topic = (s.topic_name for s in self._subs)
        self.inputs = InputAssembler(p["sync"], self.ctrl.dt, p["max_input_gap"])
        self.theta_prev: np.ndarray | None = None
        self.answers = Answers(self.inputs, self.robot.n_arm,
                               (self.js_topic, self.odom_topic, self.ref_topic), p["sync"],
                               hinted=self.answers is not None and self.answers.hinted)
        return configured(self, f"{self.robot.n_arm}-joint arm, output "
                                f"'{self.robot.output_frame}', sync={self.params['sync']}, "
                                f"safety={self.ctrl.safety} ({self.ctrl.terms})")

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start computing."""
        self.active = True
        self._timer = self.create_timer(0.05, self._watch,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.diag.set(WARN, "waiting for input")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish zero torque once and stop computing."""
        self.active = False
        self._publish_command(self.answers.zero, self.answers.last_js_stamp)
        self.destroy_timer(self._timer)
        self.diag.set(WARN, "inactive: zero torque")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy publishers and subscriptions."""
        for sub in self._subs:
            self.destroy_subscription(sub)
        self.out.remove(self.pub_cmd, self.pub_pose, self.pub_tel)
        self._subs = []
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish zero torque if active; say how the inputs were assembled."""
        if self.active:
            self.active = False
            self._publish_command(self.answers.zero, self.answers.last_js_stamp)
        summary = self.answers and self.answers.inputs_summary(self.params["max_input_gap"])
        if summary:
            self.get_logger().info(summary)
        return TransitionCallbackReturn.SUCCESS

    # ---- inputs ---------------------------------------------------------------------------

    def _on_incompatible_qos(self, topic: str, event: object) -> None:
        """Say which input a publisher cannot reach, and why (its messages never arrive)."""
        policy = qos_policy_name_from_kind(event.last_policy_kind)
        self.get_logger().warn(f"{self.get_namespace().rstrip('/')}/{topic}: a publisher's QoS "
                               f"is incompatible ({policy}): its messages are not received"
                               f"{incompatible_qos_hint(policy)}")
        self.diag.set(WARN, f"{topic}: incompatible publisher QoS ({policy})")

    def _reject(self, topic: str, exc: Exception, stamp: int | None) -> None:
        r = self.answers.reject(topic, str(exc), stamp, time.monotonic())
        if r.log:  # no flood
            self.get_logger().error(f"rejected: {r.reason}: zero torque")
        self.diag.set(ERROR, f"bad input: {r.reason}", zero_torque=True)
        self._answer(r.stamp, self.answers.zero)

    def _accept(self, topic: str) -> None:
        if self.answers.accept(topic):
            self.get_logger().info(f"{topic}: good input again")

    def _check_time(self, topic: str, stamp: int) -> None:
        """Reset when ``topic``'s validated stamps go back (:meth:`InputAssembler.jumped_back`)."""
        if self.inputs.jumped_back(topic, stamp):
            self.ctrl.reset()
            note = other_writers(self, topic)  # several writers: WARN; else a simulator reset
            if note:  # (rclpy: one severity per call site; two plants: every step, throttled)
                self.get_logger().warn(f"time jumped back: {note}: reset", throttle_duration_sec=1)
            else:
                self.get_logger().info("time jumped back (simulator reset): controller reset")
            self.theta_prev = None

    def _on_js(self, msg: JointState) -> None:
        if not self.active:
            return
        stamp = time_to_ns(msg.header.stamp)
        try:
            q, dq = parse_joint_state(msg, self.index, self.js_topic)
        except InputError as exc:  # a rejected message changes no state, its stamp neither
            self._reject(self.js_topic, exc, stamp)
            return
        self._check_time(self.js_topic, stamp)
        cached = self.answers.joint_state(stamp, time.monotonic())
        self._accept(self.js_topic)
        if cached is not None:
            self._publish_command(cached, stamp)  # a re-sent state: same answer
            return
        self.inputs.add_joints(stamp, q, dq)
        self._try_compute()

    def _on_odom(self, msg: Odometry) -> None:
        if not self.active:
            return
        stamp = time_to_ns(msg.header.stamp)
        try:
            g_s0, V_b = parse_odom(msg, self.odom_topic, self.world,
                                   self.robot.body_groups[0][0], self.prefix)
            theta = sm.base_coordinates_from_pose(self.robot, g_s0, theta_hint=self.theta_prev)
            dtheta = sm.base_rates_from_body_twist(self.robot, theta, V_b)
        except (InputError, sm.SingularBaseError) as exc:
            self._reject(self.odom_topic, exc, stamp)
            return
        self._check_time(self.odom_topic, stamp)  # only a validated message can be a reset
        self.theta_prev = theta
        self._accept(self.odom_topic)
        self.inputs.add_base(stamp, theta, dtheta)
        self._try_compute()

    def _on_ref(self, msg: MultiDOFJointTrajectory) -> None:
        if not self.active:
            return
        stamp = time_to_ns(msg.header.stamp)
        try:
            ref = parse_reference(msg, self.ref_topic, self.world, self.robot.output_frame,
                                  self.prefix)
        except InputError as exc:
            self._reject(self.ref_topic, exc, stamp)
            return
        self._accept(self.ref_topic)
        self.inputs.add_reference(stamp, ref)
        self._try_compute()

    # ---- control --------------------------------------------------------------------------

    def _try_compute(self) -> None:
        """Answer the state the assembler has complete (one instant's inputs), if any."""
        if self.answers.bad or not self.out.ready():
            return  # a re-sent state retries once the recorder is matched
        aligned = self.inputs.next()
        if aligned is None:
            return
        stamp = aligned.stamp
        applied = self.gains.apply(self.params.values)
        if applied:
            self.get_logger().info("parameters applied at this step: " + ", ".join(
                f"{k}={self.params[k]}" for k in applied))
        warning = self.answers.period_warning(aligned.period, self.ctrl.dt)
        if warning:
            self.get_logger().warn(warning)
            self.diag.values["period_warning"] = (f"{aligned.period:.6g} s vs dt "
                                                  f"{self.ctrl.dt:.6g} s")
        try:
            tau, info = self.ctrl.step(aligned.phi, aligned.dphi, aligned.ref, aligned.period)
        except (np.linalg.LinAlgError, FloatingPointError) as exc:  # e.g. |dq| = 1e200 (fuzz)
            self.get_logger().error(f"control law failed on the inputs of t={ns_to_s(stamp):.3f}"
                                    f" s: {exc}: zero torque", throttle_duration_sec=1.0)
            self.diag.set(ERROR, f"controller fault: {exc}: zero torque")
            self._answer(stamp, self.answers.zero)
            return
        self.answers.steps += 1
        self._answer(stamp, tau, aligned)
        level, message = step_status(info)
        self.diag.set(LEVELS[level], message)
        self.diag.stamp_ns = stamp
        self.diag.values.update(self.answers.step_values(aligned, info))
        if np.all(np.isfinite(info["g_out"])):
            self.pub_pose.publish(pose_stamped(info["g_out"], stamp))
        if (tel := telemetry_message(self.tel_labels, stamp, info)) is not None:
            self.pub_tel.publish(tel)

    def _answer(self, stamp: int | None, tau: np.ndarray, computed: object = None) -> None:
        self.answers.answer(stamp, tau, computed)
        self._publish_command(tau, stamp)

    def _publish_command(self, tau: np.ndarray, stamp: int | None) -> None:
        if not np.all(np.isfinite(tau)):
            self.get_logger().error(f"non-finite torque {tau}: zero torque published")
            self.diag.set(ERROR, "non-finite torque: zero torque")
            tau = self.answers.zero
        self.pub_cmd.publish(command_msg(tau, stamp))

    def _watch(self) -> None:
        """Stale-input check (wall clock) and periodic diagnostics."""
        if not self.active:
            return
        stale = self.answers.stale(time.monotonic(), self.params["input_timeout"])
        if stale is not None:
            if stale.hint:
                self.get_logger().warn(stale.hint)
            if stale.zero:  # zero torque once per timeout, not per tick
                if stale.log:  # said once per outage (the diagnostic stays)
                    self.get_logger().error(f"{stale.reason}: zero torque until input returns")
                self.diag.set(ERROR, stale.reason, zero_torque=True)
                self._answer(self.answers.last_js_stamp, self.answers.zero)
        self.diag.tick()


def main(args: list[str] | None = None) -> int:
    """Run the controller node (``ros2 run spacemanip_ros controller``)."""
    return run_node(ControllerNode, args, PARAMS, "controller")


if __name__ == "__main__":
    raise SystemExit(main())
