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

import math
import time

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.parameter import Parameter
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

import spacemanip_ros as sm
from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.core.measurement import SIGMA_FIELDS, SensorActuator, SensorActuatorModel

from .convert import (
    InputError,
    joint_state_msg,
    ns_to_time,
    odom_msg,
    parse_command,
    pose_from_msg,
    pose_to_msg,
    s_to_ns,
)
from .frames import TfTree, tf_message_type
from .outputs import ERROR, OK, WARN, plumbing
from .param_tables import SIMULATOR_PARAMS
from .process import configured, run_node
from .qos import QOS_LATCHED, QOS_NEWEST, QOS_STREAM, QOS_TF, QOS_TF_STATIC
from .setup_model import from_scenario, initial_state, load_model, load_scenario_param
from .stepping import Stepper

COMMAND_TOPIC = "effort_controller/commands"
#: Wall-clock timers: the simulator's loop and watchdogs never wait for a /clock.
STEADY = RosClock(clock_type=ClockType.STEADY_TIME)

#: The parameter table (``param_tables.py``; ``--help`` prints it).
PARAMS = SIMULATOR_PARAMS


def sensor_model(values: dict) -> SensorActuatorModel:
    """Return the measurement model of the ``measurement.*`` parameters."""
    return SensorActuatorModel(
        **{name: values[f"measurement.{name}"] for name in SIGMA_FIELDS},
        delay_steps=values["measurement.delay_steps"],
        torque_scale=tuple(values["measurement.torque_scale"] or ()),
        torque_bias=tuple(values["measurement.torque_bias"] or ()),
        seed=values["measurement.seed"])


TRIAD_LENGTH = 0.3
TRIAD_COLOURS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


class SimulatorNode(LifecycleNode):
    """Lifecycle node wrapping :class:`spacemanip_ros.Plant`."""

    def __init__(self) -> None:
        super().__init__("simulator")
        if self.get_parameter("use_sim_time").value:
            self.get_logger().warn("use_sim_time:=true ignored: the simulator is the clock "
                                   "source (it publishes /clock) and runs on its own time")
            self.set_parameters([Parameter("use_sim_time", value=False)])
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
            scen = load_scenario_param(p.values)
            self.robot = load_model(p.values, scen, "plant_masses", "plant")
            self.phi0, self.dphi0 = initial_state(p.values, self.robot, scen)
            self.dt = from_scenario(p["dt"], scen, "dt", D.DT)
            substep = from_scenario(p["substep"], scen, "substep", D.SUBSTEP)
            duration = from_scenario(p["duration"], scen, "duration", 0.0)
            self.n_steps = int(round(duration / self.dt)) if duration > 0.0 else None
            dynamics = from_scenario(p["dynamics"], scen, "plant_dynamics", D.DYNAMICS)
            self.plant = sm.Plant(self.robot, self.phi0, self.dphi0, substep, dynamics=dynamics)
            self.sensor = SensorActuator(sensor_model(p.values), self.robot)
            self.urdf = p["robot_description"] or self._read_urdf(self.robot.urdf_path)
        except (ValueError, OSError) as exc:  # SpacemanipError is a ValueError
            self.get_logger().error(f"configure failed: {exc}")
            self.diag.set(ERROR, f"configure failed: {exc}")
            return TransitionCallbackReturn.FAILURE
        self.dt_ns = s_to_ns(self.dt)
        self.stepper = Stepper(p["mode"], self.dt_ns, self.robot.n_arm)
        self.names = list(self.robot.arm_joint_names)
        self.box_links = [n for n, li in self.robot.links.items() if li.box_size is not None]
        self.brake = (p["limit_action"] == "brake" or p["limit_action"] is None and not scen
                      and self.n_steps is None)
        self.world, self.prefix = p["world_frame"], p["frame_prefix"]
        self._g_desired: np.ndarray | None = None
        self._reset_counters()
        self.pub_clock = (self.out.publisher(Clock, "/clock", QOS_STREAM)
                          if p["publish_clock"] else None)
        self.pub_js = self.out.publisher(JointState, "joint_states", QOS_STREAM)
        self.pub_odom = self.out.publisher(Odometry, "base/odom", QOS_STREAM)
        self.pub_markers = self.out.publisher(MarkerArray, "robot/markers", QOS_STREAM)
        # Latched and static outputs: not gated on a recorder (a late subscriber gets them).
        self.pub_description = self.create_publisher(String, "robot_description", QOS_LATCHED)
        self.pub_description.publish(String(data=self.urdf))
        self._make_tf()
        # Realtime holds the newest command (best effort, QOS_NEWEST: a reliable reader would
        # hold every later command behind a lost one until the controller's writer repairs
        # it, seconds after a partition heals); lockstep needs the answer to each state.
        self.sub_cmd = self.create_subscription(
            Float64MultiArray, COMMAND_TOPIC, self._on_command,
            QOS_NEWEST if p["mode"] == "realtime" else QOS_STREAM)
        self.cmd_topic = self.sub_cmd.topic_name
        self.sub_desired = self.create_subscription(PoseStamped, "ee/desired_pose",
                                                    self._on_desired, QOS_STREAM)
        self.srv_reset = self.create_service(Trigger, "~/reset", self._on_reset)
        return configured(
            self, f"{self.robot.n_arm}-joint arm, dt={self.dt} s, mode={p['mode']}, "
            f"steps={self.n_steps if self.n_steps is not None else 'unbounded'}, frames "
            f"'{self.world}' -> '{self.base_frame}', TF {'on' if self.pub_tf else 'off'}, "
            f"velocity limit: {'brake' if self.brake else 'stop'}")

    def _make_tf(self) -> None:
        """Create /tf and /tf_static publishers (and publish the static part), if possible."""
        self.pub_tf = self.pub_tf_static = None
        self.base_frame = self.prefix + self.robot.body_groups[0][0]
        self.tf_type = tf_message_type() if self.params["publish_tf"] else None
        if self.tf_type is None:
            if self.params["publish_tf"]:
                self.get_logger().warn("tf2_msgs not importable: no /tf (run scripts/"
                                       "build_interfaces.sh, or install ros-jazzy-tf2-msgs)")
            return
        try:
            self.tf_tree = TfTree(self.robot, self.prefix, self.world)
        except ValueError as exc:
            self.get_logger().warn(f"no /tf: {exc}")
            return
        self.pub_tf = self.create_publisher(self.tf_type, "/tf", QOS_TF)
        self.pub_tf_static = self.create_publisher(self.tf_type, "/tf_static", QOS_TF_STATIC)
        self.pub_tf_static.publish(self.tf_type(transforms=self.tf_tree.static(0)))

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Start the loop (after the subscribers are matched, if asked to wait)."""
        self._started = False
        self._timers.append(self.create_timer(0.01, self._watch, clock=STEADY))
        self._wait_logged = -math.inf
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
        self.out.remove(*(p for p in (self.pub_clock, self.pub_js, self.pub_odom,
                                      self.pub_markers) if p is not None))
        for pub in (self.pub_description, self.pub_tf, self.pub_tf_static):
            if pub is not None:
                self.destroy_publisher(pub)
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

    def _reset_counters(self) -> None:
        self.stepper.restart()
        self.tau_applied = np.zeros(self.robot.n_arm)
        self.finished = False
        self.bad_commands = self.good_commands = 0
        self.next_marker_ns = 0
        self.run_wall = time.monotonic()
        self.braking = False

    @property
    def k(self) -> int:
        """The current step (its state is published or about to be)."""
        return self.stepper.k

    def _ready(self) -> bool:
        if not self.out.ready():
            self._log_wait(f"waiting for '{self.params['wait_for_recorder']}' to subscribe to "
                           f"{', '.join(self.out.unmatched())} (wait_for_recorder)")
            return False
        want = self.params["wait_for_subscribers"]
        if want <= 0:
            return True
        nodes = set()
        # Every output of a step that a subscriber already asked for (a TF viewer, a test's
        # probe): volatile topics, so what is published before the match is lost to it.
        for pub in (self.pub_js, self.pub_odom, self.pub_tf):
            if pub is None:
                continue
            infos = self.get_subscriptions_info_by_topic(pub.topic_name)
            matched = pub.get_subscription_count()
            if matched < len(infos):
                self._log_wait(f"waiting for {len(infos) - matched} discovered subscriptions "
                               f"of {pub.topic_name} to match")
                return False
            if pub is self.pub_js:  # every consumer of the state reads joint_states
                nodes.update(f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos)
        commands = self.sub_cmd.get_publisher_count()
        if len(nodes) >= want and commands >= 1:
            return True
        self._log_wait(f"waiting for {want} subscriber nodes on {self.pub_js.topic_name} "
                       f"(have {len(nodes)}: "
                       f"{', '.join(sorted(nodes)) or 'none'}) and a publisher on "
                       f"{self.cmd_topic} (have {commands}); wait_for_subscribers:=0 starts "
                       "at once")
        return False

    def _log_wait(self, what: str) -> None:
        """Log what the start waits for (every 5 s) and report it in the diagnostic."""
        now = time.monotonic()
        if now - self._wait_logged >= 5.0:
            self._wait_logged = now
            self.get_logger().info(what)
        self.diag.set(OK, "waiting for subscribers", waiting_for=what)

    def _watch(self) -> None:
        """Wall-clock watchdog: start, lockstep resend/timeout, diagnostics."""
        now = time.monotonic()
        if not self._started:
            if not self._ready():
                self.diag.tick()
                return
            self._started = True
            self.run_wall = now
            first = self.params["mode"] == "realtime" and self.params["wait_for_subscribers"] > 0
            self.get_logger().info("subscribers matched: " + (
                "the clock starts at the first command" if first else "stepping"))
            self.diag.values.pop("waiting_for", None)
            self.diag.set(OK, "running")
            # Realtime in a closed loop (wait_for_subscribers) starts its clock at the first
            # answer (the state is re-sent till then, see _publish_state): a controller may
            # publish nothing for a while (its outputs wait for the recorder), and the run
            # would start uncontrolled. Alone: at once.
            if self.params["wait_for_subscribers"] <= 0:
                self._start_realtime()
            self._publish_state()
        else:
            action = self.stepper.watch(now, self.params["command_timeout"],
                                        self.params["resend_period"])
            if action == "timeout":
                self._report_timeout(now - self.stepper.state_wall)
                self._advance(np.zeros(self.robot.n_arm))
            elif action == "resend":
                if not self.stepper.commanded and self.diag.level == OK:
                    what = (f"waiting for a command on {self.cmd_topic} "
                            f"(t={self.k * self.dt:.3f} s)")
                    self.get_logger().info(what)
                    self.diag.set(WARN, what)
                self._publish_state(resend=True)
        self.diag.values.update(t=f"{self.k * self.dt:.6f}", step=self.k,
                                missed_deadlines=self.stepper.missed_deadlines,
                                command_timeouts=self.stepper.command_timeouts,
                                bad_commands=self.bad_commands)
        self.diag.tick()

    def _report_timeout(self, age: float) -> None:
        msg = (f"{self.cmd_topic}: no command for t={self.k * self.dt:.3f} s for {age:.2f} s "
               f"(command_timeout {self.params['command_timeout']} s): zero torque")
        self.get_logger().error(msg, throttle_duration_sec=1.0)
        self.diag.set(ERROR, "command timeout: zero torque",
                      command_timeouts=self.stepper.command_timeouts)

    def _start_realtime(self) -> None:
        if self.params["mode"] == "realtime":
            self.stepper.start_clock()
            self.run_wall = time.monotonic()
            self.rt_timer = self.create_timer(self.dt, self._realtime_tick, clock=STEADY)
            self._timers.append(self.rt_timer)

    def _realtime_tick(self) -> None:
        """Take one real-time step (the rule and the deadline count: :class:`.Stepper`)."""
        now = time.monotonic()
        tick = self.stepper.tick(now, self.params["command_timeout"])
        if tick.timed_out:
            self._report_timeout(tick.age)
        elif tick.no_command_yet and self.diag.level == OK:
            self.diag.set(WARN, f"waiting for a command on {self.cmd_topic}: zero torque")
        self._advance(tick.tau)
        miss_wall = self.stepper.miss_wall
        if miss_wall == now and self.diag.level == OK:
            self.diag.set(WARN, "missed real-time deadlines",
                          missed_deadlines=self.stepper.missed_deadlines)
        elif self.diag.message == "missed real-time deadlines" and now - miss_wall > 1.0:
            self.diag.set(OK, "running")  # on time again for a second

    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            tau, stamp = parse_command(msg, self.robot.n_arm, self.cmd_topic)
        except InputError as exc:
            self.bad_commands += 1
            self.get_logger().error(f"{exc}: zero torque", throttle_duration_sec=1.0)
            self.diag.set(ERROR, f"bad command: {exc}", bad_commands=self.bad_commands)
            tau, stamp = np.zeros(self.robot.n_arm), None
        else:
            self.good_commands += 1
            if self._started and not self.braking and self.diag.message.startswith(
                    ("waiting for a command", "command timeout", "bad command")):
                self.diag.set(OK, "running")  # the command's absence or fault has ended
        action = self.stepper.command(tau, stamp, time.monotonic())
        if action == "step":
            self._advance(tau)
        elif action == "start":  # realtime: the first answer
            self.get_logger().info("first command: stepping")
            self._start_realtime()

    def _advance(self, tau: np.ndarray) -> None:
        """Step the plant by dt holding ``tau``; publish the next state or finish."""
        self.stepper.awaiting = False
        if self.braking:
            tau = np.zeros(self.robot.n_arm)
        tau = self.sensor.actuate(tau)
        try:
            self.plant.step(tau, self.dt)
        except ValueError as exc:
            self._fail(f"plant step failed: {exc}")
            return
        self.tau_applied = np.array(tau, dtype=float)
        self.stepper.stepped()
        stopped = self.plant.out_of_range()  # the offline closed loop's rule, same step
        if stopped and not (self.brake and np.all(np.isfinite(self.plant.dphi))):
            self._finish(stopped)
            return
        self._brake_status(stopped)
        period = self.params["progress_period"]
        if period > 0.0 and self.k % max(1, round(period / self.dt)) == 0:
            total = f" / {self.n_steps * self.dt:.2f}" if self.n_steps is not None else ""
            self.get_logger().info(f"t = {self.k * self.dt:.2f}{total} s")
        if self.n_steps is not None and self.k >= self.n_steps:
            self._finish()
            return
        self._publish_state()

    def _brake_status(self, over: str) -> None:
        """limit_action brake: zero torque while a joint is over its velocity limit."""
        if over and not self.braking:
            self.get_logger().error(f"{over}: braking (zero torque until back under limits)")
            self.diag.set(ERROR, f"braking: {over}")
        elif self.braking and not over:
            self.get_logger().info("joint velocities back under their limits: commands applied")
            self.diag.set(OK, "running")
        self.braking = bool(over)

    def _publish_state(self, resend: bool = False) -> None:
        stamp_ns = self.k * self.dt_ns
        if not resend:  # the measurement of instant k, once (a re-send repeats it)
            self._measured = self.sensor.measure(self.k, self.plant.phi, self.plant.dphi)
        phi, dphi = self._measured
        try:
            g_s0 = sm.base_pose(self.robot, phi[:6])
            V_b = sm.base_body_twist(self.robot, phi[:6], dphi[:6])
        except sm.SingularBaseError as exc:
            self._fail(f"base coordinates singular: {exc}")
            return
        if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(dphi))
                and np.all(np.isfinite(g_s0)) and np.all(np.isfinite(V_b))):
            self._fail("non-finite plant state")
            return
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=ns_to_time(stamp_ns)))
        self.pub_js.publish(joint_state_msg(self.names, phi[6:], dphi[6:], self.tau_applied,
                                            stamp_ns))
        self.pub_odom.publish(odom_msg(g_s0, V_b, stamp_ns, self.world, self.base_frame))
        if self.pub_tf is not None:
            self.pub_tf.publish(self.tf_type(transforms=self.tf_tree.dynamic(g_s0, phi[6:],
                                                                             stamp_ns)))
        self.stepper.published(time.monotonic(), resend)
        self.diag.stamp_ns = stamp_ns
        if not resend:
            period = self.params["marker_period"]
            if period > 0.0 and stamp_ns >= self.next_marker_ns:
                self.next_marker_ns = stamp_ns + s_to_ns(period)
                self.pub_markers.publish(self._markers(self.plant.phi, stamp_ns))

    @staticmethod
    def _read_urdf(path: str) -> str:
        with open(path, encoding="utf-8") as f:
            return f.read()

    def _fail(self, reason: str) -> None:
        """Stop stepping on an error; a bounded run then ends its process with status 1."""
        self.get_logger().error(reason)
        self.diag.set(ERROR, reason)
        self._stop_timers()
        if self.params["exit_at_end"] and self.n_steps is not None and not self.done.done():
            self.done.set_result(False)

    def _finish(self, stopped: str = "") -> None:
        """End the run: at its duration, or early (``stopped``) when the plant left its range."""
        self.finished = True
        self._stop_timers()
        if stopped:
            self.get_logger().warn(f"stopped early: {stopped}")
        self.get_logger().info(f"finished: {self.k} steps, t={self.k * self.dt:.6f} s, "
                               f"command timeouts {self.stepper.command_timeouts}, missed "
                               f"deadlines {self.stepper.missed_deadlines}")
        wall = time.monotonic() - self.run_wall
        stats = {"loop_rate_hz": f"{self.k / wall:.1f}"}
        if self.stepper.latencies:
            lat = np.array(self.stepper.latencies) * 1e3
            stats.update(latency_median_ms=f"{np.median(lat):.3f}",
                         latency_p99_ms=f"{np.percentile(lat, 99):.3f}")
        self.get_logger().info("timing: " + ", ".join(f"{k} {v}" for k, v in stats.items()))
        self.diag.values.update(step=self.k, t=f"{self.k * self.dt:.6f}", **stats)
        if stopped:
            self.diag.set(WARN, f"stopped early: {stopped}")
        else:
            self.diag.set(OK, "finished")
        refused_all = self.bad_commands > 0 and self.good_commands == 0
        if refused_all:  # a run on zero torque throughout is no result: said, status 1
            reason = (f"every command was refused ({self.bad_commands} bad commands on "
                      f"{self.cmd_topic}): the run took zero torque throughout")
            self.get_logger().error(reason)
            self.diag.set(ERROR, reason)
        self.diag.publish()
        if self.params["exit_at_end"] and not self.done.done():
            self.done.set_result(not refused_all)

    # ---- viewers and services -------------------------------------------------------------

    def _on_desired(self, msg: PoseStamped) -> None:
        try:
            self._g_desired = pose_from_msg(msg.pose, self.sub_desired.topic_name, "pose")
        except InputError as exc:
            self.get_logger().warn(str(exc), throttle_duration_sec=5.0)

    def _markers(self, phi: np.ndarray, stamp_ns: int) -> MarkerArray:
        stamp = ns_to_time(stamp_ns)
        poses = sm.link_poses(self.robot, phi)
        out = MarkerArray()
        for i, name in enumerate(self.box_links):
            info = self.robot.links[name]
            m = Marker(ns="links", id=i, type=Marker.CUBE, action=Marker.ADD)
            m.header.frame_id, m.header.stamp = self.world, stamp
            pose_to_msg(poses[name] @ info.g_link_visual, m.pose)
            m.scale.x, m.scale.y, m.scale.z = (float(s) for s in info.box_size)
            m.color.r, m.color.g, m.color.b, m.color.a = 0.7, 0.7, 0.75, 0.8
            out.markers.append(m)
        frames = [("actual", poses[self.robot.output_frame])]
        if self._g_desired is not None:
            frames.append(("desired", self._g_desired))
        for ns, g in frames:
            for axis, colour in enumerate(TRIAD_COLOURS):
                m = Marker(ns=ns, id=axis, type=Marker.ARROW, action=Marker.ADD)
                m.header.frame_id, m.header.stamp = self.world, stamp
                m.pose.orientation.w = 1.0
                tip = g[:3, 3] + TRIAD_LENGTH * g[:3, axis]
                m.points = [Point(x=float(g[0, 3]), y=float(g[1, 3]), z=float(g[2, 3])),
                            Point(x=float(tip[0]), y=float(tip[1]), z=float(tip[2]))]
                m.scale.x, m.scale.y, m.scale.z = 0.02, 0.04, 0.06
                m.color.r, m.color.g, m.color.b = colour
                m.color.a = 1.0 if ns == "actual" else 0.5
                out.markers.append(m)
        return out

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        try:
            self.phi0, self.dphi0 = initial_state(self.params.values, self.robot,
                                                  load_scenario_param(self.params.values))
            self.plant.reset(self.phi0, self.dphi0)
            self.sensor.reset()
        except ValueError as exc:
            response.success, response.message = False, f"reset failed: {exc}"
            return response
        running = self._started and bool(self._timers) and not self.finished
        self._reset_counters()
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
