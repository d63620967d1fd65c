"""Inertia matrix (34–39), its derivatives (43–46), Coriolis matrix (49), forward dynamics (51)."""

import numpy as np
import pytest
from support_numerics import assert_close_rel, central_difference, random_state, richardson

import spacemanip_ros as sm
from spacemanip_ros.core.dynamics import (
    Dynamics,
    body_jacobian_partial_eq46,
    jacobian_partials,
    mass_matrix_partials,
)
from spacemanip_ros.core.kinematics import Kinematics
from spacemanip_ros.core.momentum import kinetic_energy

SEEDS = range(3)


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_symmetric_positive_definite(robot, seed):
    phi, dphi = random_state(robot, seed)
    M = sm.mass_matrix(robot, phi)
    assert np.allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M)[0] > 0.0
    # Eq. (35) against the sum of body energies, eqs. (29)-(33).
    assert np.isclose(0.5 * dphi @ M @ dphi, kinetic_energy(robot, phi, dphi), rtol=1e-12)


def test_eq_34_needs_the_base(robot):
    """Erratum: summing k = 1..N as printed drops the base and misses ~all of H_o's mass."""
    phi, _ = random_state(robot, 0)
    kin = Kinematics(robot, phi)
    M_printed = sum(J.T @ D @ J for J, D in zip(kin.J_body[1:], robot.body_D[1:], strict=True))
    M = sm.mass_matrix(robot, phi)
    rel = np.abs(M_printed[:3, :3] - M[:3, :3]).max() / np.abs(M[:3, :3]).max()
    assert rel > 0.9  # the base carries 200 of the system's 208.6 kg


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_partials_equal_central_differences(robot, seed):
    phi, _ = random_state(robot, seed)
    dM = mass_matrix_partials(robot, phi)
    scale = np.abs(dM).max()  # relative to the tensor: dM/dphi_0..2 vanish (translations)
    for i in range(robot.n_dof):
        fd = central_difference(lambda p: sm.mass_matrix(robot, p), phi, np.eye(13)[i])
        assert_close_rel(dM[i], fd, 1e-6, f"dM/dphi_{i}", scale)
    assert np.abs(dM[:3]).max() == 0.0 and np.abs(dM[3:]).max() > 1.0


@pytest.mark.parametrize("seed", SEEDS)
def test_body_jacobian_partials_eq_46_and_finite_differences(robot, seed):
    """Eq. (46) literally, the bracket form, and central differences agree (j < i <= l_k)."""
    phi, _ = random_state(robot, seed)
    kin = Kinematics(robot, phi)
    count = 0
    for k in range(robot.n_bodies):
        dJ = jacobian_partials(kin.J_body[k])
        g0, lk = robot.body_g0[k], robot.body_l[k]
        scale = np.abs(dJ).max()
        for i in range(robot.n_dof):
            fd = central_difference(lambda p, k=k: Kinematics(robot, p).J_body[k], phi,
                                    np.eye(13)[i])
            assert_close_rel(dJ[i], fd, 1e-6, f"dJ_{k}/dphi_{i}", scale)
            for j in range(robot.n_dof):
                lit = body_jacobian_partial_eq46(robot, phi, g0, lk, i, j)
                assert np.allclose(lit, dJ[i][:, j], atol=1e-12)
                count += 1
    assert count == robot.n_bodies * 13 * 13


def test_eq_46_index_condition_as_printed_is_wrong(robot):
    """As printed (nonzero for i <= j), d J_j / d phi_j would be nonzero: it is zero."""
    phi, _ = random_state(robot, 1)
    kin = Kinematics(robot, phi)
    k = robot.n_bodies - 1
    for j in range(robot.body_l[k]):
        fd = central_difference(lambda p, j=j: Kinematics(robot, p).J_body[k][:, j], phi,
                                np.eye(13)[j])
        assert np.abs(fd).max() < 1e-8
    # ... while eq. (46)'s expression evaluated at i = j is not zero for most columns.
    printed = [np.abs(jacobian_partials(kin.J_body[k])[j + 1][:, j]).max() for j in range(12)]
    assert max(printed) > 1e-2


@pytest.mark.parametrize("seed", SEEDS)
def test_coriolis_skew_symmetry_and_paper_form(robot, seed):
    phi, dphi = random_state(robot, seed)
    dyn = Dynamics(robot, phi)
    C = dyn.coriolis(dphi)
    N = dyn.M_dot(dphi) - 2.0 * C
    assert np.abs(N + N.T).max() < 1e-10 * np.abs(C).max()
    C_paper = dyn.coriolis(dphi, "paper")
    assert np.allclose(C_paper @ dphi, C @ dphi, atol=1e-10)  # same equations of motion
    N_paper = dyn.M_dot(dphi) - 2.0 * C_paper
    assert np.abs(N_paper + N_paper.T).max() > 1e-3  # eq. (49) as printed is not skew
    assert np.allclose(sm.coriolis_matrix(robot, phi, dphi), C)


@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_rate_equals_finite_difference_in_time(robot, seed):
    phi, dphi = random_state(robot, seed)
    dyn = Dynamics(robot, phi)
    fd = central_difference(lambda p: sm.mass_matrix(robot, p), phi, dphi)
    assert_close_rel(dyn.M_dot(dphi), fd, 1e-6, "dM/dt (eq. 42)")


@pytest.mark.parametrize("seed", SEEDS)
def test_forward_dynamics_power_balance_and_momentum(robot, seed):
    """Along eq. (51): dK/dt = tau_m . dq, and the total momentum (65) does not change."""
    phi, dphi = random_state(robot, seed)
    tau = np.random.default_rng(seed).normal(size=7)
    dd = sm.forward_dynamics(robot, phi, dphi, tau)

    def along(f):
        return lambda s: f(phi + s[0] * dphi + 0.5 * s[0] ** 2 * dd, dphi + s[0] * dd)

    one = np.ones(1)
    dK = richardson(along(lambda p, v: kinetic_energy(robot, p, v)), np.zeros(1), one)
    assert np.isclose(dK, tau @ dphi[6:], rtol=1e-7, atol=1e-9)
    dP = richardson(along(lambda p, v: sm.spatial_momentum(robot, p, v)), np.zeros(1), one)
    P0 = sm.spatial_momentum(robot, phi, dphi)
    assert np.abs(dP).max() < 1e-7 * np.abs(P0).max()
