"""
Time-aligned controller inputs: the joint state, base state and reference of one instant.

A plant that steps at its own rate publishes its joint state and its base odometry as two
messages, and a trajectory source stamps references on its own; pairing the newest of each
mixes instants (measured: 63 % of steps, 12 mm median pose error at 100 Hz). The assembler
brings every input to the stamp ``t`` of the joint state it answers:

* the base state at ``t``: the sample stamped ``t``; else, between samples at ``a < t < b``, the
  cubic Hermite interpolation of the coordinates with their rates at both ends and the linear
  interpolation of the rates; else the nearest sample propagated with its rates and their slope
  ``ddtheta_s`` from its neighbour sample, ``theta(t) = theta_s + dtheta_s d + ddtheta_s d^2 / 2``,
  ``dtheta(t) = dtheta_s + ddtheta_s d`` (``d = t - s``; first order with one sample only);
* the reference at ``t``: the one stamped ``t``; else the nearest, propagated with its body
  twist and acceleration, ``g(t) = g_s exp((V_s d + A_s d^2 / 2)^)``, ``V(t) = V_s + A_s d``,
  ``A(t) = A_s`` with ``d = t - s`` (exact to second order in ``d``);

each only from a sample within ``max_gap`` of ``t`` (seconds). Two pairing modes:

* ``exact`` (lockstep): a state is answered only when all three inputs carry its stamp, and
  every such state is answered in stamp order;
* ``latest`` (a plant at its own rate): the newest joint state is answered as soon as a base
  state and a reference within ``max_gap`` exist; an older state that was never answered is
  skipped (counted), so the controller never works through a backlog.

The period of an answered state is its stamp minus the previous answered stamp (the nominal
``dt`` for the first state, and where the stamps round ``dt`` to the nanosecond).
No ROS here: the controller node feeds it from its subscriptions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lie import exp_se3_general
from .trajectory import Reference

MODES = ("exact", "latest")
#: Samples kept per input (stamps): a few periods of reordering and delay.
BUFFER = 16


@dataclass(frozen=True)
class AlignedInputs:
    """The inputs of one control step, all at ``stamp`` [ns]."""

    stamp: int
    phi: np.ndarray  # (n_dof,) base coordinates then joint angles
    dphi: np.ndarray  # (n_dof,)
    ref: Reference
    period: float  # s since the previous answered state (dt for the first)
    base_gap: int  # ns between the base sample(s) used and ``stamp`` (0: exact)
    ref_gap: int  # ns between the reference used and ``stamp`` (0: exact)

    @property
    def aligned(self) -> bool:
        """True when the base state or the reference was brought to ``stamp`` (not exact)."""
        return self.base_gap != 0 or self.ref_gap != 0


def keep_newest(buf: dict, stamp: int, item: object) -> None:
    """Store ``item`` at ``stamp`` in ``buf``, dropping the oldest beyond :data:`BUFFER`."""
    buf[stamp] = item
    while len(buf) > BUFFER:
        del buf[min(buf)]


def _neighbours(buf: dict, t: int) -> tuple[int | None, int | None]:
    """Return the newest stamp <= t and the oldest stamp > t of ``buf`` (None: none)."""
    before = [s for s in buf if s <= t]
    after = [s for s in buf if s > t]
    return (max(before) if before else None), (min(after) if after else None)


def base_at(samples: dict, t: int, max_gap_ns: int) -> tuple[tuple, int] | None:
    """
    Return ``((theta, dtheta), gap_ns)`` at ``t`` from ``{stamp: (theta, dtheta)}``, or None.

    Exact, Hermite-interpolated between two samples within ``max_gap_ns`` of ``t``, or the
    nearest sample within ``max_gap_ns`` propagated with its rates (module docstring).
    """
    a, b = _neighbours(samples, t)
    if a == t:
        return samples[t], 0
    ok_a = a is not None and t - a <= max_gap_ns
    ok_b = b is not None and b - t <= max_gap_ns
    if ok_a and ok_b:
        (xa, va), (xb, vb) = samples[a], samples[b]
        h = (b - a) * 1e-9
        s = (t - a) / (b - a)
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        x = h00 * xa + h10 * h * va + h01 * xb + h11 * h * vb
        return (x, (1.0 - s) * va + s * vb), max(t - a, b - t)
    if ok_a or ok_b:
        s_ = a if ok_a and (not ok_b or t - a <= b - t) else b
        x, v = samples[s_]
        d = (t - s_) * 1e-9
        acc = _acceleration(samples, s_)
        return (x + v * d + (0.5 * d * d) * acc, v + d * acc), abs(t - s_)
    return None


def _acceleration(samples: dict, s: int) -> np.ndarray:
    """Return the rates' slope at sample ``s`` from its nearest neighbour (zero: none)."""
    others = [o for o in samples if o != s]
    if not others:
        return np.zeros_like(samples[s][1])
    o = min(others, key=lambda x: abs(x - s))
    return (samples[s][1] - samples[o][1]) / ((s - o) * 1e-9)


def reference_at(refs: dict, t: int, max_gap_ns: int) -> tuple[Reference, int] | None:
    """
    Return ``(reference, gap_ns)`` at ``t`` from ``{stamp: Reference}``, or None.

    Exact, or the nearest reference within ``max_gap_ns`` propagated with its body twist and
    acceleration (module docstring).
    """
    a, b = _neighbours(refs, t)
    if a == t:
        return refs[t], 0
    near = [s for s in (a, b) if s is not None and abs(t - s) <= max_gap_ns]
    if not near:
        return None
    s = min(near, key=lambda x: abs(t - x))
    r, d = refs[s], (t - s) * 1e-9
    pose = r.pose @ exp_se3_general(r.twist * d + 0.5 * d * d * r.accel)
    return Reference(pose, r.twist + d * r.accel, r.accel.copy()), abs(t - s)


class InputAssembler:
    """
    Buffers the three inputs by stamp and says which state to answer (module docstring).

    :param mode: ``exact`` or ``latest``.
    :param dt: Nominal control period [s] (the first state's period).
    :param max_gap: Largest distance [s] between a sample and the stamp it is brought to.
    """

    def __init__(self, mode: str, dt: float, max_gap: float) -> None:
        if mode not in MODES:
            raise ValueError(f"sync mode must be one of {', '.join(MODES)}, got {mode!r}")
        if not (np.isfinite(dt) and dt > 0.0 and np.isfinite(max_gap) and max_gap >= 0.0):
            raise ValueError(f"need dt > 0 and max_gap >= 0, got dt={dt!r}, "
                             f"max_gap={max_gap!r}")
        self.mode, self.dt, self.max_gap_ns = mode, float(dt), int(round(max_gap * 1e9))
        self.joints: dict[int, tuple] = {}
        self.base: dict[int, tuple] = {}
        self.refs: dict[int, Reference] = {}
        self.answered: int | None = None
        self.steps = self.aligned_steps = self.skipped = 0
        self.largest_gap = 0  # ns, over the answered steps
        self._candidate: int | None = None  # the newest state not answered yet (latest)
        self._last_stamp: dict[str, int] = {}  # per input (see jumped_back)

    def add_joints(self, stamp: int, q: np.ndarray, dq: np.ndarray) -> None:
        """Keep a validated joint state; in ``latest`` a newer one supersedes an unanswered one."""
        if (self.mode == "latest" and self._candidate is not None and stamp > self._candidate
                and (self.answered is None or self._candidate > self.answered)):
            self.skipped += 1
        if self.answered is None or stamp > self.answered:
            self._candidate = stamp if self._candidate is None else max(stamp, self._candidate)
        keep_newest(self.joints, stamp, (q, dq))

    def add_base(self, stamp: int, theta: np.ndarray, dtheta: np.ndarray) -> None:
        """Keep a validated base state (coordinates and their rates)."""
        keep_newest(self.base, stamp, (theta, dtheta))

    def add_reference(self, stamp: int, ref: Reference) -> None:
        """Keep a validated reference."""
        keep_newest(self.refs, stamp, ref)

    def next(self) -> AlignedInputs | None:
        """Return the inputs of the state to answer now, or None (nothing complete)."""
        if self.mode == "exact":
            ready = [s for s in self.joints if s in self.base and s in self.refs
                     and (self.answered is None or s > self.answered)]
            if not ready:
                return None
            t, gap = min(ready), 0
            base, ref, base_gap, ref_gap = self.base[t], self.refs[t], gap, gap
        else:
            if not self.joints:
                return None
            t = max(self.joints)
            if self.answered is not None and t <= self.answered:
                return None
            b = base_at(self.base, t, self.max_gap_ns)
            r = reference_at(self.refs, t, self.max_gap_ns)
            if b is None or r is None:
                return None
            (base, base_gap), (ref, ref_gap) = b, r
        q, dq = self.joints[t]
        period = self.dt if self.answered is None else (t - self.answered) / 1e9
        if abs(period - self.dt) <= 1e-6 * self.dt:  # stamps round dt to the nanosecond
            period = self.dt
        return AlignedInputs(t, np.concatenate([base[0], q]), np.concatenate([base[1], dq]),
                             ref, period, base_gap, ref_gap)

    def mark_answered(self, stamp: int, computed: AlignedInputs | None = None) -> None:
        """Record that the state ``stamp`` was answered (``computed``: by a control step)."""
        if self.answered is None or stamp > self.answered:
            self.answered = stamp
        if computed is not None:
            self.steps += 1
            self.aligned_steps += computed.aligned
            self.largest_gap = max(self.largest_gap, computed.base_gap, computed.ref_gap)

    def jumped_back(self, source: str, stamp: int) -> bool:
        """
        Return True when ``source``'s stamps go back (a plant reset): then :meth:`restart`.

        Compared with the same source's previous stamp, not with the last answered state: the
        joint state and the odometry come from two writers, and over a network (jitter, a
        partition healing) an odometry may arrive after a newer joint state was answered. Feed
        it validated messages only (a stray message must reset nothing).
        """
        last = self._last_stamp.get(source)
        self._last_stamp[source] = stamp
        if last is None or stamp >= last:
            return False
        self.restart(stamp)
        self._last_stamp = {source: stamp}  # the other sources' first stamps of the new run
        return True

    def restart(self, stamp: int) -> None:
        """Restart at ``stamp`` (a reset): keep what arrived up to it, drop the old run's rest."""
        for buf in (self.joints, self.base, self.refs):
            for s in [s for s in buf if s > stamp]:
                del buf[s]
        self.answered, self._candidate = None, None
