"""
Reduction of the dynamics on the momentum level set and the generalized Jacobian, eqs. (66)–(94).

The paper's route: every term from :class:`~spacemanip_ros.core.dynamics.Dynamics` (the
explicit ``dM/dphi`` tensor) and the spatial-Jacobian partials of eqs. (75)–(78).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import Dynamics, spatial_jacobian_partials
from .kinematics import Kinematics
from .robot import RobotModel
from .terms import ControlTerms


@dataclass(frozen=True)
class ReducedDynamics:
    """
    Reduced dynamics ``M ddq + C dq + E = tau_m`` (eq. 83) and the output map at one state.

    Shapes: n = n_arm. ``S`` (6, n), ``B`` (6,), ``Sd`` = 𝕊 (6, n), ``Bd`` = 𝔹 (6,),
    ``C_bar`` = ℂ (n_dof, n_dof), ``M`` (n, n), ``C`` (n, n), ``E`` (n,), ``J_o`` (6, 6),
    ``J_m`` (6, n), ``J_star`` (6, n), ``Jd_star`` = 𝕁* (6, n), ``Jd_o`` = 𝕁_o (6, 6),
    ``dphi`` (n_dof,) the full velocity on the level set, ``V_out`` (6,) output body twist,
    ``out_bias`` (6,) = 𝕁* dq + 𝕁_o B + J_o 𝔹 so that ``dV_N^b = J* ddq + out_bias`` (eq. 91).
    """

    S: np.ndarray
    B: np.ndarray
    Sd: np.ndarray
    Bd: np.ndarray
    C_bar: np.ndarray
    M: np.ndarray
    C: np.ndarray
    E: np.ndarray
    J_o: np.ndarray
    J_m: np.ndarray
    J_star: np.ndarray
    Jd_star: np.ndarray
    Jd_o: np.ndarray
    dphi: np.ndarray
    V_out: np.ndarray
    out_bias: np.ndarray
    g_out: np.ndarray


def base_jacobian_dot(kin: Kinematics, dphi: np.ndarray) -> np.ndarray:
    """
    Return ``d/dt bar J_0^s``, eqs. (75)–(78), shape (6, 6).

    Erratum: (78) sums from i = 2, but the translations move the rotation axes, so column j
    depends on every ``phi_i`` with ``1 <= i <= j - 1`` as (76) states; the sum starts at 1.
    """
    J0 = kin.base_spatial_jacobian()
    return np.tensordot(dphi[:6], spatial_jacobian_partials(J0), axes=1)


def momentum_map(kin: Kinematics, M: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``S = H_o^-1 H_om`` (eq. 69) and ``B = H_o^-1 (bar J_0^s)^T mu`` (eq. 70).

    On the level set, ``dtheta = B - S dq`` (eq. 68).
    """
    H_o, H_om = M[:6, :6], M[:6, 6:]
    J0 = kin.base_spatial_jacobian()
    S = np.linalg.solve(H_o, H_om)
    B = np.linalg.solve(H_o, J0.T @ mu)
    return S, B


def reduced_dynamics(robot: RobotModel, phi: np.ndarray, dq: np.ndarray, mu: np.ndarray,
                     coriolis_form: str = "christoffel") -> ReducedDynamics:
    """
    Return the reduced dynamics and generalized Jacobian at ``(phi, dq)`` with momentum ``mu``.

    Implements eqs. (68)–(73) (S, B, their derivatives), (79)–(82) (restriction to the
    level set), (84)–(86) (M, C, E), (87)–(93) (J*, 𝕁*, 𝕁_o).

    :param phi: Generalized coordinates ``[theta; q]``, shape (n_dof,); the base velocity is
        not an input: it follows from ``mu`` (eq. 68).
    :param dq: Arm joint velocities, shape (n_arm,).
    :param mu: Total spatial momentum ``[linear; angular]``, shape (6,).
    :param coriolis_form: Factorization of ``bar C`` (see :meth:`Dynamics.coriolis`).
    :raises SingularBaseError: Where the base Euler angles are singular.
    """
    dq = np.asarray(dq, dtype=float)
    mu = np.asarray(mu, dtype=float)
    kin = Kinematics(robot, phi)
    dyn = Dynamics(robot, phi, kin)
    M_bar = dyn.M
    H_o, H_om, H_m = M_bar[:6, :6], M_bar[:6, 6:], M_bar[6:, 6:]
    S, B = momentum_map(kin, M_bar, mu)
    dphi = np.concatenate([B - S @ dq, dq])  # eq. (68): restricted to the level set
    Md = dyn.M_dot(dphi)  # eq. (74) at the restricted velocity
    Hd_o, Hd_om = Md[:6, :6], Md[:6, 6:]
    J0d = base_jacobian_dot(kin, dphi)
    Sd = np.linalg.solve(H_o, Hd_om - Hd_o @ S)  # eqs. (72), (79)
    Bd = np.linalg.solve(H_o, -Hd_o @ B + J0d.T @ mu)  # eqs. (73), (80)
    C_bar = dyn.coriolis(dphi, coriolis_form)  # eq. (81)
    C_mo, C_m = C_bar[6:, :6], C_bar[6:, 6:]
    M = H_m - H_om.T @ S  # eq. (84)
    C = C_m - H_om.T @ Sd - C_mo @ S  # eq. (85)
    E = H_om.T @ Bd + C_mo @ B  # eq. (86)
    J_out = kin.J_out
    J_o, J_m = J_out[:, :6], J_out[:, 6:]
    J_star = J_m - J_o @ S  # eq. (90)
    Jd_out = np.tensordot(dphi, dyn.dJ_out, axes=1)
    Jd_o, Jd_m = Jd_out[:, :6], Jd_out[:, 6:]
    Jd_star = Jd_m - Jd_o @ S - J_o @ Sd  # eq. (92)
    V_out = J_star @ dq + J_o @ B  # eq. (89)
    out_bias = Jd_star @ dq + Jd_o @ B + J_o @ Bd  # eq. (91) without J* ddq
    return ReducedDynamics(S=S, B=B, Sd=Sd, Bd=Bd, C_bar=C_bar, M=M, C=C, E=E, J_o=J_o, J_m=J_m,
                           J_star=J_star, Jd_star=Jd_star, Jd_o=Jd_o, dphi=dphi, V_out=V_out,
                           out_bias=out_bias, g_out=kin.g_out)


def control_terms_paper(robot: RobotModel, phi: np.ndarray, dq: np.ndarray,
                        mu: np.ndarray) -> ControlTerms:
    """Return :class:`ControlTerms` by the paper's route (:func:`reduced_dynamics`)."""
    rd = reduced_dynamics(robot, phi, dq, mu)
    return ControlTerms(M=rd.M, h=rd.C @ dq + rd.E, J_star=rd.J_star, out_bias=rd.out_bias,
                        V_out=rd.V_out, g_out=rd.g_out, dphi=rd.dphi)
