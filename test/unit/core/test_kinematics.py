"""Forward kinematics (eqs. 14–15, 131) and Jacobians (eqs. 20–27) of the paper's robot."""

import numpy as np
import pytest
from support_numerics import central_difference, random_state

import spacemanip_ros as sm
from spacemanip_ros.core.base_state import (
    base_body_twist,
    base_coordinates_from_pose,
    base_pose,
    base_rates_from_body_twist,
)
from spacemanip_ros.core.kinematics import (
    Kinematics,
    arm_reach,
    body_jacobian_eq25,
    forward_kinematics,
    link_poses,
)
from spacemanip_ros.core.lie import Ad, inv_se3, vee6


def test_eq_131_initial_pose_of_10_2_1(robot):
    """Phi_9 = 60 deg, Phi_10 = -90 deg: the output pose of eq. (131) to its printed digits."""
    phi = np.zeros(13)
    phi[8], phi[9] = np.deg2rad(60.0), np.deg2rad(-90.0)
    g = sm.forward_kinematics(robot, phi)
    printed = np.array([[1, 0, 0, 0.14], [0, 0.866, 0.5, 3.25], [0, -0.5, 0.866, 1.37],
                        [0, 0, 0, 1]])
    assert np.abs(g - printed).max() < 0.005  # printed to 2-3 digits
    assert np.allclose(g.round(3)[:3, :3], printed[:3, :3])
    assert np.allclose(g[:3, 3].round(2), printed[:3, 3])


def test_zero_configuration_is_g_sN0(robot):
    g = sm.forward_kinematics(robot, np.zeros(13))
    assert np.allclose(g[:3, :3], np.eye(3)) and np.allclose(g[:3, 3], [0.14, 4.5, 0.64])


@pytest.mark.parametrize("seed", range(4))
def test_body_jacobian_is_derivative_of_forward_kinematics(robot, seed):
    phi, _ = random_state(robot, seed)
    J = sm.body_jacobian(robot, phi)
    g_inv = inv_se3(sm.forward_kinematics(robot, phi))
    for i in range(robot.n_dof):
        e = np.eye(robot.n_dof)[i]
        dg = central_difference(lambda p: sm.forward_kinematics(robot, p), phi, e)
        assert np.allclose(vee6(g_inv @ dg), J[:, i], atol=1e-8), i


@pytest.mark.parametrize("seed", range(4))
def test_eq_25_equals_eq_27_and_spatial_jacobian(robot, seed):
    """Two routes to J^b (eq. 25 column by column; eq. 27 from the spatial Jacobian)."""
    phi, _ = random_state(robot, seed)
    kin = Kinematics(robot, phi)
    assert np.allclose(body_jacobian_eq25(robot, phi, robot.out_g0, robot.out_l), kin.J_out,
                       atol=1e-12)
    for k in range(robot.n_bodies):
        J25 = body_jacobian_eq25(robot, phi, robot.body_g0[k], robot.body_l[k])
        assert np.allclose(J25, kin.J_body[k], atol=1e-12)
    assert np.allclose(Ad(kin.g_out) @ kin.J_out, sm.spatial_jacobian(robot, phi), atol=1e-12)


def test_arm_joints_do_not_move_preceding_bodies(robot):
    """Eq. (20): body k's Jacobian has zero columns past l_k."""
    kin = Kinematics(robot, random_state(robot, 7)[0])
    for k, lk in enumerate(robot.body_l):
        assert np.all(kin.J_body[k][:, lk:] == 0.0)


@pytest.mark.parametrize("seed", range(3))
def test_base_pose_and_twist_conversions_round_trip(robot, seed):
    phi, dphi = random_state(robot, seed)
    theta, dtheta = phi[:6], dphi[:6]
    g = base_pose(robot, theta)
    assert np.allclose(g, Kinematics(robot, phi).g_body[0])
    assert np.allclose(base_coordinates_from_pose(robot, g), theta, atol=1e-12)
    V = base_body_twist(robot, theta, dtheta)
    assert np.allclose(V, Kinematics(robot, phi).J_body[0] @ dphi)
    assert np.allclose(base_rates_from_body_twist(robot, theta, V), dtheta)
    wrapped = theta.copy()
    wrapped[3] += 2 * np.pi
    assert np.allclose(base_coordinates_from_pose(robot, g, theta_hint=wrapped), wrapped)


@pytest.mark.parametrize("seed", range(3))
def test_the_hint_chooses_branch_and_turns_never_the_bits(robot, seed):
    """
    Unwrapping by the hint changes an angle by whole turns (2 pi k) only, bit for bit.

    Before, ``hint + (c - hint + pi) % 2 pi - pi`` rounded with the hint: a controller that
    received an odometry twice (a re-sent state) got other last bits than a re-simulation
    of its bag, 2.6e-13 Nm off over 10.2.2.
    """
    rng = np.random.default_rng(seed)
    theta = random_state(robot, seed)[0][:6]
    g = base_pose(robot, theta)
    plain = base_coordinates_from_pose(robot, g)
    for _ in range(20):
        hint = plain + rng.normal(0.0, 0.3, 6)  # near: no turn, the angles exactly the plain
        assert np.array_equal(base_coordinates_from_pose(robot, g, theta_hint=hint), plain)
        turns = rng.integers(-3, 4, 3)
        far = hint.copy()
        far[3:] += 2 * np.pi * turns
        got = base_coordinates_from_pose(robot, g, theta_hint=far)
        assert np.array_equal(got[3:], plain[3:] + 2 * np.pi * turns)  # the same products


def test_singular_base_is_detected(robot):
    phi = np.zeros(13)
    phi[4] = np.pi / 2
    with pytest.raises(sm.SingularBaseError, match=r"phi\[4\]"):
        sm.spatial_momentum(robot, phi, np.zeros(13))
    with pytest.raises(sm.SingularBaseError):
        base_coordinates_from_pose(robot, base_pose(robot, phi[:6]))


def test_arm_reach_bounds_the_output_distance_from_the_first_joint():
    """``arm_reach``: never exceeded over random configurations, nearly reached at zero."""
    robot = sm.load_robot()
    bound = arm_reach(robot)
    rng = np.random.default_rng(11)
    first = robot.body_groups[1][0]  # the first arm joint's child link (on its axis)
    worst = 0.0
    for _ in range(300):
        phi = rng.uniform(-np.pi, np.pi, robot.n_dof)
        links = link_poses(robot, phi)
        d = np.linalg.norm(forward_kinematics(robot, phi)[:3, 3] - links[first][:3, 3])
        worst = max(worst, float(d))
    zero = np.linalg.norm(robot.out_g0[:3, 3] - link_poses(robot, np.zeros(robot.n_dof))[
        first][:3, 3])
    assert worst <= bound + 1e-12 and zero <= bound
    assert zero > 0.9 * bound  # the straight arm nearly attains it (offsets of 0.1 m aside)
    assert bound == pytest.approx(4.28)  # the paper arm: 0.1 + 0.1 + 2 + 2 + 0.04 + 0.04


@pytest.mark.parametrize("masses", ["table2", "table3"])
def test_forward_kinematics_is_the_kinematics_output_pose_bit_for_bit(masses):
    """The lean product of exponentials (no Jacobians) is Kinematics' g_out, same products."""
    robot = sm.load_robot(masses=masses)  # the masses move the world frame (eq. 130)
    rng = np.random.default_rng(7)
    for _ in range(20):
        phi = rng.uniform(-1.2, 1.2, robot.n_dof)
        np.testing.assert_array_equal(forward_kinematics(robot, phi),
                                      Kinematics(robot, phi).g_out)
    with pytest.raises(ValueError, match=r"phi has shape \(3,\)"):
        forward_kinematics(robot, np.zeros(3))
