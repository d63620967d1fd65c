"""
Euler–Lagrange dynamics of the free-floating system, the paper's route, eqs. (28)–(54).

Everything is built from the stacked body Jacobians and their partial derivatives, as the paper
derives it; it is the reference the fast path (:mod:`spacemanip_ros.core.fast`) is tested against.
"""

from __future__ import annotations

import numpy as np

from .kinematics import Kinematics
from .lie import Ad, Ad_inv, ad, exp_se3
from .robot import RobotModel


def bracket(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """
    Return ``ad_a b`` (eq. 10) for twists stored along axis 0 (broadcast over other axes).

    ``ad_a b = [w_a x v_b + v_a x w_b; w_a x w_b]``.
    """
    va, wa, vb, wb = a[:3], a[3:], b[:3], b[3:]
    return np.concatenate([np.cross(wa, vb, axis=0) + np.cross(va, wb, axis=0),
                           np.cross(wa, wb, axis=0)], axis=0)


def jacobian_partials(J: np.ndarray) -> np.ndarray:
    """
    Return all partial derivatives of a body Jacobian, eqs. (44)–(46), shape (n, 6, n).

    ``out[i][:, j] = d J_j / d phi_i``. With the index condition of eq. (46) corrected (see
    the errata in docs/paper_mapping.md): column j depends only on ``phi_i`` with
    ``j < i <= l_k``, and then eq. (46) equals ``ad_{J_j} J_i`` (both columns of the same body
    Jacobian).

    :param J: Body Jacobian, shape (6, n); columns past ``l_k`` are zero.
    """
    n = J.shape[1]
    cols_j = np.broadcast_to(J[:, None, :], (6, n, n))  # [:, i, j] = J_j
    cols_i = np.broadcast_to(J[:, :, None], (6, n, n))  # [:, i, j] = J_i
    out = np.transpose(bracket(cols_j, cols_i), (1, 0, 2))
    mask = np.tril(np.ones((n, n), dtype=bool), k=-1)  # j < i
    return out * mask[:, None, :]


def spatial_jacobian_partials(J_s: np.ndarray) -> np.ndarray:
    """
    Return the partial derivatives of spatial Jacobian columns, eqs. (75)–(77), shape (n, 6, n).

    ``out[i][:, j] = d J^s_j / d phi_i = (Ad_1^i)' ad_{xi_i} (Ad_{i+1}^{j-1})' xi_j
    = ad_{J^s_i} J^s_j`` for ``i < j`` and zero otherwise.
    """
    n = J_s.shape[1]
    cols_i = np.broadcast_to(J_s[:, :, None], (6, n, n))  # [:, i, j] = J^s_i
    cols_j = np.broadcast_to(J_s[:, None, :], (6, n, n))  # [:, i, j] = J^s_j
    out = np.transpose(bracket(cols_i, cols_j), (1, 0, 2))
    mask = np.triu(np.ones((n, n), dtype=bool), k=1)  # i < j
    return out * mask[:, None, :]


def body_jacobian_partial_eq46(robot: RobotModel, phi: np.ndarray, g0: np.ndarray, l: int,
                               i: int, j: int) -> np.ndarray:
    """
    Return ``d J_{k,j}^b / d phi_i`` literally from eq. (46), shape (6,) (0-based i, j).

    ``-Ad_{g_sk(0)^-1} Ad_{i+1}^{l_k} ad_{xi_i} Ad_j^i xi_j`` for ``j < i < l_k`` (the
    corrected index condition), zero otherwise. Kept as an independent check of
    :func:`jacobian_partials`.
    """
    if not j < i < l:
        return np.zeros(6)

    def Ad_range(lo: int, hi: int) -> np.ndarray:  # Ad(e^{-xi_hi phi_hi} ... e^{-xi_lo phi_lo})
        prod = np.eye(4)
        for m in range(hi, lo - 1, -1):
            prod = prod @ exp_se3(robot.xi[m], -phi[m])
        return Ad(prod)

    return -Ad_inv(g0) @ Ad_range(i + 1, l - 1) @ ad(robot.xi[i]) @ Ad_range(j, i) @ robot.xi[j]


def add_armature(robot: RobotModel, M: np.ndarray) -> np.ndarray:
    """
    Add the arm joints' armature to ``M`` in place and return it: ``M[6+i, 6+i] += a_i``.

    ``M`` is ``bar M`` (n_dof, n_dof) of eqs. (34)–(39). A geared drive's rotor adds the
    kinetic energy ``1/2 dq^T A dq``, ``A = diag(robot.joint_armature)`` (rotor inertia times
    the gear ratio squared), as MuJoCo's ``armature``; the rotor's own gyroscopic coupling, of
    order 1/N of this term, is neglected. ``A`` is constant and acts on the arm rates only, so
    ``d bar M / d phi`` (eq. 43), ``bar C`` (eqs. 48–49) and the base rows ``[H_o H_om]`` of
    ``bar M`` are unchanged: so are the momenta conjugate to the base coordinates and the total
    spatial momentum (eqs. 64–65). Without armature ``M`` is left untouched (same bits).
    """
    if robot.joint_armature.any():
        arm = np.arange(6, robot.n_dof)
        M[arm, arm] += robot.joint_armature
    return M


class Dynamics:
    """
    The paper's dynamic terms at one configuration: stacked Jacobians and ``dM/dphi``.

    * ``M`` (n, n): ``bar M = J^T D J``, eqs. (34)–(38), base included, plus the armature
      (:func:`add_armature`).
    * ``dM`` (n, n, n): ``dM[i] = d bar M / d phi_i``, eq. (43).
    * ``dJ_out`` (n, 6, n): partial derivatives of the output body Jacobian.
    """

    def __init__(self, robot: RobotModel, phi: np.ndarray, kin: Kinematics | None = None) -> None:
        self.robot = robot
        self.kin = kin if kin is not None else Kinematics(robot, phi)
        n = robot.n_dof
        self.M = np.zeros((n, n))
        self.dM = np.zeros((n, n, n))
        for k in range(robot.n_bodies):
            J, D = self.kin.J_body[k], robot.body_D[k]
            DJ = D @ J
            self.M += J.T @ DJ
            X = np.einsum("ar,iac->irc", DJ, jacobian_partials(J))  # J^T D dJ_i
            self.dM += X + np.transpose(X, (0, 2, 1))
        add_armature(robot, self.M)
        self.dJ_out = jacobian_partials(self.kin.J_out)

    def M_dot(self, dphi: np.ndarray) -> np.ndarray:
        """Return ``d bar M / dt = sum_i dM_i dphi_i``, eq. (42), shape (n, n)."""
        return np.tensordot(dphi, self.dM, axes=1)

    def coriolis(self, dphi: np.ndarray, form: str = "christoffel") -> np.ndarray:
        """
        Return the Coriolis matrix ``bar C(phi, dphi)``, shape (n, n).

        ``form="paper"`` is eq. (49) as printed: ``sum_i dM_i dphi_i - 1/2 [dphi^T dM_r]_r``.
        ``form="christoffel"`` (default) is the Christoffel-symbol factorization
        ``C_rc = 1/2 sum_s (dM_s,rc + dM_c,rs - dM_r,sc) dphi_s``. Both give the same
        ``bar C dphi`` (the equations of motion, eq. 51); only the Christoffel form makes
        ``d bar M/dt - 2 bar C`` skew-symmetric. The reduced ``C`` and ``E`` (eqs. 85–86) use
        the blocks of ``bar C`` separately, so they depend on the form; ``C dq + E`` does not.
        """
        Md = self.M_dot(dphi)
        N = np.einsum("s,rsc->rc", dphi, self.dM)  # row r: dphi^T dM_r
        if form == "paper":
            return Md - 0.5 * N
        if form == "christoffel":
            # 1/2 (Md_rc + sum_s dM_c,rs dphi_s - N_rc)
            return 0.5 * (Md + np.einsum("s,crs->rc", dphi, self.dM) - N)
        raise ValueError(f"unknown Coriolis form '{form}' (use 'christoffel' or 'paper')")

    def bias(self, dphi: np.ndarray) -> np.ndarray:
        """Return ``bar C dphi = dM/dt dphi - 1/2 [dphi^T dM_r dphi]_r``, eq. (48), shape (n,)."""
        return self.M_dot(dphi) @ dphi - 0.5 * np.einsum("s,rsc,c->r", dphi, self.dM, dphi)


def mass_matrix(robot: RobotModel, phi: np.ndarray, kin: Kinematics | None = None) -> np.ndarray:
    """
    Return the system inertia matrix ``bar M(phi) = J^T D J``, eqs. (34)–(39).

    Erratum: eq. (34) sums from k = 1; the base (k = 0) belongs in the sum, as (36)–(38) show.
    The arm joints' armature is added to their diagonal (:func:`add_armature`).

    :param phi: Generalized coordinates ``[theta; q]``, shape (n_dof,).
    :param kin: Kinematics at ``phi`` if already computed.
    :returns: Symmetric positive-definite matrix, shape (n_dof, n_dof).
    """
    kin = kin if kin is not None else Kinematics(robot, phi)
    return add_armature(robot, sum(J.T @ D @ J for J, D in zip(kin.J_body, robot.body_D,
                                                                  strict=True)))


def mass_matrix_partials(robot: RobotModel, phi: np.ndarray) -> np.ndarray:
    """Return ``d bar M / d phi_i`` for every i, eq. (43), shape (n_dof, n_dof, n_dof)."""
    return Dynamics(robot, phi).dM


def coriolis_matrix(robot: RobotModel, phi: np.ndarray, dphi: np.ndarray,
                    form: str = "christoffel") -> np.ndarray:
    """Return ``bar C(phi, dphi)``, eq. (49); see :meth:`Dynamics.coriolis` for ``form``."""
    return Dynamics(robot, phi).coriolis(np.asarray(dphi, dtype=float), form)


def forward_dynamics(robot: RobotModel, phi: np.ndarray, dphi: np.ndarray,
                     tau_arm: np.ndarray) -> np.ndarray:
    """
    Return ``ddphi`` of the full free-floating system, eq. (51) with ``tau = [0; tau_m]``.

    :param tau_arm: Arm joint torques/forces, shape (n_arm,).
    :returns: Generalized accelerations, shape (n_dof,).
    """
    dyn = Dynamics(robot, phi)
    tau = np.concatenate([np.zeros(6), np.asarray(tau_arm, dtype=float)])
    return np.linalg.solve(dyn.M, tau - dyn.bias(np.asarray(dphi, dtype=float)))
