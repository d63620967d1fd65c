"""
The vectorised sampler (``Trajectory.samples``) against the scalar sampler it replaced.

The oracle below is the per-instant sampler of commit 5a87907, kept verbatim in its arithmetic
(``_reference``, ``BlendedTrapezoid`` and its segments, ``Trapezoid._s``, ``_poly_eval``,
``PoseMove.sample`` and its duration search), evaluated on the new objects' inputs (segment
lengths, start pose, quintic coefficients). Every
shipped scenario, at every control instant, and goal moves planned from three instants of each:
the numbers are bit-identical.
"""

import glob
import os

import numpy as np
import pytest
import support_paths

import spacemanip_ros as sm
from spacemanip_ros.core.lie import cross3, exp_se3_general, exp_so3
from spacemanip_ros.core.trajectory import _quintic

SCENARIOS = sorted(glob.glob(os.path.join(support_paths.ROOT, "config", "scenarios", "*.yaml")))
GOALS = [np.array([0.2, -0.1, 0.05, 0.3, 0.2, -0.4]), np.array([-0.05, 0.0, 0.1, 0.0, 0.0, 0.0]),
         np.zeros(6)]


def _old_reference(p0, R0, dp, axis, sig):
    p, v_s, a_s = dp
    s, ds, dds = sig
    norm = float(np.linalg.norm(axis))
    R = exp_so3(axis / norm, norm * s) @ R0 if norm > 0.0 else R0
    w_s, dw_s = axis * ds, axis * dds
    v_b, w_b = R.T @ v_s, R.T @ w_s
    pose = np.eye(4)
    pose[:3, :3] = R
    pose[:3, 3] = p0 + p
    return sm.Reference(pose, np.concatenate([v_b, w_b]),
                        np.concatenate([R.T @ a_s - cross3(w_b, v_b), R.T @ dw_s]))


def _old_within(tau, T, c0, c1):
    if c0 == c1:
        return 0.5 * c0 * tau * tau, c0 * tau, c0
    k = np.pi / T
    d = c0 - c1
    acc = c1 + 0.5 * d * (1.0 + np.cos(k * tau))
    vel = c1 * tau + 0.5 * d * (tau + np.sin(k * tau) / k)
    pos = 0.5 * c1 * tau * tau + 0.5 * d * (0.5 * tau * tau + (1.0 - np.cos(k * tau)) / k ** 2)
    return pos, vel, acc


def _old_segments(prof):
    """Return the segment starts ``(t, x, v)``, duration and end as the earlier code did."""
    starts, t, x, v = [], 0.0, 0.0, 0.0
    for T, c0, c1 in prof.segments:
        starts.append((t, x, v))
        xe, ve, _ = _old_within(T, T, c0, c1)
        t, x, v = t + T, x + v * T + xe, v + ve
    return starts, t, x


def _old_profile(prof, t):
    starts, duration, end = _old_segments(prof)
    if t < 0.0:
        return 0.0, 0.0, 0.0
    if t >= duration:
        return end, 0.0, 0.0
    i = int(np.searchsorted([s[0] for s in starts], t, side="right")) - 1
    t0, x0, v0 = starts[i]
    T, c0, c1 = prof.segments[i]
    tau = t - t0
    dx, dv, acc = _old_within(tau, T, c0, c1)
    return x0 + v0 * tau + dx, v0 + dv, acc


def _old_trapezoid(traj, t):
    s = _old_profile(traj.profile, t)
    if traj.return_time is not None and t >= traj.return_time:
        back = _old_profile(traj.profile, t - traj.return_time)
        s = s[0] - back[0], s[1] - back[1], s[2] - back[2]
    dp = (traj.a_lin * s[0], traj.a_lin * s[1], traj.a_lin * s[2])
    return _old_reference(traj.start[:3, 3], traj.start[:3, :3], dp, traj.a_ang, s)


def _old_poly(c, t):
    powers = t ** np.arange(6)
    d1 = np.arange(1, 6) * c[1:]
    d2 = np.arange(2, 6) * np.arange(1, 5) * c[2:]
    return float(c @ powers), float(d1 @ powers[:5]), float(d2 @ powers[:4])


def _old_move_duration(start, goal, v_max=0.1, a_max=0.1, w_max=0.2, alpha_max=0.2):
    p0, R0 = start.pose[:3, 3], start.pose[:3, :3]
    v0, dp = R0 @ start.twist[:3], goal[:3, 3] - p0
    angle = float(np.linalg.norm(sm.core.lie.log_so3(goal[:3, :3] @ R0.T)))
    dist = float(np.linalg.norm(dp))
    T = max(0.5, 1.875 * dist / v_max, np.sqrt(5.7735 * dist / a_max), 1.875 * angle / w_max,
            np.sqrt(5.7735 * angle / alpha_max))
    for _ in range(60):
        coeffs = [_quintic(T, 0.0, v0[i], dp[i]) for i in range(3)]
        sig = _quintic(T, 0.0, 0.0, 1.0)
        ts = np.linspace(0.0, T, 101)
        lin = np.array([[_old_poly(c, t)[1:] for c in coeffs] for t in ts])
        ang = np.array([_old_poly(sig, t)[1:] for t in ts]) * angle
        v_bound = max(v_max, float(np.linalg.norm(v0)))
        if (np.linalg.norm(lin[:, :, 0], axis=1).max() <= v_bound * (1 + 1e-9)
                and np.linalg.norm(lin[:, :, 1], axis=1).max() <= a_max * (1 + 1e-9)
                and np.abs(ang[:, 0]).max() <= w_max * (1 + 1e-9)
                and np.abs(ang[:, 1]).max() <= alpha_max * (1 + 1e-9)):
            return T
        T *= 1.1
    return T


def _old_move(move, t):
    t = min(max(t, 0.0), move.duration)
    vals = np.array([_old_poly(c, t) for c in move.coeffs])
    return _old_reference(move.p0, move.R0, (vals[:, 0], vals[:, 1], vals[:, 2]), move.axis,
                          _old_poly(move.sigma, t))


def _assert_identical(table, oracle, ts, what):
    for k in range(len(ts)):
        want = oracle(float(ts[k]))
        for field in ("pose", "twist", "accel"):
            assert np.array_equal(getattr(table, field)[k], getattr(want, field)), (what, k,
                                                                                     field)


@pytest.mark.parametrize("path", SCENARIOS, ids=os.path.basename)
def test_samples_equal_the_scalar_sampler_on_every_scenario_and_goal_move(path):
    scen = sm.load_scenario(path)
    traj = scen.make_trajectory(sm.forward_kinematics(scen.controller_robot(), scen.phi0))
    ts = np.arange(scen.n_steps) * scen.dt
    _assert_identical(traj.samples(ts), lambda t: _old_trapezoid(traj, t), ts, scen.name)
    for frac in (0.0, 0.37, 0.9):
        now = traj.sample(frac * traj.duration)
        for goal in GOALS:
            g_goal = now.pose @ exp_se3_general(goal)
            move = sm.plan_pose_move(now, g_goal)
            assert move.duration == _old_move_duration(now, g_goal)
            ts_move = np.arange(int(move.duration / scen.dt) + 20) * scen.dt
            _assert_identical(move.samples(ts_move), lambda t, m=move: _old_move(m, t), ts_move,
                              f"{scen.name} goal move")


@pytest.mark.parametrize("path", SCENARIOS[:1], ids=os.path.basename)
def test_one_instant_equals_its_row_of_many(path):
    """``sample(t)`` is the one-row case: the same bits as row ``k`` of ``samples``."""
    scen = sm.load_scenario(path)
    g0 = sm.forward_kinematics(scen.controller_robot(), scen.phi0)
    ts = np.arange(scen.n_steps) * scen.dt
    move = sm.plan_pose_move(sm.Hold(g0).sample(0.0), g0 @ exp_se3_general(GOALS[0]))
    for traj in (scen.make_trajectory(g0), sm.Hold(g0), move):
        table = traj.samples(ts)
        for k in range(0, len(ts), 17):
            one = traj.sample(float(ts[k]))
            assert all(np.array_equal(getattr(one, f), getattr(table[k], f))
                       for f in ("pose", "twist", "accel"))
