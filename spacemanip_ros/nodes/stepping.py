"""
The simulator's stepping rule, without ROS: when a step is taken, and with which torque.

* ``lockstep``: the state of step ``k`` is published and awaited; the command answering it
  (its label carries the state's stamp ``k dt``, or it has none: a third-party controller)
  takes the step. An unanswered state is re-sent every ``resend_period``; once some command
  has ever come, a state unanswered for ``command_timeout`` is stepped with zero torque and
  counted (before the first command only re-sending: a starting controller must not change a
  run's first steps).
* ``realtime``: a wall-clock tick every ``dt`` takes the step with the newest command held,
  zero torque once it is older than ``command_timeout`` — by its arrival, or by the stamp of
  the state it answers (a controller working through a backlog is as missing as none). A tick
  ``n dt`` after the previous one missed ``n - 1`` deadlines (counted). Until the clock
  starts (a closed loop starts it at the first command), states await an answer as in
  lockstep.

The simulator node feeds it wall times (``time.monotonic()``) and acts on its answers
(publish, step the plant, log, diagnose); tested in process (``test/unit/nodes/test_stepping.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MODES = ("lockstep", "realtime")


@dataclass(frozen=True)
class Tick:
    """What one realtime tick does: the torque to hold for the step, and why."""

    tau: np.ndarray
    timed_out: bool  # a command came once, but none current: zero torque (counted)
    no_command_yet: bool  # no command ever: zero torque (not counted)
    age: float  # s, age of the command held (inf: none)


class Stepper:
    """
    The stepping state of one run (module docstring).

    :param mode: ``lockstep`` or ``realtime``.
    :param dt_ns: Step period [ns].
    :param n_arm: Number of arm joints (the torque's length).

    The timeouts are arguments of :meth:`watch` and :meth:`tick` (the node's parameters, which
    may change at run time): ``command_timeout``, wall seconds without a current command
    before zero torque; ``resend_period``, wall seconds before an unanswered state is re-sent.
    """

    def __init__(self, mode: str, dt_ns: int, n_arm: int) -> None:
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        self.mode, self.dt_ns, self.n_arm = mode, int(dt_ns), int(n_arm)
        self.clock_running = False
        self.restart()

    def restart(self) -> None:
        """
        Back to step 0 with nothing received (a new run or ``~/reset``).

        A running realtime clock keeps running (its ticks go on from step 0).
        """
        self.k = 0
        self.tau_cmd = np.zeros(self.n_arm)
        self.cmd_wall = -math.inf
        self.cmd_stamp: int | None = None
        self.state_wall = self.sent_wall = 0.0
        self.awaiting = False
        self.last_tick = math.inf
        self.missed_deadlines = self.command_timeouts = 0
        self.miss_wall = -math.inf
        self.latencies: list[float] = []

    @property
    def stamp_ns(self) -> int:
        """Stamp of the current step's state."""
        return self.k * self.dt_ns

    @property
    def commanded(self) -> bool:
        """True once any command has arrived."""
        return self.cmd_wall > -math.inf

    def published(self, now: float, resend: bool = False) -> None:
        """Record that the current state was published at ``now`` (``resend``: again)."""
        self.sent_wall = now
        if not resend:
            self.state_wall = now
            self.awaiting = self.mode == "lockstep" or not self.clock_running

    def command(self, tau: np.ndarray, stamp: int | None, now: float) -> str:
        """
        Take a command (zero torque and no stamp for a refused one) arrived at ``now``.

        :returns: ``"step"`` (lockstep: it answers the awaited state: take the step with it),
            ``"start"`` (realtime: the first answer: start the clock) or ``"hold"``.
        """
        self.tau_cmd, self.cmd_stamp, self.cmd_wall = tau, stamp, now
        if self.mode == "lockstep" and self.awaiting and (stamp is None
                                                          or stamp == self.stamp_ns):
            self.latencies.append(now - self.state_wall)
            return "step"
        if self.mode == "realtime" and self.awaiting:
            self.awaiting = False
            return "start"
        return "hold"

    def watch(self, now: float, command_timeout: float, resend_period: float) -> str:
        """
        Return what the awaited state needs at ``now``.

        ``"timeout"`` (step with zero torque, counted), ``"resend"`` or ``"none"``.
        """
        if not self.awaiting:
            return "none"
        if self.commanded and now - self.state_wall > command_timeout:
            self.command_timeouts += 1
            return "timeout"
        if now - self.sent_wall > resend_period:
            return "resend"
        return "none"

    def start_clock(self) -> None:
        """Start the realtime clock: ticks from now on."""
        self.clock_running = True
        self.last_tick = math.inf

    def stop_clock(self) -> None:
        """Stop the clock (the run ended or failed): nothing is awaited any more."""
        self.clock_running = False
        self.awaiting = False

    def tick(self, now: float, command_timeout: float) -> Tick:
        """One realtime tick at ``now``: count the missed deadlines, choose the torque."""
        missed = round((now - self.last_tick) * 1e9 / self.dt_ns) - 1 \
            if self.last_tick < now else 0
        self.last_tick = now
        if missed > 0:
            self.missed_deadlines += missed
            self.miss_wall = now
        age = now - self.cmd_wall
        if self.cmd_stamp is not None:
            age = max(age, (self.stamp_ns - self.cmd_stamp) * 1e-9)
        if age <= command_timeout:
            return Tick(self.tau_cmd, False, False, age)
        timed_out = self.k > 0 and self.commanded
        self.command_timeouts += timed_out
        return Tick(np.zeros(self.n_arm), timed_out, not self.commanded, age)

    def stepped(self) -> None:
        """Record that the step was taken: the next state is current."""
        self.awaiting = False
        self.k += 1
