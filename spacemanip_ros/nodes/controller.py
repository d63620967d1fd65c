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
from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.core.control import (
    TELEMETRY_FIELDS,
    WorkspaceController,
    active_guards,
)
from spacemanip_ros.core.input_assembly import InputAssembler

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
from .outputs import ERROR, OK, WARN, plumbing
from .param_tables import CONTROLLER_PARAMS
from .process import configured, run_node
from .qos import QOS_NEWEST, QOS_STREAM
from .setup_model import from_scenario, load_model, load_scenario_param

COMMAND_TOPIC = "effort_controller/commands"
#: Run-time settable parameters (applied at the next control step).
LIVE = ("kp", "kd", "ki", "w_t", "lambda0", "effort_limits")


#: The parameter table (``param_tables.py``; ``--help`` prints it).
PARAMS = CONTROLLER_PARAMS


class ControllerNode(LifecycleNode):
    """Lifecycle node wrapping :class:`spacemanip_ros.WorkspaceController`."""

    def __init__(self) -> None:
        super().__init__("controller")
        self.params, self.out, self.diag = plumbing(self, PARAMS, "spacemanip_ros: controller")
        self.params.check_all = self._check_live
        self.params.on_change = self._on_params
        self.ctrl: WorkspaceController | None = None
        self._writing_back = False
        self._sync_hint_logged = False
        self.pending: set[str] = set()
        self.active = False
        self._subs: list = []
        self._timer = None

    # ---- lifecycle ------------------------------------------------------------------------

    def _make_controller(self) -> WorkspaceController:
        v = self.params.values
        scen = load_scenario_param(v)
        self.robot = load_model(v, scen, "controller_masses", "controller")

        def pick(name: str, fallback: object) -> object:
            val = v[name]
            if isinstance(val, list):  # a list of one is a scalar; an empty one is unset
                val = None if not val else val[0] if len(val) == 1 else val
            return from_scenario(val, scen, name, fallback)

        momentum = v["momentum"] or (scen.momentum if scen is not None else None)
        guards = (scen.guards if scen is not None else D.Guards()).as_dict()
        guards.update({k: v[f"guards.{k}"] for k in guards if v[f"guards.{k}"] is not None})
        ctrl = WorkspaceController(
            self.robot, kp=pick("kp", D.KP), kd=pick("kd", D.KD), ki=pick("ki", D.KI),
            dt=pick("dt", D.DT), w_t=pick("w_t", D.W_T), lambda0=pick("lambda0", D.LAMBDA0),
            feedforward=pick("feedforward", D.FEEDFORWARD),
            momentum=None if momentum is None else np.asarray(momentum, dtype=float),
            dynamics=pick("dynamics", D.DYNAMICS), safety=pick("safety", D.SAFETY),
            posture=v["posture"] or (scen.posture if scen is not None else None),
            guards=guards, allow_unsafe_gains=bool(
                v["allow_unsafe_gains"] or (scen is not None and scen.allow_unsafe_gains)))
        if v["effort_limits"]:
            ctrl.set_gains(effort_limits=v["effort_limits"])
        return ctrl

    # ---- run-time parameters ----------------------------------------------------------------

    @staticmethod
    def _gain_args(v: dict, names: tuple[str, ...] | set[str]) -> dict:
        """Return the parameters ``names`` of ``v`` as ``WorkspaceController.set_gains`` args.

        A list of one value is a scalar (one gain for every axis, one limit for every joint).
        """
        return {k: (v[k][0] if isinstance(v[k], list) and len(v[k]) == 1 else v[k])
                for k in names}

    def _check_live(self, v: dict) -> str | None:
        """Why the run-time parameters ``v`` are refused (Theorem 1, limits), or None."""
        if self.ctrl is None:
            return None  # unconfigured: checked with the whole model at configure
        unset = [k for k in ("kp", "kd", "ki", "effort_limits") if not v[k]]
        if unset:
            return f"{', '.join(unset)}: a value is needed while configured (no unset)"
        try:
            self.ctrl.set_gains(**self._gain_args(v, LIVE), check_only=True)
        except ValueError as exc:  # GainError is a ValueError
            return str(exc)
        return None

    def _on_params(self, names: set[str]) -> None:
        live = names & set(LIVE)
        if live and self.ctrl is not None and not self._writing_back:
            self.pending |= live  # applied at the next control step

    def _apply_pending(self) -> None:
        v = self.params.values
        self.ctrl.set_gains(**self._gain_args(v, self.pending))
        self.get_logger().info("parameters applied at this step: " + ", ".join(
            f"{k}={v[k]}" for k in sorted(self.pending)))
        self.pending = set()

    def _write_back(self) -> None:
        """Set the live parameters to the values in use (``ros2 param get`` shows them)."""
        c = self.ctrl
        values = {k: [float(x) for x in np.diag(getattr(c, k))] for k in ("kp", "kd", "ki")}
        values.update(w_t=c.w_t, lambda0=c.lambda0,
                      effort_limits=[float(x) for x in c.tau_max])
        self._writing_back = True
        try:
            self.set_parameters_atomically([Parameter(k, value=val) for k, val in values.items()])
        finally:
            self._writing_back = False

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the model and gains; create publishers and subscriptions."""
        try:
            self.ctrl = self._make_controller()
        except (ValueError, OSError) as exc:  # SpacemanipError/GainError are ValueErrors
            self.get_logger().error(f"configure failed: {exc}")
            self.diag.set(ERROR, f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        # The odometry conversion imports scipy on first use: now, not in the first callback.
        sm.base_coordinates_from_pose(self.robot, sm.base_pose(self.robot, np.zeros(6)))
        self.pending = set()
        self._write_back()
        p = self.params
        self.world, self.prefix = p["world_frame"], p["frame_prefix"]
        self.index = {n: i for i, n in enumerate(self.robot.arm_joint_names)}
        self.zero = np.zeros(self.robot.n_arm)
        self.labels = ["t", *TELEMETRY_FIELDS]
        self._clear()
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
        return configured(self, f"{self.robot.n_arm}-joint arm, output "
                                f"'{self.robot.output_frame}', sync={self.params['sync']}, "
                                f"safety={self.ctrl.safety}")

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
        self._publish_command(self.zero, self.last_js_stamp)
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
            self._publish_command(self.zero, self.last_js_stamp)
        inputs = getattr(self, "inputs", None)
        if inputs is not None and inputs.steps:
            self.get_logger().info(
                f"inputs: {inputs.steps} control steps, {inputs.aligned_steps} with the base "
                f"state or reference brought to the joint-state stamp (largest gap "
                f"{inputs.largest_gap / 1e6:.3g} ms, max_input_gap "
                f"{self.params['max_input_gap'] * 1e3:.3g} ms), {inputs.skipped} states "
                "skipped, none mixing instants")
        return TransitionCallbackReturn.SUCCESS

    # ---- inputs ---------------------------------------------------------------------------

    def _on_incompatible_qos(self, topic: str, event: object) -> None:
        """Say which input a publisher cannot reach, and why (its messages never arrive)."""
        policy = qos_policy_name_from_kind(event.last_policy_kind)
        hint = (" (sync 'exact' reads reliable: publish reliable, or set sync:=latest, which "
                "takes best-effort and reliable publishers)" if policy == "RELIABILITY" else "")
        self.get_logger().warn(f"{self.get_namespace().rstrip('/')}/{topic}: a publisher's QoS "
                               f"is incompatible ({policy}): its messages are not received"
                               f"{hint}")
        self.diag.set(WARN, f"{topic}: incompatible publisher QoS ({policy})")

    def _clear(self) -> None:
        self.inputs = InputAssembler(self.params["sync"], self.ctrl.dt,
                                     self.params["max_input_gap"])
        self._period_warned = False
        self.theta_prev: np.ndarray | None = None
        self.bad: dict[str, str] = {}
        self.last_js_stamp: int | None = None
        self.js_wall = 0.0
        self.stale_wall = -1e9
        self.last_reason, self.last_reason_wall = "", -1e9
        self.cached: np.ndarray = np.zeros(self.robot.n_arm)
        self.steps = 0

    @property
    def answered(self) -> int | None:
        """Stamp of the newest answered state."""
        return self.inputs.answered

    def _reject(self, topic: str, exc: Exception, stamp: int | None) -> None:
        reason = str(exc) if str(exc).startswith(topic) else f"{topic}: {exc}"
        self.bad[topic] = reason
        now = time.monotonic()
        if reason != self.last_reason or now - self.last_reason_wall > 1.0:  # no flood
            self.last_reason, self.last_reason_wall = reason, now
            self.get_logger().error(f"rejected: {reason}: zero torque")
        self.diag.set(ERROR, f"bad input: {reason}", zero_torque=True)
        if stamp is None:
            stamp = self.last_js_stamp
        self._answer(stamp, self.zero)

    def _accept(self, topic: str) -> None:
        if self.bad.pop(topic, None) is not None:
            self.get_logger().info(f"{topic}: good input again")

    def _check_time(self, topic: str, stamp: int) -> None:
        """
        Reset the controller when ``topic``'s stamps go back (a simulator reset or restart).

        Called for validated messages only: a stray message (NaN, the stamp 0 of a hand-typed
        ``ros2 topic pub``) is rejected and resets nothing. The rule, and what of the inputs
        is kept (what arrived for the new run: a reference for t = 0 may come before the state
        that reveals the reset), is :meth:`InputAssembler.jumped_back`.
        """
        if not self.inputs.jumped_back(topic, stamp):
            return
        self.get_logger().info("time jumped back (simulator reset): controller reset")
        self.ctrl.reset()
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
        self.last_js_stamp, self.js_wall = stamp, time.monotonic()
        self._accept(self.js_topic)
        if stamp == self.answered:
            self._publish_command(self.cached, stamp)  # a re-sent state: same answer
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
        if self.bad or not self.out.ready():
            return  # a re-sent state retries once the recorder is matched
        aligned = self.inputs.next()
        if aligned is None:
            return
        stamp = aligned.stamp
        if self.pending:
            self._apply_pending()
        self._check_period(aligned.period)
        try:
            tau, info = self.ctrl.step(aligned.phi, aligned.dphi, aligned.ref, aligned.period)
        except (np.linalg.LinAlgError, FloatingPointError) as exc:  # e.g. |dq| = 1e200 (fuzz)
            self.get_logger().error(f"control law failed on the inputs of t={ns_to_s(stamp):.3f}"
                                    f" s: {exc}: zero torque", throttle_duration_sec=1.0)
            self.diag.set(ERROR, f"controller fault: {exc}: zero torque")
            self._answer(stamp, self.zero)
            return
        self.steps += 1
        self._answer(stamp, tau, aligned)
        if info["fault"]:
            self.diag.set(ERROR, f"controller fault: {info['fault']}: zero torque")
        elif info["saturated"]:
            self.diag.set(WARN, "saturated: " + ", ".join(info["saturated"]))
        elif active_guards(info):
            self.diag.set(WARN, "safety guard active: " + ", ".join(active_guards(info)))
        elif info["damping"] > 0.0:
            self.diag.set(WARN, "near singularity: damped inverse")
        else:
            self.diag.set(OK, "running")
        self.diag.stamp_ns = stamp
        self.diag.values.update(t=f"{ns_to_s(stamp):.6f}", steps=self.steps,
                                aligned_steps=self.inputs.aligned_steps,
                                skipped_states=self.inputs.skipped,
                                period=f"{aligned.period:.6g}",
                                manipulability=f"{info['manipulability']:.6g}",
                                damping=f"{info['damping']:.6g}")
        if np.all(np.isfinite(info["g_out"])):
            self.pub_pose.publish(pose_stamped(info["g_out"], stamp))
        values = [ns_to_s(stamp), *(info[f] for f in TELEMETRY_FIELDS)]
        if np.all(np.isfinite(values)):
            self.pub_tel.publish(labelled_array(self.labels, values))

    def _check_period(self, period: float) -> None:
        """Say once when the states' period is not the controller's ``dt`` (by > 10 %)."""
        dt = self.ctrl.dt
        if not self._period_warned and abs(period - dt) > 0.1 * dt:
            self._period_warned = True
            self.get_logger().warn(
                f"the states' period from their stamps is {period * 1e3:.3g} ms, not the "
                f"controller's dt {dt * 1e3:.3g} ms: the integral and the observer use the "
                "measured period (set dt to the plant's period to silence this)")
            self.diag.values["period_warning"] = f"{period:.6g} s vs dt {dt:.6g} s"

    def _answer(self, stamp: int | None, tau: np.ndarray, computed: object = None) -> None:
        if stamp is not None and (self.answered is None or stamp >= self.answered):
            self.inputs.mark_answered(stamp, computed)
            self.cached = tau
        self._publish_command(tau, stamp)

    def _publish_command(self, tau: np.ndarray, stamp: int | None) -> None:
        if not np.all(np.isfinite(tau)):
            self.get_logger().error(f"non-finite torque {tau}: zero torque published")
            self.diag.set(ERROR, "non-finite torque: zero torque")
            tau = self.zero
        self.pub_cmd.publish(command_msg(tau, stamp))

    def _watch(self) -> None:
        """Stale-input check (wall clock) and periodic diagnostics."""
        if not self.active:
            return
        now, timeout = time.monotonic(), self.params["input_timeout"]
        age = now - self.js_wall
        if self.last_js_stamp is not None and age > timeout and not self.bad:
            if self.answered == self.last_js_stamp:
                stale = [f"{self.js_topic} (no message for {age:.2f} s)"]
            else:
                exact = self.params["sync"] == "exact"
                stale = [f"{t} (none for t={ns_to_s(self.last_js_stamp):.3f} s)"
                         for t, buf in ((self.odom_topic, self.inputs.base),
                                       (self.ref_topic, self.inputs.refs))
                         if (self.last_js_stamp not in buf if exact else not buf)]
            reason = "stale input: " + (", ".join(stale) or "no usable inputs")
            refs = self.inputs.refs
            if (self.params["sync"] == "exact" and refs and not self._sync_hint_logged
                    and self.last_js_stamp not in refs):
                self._sync_hint_logged = True
                self.get_logger().warn(
                    f"{self.ref_topic}: references stamped t={ns_to_s(max(refs)):.3f} s "
                    f"are ignored: sync is 'exact' and no reference carries the joint state's "
                    f"stamp t={ns_to_s(self.last_js_stamp):.3f} s; for a source that does not "
                    "stamp in step (wall-clock stamps) set sync:=latest")
            if now - self.stale_wall >= timeout:  # zero torque once per timeout, not per tick
                if self.stale_wall < self.js_wall:  # said once per outage (the diagnostic stays)
                    self.get_logger().error(f"{reason}: zero torque until input returns")
                self.stale_wall = now
                self.diag.set(ERROR, reason, zero_torque=True)
                self._answer(self.last_js_stamp, self.zero)
        self.diag.tick()


def main(args: list[str] | None = None) -> int:
    """Run the controller node (``ros2 run spacemanip_ros controller``)."""
    return run_node(ControllerNode, args, PARAMS, "controller")


if __name__ == "__main__":
    raise SystemExit(main())
