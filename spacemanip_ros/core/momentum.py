"""Total spatial momentum of the free-floating system, eqs. (55)–(67)."""

from __future__ import annotations

import numpy as np

from .dynamics import mass_matrix
from .kinematics import Kinematics
from .lie import Ad_inv
from .robot import RobotModel


def spatial_momentum(robot: RobotModel, phi: np.ndarray, dphi: np.ndarray,
                     kin: Kinematics | None = None, M: np.ndarray | None = None) -> np.ndarray:
    """
    Return the total spatial momentum ``P^s = (bar J_0^s)^-T [H_o H_om] dphi``, eq. (65).

    ``[linear; angular]``, the angular part about the world origin.

    :param phi: Generalized coordinates, shape (n_dof,).
    :param dphi: Generalized velocities, shape (n_dof,).
    :param kin: Kinematics at ``phi`` if already computed.
    :param M: ``bar M(phi)`` if already computed.
    :returns: Shape (6,).
    :raises SingularBaseError: Where the base Euler angles are singular.
    """
    kin = kin if kin is not None else Kinematics(robot, phi)
    if M is None:
        M = mass_matrix(robot, phi, kin)
    P_bar = M[:6] @ np.asarray(dphi, dtype=float)  # eq. (64)
    return np.linalg.solve(kin.base_spatial_jacobian().T, P_bar)


def spatial_momentum_of_bodies(robot: RobotModel, phi: np.ndarray,
                               dphi: np.ndarray) -> np.ndarray:
    """
    Return ``P^s = sum_k Ad_{g_sk}^-T D_k V_k^b``, eqs. (58)–(60), shape (6,).

    An independent route to :func:`spatial_momentum` (no base Jacobian inverse).
    """
    kin = Kinematics(robot, phi)
    P = np.zeros(6)
    for g, J, D in zip(kin.g_body, kin.J_body, robot.body_D, strict=True):
        P += Ad_inv(g).T @ (D @ (J @ dphi))
    return P


def kinetic_energy(robot: RobotModel, phi: np.ndarray, dphi: np.ndarray) -> float:
    """
    Return ``K = 1/2 sum_k V_k^bT D_k V_k^b``, eqs. (29)–(33), plus the rotors' ``1/2 dq^T A dq``.

    ``A = diag(robot.joint_armature)`` (see :func:`~spacemanip_ros.core.dynamics.add_armature`),
    so ``K = 1/2 dphi^T bar M dphi`` with the armature in ``bar M``, computed from the bodies'
    twists here, not from ``bar M``.
    """
    kin = Kinematics(robot, phi)
    K = 0.5 * float(sum((J @ dphi) @ D @ (J @ dphi)
                        for J, D in zip(kin.J_body, robot.body_D, strict=True)))
    if robot.joint_armature.any():
        dq = np.asarray(dphi, dtype=float)[6:]
        K += 0.5 * float(dq @ (robot.joint_armature * dq))
    return K


def center_of_mass(robot: RobotModel, phi: np.ndarray) -> np.ndarray:
    """Return the system centre of mass in the world frame, shape (3,)."""
    kin = Kinematics(robot, phi)
    m = robot.body_D[:, 0, 0]
    return (m[:, None] * kin.g_body[:, :3, 3]).sum(axis=0) / m.sum()
