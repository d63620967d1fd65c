"""Momentum (55–67), reduction on the momentum level set (68–86), generalized Jacobian (87–93)."""

import numpy as np
import pytest
from support_numerics import assert_close_rel, central_difference, random_state

import spacemanip_ros as sm
from spacemanip_ros.core.dynamics import spatial_jacobian_partials
from spacemanip_ros.core.kinematics import Kinematics
from spacemanip_ros.core.momentum import center_of_mass, spatial_momentum_of_bodies
from spacemanip_ros.core.reduction import base_jacobian_dot, momentum_map

SEEDS = range(3)


def _state(robot, seed):
    phi, dphi = random_state(robot, seed)
    mu = np.random.default_rng(100 + seed).normal(0.0, 5.0, 6)
    return phi, dphi[6:], mu


@pytest.mark.parametrize("seed", SEEDS)
def test_momentum_two_routes_and_centre_of_mass(robot, seed):
    """Eq. (65) equals the sum of body momenta (58)–(60); its linear part is m_tot dc/dt."""
    phi, dphi = random_state(robot, seed)
    P = sm.spatial_momentum(robot, phi, dphi)
    assert np.allclose(P, spatial_momentum_of_bodies(robot, phi, dphi), rtol=1e-12, atol=1e-10)
    dc = central_difference(lambda p: center_of_mass(robot, p), phi, dphi)
    assert np.allclose(P[:3], robot.total_mass * dc, rtol=1e-8, atol=1e-8)


def _S_B(robot, mu):
    def f(p):
        kin = Kinematics(robot, p)
        return momentum_map(kin, sm.mass_matrix(robot, p), mu)
    return f


@pytest.mark.parametrize("seed", SEEDS)
def test_level_set_velocity_carries_mu(robot, seed):
    """Eq. (68): dtheta = B - S dq puts the state on the level set P^s = mu (66)."""
    phi, dq, mu = _state(robot, seed)
    rd = sm.reduced_dynamics(robot, phi, dq, mu)
    assert np.allclose(sm.spatial_momentum(robot, phi, rd.dphi), mu, atol=1e-10)
    assert np.allclose(rd.dphi[6:], dq)


@pytest.mark.parametrize("seed", SEEDS)
def test_S_B_rates_equal_finite_differences(robot, seed):
    """Eqs. (72)–(73) restricted to the level set, (79)–(80): 𝕊 and 𝔹."""
    phi, dq, mu = _state(robot, seed)
    rd = sm.reduced_dynamics(robot, phi, dq, mu)
    f = _S_B(robot, mu)
    dS = central_difference(lambda p: f(p)[0], phi, rd.dphi)
    dB = central_difference(lambda p: f(p)[1], phi, rd.dphi)
    assert_close_rel(rd.Sd, dS, 1e-6, "𝕊 (eq. 79)")
    assert_close_rel(rd.Bd, dB, 1e-6, "𝔹 (eq. 80)")


@pytest.mark.parametrize("seed", SEEDS)
def test_base_spatial_jacobian_rate(robot, seed):
    """Eqs. (75)–(78) against central differences, and erratum (78): the sum starts at i = 1."""
    phi, dphi = random_state(robot, seed)
    kin = Kinematics(robot, phi)
    fd = central_difference(lambda p: Kinematics(robot, p).J_s[:, :6], phi, dphi)
    assert_close_rel(base_jacobian_dot(kin, dphi), fd, 1e-6, "dJ0s/dt")
    partials = spatial_jacobian_partials(kin.J_s[:, :6])
    printed = np.tensordot(dphi[1:6], partials[1:], axes=1)  # (78) as printed: i = 2..6
    assert np.abs(printed - fd).max() > 1e-3 * np.abs(fd).max()


@pytest.mark.parametrize("seed", SEEDS)
def test_generalized_jacobian_and_its_rates(robot, seed):
    """J* (90), 𝕁* (92), 𝕁_o (93) against central differences along the level-set velocity."""
    phi, dq, mu = _state(robot, seed)
    rd = sm.reduced_dynamics(robot, phi, dq, mu)
    f = _S_B(robot, mu)

    def J_star(p):
        J = Kinematics(robot, p).J_out
        return J[:, 6:] - J[:, :6] @ f(p)[0]

    assert np.allclose(rd.J_star, J_star(phi))
    assert_close_rel(rd.Jd_star, central_difference(J_star, phi, rd.dphi), 1e-6, "𝕁*")
    Jo = central_difference(lambda p: Kinematics(robot, p).J_out[:, :6], phi, rd.dphi)
    assert_close_rel(rd.Jd_o, Jo, 1e-6, "𝕁_o")
    # Eq. (89): the output twist from the reduced map equals J_N^b dphi.
    V = Kinematics(robot, phi).J_out @ rd.dphi
    assert np.abs(rd.V_out - V).max() < 1e-9 * max(1.0, np.abs(V).max())


@pytest.mark.parametrize("seed", SEEDS)
def test_reduced_dynamics_equal_full_dynamics_on_level_set(robot, seed):
    """Eq. (83) with (84)–(86) gives the arm accelerations of eq. (51); (71) the base's."""
    phi, dq, mu = _state(robot, seed)
    tau = np.random.default_rng(seed).normal(size=7)
    rd = sm.reduced_dynamics(robot, phi, dq, mu)
    ddq = np.linalg.solve(rd.M, tau - rd.C @ dq - rd.E)
    dd = sm.forward_dynamics(robot, phi, rd.dphi, tau)
    assert_close_rel(ddq, dd[6:], 1e-10, "ddq (83) vs (51)")
    assert_close_rel(rd.Bd - rd.Sd @ dq - rd.S @ ddq, dd[:6], 1e-10, "ddtheta (71)")
    # Eq. (91): output acceleration = J* ddq + 𝕁* dq + 𝕁_o B + J_o 𝔹 = d/dt (J_N^b dphi).
    V = central_difference(lambda s: Kinematics(robot, phi + s[0] * rd.dphi + 0.5 * s[0] ** 2
                                                * dd).J_out @ (rd.dphi + s[0] * dd),
                           np.zeros(1), np.ones(1))
    assert_close_rel(rd.J_star @ ddq + rd.out_bias, V, 1e-6, "dV_N^b (91)")


@pytest.mark.parametrize("seed", SEEDS)
def test_reduced_inertia_spd_and_coriolis_form_invariance(robot, seed):
    phi, dq, mu = _state(robot, seed)
    rd = sm.reduced_dynamics(robot, phi, dq, mu)
    assert np.allclose(rd.M, rd.M.T, atol=1e-12) and np.linalg.eigvalsh(rd.M)[0] > 0.0
    rp = sm.reduced_dynamics(robot, phi, dq, mu, coriolis_form="paper")
    assert np.allclose(rp.C @ dq + rp.E, rd.C @ dq + rd.E, atol=1e-10)
    assert np.abs(rp.C - rd.C).max() > 1e-6  # the split into C and E depends on the form
