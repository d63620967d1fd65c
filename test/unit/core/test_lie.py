"""Lie-group helpers (eqs. 2–10) against scipy's matrix exponential and their definitions."""

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from spacemanip_ros.core import lie


def random_twist(rng, unit_w=True):
    xi = rng.normal(size=6)
    if unit_w:
        xi[3:] /= np.linalg.norm(xi[3:])
    return xi


@pytest.mark.parametrize("seed", range(5))
def test_exp_se3_matches_matrix_exponential(seed):
    rng = np.random.default_rng(seed)
    xi, angle = random_twist(rng), rng.uniform(-3, 3)
    assert np.allclose(lie.exp_se3(xi, angle), expm(lie.hat6(xi) * angle), atol=1e-12)
    prism = np.concatenate([rng.normal(size=3), np.zeros(3)])
    assert np.allclose(lie.exp_se3(prism, angle), expm(lie.hat6(prism) * angle), atol=1e-12)
    general = rng.normal(size=6)
    assert np.allclose(lie.exp_se3_general(general), expm(lie.hat6(general)), atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_exp_so3_rodrigues_and_log(seed):
    rng = np.random.default_rng(seed)
    w = rng.normal(size=3)
    w /= np.linalg.norm(w)
    angle = rng.uniform(-3.1, 3.1)
    R = lie.exp_so3(w, angle)
    assert np.allclose(R, expm(lie.hat3(w) * angle), atol=1e-12)
    assert np.allclose(lie.exp_so3(*_axis_angle(lie.log_so3(R))), R, atol=1e-10)


def _axis_angle(r):
    n = np.linalg.norm(r)
    return r / n, n


def test_log_so3_near_pi():
    w = np.array([1.0, 2.0, -2.0]) / 3.0
    R = lie.exp_so3(w, np.pi - 1e-8)
    axis, angle = _axis_angle(lie.log_so3(R))
    assert np.allclose(lie.exp_so3(axis, angle), R, atol=1e-7)


@pytest.mark.parametrize("seed", range(5))
def test_adjoint_definitions(seed):
    rng = np.random.default_rng(seed)
    g = lie.exp_se3_general(rng.normal(size=6))
    xi, eta = rng.normal(size=6), rng.normal(size=6)
    # Ad_g xi = (g xi^ g^-1)^v, eq. (9)
    assert np.allclose(lie.hat6(lie.Ad(g) @ xi), g @ lie.hat6(xi) @ np.linalg.inv(g))
    assert np.allclose(lie.Ad_inv(g), np.linalg.inv(lie.Ad(g)))
    assert np.allclose(lie.inv_se3(g), np.linalg.inv(g))
    # ad_xi eta = [xi^, eta^]^v, eq. (10)
    bracket = lie.hat6(xi) @ lie.hat6(eta) - lie.hat6(eta) @ lie.hat6(xi)
    assert np.allclose(lie.hat6(lie.ad(xi) @ eta), bracket)
    assert np.allclose(lie.vee6(lie.hat6(xi)), xi)


@pytest.mark.parametrize("seed", range(5))
def test_quaternion_and_rpy_match_scipy(seed):
    rng = np.random.default_rng(seed)
    R = Rotation.random(random_state=seed).as_matrix()
    q = lie.quat_from_rot(R)
    assert np.isclose(np.linalg.norm(q), 1.0) and q[3] >= 0.0
    assert np.allclose(lie.rot_from_quat(q), R, atol=1e-12)
    rpy = rng.uniform(-1.5, 1.5, 3)
    assert np.allclose(lie.rot_from_rpy(rpy), Rotation.from_euler("xyz", rpy).as_matrix())
