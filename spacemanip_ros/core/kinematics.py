"""
Product-of-exponentials kinematics of the free-floating system, eqs. (11)–(27).

:class:`Kinematics` holds everything that depends only on ``phi`` (exponentials, their
prefix products, spatial Jacobian columns, body poses and body Jacobians); the dynamics,
momentum and reduction functions take it so the kinematics is computed once per state.
"""

from __future__ import annotations

import numpy as np

from .errors import SingularBaseError
from .lie import Ad, Ad_inv, exp_se3
from .robot import RobotModel

#: |cos(second base angle)| below this is treated as the Euler singularity of the base.
BASE_SINGULARITY_COS = 1e-6


class Kinematics:
    """
    Kinematics of every body at one configuration ``phi`` (paper route, eqs. 14–27).

    Attributes (all arrays):

    * ``E`` (n_dof, 4, 4): ``exp(xi_i^ phi_i)``.
    * ``P`` (n_dof + 1, 4, 4): prefix products, ``P[i] = E_1 ... E_i`` (``P[0] = 1``).
    * ``J_s`` (6, n_dof): spatial Jacobian columns ``(Ad_1^{i-1})' xi_i``, eqs. (20)–(22);
      column i belongs to every body with ``l_k >= i`` (eq. 20).
    * ``g_body`` (n_bodies, 4, 4): ``g_sk``, eq. (15).
    * ``J_body`` (n_bodies, 6, n_dof): body Jacobians ``J_k^b``, eq. (27).
    """

    def __init__(self, robot: RobotModel, phi: np.ndarray) -> None:
        phi = np.asarray(phi, dtype=float)
        if phi.shape != (robot.n_dof,):
            raise ValueError(f"phi has shape {phi.shape}, expected ({robot.n_dof},)")
        self.robot = robot
        self.phi = phi
        n = robot.n_dof
        self.E = np.array([exp_se3(robot.xi[i], phi[i]) for i in range(n)])
        P = np.empty((n + 1, 4, 4))
        P[0] = np.eye(4)
        for i in range(n):
            P[i + 1] = P[i] @ self.E[i]
        self.P = P
        self.J_s = np.array([Ad(P[i]) @ robot.xi[i] for i in range(n)]).T
        self.g_body = np.array([P[lk] @ g0
                                for lk, g0 in zip(robot.body_l, robot.body_g0, strict=True)])
        self.J_body = np.zeros((robot.n_bodies, 6, n))
        for k, lk in enumerate(robot.body_l):
            self.J_body[k, :, :lk] = Ad_inv(self.g_body[k]) @ self.J_s[:, :lk]
        self.g_out = P[robot.out_l] @ robot.out_g0
        self.J_out = np.zeros((6, n))
        self.J_out[:, :robot.out_l] = Ad_inv(self.g_out) @ self.J_s[:, :robot.out_l]

    def base_spatial_jacobian(self) -> np.ndarray:
        """
        Return ``bar J_0^s``, the first six spatial Jacobian columns, eq. (62), shape (6, 6).

        :raises SingularBaseError: Where the Euler-angle base coordinates are singular.
        """
        angle = float(self.phi[self.robot.base_rot_index])
        if abs(np.cos(angle)) < BASE_SINGULARITY_COS:
            raise SingularBaseError(angle)
        return self.J_s[:, :6]


def forward_kinematics(robot: RobotModel, phi: np.ndarray) -> np.ndarray:
    """
    Return the output frame pose ``g_sN(phi)``, eqs. (14)–(15), shape (4, 4).

    The product of exponentials up to the output frame only, in the order and with the
    products of :class:`Kinematics` (whose ``g_out`` it equals bit for bit), without the
    Jacobians.

    :param phi: Generalized coordinates ``[theta; q]``, shape (n_dof,).
    """
    phi = np.asarray(phi, dtype=float)
    if phi.shape != (robot.n_dof,):
        raise ValueError(f"phi has shape {phi.shape}, expected ({robot.n_dof},)")
    P = np.eye(4)
    for i in range(robot.out_l):
        P = P @ exp_se3(robot.xi[i], phi[i])
    return P @ robot.out_g0


def arm_reach(robot: RobotModel) -> float:
    """
    Return a bound on the output origin's distance from the first arm joint [m].

    With ``o_i`` the origin of joint ``i``'s child link at the zero configuration (on the
    joint's axis, as URDF places it), a rotation about axis ``i`` keeps every downstream
    distance to ``o_i``, so for any configuration ``|p_out - o_1| <= sum |o_(i+1) - o_i| +
    |p_out - o_N|`` over the joints before the output frame (eq. 14's product of
    exponentials, joint by joint); equality where the chain is straight through the origins.
    A prismatic joint has no bound (inf).
    """
    if any(np.linalg.norm(robot.xi[i, 3:]) < 1e-12 for i in range(6, robot.out_l)):
        return float("inf")
    links = link_poses(robot, np.zeros(robot.n_dof))
    points = [links[group[0]][:3, 3] for group, before in zip(robot.body_groups, robot.body_l,
                                                              strict=True)
              if 6 < before <= robot.out_l]
    points.append(robot.out_g0[:3, 3])
    return float(sum(np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:],
                                                            strict=True)))


def body_poses(robot: RobotModel, phi: np.ndarray) -> np.ndarray:
    """Return the pose ``g_sk`` of every rigid body, eq. (15), shape (n_bodies, 4, 4)."""
    return Kinematics(robot, phi).g_body


def link_poses(robot: RobotModel, phi: np.ndarray) -> dict:
    """Return the world pose of every URDF link at ``phi``: ``{name: (4, 4)}``."""
    g_body = body_poses(robot, phi)
    return {name: g_body[info.body] @ info.g_body_link for name, info in robot.links.items()}


def spatial_jacobian(robot: RobotModel, phi: np.ndarray) -> np.ndarray:
    """
    Return the output frame's spatial Jacobian ``J_N^s``, eqs. (20)–(22), shape (6, n_dof).

    Rows ``[v; w]``; columns past ``l_N`` are zero.
    """
    kin = Kinematics(robot, phi)
    J = np.zeros((6, robot.n_dof))
    J[:, :robot.out_l] = kin.J_s[:, :robot.out_l]
    return J


def body_jacobian(robot: RobotModel, phi: np.ndarray) -> np.ndarray:
    """
    Return the output frame's body Jacobian ``J_N^b``, eqs. (24)–(27), shape (6, n_dof).

    ``V_N^b = J_N^b dphi`` (eq. 23), rows ``[v; w]``.
    """
    return Kinematics(robot, phi).J_out


def body_jacobian_eq25(robot: RobotModel, phi: np.ndarray, g0: np.ndarray, l: int) -> np.ndarray:
    """
    Return a body Jacobian column by column from eqs. (25)–(26) (independent of eq. 27).

    ``eta_i = Ad_{g_sk(0)^-1} Ad_i^{l_k} xi_i`` with
    ``Ad_i^l = Ad(e^{-xi_l phi_l} ... e^{-xi_i phi_i})``.

    :param g0: Zero-configuration pose of the frame, shape (4, 4).
    :param l: Number of coordinates preceding the frame.
    :returns: Shape (6, n_dof).
    """
    J = np.zeros((6, robot.n_dof))
    Ad_g0_inv = Ad_inv(g0)
    for i in range(l):
        prod = np.eye(4)
        for m in range(l - 1, i - 1, -1):  # e^{-xi_l phi_l} ... e^{-xi_i phi_i}
            prod = prod @ exp_se3(robot.xi[m], -phi[m])
        J[:, i] = Ad_g0_inv @ Ad(prod) @ robot.xi[i]
    return J
