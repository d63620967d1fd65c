"""
Lie-group helpers on SO(3) and SE(3), eqs. (1)–(10) of the paper.

Twists are 6-vectors ``[v; w]`` (linear first), as in eq. (4); poses are 4x4 homogeneous
matrices, eq. (1).
"""

from __future__ import annotations

import numpy as np


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Return ``a x b`` for 3-vectors (``np.cross`` costs ~10x more on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def hat3(u: np.ndarray) -> np.ndarray:
    """Return the skew-symmetric matrix of ``u`` (the tilde operator, eq. 2), shape (3, 3)."""
    return np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])


def vee3(m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat3`: the vector of a skew-symmetric matrix, shape (3,)."""
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def hat6(xi: np.ndarray) -> np.ndarray:
    """Return the se(3) matrix of the twist ``xi = [v; w]`` (eq. 4), shape (4, 4)."""
    out = np.zeros((4, 4))
    out[:3, :3] = hat3(xi[3:])
    out[:3, 3] = xi[:3]
    return out


def vee6(m: np.ndarray) -> np.ndarray:
    """Inverse of :func:`hat6`: the twist ``[v; w]`` of an se(3) matrix, shape (6,)."""
    return np.concatenate([m[:3, 3], vee3(m[:3, :3])])


def exp_so3(w: np.ndarray, angle: float) -> np.ndarray:
    """
    Return ``exp(w~ angle)`` for a unit axis ``w`` by the Rodrigues formula, eq. (3).

    :param w: Unit rotation axis, shape (3,).
    :param angle: Rotation angle in radians.
    :returns: Rotation matrix, shape (3, 3).
    """
    w_hat = hat3(w)
    return np.eye(3) + np.sin(angle) * w_hat + (1.0 - np.cos(angle)) * (w_hat @ w_hat)


def exp_se3(xi: np.ndarray, angle: float) -> np.ndarray:
    """
    Return ``exp(xi^ angle)`` for a joint twist, eqs. (5)–(6).

    :param xi: Twist ``[v; w]`` with ``|w| = 1`` (revolute/screw) or ``w = 0`` (prismatic).
    :param angle: Joint displacement (rad, or m for ``w = 0``).
    :returns: Homogeneous transformation, shape (4, 4).
    """
    v, w = xi[:3], xi[3:]
    g = np.eye(4)
    if not w.any():
        g[:3, 3] = v * angle
        return g
    R = exp_so3(w, angle)
    g[:3, :3] = R
    g[:3, 3] = (np.eye(3) - R) @ cross3(w, v) + w * (w @ v) * angle
    return g


def exp_se3_general(xi: np.ndarray) -> np.ndarray:
    """
    Return ``exp(xi^)`` for any twist (not necessarily unit rotation), shape (4, 4).

    Builds poses along a constant-twist motion (tests); reduces to eq. (5) for ``|w| = 1``.
    """
    v, w = xi[:3], xi[3:]
    theta = float(np.linalg.norm(w))
    g = np.eye(4)
    if theta < 1e-12:
        g[:3, :3] = np.eye(3) + hat3(w)
        g[:3, 3] = v + 0.5 * cross3(w, v)
        return g
    w_hat = hat3(w / theta)
    R = np.eye(3) + np.sin(theta) * w_hat + (1.0 - np.cos(theta)) * (w_hat @ w_hat)
    V = (np.eye(3) + (1.0 - np.cos(theta)) / theta * w_hat
         + (theta - np.sin(theta)) / theta * (w_hat @ w_hat))
    g[:3, :3] = R
    g[:3, 3] = V @ v
    return g


def log_so3(R: np.ndarray) -> np.ndarray:
    """Return the rotation vector ``w angle`` of ``R`` (inverse of eq. 3), shape (3,)."""
    cos_angle = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = float(np.arccos(cos_angle))
    if angle < 1e-9:
        return vee3(R - R.T) / 2.0
    if np.pi - angle < 1e-6:
        # Near pi: axis from the symmetric part, sign from the skew part.
        B = (R + np.eye(3)) / 2.0
        axis = np.sqrt(np.clip(np.diag(B), 0.0, None))
        k = int(np.argmax(axis))
        axis = B[:, k] / np.sqrt(B[k, k])
        return axis * angle
    return vee3(R - R.T) * angle / (2.0 * np.sin(angle))


def inv_se3(g: np.ndarray) -> np.ndarray:
    """Return ``g^-1`` of a homogeneous transformation without a general inverse, shape (4, 4)."""
    out = np.eye(4)
    out[:3, :3] = g[:3, :3].T
    out[:3, 3] = -g[:3, :3].T @ g[:3, 3]
    return out


def Ad(g: np.ndarray) -> np.ndarray:
    """
    Return the Adjoint ``Ad_g`` of a pose, eq. (9), for ``[v; w]`` twists.

    :param g: Homogeneous transformation ``(R, p)``, shape (4, 4).
    :returns: ``[[R, p~ R], [0, R]]``, shape (6, 6).
    """
    R, p = g[:3, :3], g[:3, 3]
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[:3, 3:] = hat3(p) @ R
    out[3:, 3:] = R
    return out


def Ad_inv(g: np.ndarray) -> np.ndarray:
    """Return ``Ad_{g^-1}`` (= ``Ad_g^-1``) without inverting a 6x6 matrix, shape (6, 6)."""
    return Ad(inv_se3(g))


def ad(xi: np.ndarray) -> np.ndarray:
    """
    Return the adjoint ``ad_xi`` (Lie bracket ``[xi, .]`` on se(3)), eq. (10).

    :param xi: Twist ``[v; w]``, shape (6,).
    :returns: ``[[w~, v~], [0, w~]]``, shape (6, 6).
    """
    out = np.zeros((6, 6))
    w_hat = hat3(xi[3:])
    out[:3, :3] = w_hat
    out[:3, 3:] = hat3(xi[:3])
    out[3:, 3:] = w_hat
    return out


def quat_from_rot(R: np.ndarray) -> np.ndarray:
    """Return the unit quaternion ``(x, y, z, w)`` of a rotation matrix (ROS order), w >= 0."""
    tr = float(np.trace(R))
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    q /= np.linalg.norm(q)
    return q if q[3] >= 0.0 else -q


def rot_from_quat(q: np.ndarray) -> np.ndarray:
    """Return the rotation matrix of a unit quaternion ``(x, y, z, w)`` (ROS order)."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def rot_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """Return the URDF fixed-axis roll-pitch-yaw rotation ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    ex, ey, ez = np.eye(3)
    return exp_so3(ez, rpy[2]) @ exp_so3(ey, rpy[1]) @ exp_so3(ex, rpy[0])
