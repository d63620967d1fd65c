"""
The simulator's run, without ROS: when it may start, how a step goes, what it reports, its end.

* Start (``wait_for_subscribers``): this many distinct nodes subscribe to ``joint_states``,
  every discovered subscription of the step's outputs is matched, and a command publisher is
  there; what the start still waits for is logged every 5 s.
* A step: the command (zero torque while braking) through the actuator model, the plant
  stepped by ``dt``, the range check, a progress line every ``progress_period``, the end at
  the run's duration. The state published is the sensor model's measurement of step ``k``
  (a re-send repeats it).
* Commands are counted, good and bad; a good one ends a status that said a command was
  missing, late or bad.
* A joint over its URDF velocity limit stops the run (as the offline loop does), or, with
  ``limit_action: brake``, applies zero torque until the joints are back under their limits;
  a non-finite state always stops it.
* The end: the summary line and timing, and whether the run is a result (not when every
  command was refused: it ran on zero torque throughout).

The simulator node feeds it what the graph shows, wall times (``time.monotonic()``) and the
plant's checks, and acts on its answers (log, diagnose, stop); the stepping rule itself is
:class:`.stepping.Stepper`. Tested in process (``test/unit/nodes/test_sim_run.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from spacemanip_ros.core.measurement import SensorActuator
from spacemanip_ros.core.plant import Plant

from .stepping import Stepper, Tick

#: Wall seconds between two log lines of what the start waits for.
WAIT_LOG_PERIOD = 5.0
#: Statuses a good command ends (its absence or fault is over).
COMMAND_STATUSES = ("waiting for a command", "command timeout", "bad command")
MISSED = "missed real-time deadlines"
#: Wall seconds on time after which a missed-deadline status ends.
ON_TIME = 1.0


@dataclass(frozen=True)
class Note:
    """A status to report: the diagnostic (level, message, values) and a log line ("": none)."""

    level: str  # OK, WARN or ERROR
    message: str
    log: str = ""
    #: The log line's kind: info, warn, error ("": the level's), or timeout or bad command
    #: (each at most once a second); the node logs each kind from a call of its own.
    log_as: str = ""
    values: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Output:
    """One output of a step as the graph shows it."""

    topic: str
    matched: int  # subscriptions the publisher has matched
    subscribers: tuple[str, ...]  # node (``namespace/name``) of each discovered subscription


class StartGate:
    """
    Whether the simulator may start stepping (``wait_for_subscribers``, module docstring).

    :param want: Distinct subscriber nodes needed on ``js_topic`` (0: start at once).
    :param js_topic: Resolved name of the joint-state output.
    :param cmd_topic: Resolved name of the command input.
    """

    def __init__(self, want: int, js_topic: str, cmd_topic: str) -> None:
        self.want, self.js_topic, self.cmd_topic = want, js_topic, cmd_topic
        self.logged = -math.inf

    def waiting_for(self, outputs: list[Output], commands: int) -> str | None:
        """Return what the start waits for (``commands``: command publishers), None: start."""
        if self.want <= 0:
            return None
        nodes: set[str] = set()
        for out in outputs:
            if out.matched < len(out.subscribers):
                return (f"waiting for {len(out.subscribers) - out.matched} discovered "
                        f"subscriptions of {out.topic} to match")
            if out.topic == self.js_topic:  # every consumer of the state reads joint_states
                nodes.update(out.subscribers)
        if len(nodes) >= self.want and commands >= 1:
            return None
        return (f"waiting for {self.want} subscriber nodes on {self.js_topic} (have "
                f"{len(nodes)}: {', '.join(sorted(nodes)) or 'none'}) and a publisher on "
                f"{self.cmd_topic} (have {commands}); wait_for_subscribers:=0 starts at once")

    def start(self, mode: str) -> tuple[str, bool]:
        """
        Return the start's log line, and whether a realtime clock starts now.

        Realtime in a closed loop (``wait_for_subscribers``) starts its clock at the first
        answer (the state is re-sent till then): a controller may publish nothing for a while
        (its outputs wait for the recorder), and the run would start uncontrolled. Alone: at
        once.
        """
        first = mode == "realtime" and self.want > 0
        return ("subscribers matched: " + ("the clock starts at the first command" if first
                                           else "stepping"), self.want <= 0)

    def log_due(self, now: float) -> bool:
        """Return True when what the start waits for is to be logged at ``now`` (every 5 s)."""
        if now - self.logged < WAIT_LOG_PERIOD:
            return False
        self.logged = now
        return True


@dataclass(frozen=True)
class Summary:
    """The end of a run: its log lines, diagnostic values and statuses, in order."""

    lines: list[str]
    values: dict[str, object]
    notes: list[Note]
    ok: bool  # a result (not: every command refused, a run on zero torque throughout)


@dataclass(frozen=True)
class Step:
    """What a step did: ``failed`` (the plant refused it) or the range check, progress, end."""

    failed: str = ""  # the plant step raised: the run fails
    stopped: str = ""  # the plant left its range: the run ends early, for this reason
    note: Note | None = None  # braking, or back under the limits
    progress: str | None = None  # the progress line due at this step
    end: bool = False  # the run's duration is reached


class SimulatorRun:
    """
    One simulated run (module docstring).

    :param plant: The plant (its state is the run's).
    :param sensor: The sensor and actuator models between plant and controller.
    :param stepper: The stepping rule (its step ``k`` is the run's).
    :param dt: Step period [s].
    :param n_steps: Steps of the run (None: until stopped).
    :param brake: ``limit_action`` brake (else a joint over its velocity limit stops the run).
    """

    def __init__(self, plant: Plant, sensor: SensorActuator, stepper: Stepper, dt: float,
                 n_steps: int | None, brake: bool) -> None:
        self.plant, self.sensor, self.stepper = plant, sensor, stepper
        self.dt, self.n_steps, self.brake = dt, n_steps, brake
        self.restart(0.0)

    def restart(self, now: float) -> None:
        """Back to step 0 of a new run at wall time ``now`` (configure, ``~/reset``)."""
        self.stepper.restart()
        self.tau_applied = np.zeros(self.stepper.n_arm)
        self.measured: tuple[np.ndarray, np.ndarray] | None = None
        self.finished = self.braking = False
        self.bad_commands = self.good_commands = 0
        self.run_wall = now

    def reset(self, phi0: np.ndarray, dphi0: np.ndarray) -> None:
        """Reset the plant to ``(phi0, dphi0)`` and the sensor models (``~/reset``)."""
        self.plant.reset(phi0, dphi0)
        self.sensor.reset()

    def measure(self, resend: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Return the measured state of the current step (``resend``: the same again)."""
        if not resend:  # the measurement of instant k, once
            self.measured = self.sensor.measure(self.stepper.k, self.plant.phi, self.plant.dphi)
        return self.measured

    def advance(self, tau: np.ndarray, progress_period: float) -> Step:
        """Step the plant by ``dt`` holding the command ``tau``; say what the step did."""
        self.stepper.awaiting = False
        if self.braking:
            tau = np.zeros(self.stepper.n_arm)
        tau = self.sensor.actuate(tau)
        try:
            self.plant.step(tau, self.dt)
        except ValueError as exc:
            return Step(failed=f"plant step failed: {exc}")
        self.tau_applied = np.array(tau, dtype=float)
        self.stepper.stepped()
        over = self.plant.out_of_range()  # the offline closed loop's rule, same step
        limit = self.limit(over, bool(np.all(np.isfinite(self.plant.dphi))))
        if limit == "stop":
            return Step(stopped=over)
        note = (Note("ERROR", f"braking: {over}", f"{over}: braking (zero torque until back "
                     "under limits)") if limit == "brake" else Note(
            "OK", "running", "joint velocities back under their limits: commands applied",
            "info") if limit == "release" else None)
        k = self.stepper.k
        return Step(note=note, progress=progress_line(k, self.dt, progress_period, self.n_steps),
                    end=self.n_steps is not None and k >= self.n_steps)

    def command(self, error: str, started: bool, status: str) -> Note | None:
        """
        Count a command (``error``: why it was refused, "": good); return the status it sets.

        :param started: Whether the run has started.
        :param status: The node's diagnostic message now (a good command may end it).
        """
        if error:
            self.bad_commands += 1
            return Note("ERROR", f"bad command: {error}", f"{error}: zero torque",
                        "bad command", {"bad_commands": self.bad_commands})
        self.good_commands += 1
        if started and not self.braking and status.startswith(COMMAND_STATUSES):
            return Note("OK", "running")  # the command's absence or fault has ended
        return None

    def timeout(self, age: float, command_timeout: float, topic: str) -> Note:
        """Return the status of a command timeout (``age``: of the newest command, s)."""
        return Note("ERROR", "command timeout: zero torque",
                    f"{topic}: no command for t={self.stepper.k * self.dt:.3f} s for "
                    f"{age:.2f} s (command_timeout {command_timeout} s): zero torque",
                    "timeout", {"command_timeouts": self.stepper.command_timeouts})

    def resend(self, ok: bool, topic: str) -> Note | None:
        """Return the status of a re-send (``ok``: the status is OK now), or None."""
        if self.stepper.commanded or not ok:
            return None
        what = f"waiting for a command on {topic} (t={self.stepper.k * self.dt:.3f} s)"
        return Note("WARN", what, what, "info")

    def tick(self, tick: Tick, ok: bool, command_timeout: float, topic: str) -> Note | None:
        """Return the status of a realtime tick's torque (``ok``: the status is OK now)."""
        if tick.timed_out:
            return self.timeout(tick.age, command_timeout, topic)
        if tick.no_command_yet and ok:
            return Note("WARN", f"waiting for a command on {topic}: zero torque")
        return None

    def deadlines(self, now: float, ok: bool, status: str) -> Note | None:
        """Return the deadline status after a realtime step at ``now``, or None."""
        miss_wall = self.stepper.miss_wall
        if miss_wall == now and ok:
            return Note("WARN", MISSED, values={"missed_deadlines": self.stepper.missed_deadlines})
        if status == MISSED and now - miss_wall > ON_TIME:
            return Note("OK", "running")  # on time again for a second
        return None

    def values(self) -> dict[str, object]:
        """Return the diagnostic values of the current step."""
        k = self.stepper.k
        return {"t": f"{k * self.dt:.6f}", "step": k,
                "missed_deadlines": self.stepper.missed_deadlines,
                "command_timeouts": self.stepper.command_timeouts,
                "bad_commands": self.bad_commands}

    def limit(self, over: str, finite: bool) -> str:
        """
        Return what a step's range check asks for: ``stop``, ``brake``, ``release`` or ``""``.

        :param over: The plant's out-of-range reason (empty: within range).
        :param finite: Whether the plant's rates are finite (braking cannot mend a NaN).
        """
        if over and not (self.brake and finite):
            return "stop"
        action = "brake" if over and not self.braking else "release" if (
            self.braking and not over) else ""
        self.braking = bool(over)
        return action

    def summary(self, now: float, cmd_topic: str, stopped: str = "") -> Summary:
        """Return the end of the run at wall time ``now`` (``stopped``: why it ended early)."""
        self.finished = True
        stepper, dt = self.stepper, self.dt
        k = stepper.k
        stats = {"loop_rate_hz": f"{k / (now - self.run_wall):.1f}"}
        if stepper.latencies:
            lat = np.array(stepper.latencies) * 1e3
            stats.update(latency_median_ms=f"{np.median(lat):.3f}",
                         latency_p99_ms=f"{np.percentile(lat, 99):.3f}")
        notes = [Note("WARN", f"stopped early: {stopped}") if stopped else Note("OK", "finished")]
        refused = self.bad_commands > 0 and self.good_commands == 0
        if refused:
            reason = (f"every command was refused ({self.bad_commands} bad commands on "
                      f"{cmd_topic}): the run took zero torque throughout")
            notes.append(Note("ERROR", reason, reason))
        return Summary(
            [f"finished: {k} steps, t={k * dt:.6f} s, command timeouts "
             f"{stepper.command_timeouts}, missed deadlines {stepper.missed_deadlines}",
             "timing: " + ", ".join(f"{key} {v}" for key, v in stats.items())],
            {"step": k, "t": f"{k * dt:.6f}", **stats}, notes, not refused)


def progress_line(k: int, dt: float, period: float, n_steps: int | None) -> str | None:
    """Return the progress line of step ``k`` every ``period`` simulated seconds, else None."""
    if not (period > 0.0 and k % max(1, round(period / dt)) == 0):
        return None
    total = f" / {n_steps * dt:.2f}" if n_steps is not None else ""
    return f"t = {k * dt:.2f}{total} s"
