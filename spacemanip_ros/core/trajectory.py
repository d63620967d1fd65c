"""
Desired SE(3) trajectories of the output frame: ``bar g(t)``, ``bar V^b(t)``, ``d bar V^b/dt``.

Every trajectory here moves the position along a curve ``p(t)`` and the orientation about one
fixed spatial axis, ``R(t) = exp(r~ sigma(t)) R_0``, so pose, body twist and body acceleration
follow in closed form and are mutually consistent (tested by numerical differentiation):

* ``V^b = [R^T dp; R^T w_s]`` with ``w_s = r dsigma``  (the paper's ``bar V^b = g^-1 dg``, §8.2)
* ``dV^b = [R^T ddp - w_b x (R^T dp); R^T dw_s]``.

A trajectory is evaluated at many instants in one vectorised call (:meth:`Trajectory.samples`,
how the offline loop samples a whole run before it starts); :meth:`Trajectory.sample` is the
one-instant case of the same arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lie import hat3, log_so3


@dataclass(frozen=True)
class Reference:
    """Desired output state at one time: pose (4, 4), body twist (6,), body acceleration (6,)."""

    pose: np.ndarray
    twist: np.ndarray
    accel: np.ndarray


@dataclass(frozen=True)
class References:
    """Desired output states at ``K`` instants: pose (K, 4, 4), twist (K, 6), accel (K, 6)."""

    pose: np.ndarray
    twist: np.ndarray
    accel: np.ndarray

    def __len__(self) -> int:
        return self.pose.shape[0]

    def __getitem__(self, k: int) -> Reference:
        """Return instant ``k`` (views of the rows, not copies)."""
        return Reference(self.pose[k], self.twist[k], self.accel[k])


def _references(p0: np.ndarray, R0: np.ndarray, dp: tuple, axis: np.ndarray,
                sig: tuple) -> References:
    """
    Assemble References from positions (p, dp, ddp; each (K, 3)) and a fixed-axis rotation.

    ``sig`` is ``(sigma, dsigma, ddsigma)``, each (K,); ``R = exp(r~ sigma) R_0`` by Rodrigues'
    formula (eq. 3), then the twist and acceleration of the module doc (``R^T`` times each of
    ``dp, w_s, ddp, dw_s``, one product per vector: a product of all four at once rounds
    differently).
    """
    p, v_s, a_s = dp
    s, ds, dds = sig
    K = s.shape[0]
    norm = float(np.linalg.norm(axis))
    if norm > 0.0:
        w_hat = hat3(axis / norm)
        angle = (norm * s)[:, None, None]
        R = (np.eye(3) + np.sin(angle) * w_hat + (1.0 - np.cos(angle)) * (w_hat @ w_hat)) @ R0
    else:
        R = np.broadcast_to(R0, (K, 3, 3))
    Rt = R.transpose(0, 2, 1)
    body = np.empty((K, 12))
    for j, vec in enumerate((v_s, ds[:, None] * axis, a_s, dds[:, None] * axis)):
        body[:, 3 * j:3 * j + 3] = np.matmul(Rt, vec[:, :, None])[:, :, 0]
    (v1, v2, v3), (w1, w2, w3) = body[:, :3].T, body[:, 3:6].T
    body[:, 6] -= w2 * v3 - w3 * v2  # w_b x v_b (lie.cross3's formula)
    body[:, 7] -= w3 * v1 - w1 * v3
    body[:, 8] -= w1 * v2 - w2 * v1
    pose = np.zeros((K, 4, 4))
    pose[:, :3, :3] = R
    pose[:, :3, 3] = p0 + p
    pose[:, 3, 3] = 1.0
    return References(pose, body[:, :6], body[:, 6:])


class Trajectory:
    """Base class: ``samples(t) -> References``; holds the last pose after ``duration``."""

    duration: float = 0.0

    def samples(self, t: np.ndarray) -> References:  # pragma: no cover - interface
        """Return the references at the times ``t`` (K,) (seconds from the start)."""
        raise NotImplementedError

    def sample(self, t: float) -> Reference:
        """Return the reference at time ``t`` (seconds from the trajectory's start)."""
        return self.samples(np.array([float(t)]))[0]


class Hold(Trajectory):
    """Hold one pose at rest."""

    def __init__(self, pose: np.ndarray) -> None:
        self.pose = np.array(pose, dtype=float)
        self.duration = 0.0

    def samples(self, t: np.ndarray) -> References:
        """Return the held pose with zero twist and acceleration at every time."""
        K = np.shape(t)[0]
        return References(np.repeat(self.pose[None], K, axis=0), np.zeros((K, 6)),
                          np.zeros((K, 6)))


class BlendedTrapezoid:
    """
    Scalar unit-acceleration profile ``+1, blend, 0, blend, -1`` (section 10.2.1's reading).

    Accelerate at +1 for ``accel_time``, blend to 0 with a half cosine over ``blend_time``,
    cruise for ``cruise_time``, blend to −1, decelerate for ``accel_time``: it ends at rest.
    ``blend_time = 0`` gives the sharp trapezoid of section 10.2.2.
    """

    def __init__(self, accel_time: float, blend_time: float, cruise_time: float) -> None:
        for name, val in (("accel_time", accel_time), ("blend_time", blend_time),
                          ("cruise_time", cruise_time)):
            if not (np.isfinite(val) and val >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {val}")
        # Segments: (duration, accel at start, accel at end); blends are half cosines.
        segs = [(accel_time, 1.0, 1.0), (blend_time, 1.0, 0.0), (cruise_time, 0.0, 0.0),
                (blend_time, 0.0, -1.0), (accel_time, -1.0, -1.0)]
        self.segments = [s for s in segs if s[0] > 0.0]
        self.starts = []
        t = v = x = 0.0
        for T, c0, c1 in self.segments:
            self.starts.append((t, x, v))
            xe, ve, _ = self._within(T, T, c0, c1)
            t, x, v = t + T, x + v * T + float(xe), v + float(ve)
        self.duration = t
        self.end = (x, v)
        #: Per segment (columns): start time, position and velocity, then duration, c0, c1.
        self._table = np.array([st + sg for st, sg in zip(self.starts, self.segments,
                                                           strict=True)]).T

    @staticmethod
    def _within(tau: float | np.ndarray, T: float | np.ndarray, c0: float | np.ndarray,
                c1: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return displacement, velocity change and acceleration ``tau`` into a segment from rest.

        Elementwise over arrays of times and segment constants: both kinds (constant
        acceleration, half-cosine blend) are evaluated and ``c0 == c1`` picks one.
        """
        flat = c0 == c1
        k = np.pi / T
        d = c0 - c1  # blend: accel = c1 + d (1 + cos(k tau)) / 2
        cos = np.cos(k * tau)
        acc = np.where(flat, c0, c1 + 0.5 * d * (1.0 + cos))
        vel = np.where(flat, c0 * tau, c1 * tau + 0.5 * d * (tau + np.sin(k * tau) / k))
        pos = np.where(flat, 0.5 * c0 * tau * tau,
                       0.5 * c1 * tau * tau + 0.5 * d * (0.5 * tau * tau + (1.0 - cos) / k ** 2))
        return pos, vel, acc

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return ``(s, ds, dds)`` at the times ``t`` (K,); at rest before 0 and after the end.

        Right-continuous at the acceleration steps (``dds(0) = +1``), so a controller sampling
        at ``t_k`` and holding sees the acceleration of the interval it holds over.
        """
        t = np.asarray(t, dtype=float)
        i = np.clip(np.searchsorted(self._table[0], t, side="right") - 1, 0, None)
        t0, x0, v0, T, c0, c1 = self._table[:, i]
        tau = t - t0
        dx, dv, acc = self._within(tau, T, c0, c1)
        after = t >= self.duration
        rest = (t < 0.0) | after
        s = np.where(rest, np.where(after, self.end[0], 0.0), x0 + v0 * tau + dx)
        return s, np.where(rest, 0.0, v0 + dv), np.where(rest, 0.0, acc)


class Trapezoid(Trajectory):
    """
    Full-pose trapezoidal profile of section 10.2.1 (and the linear-only one of 10.2.2).

    Position ``p(t) = p_0 + a_lin s(t)`` along the spatial axes and orientation
    ``R(t) = exp((a_ang s(t))~) R_0`` about the spatial axes, ``s`` a :class:`BlendedTrapezoid`.
    With ``return_time`` the same path is then run backwards to the start, beginning at
    ``return_time``: ``s(t) - s(t - return_time)`` (``s`` is 0 before 0 and its end value after
    its duration), so it ends at rest at ``p_0, R_0`` at ``return_time + duration``.

    :param start: Initial output pose ``bar g(0)``, shape (4, 4).
    :param linear_accel: Per-axis linear acceleration of the first phase, m/s², shape (3,).
    :param angular_accel: Per-axis angular acceleration, rad/s², shape (3,).
    :param return_time: Start of the way back [s] (>= the out-bound duration), or None.
    """

    def __init__(self, start: np.ndarray, linear_accel: np.ndarray, angular_accel: np.ndarray,
                 accel_time: float, blend_time: float, cruise_time: float,
                 return_time: float | None = None) -> None:
        self.start = np.array(start, dtype=float)
        self.a_lin = np.asarray(linear_accel, dtype=float).reshape(3)
        self.a_ang = np.asarray(angular_accel, dtype=float).reshape(3)
        self.profile = BlendedTrapezoid(accel_time, blend_time, cruise_time)
        self.duration = self.profile.duration
        self.return_time = return_time
        if return_time is not None:
            if not (np.isfinite(return_time) and return_time >= self.profile.duration):
                raise ValueError(f"return_time must be >= the out-bound duration "
                                 f"{self.profile.duration}, got {return_time}")
            self.duration = return_time + self.profile.duration

    def _s(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.profile(t)
        if self.return_time is None:
            return s
        back = self.profile(t - self.return_time)  # 0 before return_time: s - 0 is s exactly
        return s[0] - back[0], s[1] - back[1], s[2] - back[2]

    def samples(self, t: np.ndarray) -> References:
        """Return pose, body twist and body acceleration at the times ``t`` (module doc)."""
        s = self._s(t)
        dp = (s[0][:, None] * self.a_lin, s[1][:, None] * self.a_lin,
              s[2][:, None] * self.a_lin)
        return _references(self.start[:3, 3], self.start[:3, :3], dp, self.a_ang, s)


def _quintic(T: float, x0: float, v0: float, x1: float) -> np.ndarray:
    """Coefficients of the quintic from (x0, v0, 0) to (x1, 0, 0) over T (ascending powers)."""
    A = np.array([[T ** 3, T ** 4, T ** 5], [3 * T ** 2, 4 * T ** 3, 5 * T ** 4],
                  [6 * T, 12 * T ** 2, 20 * T ** 3]])
    b = np.array([x1 - x0 - v0 * T, -v0, 0.0])
    return np.concatenate([[x0, v0, 0.0], np.linalg.solve(A, b)])


def _poly_eval(c: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the quintic ``c`` (ascending powers) and its two derivatives at ``t`` (K,).

    Summed term by term in ascending order, so an instant's value does not depend on ``K``.
    """
    powers = [t ** j for j in range(6)]
    return (sum(c[j] * powers[j] for j in range(6)),
            sum((j * c[j]) * powers[j - 1] for j in range(1, 6)),
            sum((j * (j - 1) * c[j]) * powers[j - 2] for j in range(2, 6)))


class PoseMove(Trajectory):
    """
    Smooth point-to-point SE(3) move to a goal pose with bounded velocity and acceleration.

    Position: a quintic per axis from the current position and spatial linear velocity to the
    goal at rest. Orientation: a rest-to-rest quintic angle about the fixed axis of
    ``log(R_goal R_0^T)`` (an initial angular velocity is not carried over). The duration is
    the shortest (10 % steps) for which the sampled peaks respect the bounds.
    """

    def __init__(self, start: Reference, goal: np.ndarray, v_max: float = 0.1,
                 a_max: float = 0.1, w_max: float = 0.2, alpha_max: float = 0.2,
                 min_duration: float = 0.5) -> None:
        for name, val in (("v_max", v_max), ("a_max", a_max), ("w_max", w_max),
                          ("alpha_max", alpha_max)):
            if not (np.isfinite(val) and val > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {val}")
        goal = np.asarray(goal, dtype=float)
        if goal.shape != (4, 4) or not np.all(np.isfinite(goal)):
            raise ValueError("goal must be a finite 4x4 pose")
        self.p0 = start.pose[:3, 3].copy()
        self.R0 = start.pose[:3, :3].copy()
        v0 = self.R0 @ start.twist[:3]
        dp = goal[:3, 3] - self.p0
        self.axis = log_so3(goal[:3, :3] @ self.R0.T)
        dist, angle = float(np.linalg.norm(dp)), float(np.linalg.norm(self.axis))
        T = max(min_duration, 1.875 * dist / v_max, np.sqrt(5.7735 * dist / a_max),
                1.875 * angle / w_max, np.sqrt(5.7735 * angle / alpha_max))
        v_bound = max(v_max, float(np.linalg.norm(v0)))  # a faster start only slows down
        for _ in range(60):
            coeffs = [_quintic(T, 0.0, v0[i], dp[i]) for i in range(3)]
            sig = _quintic(T, 0.0, 0.0, 1.0)
            ts = np.linspace(0.0, T, 101)
            lin = np.array([_poly_eval(c, ts)[1:] for c in coeffs])  # (3, 2, 101)
            _, w, alpha = _poly_eval(sig, ts)
            if (np.linalg.norm(lin[:, 0], axis=0).max() <= v_bound * (1 + 1e-9)
                    and np.linalg.norm(lin[:, 1], axis=0).max() <= a_max * (1 + 1e-9)
                    and np.abs(w * angle).max() <= w_max * (1 + 1e-9)
                    and np.abs(alpha * angle).max() <= alpha_max * (1 + 1e-9)):
                break
            T *= 1.1
        self.coeffs, self.sigma, self.duration = coeffs, sig, T
        self.goal = goal

    def samples(self, t: np.ndarray) -> References:
        """Return the move's references at ``t`` (K,) (the goal at rest after ``duration``)."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        vals = np.array([_poly_eval(c, t) for c in self.coeffs])  # (3 axes, p/dp/ddp, K)
        dp = (vals[:, 0].T, vals[:, 1].T, vals[:, 2].T)
        return _references(self.p0, self.R0, dp, self.axis, _poly_eval(self.sigma, t))


def plan_pose_move(ref_now: Reference, g_goal: np.ndarray, v_max: float = 0.1,
                   a_max: float = 0.1, w_max: float = 0.2, alpha_max: float = 0.2) -> PoseMove:
    """Return a :class:`PoseMove` from the current reference to ``g_goal`` (time from 0)."""
    return PoseMove(ref_now, g_goal, v_max, a_max, w_max, alpha_max)
