"""Time-aligned controller inputs (``core/input_assembly.py``), in process: no ROS."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.closed_loop import run_closed_loop
from spacemanip_ros.core.input_assembly import InputAssembler, base_at, reference_at
from spacemanip_ros.core.lie import exp_se3_general, log_so3
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.trajectory import Reference

MS = 1_000_000  # ns


def ref_at(k: int) -> Reference:
    return Reference(np.eye(4), np.full(6, float(k)), np.zeros(6))


def test_exact_answers_complete_stamps_in_order_with_the_stamps_period():
    a = InputAssembler("exact", 0.01, 0.0)
    q = np.zeros(7)
    for k in (1, 2):
        a.add_joints(k * 10 * MS, q, q)
        a.add_base(k * 10 * MS, np.zeros(6), np.zeros(6))
    assert a.next() is None  # no reference yet
    a.add_reference(20 * MS, ref_at(2))
    a.add_reference(10 * MS, ref_at(1))
    first = a.next()
    assert first.stamp == 10 * MS and first.period == 0.01 and not first.aligned
    a.mark_answered(first.stamp, first)
    second = a.next()
    assert second.stamp == 20 * MS and second.period == 0.01 and second.ref.twist[0] == 2.0
    a.mark_answered(second.stamp, second)
    assert a.next() is None and a.steps == 2 and a.aligned_steps == 0
    # A plant at 5 ms: the period is the stamps' (the integral and observer use it).
    a.add_joints(25 * MS, q, q)
    a.add_base(25 * MS, np.zeros(6), np.zeros(6))
    a.add_reference(25 * MS, ref_at(3))
    assert a.next().period == 0.005


def test_base_interpolation_and_propagation_are_exact_on_polynomials():
    rng = np.random.default_rng(2)
    c0, c1, c2, c3 = rng.standard_normal((4, 6))

    def cubic(t: float) -> tuple:
        return c0 + c1 * t + c2 * t**2 + c3 * t**3, c1 + 2 * c2 * t + 3 * c3 * t**2

    samples = {s: cubic(s / 1e9) for s in (10 * MS, 20 * MS)}
    (x, v), gap = base_at(samples, 13 * MS, 10 * MS)
    np.testing.assert_allclose(x, cubic(0.013)[0], atol=1e-14)  # Hermite: exact on cubics
    assert gap == 7 * MS
    # The rates are interpolated linearly: exact for a quadratic.
    quad = {s: (c0 + c1 * s / 1e9 + c2 * (s / 1e9) ** 2, c1 + 2 * c2 * s / 1e9)
            for s in (10 * MS, 20 * MS)}
    (_, v), _ = base_at(quad, 16 * MS, 10 * MS)
    np.testing.assert_allclose(v, c1 + 2 * c2 * 0.016, atol=1e-14)
    # One sample: propagated with its rates, exact on a line, forward and back.
    line = {20 * MS: (c0 + c1 * 0.02, c1)}
    for t in (24 * MS, 17 * MS):
        (x, _), gap = base_at(line, t, 5 * MS)
        np.testing.assert_allclose(x, c0 + c1 * t / 1e9, atol=1e-14)
        assert gap == abs(t - 20 * MS)
    assert base_at(line, 26 * MS, 5 * MS) is None  # beyond max_gap
    # Two older samples: extrapolated with the rates' slope, exact on a quadratic.
    (x, v), gap = base_at(quad, 27 * MS, 10 * MS)
    np.testing.assert_allclose(x, c0 + c1 * 0.027 + c2 * 0.027**2, atol=1e-14)
    np.testing.assert_allclose(v, c1 + 2 * c2 * 0.027, atol=1e-14)
    assert gap == 7 * MS


def test_reference_propagation_follows_the_trajectory_to_second_order():
    """A trapezoid sampled 10 ms early and propagated equals the sample at the stamp."""
    scen = sm.load_scenario("trapezoid")
    traj = scen.make_trajectory(sm.forward_kinematics(scen.controller_robot(), scen.phi0))
    worst_prop = worst_hold = 0.0
    for t in np.arange(0.02, 2.3, 0.05):
        s, k = int(round((t - 0.01) * 1e9)), int(round(t * 1e9))
        true = traj.sample(k / 1e9)
        early = traj.sample(s / 1e9)
        prop, gap = reference_at({s: early}, k, 20 * MS)
        assert gap == 10 * MS
        err = np.linalg.norm(prop.pose[:3, 3] - true.pose[:3, 3]) + np.linalg.norm(
            log_so3(prop.pose[:3, :3].T @ true.pose[:3, :3]))
        worst_prop = max(worst_prop, err, float(np.abs(prop.twist - true.twist).max()) * 0.01)
        worst_hold = max(worst_hold, np.linalg.norm(early.pose[:3, 3] - true.pose[:3, 3]))
    print(f"propagated: {worst_prop:.2e}, held: {worst_hold:.2e}")
    # 2.0e-6 here (the blends' jerk); the hold is what `latest` did before: 2.4e-3.
    assert worst_prop < 1e-5 and worst_hold > 1e-3
    # Constant body twist: exactly the exponential.
    V = np.array([0.1, -0.2, 0.05, 0.3, 0.1, -0.2])
    r, _ = reference_at({0: Reference(np.eye(4), V, np.zeros(6))}, 7 * MS, 10 * MS)
    np.testing.assert_allclose(r.pose, exp_se3_general(V * 0.007), atol=1e-15)


def test_latest_answers_the_newest_state_and_counts_the_skipped():
    a = InputAssembler("latest", 0.01, 0.02)
    q = np.zeros(7)
    a.add_base(0, np.zeros(6), np.zeros(6))
    a.add_reference(0, ref_at(0))
    a.add_joints(10 * MS, q, q)
    a.add_joints(20 * MS, q, q)  # a state never answered (the controller was busy)
    got = a.next()
    assert got.stamp == 20 * MS and got.base_gap == got.ref_gap == 20 * MS and got.aligned
    assert a.skipped == 1
    a.mark_answered(got.stamp, got)
    a.add_joints(50 * MS, q, q)  # the base state is 50 ms old: beyond max_gap, not answered
    assert a.next() is None
    a.add_base(50 * MS, np.ones(6), np.zeros(6))
    a.add_reference(45 * MS, ref_at(1))
    got = a.next()
    assert got.stamp == 50 * MS and got.base_gap == 0 and got.ref_gap == 5 * MS
    assert got.period == pytest.approx(0.03) and np.all(got.phi[:6] == 1.0)
    a.mark_answered(got.stamp, got)
    assert a.next() is None and a.steps == 2 and a.aligned_steps == 2
    a.restart(10 * MS)  # a reset: the old run's later samples go
    assert max(a.base) <= 10 * MS and max(a.joints) <= 10 * MS and a.answered is None


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="sync mode"):
        InputAssembler("nearest", 0.01, 0.02)
    with pytest.raises(ValueError, match="max_gap"):
        InputAssembler("latest", 0.01, float("nan"))


def test_a_5ms_plant_with_the_default_dt_equals_a_5ms_loop():
    """
    Take the period from the stamps.

    A plant at 5 ms with a controller whose ``dt`` is the scenario's 10 ms gives the 5 ms
    offline loop's commands bit for bit (before: 1.5 cm off at the end of 10.2.1).
    """
    scen = sm.load_scenario("trapezoid")
    n = 120
    traj = scen.make_trajectory(sm.forward_kinematics(scen.controller_robot(), scen.phi0))
    ref_plant = Plant(scen.plant_robot(), scen.phi0, scen.dphi0, scen.substep / 2)
    offline = run_closed_loop(ref_plant, scen.make_controller(dt=0.005), traj, 0.005, n)
    plant = Plant(scen.plant_robot(), scen.phi0, scen.dphi0, scen.substep / 2)
    ctrl = scen.make_controller()  # dt 0.01, the scenario's
    assert ctrl.dt == 0.01
    a = InputAssembler("exact", ctrl.dt, 0.0)
    for k in range(n):
        stamp = k * 5 * MS
        a.add_joints(stamp, plant.phi[6:].copy(), plant.dphi[6:].copy())
        a.add_base(stamp, plant.phi[:6].copy(), plant.dphi[:6].copy())
        a.add_reference(stamp, traj.sample(k * 0.005))  # the offline loop's instants
        got = a.next()
        if k == 0:  # the first state's period is dt: the 5 ms loop's first period is 5 ms
            got = dataclasses.replace(got, period=0.005)
        tau, _ = ctrl.step(got.phi, got.dphi, got.ref, got.period)
        a.mark_answered(got.stamp, got)
        np.testing.assert_array_equal(tau, offline.tau[k])
        plant.step(tau, 0.005)
    # Without the stamps' period (dt 0.01 for the integral and observer) the run differs.
    plant2 = Plant(scen.plant_robot(), scen.phi0, scen.dphi0, scen.substep / 2)
    ctrl2 = scen.make_controller()
    for k in range(n):
        tau2, _ = ctrl2.step(plant2.phi, plant2.dphi, traj.sample(k * 0.005))
        plant2.step(tau2, 0.005)
    assert np.abs(tau2 - offline.tau[-1]).max() > 1e-6


def test_a_stamp_going_back_on_one_input_is_a_reset_not_a_late_sample():
    """Per input: a late odometry after a newer joint state is no reset; a jump back is."""
    a = InputAssembler("exact", 0.01, 0.0)
    q = np.zeros(7)
    assert not a.jumped_back("js", 20 * MS) and not a.jumped_back("odom", 10 * MS)  # late
    a.add_joints(20 * MS, q, q)
    a.add_base(30 * MS, np.zeros(6), np.zeros(6))
    a.mark_answered(20 * MS)
    assert not a.jumped_back("odom", 30 * MS)
    assert a.jumped_back("js", 0)  # the plant restarted at t = 0
    assert a.answered is None and not a.joints and not a.base  # the old run's samples go
    assert not a.jumped_back("odom", 0)  # the other input's first stamp of the new run


def test_a_re_sent_state_is_no_reset_and_an_earlier_one_is():
    """
    Reset detection (``jumped_back``): only a stamp before the same input's last one resets.

    A lockstep simulator re-sends an unanswered state with its stamp; taken for a reset, each
    re-send would clear the controller's integral, observer and posture.
    """
    a = InputAssembler("exact", 0.01, 0.0)
    assert not a.jumped_back("joint_states", 30 * MS)  # the first stamp
    assert not a.jumped_back("joint_states", 30 * MS)  # re-sent
    assert not a.jumped_back("joint_states", 40 * MS)
    assert not a.jumped_back("base/odom", 40 * MS)  # another input's own history
    a.add_joints(40 * MS, np.zeros(7), np.zeros(7))
    a.add_joints(50 * MS, np.zeros(7), np.zeros(7))
    assert a.jumped_back("joint_states", 0)  # the plant reset
    assert 50 * MS not in a.joints and 40 * MS not in a.joints  # the old run's rest dropped
    assert not a.jumped_back("joint_states", 0) and not a.jumped_back("base/odom", 0)


def test_stamps_rounded_to_the_nanosecond_give_the_nominal_period():
    """A 300 Hz plant's ns stamps alternate 3333333 / 3333334 ns: the period is dt itself."""
    dt = 1.0 / 300.0
    a = InputAssembler("exact", dt, 0.0)
    q = np.zeros(7)
    periods = []
    for k in range(1, 8):
        stamp = round(k * dt * 1e9)
        a.add_joints(stamp, q, q)
        a.add_base(stamp, np.zeros(6), np.zeros(6))
        a.add_reference(stamp, ref_at(k))
        got = a.next()
        a.mark_answered(got.stamp, got)
        periods.append(got.period)
    assert periods == [dt] * 7  # bit for bit: the integral and the observer use it
