"""
Conversions between the base coordinates ``theta`` (eq. 15) and the base pose and body twist.

``theta`` are the coordinates of the first six screws; the pose and body twist are what a
navigation filter or ``nav_msgs/Odometry`` carries.

The base coordinates are three translations along the world axes followed by three rotations
about the base centre of mass (any order of each kind; the paper's is z, y, x then z, y, x), so
``g_s0(theta) = Trans(p) Rot(angles)`` and ``theta`` holds Euler angles.
"""

from __future__ import annotations

import warnings

import numpy as np

from .errors import SingularBaseError, SpacemanipError
from .kinematics import BASE_SINGULARITY_COS
from .lie import Ad, Ad_inv, exp_se3
from .robot import RobotModel


def _check_order(robot: RobotModel) -> None:
    kinds = [tok[0] for tok in robot.base_order]
    if kinds != ["t", "t", "t", "r", "r", "r"]:
        raise SpacemanipError(f"base_order {robot.base_order}: pose conversions need the three "
                              "translations before the three rotations")


def base_pose(robot: RobotModel, theta: np.ndarray) -> np.ndarray:
    """Return the base centre-of-mass pose ``g_s0(theta)``, eq. (15) with k = 0, shape (4, 4)."""
    g = np.eye(4)
    for i in range(6):
        g = g @ exp_se3(robot.xi[i], theta[i])
    return g @ robot.body_g0[0]


def base_coordinates_from_pose(robot: RobotModel, g_s0: np.ndarray,
                               theta_hint: np.ndarray | None = None) -> np.ndarray:
    """
    Return base coordinates ``theta`` with ``base_pose(theta) = g_s0``, shape (6,).

    :param g_s0: Base centre-of-mass pose in the world frame, shape (4, 4).
    :param theta_hint: Previous coordinates; the angles are unwrapped to lie nearest to them:
        the Euler branch and a whole number of turns are chosen by the hint, the bits are not
        (an angle that needs no turn is returned exactly as without a hint). The controller's
        hint is the last odometry it received, a re-simulation's the previous stamp's: with
        rounding that followed the hint, a re-sent odometry changed the last bits of a run.
    :raises SingularBaseError: If the pose sits on the Euler singularity.
    """
    _check_order(robot)
    theta = np.empty(6)
    p = g_s0[:3, 3] - robot.body_g0[0][:3, 3]
    for i, tok in enumerate(robot.base_order[:3]):
        theta[i] = p["xyz".index(tok[1])]
    seq = "".join(tok[1].upper() for tok in robot.base_order[3:])
    # Imported here: scipy.spatial costs ~0.5 s at import, paid only by the processes that
    # need it (the controller), not by every node's start-up (docs/nodes.md: cold start).
    from scipy.spatial.transform import Rotation

    with warnings.catch_warnings():  # gimbal lock is reported below as SingularBaseError
        warnings.simplefilter("ignore", UserWarning)
        angles = Rotation.from_matrix(g_s0[:3, :3]).as_euler(seq)
    if abs(np.cos(angles[1])) < BASE_SINGULARITY_COS:
        raise SingularBaseError(float(angles[1]))
    if theta_hint is not None:
        # The other Euler branch (a + pi, pi - b, c + pi) or a 2 pi wrap may lie closer.
        alt = np.array([angles[0] + np.pi, np.pi - angles[1], angles[2] + np.pi])
        cands = [angles, alt]
        hint = np.asarray(theta_hint[3:6], dtype=float)
        best = None
        for c in cands:
            c = c + 2 * np.pi * np.round((hint - c) / (2 * np.pi))  # + 0.0 where no turn
            if best is None or np.linalg.norm(c - hint) < np.linalg.norm(best - hint):
                best = c
        angles = best
    theta[3:] = angles
    return theta


def base_jacobian_body(robot: RobotModel, theta: np.ndarray) -> np.ndarray:
    """Return ``bar J_0^b(theta)``: ``V_0^b = bar J_0^b dtheta``, eqs. (61)–(62), shape (6, 6)."""
    if abs(np.cos(theta[robot.base_rot_index])) < BASE_SINGULARITY_COS:
        raise SingularBaseError(float(theta[robot.base_rot_index]))
    J = np.empty((6, 6))
    prefix = np.eye(4)
    for i in range(6):
        J[:, i] = Ad(prefix) @ robot.xi[i]
        prefix = prefix @ exp_se3(robot.xi[i], theta[i])
    return Ad_inv(prefix @ robot.body_g0[0]) @ J


def base_body_twist(robot: RobotModel, theta: np.ndarray, dtheta: np.ndarray) -> np.ndarray:
    """Return the base body twist ``V_0^b = [v; w]`` in the base frame, shape (6,)."""
    return base_jacobian_body(robot, theta) @ dtheta


def base_rates_from_body_twist(robot: RobotModel, theta: np.ndarray,
                               V_b: np.ndarray) -> np.ndarray:
    """Return ``dtheta`` from the base body twist (inverse of :func:`base_body_twist`)."""
    return np.linalg.solve(base_jacobian_body(robot, theta), V_b)
