"""
The controller's answering rule, without ROS: which command answers which joint state.

* A state is computed once: a re-sent state (the simulator did not get the answer) is answered
  with the cached command of its stamp. A command for a stamp older than the newest answered
  one (the zero torque of a late rejected message) is published but caches nothing.
* A rejected message marks its topic bad until a good one comes; the same reason is logged at
  most once a second.
* Stale input: no joint state for ``input_timeout`` wall seconds, or the state's base state or
  reference missing for that long. Zero torque is re-sent once per timeout, the error logged
  once per outage.
* The states' period from their stamps is said once when it is not ``dt`` (by more than 10 %);
  with ``sync: exact``, references of other stamps than the state's are said once per node.

The controller node feeds it stamps (integer ns) and wall times (``time.monotonic()``) and acts
on its answers (publish, log, diagnose); tested in process
(``test/unit/nodes/test_controller_answers.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spacemanip_ros.core.control import active_guards
from spacemanip_ros.core.input_assembly import AlignedInputs, InputAssembler

#: Wall seconds between two logs of one rejection reason.
REASON_LOG_PERIOD = 1.0
#: Relative difference of the states' period from ``dt`` that is said (once).
PERIOD_TOLERANCE = 0.1


@dataclass(frozen=True)
class Rejection:
    """A rejected message: the reason (topic first), whether to log it, the stamp to answer."""

    reason: str
    log: bool
    stamp: int | None


@dataclass(frozen=True)
class Stale:
    """Stale input now: the reason, what to do, and a hint for references never matched."""

    reason: str
    zero: bool  # send zero torque now (once per timeout)
    log: bool  # the first zero torque of this outage: log the error
    hint: str | None  # sync exact, references of other stamps only: why ignored (said once)


class Answers:
    """
    The answers of one configured controller (module docstring).

    :param inputs: The input assembler of this configuration (holds the answered stamp).
    :param n_arm: Number of arm joints (the torque's length).
    :param topics: Resolved names of the joint-state, odometry and reference topics.
    :param sync: ``exact`` or ``latest`` (what a missing input means).
    :param hinted: True when the node has given the ``sync`` hint already (it is given once
        per node, across configurations).
    """

    def __init__(self, inputs: InputAssembler, n_arm: int, topics: tuple[str, str, str],
                 sync: str, hinted: bool = False) -> None:
        self.inputs = inputs
        self.js_topic, self.odom_topic, self.ref_topic = topics
        self.exact = sync == "exact"
        self.zero = np.zeros(n_arm)
        self.cached: np.ndarray = np.zeros(n_arm)
        self.bad: dict[str, str] = {}
        self.last_js_stamp: int | None = None
        self.js_wall = 0.0
        self.stale_wall = -1e9
        self.last_reason, self.last_reason_wall = "", -1e9
        self.period_warned = False
        self.hinted = hinted
        self.steps = 0

    @property
    def answered(self) -> int | None:
        """Stamp of the newest answered state."""
        return self.inputs.answered

    def joint_state(self, stamp: int, now: float) -> np.ndarray | None:
        """Record a validated joint state at ``now``; return the cached answer of a re-send."""
        self.last_js_stamp, self.js_wall = stamp, now
        return self.cached if stamp == self.answered else None

    def answer(self, stamp: int | None, tau: np.ndarray, computed: object = None) -> None:
        """Record the command ``tau`` for the state ``stamp`` (``computed``: its inputs)."""
        if stamp is not None and (self.answered is None or stamp >= self.answered):
            self.inputs.mark_answered(stamp, computed)
            self.cached = tau

    def reject(self, topic: str, error: str, stamp: int | None, now: float) -> Rejection:
        """Mark ``topic`` bad for ``error``; answer ``stamp``, else the newest joint state."""
        reason = error if error.startswith(topic) else f"{topic}: {error}"
        self.bad[topic] = reason
        log = reason != self.last_reason or now - self.last_reason_wall > REASON_LOG_PERIOD
        if log:
            self.last_reason, self.last_reason_wall = reason, now
        return Rejection(reason, log, self.last_js_stamp if stamp is None else stamp)

    def accept(self, topic: str) -> bool:
        """Record a good message on ``topic``; True when it was bad until now."""
        return self.bad.pop(topic, None) is not None

    def period_warning(self, period: float, dt: float) -> str | None:
        """Return the warning the first time the states' ``period`` is not ``dt`` (> 10 %)."""
        if self.period_warned or abs(period - dt) <= PERIOD_TOLERANCE * dt:
            return None
        self.period_warned = True
        return (f"the states' period from their stamps is {period * 1e3:.3g} ms, not the "
                f"controller's dt {dt * 1e3:.3g} ms: the integral and the observer use the "
                "measured period (set dt to the plant's period to silence this)")

    def step_values(self, aligned: AlignedInputs, info: dict) -> dict[str, object]:
        """Return the diagnostic values of a computed step (``info``: the law's)."""
        return {"t": f"{aligned.stamp / 1e9:.6f}", "steps": self.steps,
                "aligned_steps": self.inputs.aligned_steps,
                "skipped_states": self.inputs.skipped, "period": f"{aligned.period:.6g}",
                "manipulability": f"{info['manipulability']:.6g}",
                "damping": f"{info['damping']:.6g}"}

    def inputs_summary(self, max_gap: float) -> str | None:
        """Return how the inputs were assembled (``max_gap``: ``max_input_gap`` [s]), or None."""
        inputs = self.inputs
        if not inputs.steps:
            return None
        return (f"inputs: {inputs.steps} control steps, {inputs.aligned_steps} with the base "
                f"state or reference brought to the joint-state stamp (largest gap "
                f"{inputs.largest_gap / 1e6:.3g} ms, max_input_gap {max_gap * 1e3:.3g} ms), "
                f"{inputs.skipped} states skipped, none mixing instants")

    def stale(self, now: float, timeout: float) -> Stale | None:
        """Return what is stale at ``now`` (``timeout``: ``input_timeout``), or None."""
        js = self.last_js_stamp
        age = now - self.js_wall
        if js is None or not age > timeout or self.bad:
            return None
        if self.answered == js:
            stale = [f"{self.js_topic} (no message for {age:.2f} s)"]
        else:
            stale = [f"{t} (none for t={js / 1e9:.3f} s)"
                     for t, buf in ((self.odom_topic, self.inputs.base),
                                    (self.ref_topic, self.inputs.refs))
                     if (js not in buf if self.exact else not buf)]
        refs = self.inputs.refs
        hint = None
        if self.exact and refs and not self.hinted and js not in refs:
            self.hinted = True
            hint = (f"{self.ref_topic}: references stamped t={max(refs) / 1e9:.3f} s are "
                    f"ignored: sync is 'exact' and no reference carries the joint state's "
                    f"stamp t={js / 1e9:.3f} s; for a source that does not stamp in step "
                    "(wall-clock stamps) set sync:=latest")
        zero = now - self.stale_wall >= timeout
        log = zero and self.stale_wall < self.js_wall
        if zero:
            self.stale_wall = now
        return Stale("stale input: " + (", ".join(stale) or "no usable inputs"), zero, log, hint)


def step_status(info: dict) -> tuple[str, str]:
    """Return the diagnostic level (``OK``, ``WARN``, ``ERROR``) and message of a step."""
    if info["fault"]:
        return "ERROR", f"controller fault: {info['fault']}: zero torque"
    if info["saturated"]:
        return "WARN", "saturated: " + ", ".join(info["saturated"])
    guards = active_guards(info)
    if guards:
        return "WARN", "safety guard active: " + ", ".join(guards)
    if info["damping"] > 0.0:
        return "WARN", "near singularity: damped inverse"
    return "OK", "running"
