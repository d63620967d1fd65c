"""The fast path (core/fast.py, both backends) against the paper's route, at random states."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from benchmarks.chain_urdf import load_chain
from spacemanip_ros.core.dynamics import Dynamics
from spacemanip_ros.core.errors import SingularBaseError
from spacemanip_ros.core.fast import BACKENDS, FastModel
from spacemanip_ros.core.kinematics import Kinematics
from spacemanip_ros.core.momentum import spatial_momentum, spatial_momentum_of_bodies
from spacemanip_ros.core.reduction import control_terms_paper, reduced_dynamics
from spacemanip_ros.core.robot import load_robot

TOL = 1e-10  # relative, direct terms
TOL_STENCIL = 1e-8  # relative, time derivatives by a 6th-order difference (error ~ 1e-12)
SEEDS = (0, 1, 2, 3)
HAVE_NUMBA = importlib.util.find_spec("numba") is not None


@pytest.fixture(scope="module", params=["paper", "chain9", "chain14"])
def robot(request, tmp_path_factory):
    if request.param == "paper":
        return load_robot()
    n_arm = int(request.param[len("chain"):])
    return load_chain(str(tmp_path_factory.mktemp("urdf")), n_arm)


@pytest.fixture(scope="module", params=list(BACKENDS))
def backend(request):
    if request.param == "numba" and not HAVE_NUMBA:
        pytest.skip("numba not installed")
    return request.param


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-1.2, 1.2, robot.n_dof)
    phi[:3] = rng.normal(size=3)
    dphi = rng.normal(size=robot.n_dof)
    mu = rng.normal(size=6) * np.array([5.0, 5.0, 5.0, 20.0, 20.0, 20.0])
    tau = rng.normal(size=robot.n_arm) * 3.0
    return phi, dphi, mu, tau


def _rel(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def _ddt(f, phi, dphi, h=5e-3):
    """``d/dt f(phi + t dphi)`` at t = 0 by the 6th-order central difference."""
    c = (1.0 / 60.0, -3.0 / 20.0, 3.0 / 4.0)
    return sum(ck * (f(phi + k * h * dphi) - f(phi - k * h * dphi))
               for k, ck in zip((3, 2, 1), c, strict=True)) / h


@pytest.mark.parametrize("seed", SEEDS)
def test_full_terms_agree(robot, backend, seed):
    phi, dphi, _, tau = _state(robot, seed)
    fm = FastModel(robot, backend)
    dyn = Dynamics(robot, phi)
    assert _rel(fm.mass_matrix(phi), dyn.M) < TOL
    assert _rel(fm.bias(phi, dphi), dyn.bias(dphi)) < TOL
    assert _rel(fm.output_jacobian(phi), Kinematics(robot, phi).J_out) < TOL
    P = fm.momentum(phi, dphi)
    assert _rel(P, spatial_momentum(robot, phi, dphi)) < TOL
    assert _rel(P, spatial_momentum_of_bodies(robot, phi, dphi)) < TOL
    tau_full = np.concatenate([np.zeros(6), tau])
    ddphi_paper = np.linalg.solve(dyn.M, tau_full - dyn.bias(dphi))
    assert _rel(fm.forward_dynamics(phi, dphi, tau), ddphi_paper) < TOL


@pytest.mark.parametrize("seed", SEEDS)
def test_control_terms_agree(robot, backend, seed):
    phi, dphi, mu, _ = _state(robot, seed)
    fast = FastModel(robot, backend).control_terms(phi, dphi[6:], mu)
    paper = control_terms_paper(robot, phi, dphi[6:], mu)
    for name in ("M", "h", "J_star", "out_bias", "V_out", "g_out", "dphi"):
        assert _rel(getattr(fast, name), getattr(paper, name)) < TOL, name


@pytest.mark.parametrize("seed", SEEDS)
def test_control_terms_of_a_measured_state(robot, backend, seed):
    """One pass: the momentum of the measured state (65) and the terms on its level set."""
    phi, dphi, _, _ = _state(robot, seed)
    mu_paper = spatial_momentum(robot, phi, dphi)
    mu, fast = FastModel(robot, backend).control_terms_measured(phi, dphi)
    assert _rel(mu, mu_paper) < TOL
    paper = control_terms_paper(robot, phi, dphi[6:], mu_paper)
    for name in ("M", "h", "J_star", "out_bias", "V_out", "g_out", "dphi"):
        assert _rel(getattr(fast, name), getattr(paper, name)) < TOL, name
    assert _rel(fast.dphi, dphi) < TOL  # the measured velocity is on its own level set


@pytest.mark.parametrize("seed", SEEDS)
def test_reduced_quantities_from_fast_terms(robot, backend, seed):
    """S, B, 𝕊, 𝔹, M, C dq + E, J*, 𝕁* dq and 𝕁_o B + J_o 𝔹 of eqs. (68)–(92)."""
    phi, dphi, mu, _ = _state(robot, seed)
    dq = dphi[6:]
    fm = FastModel(robot, backend)
    rd = reduced_dynamics(robot, phi, dq, mu)
    ct = fm.control_terms(phi, dq, mu)
    S, B = fm.momentum_map(phi, mu)
    assert _rel(S, rd.S) < TOL and _rel(B, rd.B) < TOL
    assert _rel(ct.dphi[:6], B - S @ dq) < TOL
    assert _rel(ct.M, rd.M) < TOL
    assert _rel(ct.h, rd.C @ dq + rd.E) < TOL
    assert _rel(ct.J_star, rd.J_star) < TOL
    # Time derivatives along the level-set motion (eqs. 72–73, 79–80, 92).
    v = ct.dphi
    Sd = _ddt(lambda p: fm.momentum_map(p, mu)[0], phi, v)
    Bd = _ddt(lambda p: fm.momentum_map(p, mu)[1], phi, v)
    assert _rel(Sd, rd.Sd) < TOL_STENCIL and _rel(Bd, rd.Bd) < TOL_STENCIL
    Jd_star_dq = _ddt(lambda p: fm.control_terms(p, dq, mu).J_star @ dq, phi, v)
    assert _rel(Jd_star_dq, rd.Jd_star @ dq) < TOL_STENCIL
    rest = ct.out_bias - Jd_star_dq  # 𝕁_o B + J_o 𝔹, scaled by |out_bias| (cancellation)
    err = np.linalg.norm(rest - (rd.Jd_o @ rd.B + rd.J_o @ rd.Bd))
    assert err < TOL_STENCIL * np.linalg.norm(ct.out_bias)
    # Exact: with tau = h the arm does not accelerate and ddtheta = 𝔹 - 𝕊 dq.
    ddphi = fm.forward_dynamics(phi, v, ct.h)
    assert np.linalg.norm(ddphi[6:]) < TOL * np.linalg.norm(ddphi)
    assert _rel(ddphi[:6], rd.Bd - rd.Sd @ dq) < TOL


def test_backends_agree_bitwise_close(robot):
    if not HAVE_NUMBA:
        pytest.skip("numba not installed")
    phi, dphi, mu, tau = _state(robot, 7)
    a, b = FastModel(robot, "numpy"), FastModel(robot, "numba")
    assert _rel(a.forward_dynamics(phi, dphi, tau), b.forward_dynamics(phi, dphi, tau)) < TOL
    assert _rel(a.control_terms(phi, dphi[6:], mu).h, b.control_terms(phi, dphi[6:], mu).h) < TOL


def test_results_do_not_alias_work_arrays(backend):
    robot = load_robot()
    fm = FastModel(robot, backend)
    phi, dphi, mu, tau = _state(robot, 0)
    first = fm.control_terms(phi, dphi[6:], mu)
    M0, h0, g0 = first.M.copy(), first.h.copy(), first.g_out.copy()
    mm = fm.mass_matrix(phi)
    mm0 = mm.copy()
    phi2, dphi2, mu2, _ = _state(robot, 1)
    fm.control_terms(phi2, dphi2[6:], mu2)
    fm.forward_dynamics(phi2, dphi2, tau)
    assert np.array_equal(first.M, M0) and np.array_equal(first.h, h0)
    assert np.array_equal(first.g_out, g0) and np.array_equal(mm, mm0)


def test_singular_base_raises(backend):
    robot = load_robot()
    fm = FastModel(robot, backend)
    phi = np.zeros(robot.n_dof)
    phi[robot.base_rot_index] = np.pi / 2
    with pytest.raises(SingularBaseError):
        fm.control_terms(phi, np.zeros(robot.n_arm), np.zeros(6))
    with pytest.raises(SingularBaseError):
        fm.momentum_map(phi, np.zeros(6))
    assert np.all(np.isfinite(fm.momentum(phi, np.ones(robot.n_dof))))


def test_bad_inputs_raise():
    robot = load_robot()
    with pytest.raises(ValueError, match="dynamics 'fortran'"):
        FastModel(robot, "fortran")
    fm = FastModel(robot, "numpy")
    with pytest.raises(ValueError, match="phi"):
        fm.mass_matrix(np.zeros(robot.n_dof + 1))
    with pytest.raises(ValueError, match="tau_arm"):
        fm.forward_dynamics(np.zeros(robot.n_dof), np.zeros(robot.n_dof), np.zeros(3))
