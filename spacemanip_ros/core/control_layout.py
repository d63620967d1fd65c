"""
Layout of the control law's output vector (one array the numpy and compiled laws fill alike).

Scalars first (index constants), then the 6-vectors ``V_e``, ``U``, ``grad psi`` (start
offsets), then the torque demand (``TAU`` to the end). Both laws and their tests index by these
names only; :data:`SCALAR_FIELDS` names the scalars in index order (the telemetry keys).
"""

from __future__ import annotations

#: Names of the scalar entries, in index order.
SCALAR_FIELDS = (
    "psi", "lyapunov", "manipulability", "damping", "position_error", "rotation_error",
    "sigma_min", "self_motion_speed", "error_clamped", "joint_damping",
)
(PSI, LYAPUNOV, MANIPULABILITY, DAMPING, POSITION_ERROR, ROTATION_ERROR,
 SIGMA_MIN, SELF_MOTION_SPEED, ERROR_CLAMPED, JOINT_DAMPING) = range(len(SCALAR_FIELDS))
#: Start of the velocity error ``V_e`` (6), the commanded acceleration ``U`` (6) and the
#: error gradient ``grad psi`` (6).
V_E = len(SCALAR_FIELDS)
U = V_E + 6
GRAD = U + 6
#: Start of the torque demand (n_arm entries, to the end of the vector).
TAU = GRAD + 6


def size(n_arm: int) -> int:
    """Return the length of the output vector for an ``n_arm``-joint arm."""
    return TAU + n_arm
