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


#: Return codes of the compiled period (:func:`~.control_step_numba.controller_step`).
STEP_DONE, FAULT_INPUT, FAULT_SINGULAR_BASE, FAULT_TORQUE = range(4)
#: Entries of its flags array (floats: 0 or 1, but ``stage`` and ``jacobians``, the number of
#: evaluations of the arm's Jacobian in the step, 0 to 2).
FLAGS = ("was_damped", "observer_paired", "posture_set", "stage", "gap", "jacobians")
WAS_DAMPED, OBSERVER_PAIRED, POSTURE_SET, STAGE, GAP, JACOBIANS = range(len(FLAGS))
#: ``flags[STAGE]`` while the model terms / the law are evaluated (what a LAPACK error meant).
STAGE_MODEL, STAGE_LAW = 1.0, 2.0
#: Entries of its extras array: a step's telemetry that the law's vector does not hold.
EXTRAS = ("torque_demand_max", "saturated_count", "integral_frozen", "out_of_reach",
          "posture_error", "disturbance_max")
