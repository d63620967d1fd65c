"""
Simulator node (lifecycle): integrates the free-floating plant and publishes its state.

Publishes ``/clock`` (unless ``publish_clock`` is false), ``joint_states`` (position, velocity,
and the effort applied over the period that ended at the stamp), ``base/odom`` (base CoM pose in
``world_frame``, body twist in ``<prefix>base_link``), ``/tf`` (world -> every link, stamped with
the state's time), ``/tf_static`` (fixed joints), the latched ``robot_description`` (the URDF in
use), ``robot/markers`` and ``/diagnostics``; applies the latest ``effort_controller/commands``
with zero-order hold. Robot topics are relative (``__ns`` moves them); ``/clock``, ``/tf``,
``/tf_static`` and ``/diagnostics`` are global. The simulator is the clock source: it runs on
its own time and ignores ``use_sim_time`` (said in the log).

Modes:

* ``lockstep``: publish the state at ``t_k`` (all stamps and ``/clock`` = ``t_k``), then advance
  only when the command computed from that state arrives (its layout label carries ``t_k``; an
  unlabelled command from a third-party controller is taken as the answer too). A state without
  an answer is published again every ``resend_period``; after ``command_timeout`` the step is
  taken with zero torque and reported.
* ``realtime``: a wall-clock timer at ``dt``; the latest command is held, zero torque once it is
  older than ``command_timeout`` (by arrival, or by the stamp of the state it answers);
  ticks that start later than their deadline are counted. With ``wait_for_subscribers`` the
  timer starts at the first command (the state at t = 0 is re-sent until then).
"""

from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

import spacemanip_ros as sm
from spacemanip_ros.core.measurement import SensorActuator

from .convert import (
    InputError,
    parse_command,
    pose_from_msg,
    s_to_ns,
)
from .node_config import SimulatorConfig, sensor_model
from .outputs import ERROR, LEVELS, OK, SEVERITY, WARN, plumbing
from .param_tables import SIMULATOR_PARAMS
from .params import ignore_sim_time
from .process import configured, run_node
from .qos import QOS_NEWEST, QOS_STREAM
from .setup_model import initial_state, load_scenario_param, urdf_text
from .sim_outputs import SimulatorOutputs
from .sim_run import Note, SimulatorRun, StartGate
from .stepping import Stepper

COMMAND_TOPIC = "effort_controller/commands"
#: Wall-clock timers: the simulator's loop and watchdogs never wait for a /clock.
STEADY = RosClock(clock_type=ClockType.STEADY_TIME)

#: The parameter table (``param_tables.py``; ``--help`` prints it).
PARAMS = SIMULATOR_PARAMS
#: The log call of each kind of status line (``sim_run.Note.log_as``): rclpy binds a call's
#: severity and throttle to its site, so each kind has a call of its own.
LOG_CALLS = {
    "info": lambda log, line: log.info(line),
    "warn": lambda log, line: log.warn(line),
    "error": lambda log, line: log.error(line),
    "timeout": lambda log, line: log.error(line, throttle_duration_sec=1.0),
    "bad command": lambda log, line: log.error(line, throttle_duration_sec=1.0),
}


class SimulatorNode(LifecycleNode):
    """Lifecycle node wrapping :class:`spacemanip_ros.Plant`."""

    def __init__(self) -> None:
        super().__init__("simulator")
        ignore_sim_time(self, "the simulator is the clock source (it publishes /clock) and "
                        "runs on its own time")
        self.params, self.out, self.diag = plumbing(self, PARAMS, "spacemanip_ros: simulator")
        #: Completes when the run reached its duration (ends the process if exit_at_end).
        self.done = Future()
        self._timers: list = []
        self.rt_timer = None  # the realtime clock, once started
        self.stepper: Stepper | None = None  # the stepping rule, from configure on

    # ---- lifecycle ------------------------------------------------------------------------

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the model and initial state; create publishers, subscriptions, services."""
        p = self.params
        try:
            config = SimulatorConfig.from_params(p.values)
            self.robot, self.dt = config.robot, config.dt
            plant = sm.Plant(self.robot, config.phi0, config.dphi0, config.substep,
                             dynamics=config.dynamics)
            sensor = SensorActuator(sensor_model(p.values), self.robot)
            urdf = urdf_text(p.values, self.robot)
        except (ValueError, OSError) as exc:  # SpacemanipError is a ValueError
            self.get_logger().error(f"configure failed: {exc}")
            self.diag.set(ERROR, f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.dt_ns = s_to_ns(self.dt)
        self.stepper = Stepper(p["mode"], self.dt_ns, self.robot.n_arm)
        self.run = SimulatorRun(plant, sensor, self.stepper, self.dt, config.n_steps,
                                config.brake)
        self.run.restart(time.monotonic())
        self._g_desired: np.ndarray | None = None
        self.outputs = SimulatorOutputs(self, self.out, self.robot, urdf, p.values)
        # Realtime: the newest command, best effort (qos.QOS_NEWEST); lockstep: every answer.
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, COMMAND_TOPIC, self._on_command,
            QOS_NEWEST if p["mode"] == "realtime" else QOS_STREAM)
        self.cmd_topic = self.sub_cmd.topic_name
        self.sub_desired = self.create_subscription(PoseStamped, "ee/desired_pose",
                                                    self._on_desired, QOS_STREAM)
        self.srv_reset = self.create_service(Trigger, "~/reset", self._on_reset)
        return configured(self, config.summary(
            p["mode"], f"'{self.outputs.world}' -> '{self.outputs.base_frame}'",
            self.outputs.pub_tf is not None))

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start the loop (after the subscribers are matched, if asked to wait)."""
        self._started = False
        self._timers.append(self.create_timer(0.01, self._watch, clock=STEADY))
        self.gate = StartGate(self.params["wait_for_subscribers"],
                              self.outputs.pub_js.topic_name, self.cmd_topic)
        self.diag.set(OK, "waiting for subscribers")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop stepping; the state is kept."""
        self._stop_timers()
        self.diag.set(WARN, "inactive")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy publishers, subscriptions and services."""
        self._stop_timers()
        self.outputs.destroy()
        self.destroy_subscription(self.sub_cmd)
        self.destroy_subscription(self.sub_desired)
        self.destroy_service(self.srv_reset)
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop stepping."""
        self._stop_timers()
        return TransitionCallbackReturn.SUCCESS

    def _stop_timers(self) -> None:
        for tmr in self._timers:
            self.destroy_timer(tmr)
        self._timers = []
        self.rt_timer = None
        if self.stepper is not None:
            self.stepper.stop_clock()

    # ---- loop -----------------------------------------------------------------------------

    def _ready(self) -> bool:
        """Return True once the run may start; else say what it waits for (every 5 s)."""
        if not self.out.ready():
            what = (f"waiting for '{self.params['wait_for_recorder']}' to subscribe to "
                    f"{', '.join(self.out.unmatched())} (wait_for_recorder)")
        else:
            what = self.gate.waiting_for(self.outputs.step_outputs(),
                                         self.sub_cmd.get_publisher_count())
        if not what:
            return True
        if self.gate.log_due(time.monotonic()):
            self.get_logger().info(what)
        self.diag.set(OK, "waiting for subscribers", waiting_for=what)
        return False

    def _watch(self) -> None:
        """Wall-clock watchdog: start, lockstep resend/timeout, diagnostics."""
        now = time.monotonic()
        if not self._started:
            if not self._ready():
                self.diag.tick()
                return
            self._started = True
            self.run.run_wall = now
            line, clock_now = self.gate.start(self.params["mode"])
            self.get_logger().info(line)
            self.diag.values.pop("waiting_for", None)
            self.diag.set(OK, "running")
            if clock_now:  # else at the first command (StartGate.start)
                self._start_realtime()
            self._publish_state()
        else:
            action = self.stepper.watch(now, self.params["command_timeout"],
                                        self.params["resend_period"])
            if action == "timeout":
                self._note(self.run.timeout(now - self.stepper.state_wall,
                                            self.params["command_timeout"], self.cmd_topic))
                self._advance(np.zeros(self.robot.n_arm))
            elif action == "resend":
                self._note(self.run.resend(self.diag.level == OK, self.cmd_topic))
                self._publish_state(resend=True)
        self.diag.values.update(self.run.values())
        self.diag.tick()

    def _note(self, note: Note | None) -> None:
        """Log and diagnose a status the run reports (:mod:`.sim_run` decides them)."""
        if note is None:
            return
        if note.log:
            LOG_CALLS[note.log_as or SEVERITY[note.level]](self.get_logger(), note.log)
        self.diag.set(LEVELS[note.level], note.message, **note.values)

    def _start_realtime(self) -> None:
        if self.params["mode"] == "realtime":
            self.stepper.start_clock()
            self.run.run_wall = time.monotonic()
            self.rt_timer = self.create_timer(self.dt, self._realtime_tick, clock=STEADY)
            self._timers.append(self.rt_timer)

    def _realtime_tick(self) -> None:
        """Take one real-time step (the rule and the deadline count: :class:`.Stepper`)."""
        now, timeout = time.monotonic(), self.params["command_timeout"]
        tick = self.stepper.tick(now, timeout)
        self._note(self.run.tick(tick, self.diag.level == OK, timeout, self.cmd_topic))
        self._advance(tick.tau)
        self._note(self.run.deadlines(now, self.diag.level == OK, self.diag.message))

    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            tau, stamp = parse_command(msg, self.robot.n_arm, self.cmd_topic)
        except InputError as exc:
            self._note(self.run.command(str(exc), self._started, self.diag.message))
            tau, stamp = np.zeros(self.robot.n_arm), None
        else:
            self._note(self.run.command("", self._started, self.diag.message))
        action = self.stepper.command(tau, stamp, time.monotonic())
        if action == "step":
            self._advance(tau)
        elif action == "start":  # realtime: the first answer
            self.get_logger().info("first command: stepping")
            self._start_realtime()

    def _advance(self, tau: np.ndarray) -> None:
        """Step the plant by dt holding ``tau``; publish the next state or finish."""
        step = self.run.advance(tau, self.params["progress_period"])
        if step.failed:
            self._fail(step.failed)
            return
        if step.stopped:
            self._finish(step.stopped)
            return
        self._note(step.note)
        if step.progress:
            self.get_logger().info(step.progress)
        if step.end:
            self._finish()
            return
        self._publish_state()

    def _publish_state(self, resend: bool = False) -> None:
        stamp_ns = self.stepper.stamp_ns
        failed = self.outputs.state(stamp_ns, *self.run.measure(resend), self.run.tau_applied)
        if failed:
            self._fail(failed)
            return
        self.stepper.published(time.monotonic(), resend)
        self.diag.stamp_ns = stamp_ns
        if not resend:
            self.outputs.markers(stamp_ns, self.run.plant.phi, self._g_desired,
                                 self.params["marker_period"])

    def _fail(self, reason: str) -> None:
        """Stop stepping on an error; a bounded run then ends its process with status 1."""
        self._note(Note("ERROR", reason, reason))
        self._stop_timers()
        if self.params["exit_at_end"] and self.run.n_steps is not None and not self.done.done():
            self.done.set_result(False)

    def _finish(self, stopped: str = "") -> None:
        """End the run: at its duration, or early (``stopped``) when the plant left its range."""
        self._stop_timers()
        if stopped:
            self.get_logger().warn(f"stopped early: {stopped}")
        end = self.run.summary(time.monotonic(), self.cmd_topic, stopped)
        for line in end.lines:
            self.get_logger().info(line)
        self.diag.values.update(end.values)
        for note in end.notes:
            self._note(note)
        self.diag.publish()
        if self.params["exit_at_end"] and not self.done.done():
            self.done.set_result(end.ok)

    # ---- viewers and services -------------------------------------------------------------

    def _on_desired(self, msg: PoseStamped) -> None:
        try:
            self._g_desired = pose_from_msg(msg.pose, self.sub_desired.topic_name, "pose")
        except InputError as exc:
            self.get_logger().warn(str(exc), throttle_duration_sec=5.0)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        try:
            self.run.reset(*initial_state(self.params.values, self.robot,
                                          load_scenario_param(self.params.values)))
        except ValueError as exc:
            response.success, response.message = False, f"reset failed: {exc}"
            return response
        running = self._started and bool(self._timers) and not self.run.finished
        self.run.restart(time.monotonic())
        self.outputs.next_marker_ns = 0
        if self._started:
            if not running:
                self._timers.append(self.create_timer(0.01, self._watch, clock=STEADY))
                self._start_realtime()
            self._publish_state()
        self.get_logger().info("reset to the initial state, t = 0")
        response.success, response.message = True, "reset to the initial state, t = 0"
        return response


def main(args: list[str] | None = None) -> int:
    """Run the simulator node (``ros2 run spacemanip_ros simulator``); 1 if the run failed."""
    return run_node(SimulatorNode, args, PARAMS, "simulator")


if __name__ == "__main__":
    raise SystemExit(main())
