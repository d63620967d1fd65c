"""
Full-pose workspace controller of the paper's sections 7–9.

Feedback linearization on se(3) (eq. 95) of the momentum-reduced dynamics, feedforward + PID on
SE(3) (eqs. 97–110), Lyapunov monitor (111), singularity-robust inverse (126–128).

Errata applied by default (``feedforward="corrected"``; ``"paper"`` keeps (107)/(110) as printed):

* (107): the exact gradient of psi has ``R_e^T p_e`` in its position part, not ``p_e``.
* (110): for (114) to hold, the ad-term of the feedforward has the opposite sign:
  ``U_ff = -ad_V Ad_{g_e^-1} bar V + Ad_{g_e^-1} d bar V/dt``.
* (126): the damped least-squares inverse is ``J^T (J J^T + lambda 1)^-1`` (plus sign).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from . import control_defaults as D
from . import control_layout as L
from .control_defaults import Guards, guards_from
from .control_layout import (
    EXTRAS,
    FAULT_INPUT,
    FAULT_SINGULAR_BASE,
    GAP,
    STAGE,
    STAGE_MODEL,
    STEP_DONE,
)
from .errors import GainError, SingularBaseError
from .lie import Ad_inv, ad, inv_se3, vee3
from .model import DynamicsModel, dynamics_model
from .observer import TorqueObserver
from .robot import RobotModel
from .state_prediction import StatePredictor
from .terms import DYNAMICS, ControlTerms
from .trajectory import Reference

#: Scalar telemetry of every step, in this order (``info`` keys and the ROS telemetry labels).
TELEMETRY_FIELDS = (
    "psi", "lyapunov", "manipulability", "damping", "position_error", "rotation_error",
    "ve_vx", "ve_vy", "ve_vz", "ve_wx", "ve_wy", "ve_wz", "torque_demand_max", "saturated_count",
    "sigma_min", "self_motion_speed", "error_clamped", "joint_damping", "integral_frozen",
    "out_of_reach", "posture_error", "disturbance_max",
)
#: Telemetry fields that are 1 while a guard of the safe law is active (0 otherwise).
GUARD_FLAGS = ("error_clamped", "integral_frozen", "out_of_reach")
_VE_FIELDS = TELEMETRY_FIELDS[6:12]


def law_terms(safety: str, guards: Guards | None) -> str:
    """Return the terms of the law ``safety``/``guards`` selects, for people (summaries, logs)."""
    if safety == "off" or guards is None:
        return "the paper's law (eqs. 95-128)"
    terms = ["the paper's law", "guards S1-S5"]
    if guards.posture_gain > 0.0 or guards.posture_damping > 0.0:
        terms.append(f"posture task R1 (k_c {guards.posture_gain:g}/s^2, d_c "
                     f"{guards.posture_damping:g}/s)")
    if guards.observer_time_constant > 0.0:
        terms.append(f"torque observer R2 (T_o {guards.observer_time_constant:g} s)")
    if guards.allocation_weight > 0.0:
        terms.append(f"inertia-weighted allocation R3 (p {guards.allocation_weight:g})")
    if guards.latency_steps > 0.0:
        m = guards.latency_steps
        terms.append(f"latency compensation R4 ({m:g} period{'' if m == 1 else 's'})")
    return " + ".join(terms)


def active_guards(info: dict) -> list[str]:
    """Return the names of the guard flags set in a step's telemetry (empty: none active)."""
    return [f for f in GUARD_FLAGS if info.get(f, 0.0) > 0.0]


def pose_error(g_ref: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Return ``g_e = bar g^-1 g`` (eqs. 97–99), shape (4, 4)."""
    return inv_se3(g_ref) @ g


def error_function(g_e: np.ndarray) -> float:
    """Return ``psi(g_e) = 1/2 tr(1 - R_e) + 1/2 |p_e|^2`` (eqs. 100–103)."""
    return 0.5 * float(np.trace(np.eye(3) - g_e[:3, :3])) + 0.5 * float(g_e[:3, 3] @ g_e[:3, 3])


def error_gradient(g_e: np.ndarray, literal: bool = False) -> np.ndarray:
    """
    Return ``grad psi`` with ``dpsi/dt = grad psi . V_e^b`` (eq. 107), shape (6,).

    :param literal: Use eq. (107) as printed (``[p_e; skew(R_e)^v]``) instead of the exact
        gradient ``[R_e^T p_e; skew(R_e)^v]``; they agree when ``R_e = 1``.
    """
    R_e, p_e = g_e[:3, :3], g_e[:3, 3]
    lin = p_e if literal else R_e.T @ p_e
    return np.concatenate([lin, vee3(0.5 * (R_e - R_e.T))])


def velocity_error(g_e: np.ndarray, V: np.ndarray, V_ref: np.ndarray) -> np.ndarray:
    """Return ``V_e^b = V^b - Ad_{g_e^-1} bar V^b`` (eq. 104), shape (6,)."""
    return V - Ad_inv(g_e) @ V_ref


def feedforward(g_e: np.ndarray, V: np.ndarray, V_ref: np.ndarray, dV_ref: np.ndarray,
                literal: bool = False) -> np.ndarray:
    """
    Return ``U_ff`` (eq. 110), shape (6,).

    Corrected (default): ``-ad_V Ad_{g_e^-1} bar V + Ad_{g_e^-1} d bar V``, which makes
    ``dV_e/dt = U_pi + U_d`` (eq. 114) hold exactly; ``literal=True``: the printed ``+ad_V``.
    """
    Ad_e = Ad_inv(g_e)
    sign = 1.0 if literal else -1.0
    return sign * ad(V) @ (Ad_e @ V_ref) + Ad_e @ dV_ref


def lyapunov(psi: float, V_e: np.ndarray, F_i: np.ndarray, kp_inv: np.ndarray) -> float:
    """Return ``V_L = psi + 1/2 |V_e|^2_{Kp^-1} + 1/2 |F_i + V_e|^2_{Kp^-1}`` (eq. 111)."""
    s = F_i + V_e
    return psi + 0.5 * float(V_e @ kp_inv @ V_e) + 0.5 * float(s @ kp_inv @ s)


def manipulability(J: np.ndarray) -> float:
    """Return Yoshikawa's ``w = sqrt(det(J J^T))`` (eq. 127)."""
    return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


def damping_factor(w: float, w_t: float, lambda0: float) -> float:
    """Return ``lambda = lambda0 (1 - w/w_t)^2`` below the threshold, else 0 (eq. 128)."""
    return lambda0 * (1.0 - w / w_t) ** 2 if w < w_t else 0.0


def allocation_scales(M: np.ndarray, p: float) -> np.ndarray:
    """
    Return ``s = diag(W)^(-1/2)``, ``W = diag(M_jj / m)^p`` of the weighted inverse (eq. R3).

    ``m`` is the geometric mean of the ``M_jj``, so ``s`` does not depend on the units (a
    uniform scaling of the inertias leaves it unchanged).
    """
    d = np.diag(M)
    return (d / np.exp(np.mean(np.log(d)))) ** (-0.5 * p)


def sr_inverse_apply(J: np.ndarray, lam: float, x: np.ndarray,
                     s: np.ndarray | None = None) -> np.ndarray:
    """
    Return ``J^diamond x`` with ``J^diamond = J^T (J J^T + lambda 1)^-1`` (eq. 126, sign fixed).

    With ``lambda = 0`` this is the Moore–Penrose pseudo-inverse (123), and for a square ``J``
    (exactly six arm DOF) the plain inverse, which is then used directly. With column scales
    ``s`` (:func:`allocation_scales`) it is the weighted inverse of eq. (R3),
    ``W^-1 J^T (J W^-1 J^T + lambda 1)^-1 = S (J S)^T ((J S)(J S)^T + lambda 1)^-1`` with
    ``S = diag(s)``: the least-``ddq^T W ddq`` solution of ``J ddq = x`` while undamped.
    """
    if lam == 0.0 and J.shape[0] == J.shape[1]:
        return np.linalg.solve(J, x)
    if s is None:
        return J.T @ np.linalg.solve(J @ J.T + lam * np.eye(J.shape[0]), x)
    Js = J * s
    return s * (Js.T @ np.linalg.solve(Js @ Js.T + lam * np.eye(J.shape[0]), x))


def as_gain(value: float | np.ndarray, name: str) -> np.ndarray:
    """Return a 6x6 gain from a scalar, a 6-vector (diagonal) or a 6x6 matrix."""
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):  # before eye(6) scaling: inf * 0 would warn, then be NaN
        raise GainError(f"{name}: non-finite entries")
    if arr.ndim == 0:
        arr = float(arr) * np.eye(6)
    elif arr.shape == (6,):
        arr = np.diag(arr)
    elif arr.shape != (6, 6):
        raise GainError(f"{name}: expected a scalar, 6 values or a 6x6 matrix, got shape "
                        f"{arr.shape}")
    return arr


def check_gains(kp: np.ndarray, kd: np.ndarray, ki: np.ndarray) -> list[str]:
    """
    Return the violated conditions of Theorem 1 (empty if none).

    Kp, Kd, Ki symmetric positive definite; Kd − Ki positive definite; and the quadratic form
    of (122) negative semidefinite (equivalent to Kd > Ki when the gains commute).
    """
    problems = []
    for name, K in (("Kp", kp), ("Kd", kd), ("Ki", ki)):
        if not np.allclose(K, K.T, atol=1e-12, rtol=0.0):
            problems.append(f"{name} is not symmetric")
        elif np.linalg.eigvalsh(K)[0] <= 0.0:
            problems.append(f"{name} is not positive definite (smallest eigenvalue "
                            f"{np.linalg.eigvalsh(K)[0]:.6g})")
    if problems:
        return problems
    if np.linalg.eigvalsh(0.5 * ((kd - ki) + (kd - ki).T))[0] <= 0.0:
        problems.append("Kd - Ki is not positive definite (Theorem 1 needs Kd > Ki)")
    kp_inv = np.linalg.inv(kp)
    A, B = kp_inv @ ki, kp_inv @ kd
    Q = np.block([[A, A], [A, B]])
    if np.linalg.eigvalsh(0.5 * (Q + Q.T))[0] < -1e-12:
        problems.append("the quadratic form of eq. (122) is not definite: dV_L/dt can be > 0")
    return problems


def manipulability_gradient(J_b: np.ndarray) -> np.ndarray:
    """
    Return ``d w / d q`` of the arm's own manipulability ``w_a = sqrt(det(J_b J_b^T))`` (eq. S4).

    ``J_b`` is the arm part of the output body Jacobian (6, n). With ``P = (J_b J_b^T)^-1 J_b``
    and the partials of a body Jacobian ``d J_j / d q_i = ad_{J_j} J_i`` for ``j < i`` (eqs.
    44–46): ``d w_a / d q_i = w_a sum_{j<i} P_j . ad_{J_j} J_i``.
    """
    G = J_b @ J_b.T
    n = J_b.shape[1]
    out = np.zeros(n)
    det = np.linalg.det(G)
    if not det > 0.0:  # the arm itself singular (or no Jacobian given): no ascent direction
        return out
    P = np.linalg.solve(G, J_b)
    w_a = np.sqrt(det)
    for i in range(n):
        for j in range(i):
            out[i] += P[:, j] @ (ad(J_b[:, j]) @ J_b[:, i])
    return w_a * out


def clamp_factors(grad: np.ndarray, guards: Guards) -> tuple[float, float]:
    """
    Return the limits ``(c_p, c_r)`` of the error clamp (eq. S1).

    The law scales the whole ``grad psi`` by ``min(c_p, c_r)``, which keeps its direction.
    ``c_p = min(1, e_p / |grad_p|)`` with ``|grad_p| = |p_e|`` and ``c_r = min(1, e_r /
    |grad_r|)`` with ``|grad_r| = sin(angle(R_e))``.
    """
    n_p, n_r = float(np.linalg.norm(grad[:3])), float(np.linalg.norm(grad[3:]))
    return (min(1.0, guards.clamp_position / n_p) if n_p > 0.0 else 1.0,
            min(1.0, guards.clamp_rotation / n_r) if n_r > 0.0 else 1.0)


def self_motion(J: np.ndarray, dq: np.ndarray) -> tuple[float, float]:
    """
    Return ``(sigma_min(J), |(1 - J^+ J) dq|)``.

    That is the smallest singular value of ``J`` and the speed of the self-motion (the part of
    ``dq`` in the null space of ``J``).
    """
    e, Q = np.linalg.eigh(J @ J.T)
    proj = Q.T @ (J @ dq)
    keep = e > 1e-12 * max(float(e[-1]), 1e-300)
    row = float(np.sum(proj[keep] ** 2 / e[keep]))
    return float(np.sqrt(max(e[0], 0.0))), float(np.sqrt(max(float(dq @ dq) - row, 0.0)))


def posture_acceleration(q: np.ndarray, q_c: np.ndarray, dq: np.ndarray, k_c: float,
                         d_c: float, q_error: np.ndarray, out: np.ndarray) -> None:
    """
    Write the posture task's joint acceleration ``z_c = -k_c (q - q_c) - d_c dq`` (eq. R1).

    ``q_error`` receives ``q - q_c``, ``out`` the acceleration (the numpy reference of
    :func:`~spacemanip_ros.core.control_safe_numba.posture_kernel`).

    The law adds it to the null-space acceleration of eq. (S3), so it acts through the damped
    projector ``1 - J◇ J*`` only: along the self-motion while ``lambda = 0`` (the output is
    untouched), and as a joint-space PD in the directions the damping gives up.
    """
    np.subtract(q, q_c, out=q_error)
    np.multiply(q_error, -k_c, out=out)
    out -= d_c * dq


def control_law(T: ControlTerms, dq: np.ndarray, J_arm: np.ndarray, ref: Reference,
                F_i: np.ndarray,
                kp: np.ndarray, kd: np.ndarray, ki: np.ndarray, kp_inv: np.ndarray, w_t: float,
                lambda0: float, literal: bool, guards: Guards | None, out: np.ndarray,
                z_posture: np.ndarray | None = None) -> None:
    """
    Evaluate the control law at one state into ``out`` (the numpy reference).

    ``out`` is laid out as :mod:`~spacemanip_ros.core.control_layout` names it. The paper's
    law (``guards=None``): eqs. (97)–(111) for U, (127)–(128) for the damping, (126) and (95)
    for the torque. The safe law (``guards`` given) adds the error clamp (S1) and the joint
    damping and manipulability ascent through the damped null-space projector (S3–S4), and
    the posture acceleration ``z_posture`` (eq. R1, :func:`posture_acceleration`; None: none)
    through the same projector, and with ``guards.allocation_weight > 0`` the inverse and the
    projector weighted by the joints' inertias (eq. R3, :func:`sr_inverse_apply`).
    :mod:`~spacemanip_ros.core.control_numba` and
    :mod:`~spacemanip_ros.core.control_safe_numba` compute the same in one call.
    """
    g_e = pose_error(ref.pose, T.g_out)
    psi = error_function(g_e)
    grad = error_gradient(g_e, literal)
    V_e = velocity_error(g_e, T.V_out, ref.twist)
    clamped = 0.0
    grad_u = grad
    if guards is not None:
        c = min(clamp_factors(grad, guards))
        if c < 1.0:
            clamped, grad_u = 1.0, c * grad
    U = (-kp @ grad_u - ki @ F_i - kd @ V_e
         + feedforward(g_e, T.V_out, ref.twist, ref.accel, literal))
    J = T.J_star
    w = manipulability(J)
    lam = damping_factor(w, w_t, lambda0)
    s = (allocation_scales(T.M, guards.allocation_weight)
         if guards is not None and guards.allocation_weight > 0.0 else None)  # eq. (R3)
    ddq = sr_inverse_apply(J, lam, U - T.out_bias, s)
    k_q = 0.0
    if guards is not None:  # eqs. (S3)-(S4): z through N_lambda = 1 - J^diamond J
        ramp = lam / lambda0 if lambda0 > 0.0 else 0.0
        k_q = guards.joint_damping + (guards.joint_damping_max - guards.joint_damping) * ramp
    if guards is not None and not (lam == 0.0 and J.shape[0] == J.shape[1]):  # else N = 0
        z = -k_q * dq
        if z_posture is not None:
            z = z + z_posture
        if guards.manipulability_gain > 0.0 and ramp > 0.0:  # (S4) acts only while damped
            z = z + guards.manipulability_gain * ramp * manipulability_gradient(J_arm)
        ddq = ddq + z - sr_inverse_apply(J, lam, J @ z, s)
    R_e = g_e[:3, :3]
    s_min, v_self = self_motion(J, dq)
    out[L.PSI], out[L.LYAPUNOV] = psi, lyapunov(psi, V_e, F_i, kp_inv)
    out[L.MANIPULABILITY], out[L.DAMPING] = w, lam
    out[L.POSITION_ERROR] = np.linalg.norm(g_e[:3, 3])
    out[L.ROTATION_ERROR] = np.arccos(np.clip((np.trace(R_e) - 1.0) / 2.0, -1.0, 1.0))
    out[L.SIGMA_MIN], out[L.SELF_MOTION_SPEED] = s_min, v_self
    out[L.ERROR_CLAMPED], out[L.JOINT_DAMPING] = clamped, k_q
    out[L.V_E:L.V_E + 6], out[L.U:L.U + 6], out[L.GRAD:L.GRAD + 6] = V_e, U, grad_u
    out[L.TAU:] = T.M @ ddq + T.h


class WorkspaceController:
    """
    The paper's output-tracking controller, one call per control period.

    :param robot: The controller's model (e.g. Table 2 masses).
    :param kp: Proportional gain (scalar, 6 values or 6x6), SPD.
    :param kd: Derivative gain, SPD, ``Kd - Ki`` PD.
    :param ki: Integral gain, SPD.
    :param dt: Control period in seconds (integration step of ``F_i``, eq. 109).
    :param w_t: Manipulability threshold of eq. (128).
    :param lambda0: Maximum damping of eq. (128); 0 gives the plain pseudo-inverse.
    :param feedforward: ``"corrected"`` (default) or ``"paper"`` (eqs. 107 and 110 as printed).
    :param momentum: Fixed total momentum ``mu`` (6,); None estimates it from every measured
        state with this model (eq. 65).
    :param dynamics: The route of the controller's model
        (:func:`~spacemanip_ros.core.model.dynamics_model`): ``"fast"`` (recursive algorithms,
        default; numba where it imports), ``"numba"``, ``"numpy"`` or ``"paper"`` (explicit
        tensors). On the numba route the control law itself runs compiled
        (:mod:`~spacemanip_ros.core.control_numba`); the other routes keep it in numpy. The
        model is the attribute ``model`` and its resolved route ``dynamics``.
    :param safety: ``"on"`` (default): the paper's law with the guards of docs/safety.md
        (error clamp S1, integral freeze S2, joint damping and
        manipulability ascent through the damped null-space projector S3–S4); ``"off"``: the
        paper's law exactly (eqs. 95–128 with the errata), for reproduction.
    :param guards: Guard gains (:class:`~spacemanip_ros.core.control_defaults.Guards` or a
        partial mapping of them); None: the defaults. Ignored with ``safety="off"``.
    :param posture: The posture ``q_c`` (n_arm,) of the null-space posture task (eq. R1);
        None: the first measured joints after construction or :meth:`reset`. Used with
        ``safety="on"`` while ``guards.posture_gain`` or ``guards.posture_damping`` is > 0.
    :param integral_hold: Not in the paper: hold ``F_i`` while the SR-inverse damps
        (``lambda > 0``), so tracking errors the damping accepts on purpose do not wind up the
        integral (default False: the paper's law; ``safety="on"`` includes it).
    :param allow_unsafe_gains: Accept gains that violate Theorem 1 (with a warning).
    :raises GainError: For gains that violate Theorem 1, naming the condition.
    """

    def __init__(self, robot: RobotModel, kp: float | np.ndarray, kd: float | np.ndarray,
                 ki: float | np.ndarray, dt: float = D.DT, w_t: float = D.W_T,
                 lambda0: float = D.LAMBDA0, feedforward: str = D.FEEDFORWARD,
                 momentum: np.ndarray | None = None, dynamics: str = D.DYNAMICS,
                 safety: str = D.SAFETY, guards: Guards | dict | None = None,
                 integral_hold: bool = False, allow_unsafe_gains: bool = False,
                 posture: np.ndarray | None = None) -> None:
        if robot.n_arm < 6:
            raise GainError(f"the arm has {robot.n_arm} DOF: full-pose control needs at least 6 "
                            "(Assumption 1)")
        self.robot = robot
        self.allow_unsafe_gains = bool(allow_unsafe_gains)
        self.kp = self.kd = self.ki = self.kp_inv = None
        self.set_gains(kp, kd, ki, w_t, lambda0, robot.effort_limits)
        if not (np.isfinite(dt) and dt > 0.0):
            raise GainError(f"dt must be positive and finite, got {dt}")
        if feedforward not in ("corrected", "paper"):
            raise GainError(f"feedforward must be 'corrected' or 'paper', got '{feedforward}'")
        if safety not in D.SAFETY_CHOICES:
            raise GainError(f"safety must be 'on' or 'off', got {safety!r}")
        self.safety = safety
        self.guards = (None if safety == "off" else
                       guards if isinstance(guards, Guards) else guards_from(guards))
        if self.guards is not None and not dt * self.guards.integral_leak <= 1.0:
            raise GainError(f"guard integral_leak * dt must be <= 1, got "
                            f"{self.guards.integral_leak} * {dt}")
        self.dt = float(dt)
        self.literal = feedforward == "paper"
        self.integral_hold = bool(integral_hold)
        self.fixed_mu = None if momentum is None else np.asarray(momentum, dtype=float)
        if self.fixed_mu is not None and self.fixed_mu.shape != (6,):
            raise GainError(f"momentum must have 6 entries, got shape {self.fixed_mu.shape}")
        if dynamics not in DYNAMICS:
            raise GainError(f"dynamics must be one of {', '.join(DYNAMICS)}, got '{dynamics}'")
        self.model: DynamicsModel = dynamics_model(robot, dynamics)
        self.dynamics = self.model.dynamics
        self._out = np.empty(L.size(robot.n_arm))
        self._no_jacobian = np.zeros((6, robot.n_arm))
        self.fixed_posture = None if posture is None else np.asarray(posture, dtype=float)
        if self.fixed_posture is not None and (self.fixed_posture.shape != (robot.n_arm,)
                                               or not np.all(np.isfinite(self.fixed_posture))):
            raise GainError(f"posture must be {robot.n_arm} finite joint angles (one per arm "
                            f"joint), got {np.asarray(posture).tolist()}")
        g = self.guards
        self.posture_on = g is not None and (g.posture_gain > 0.0 or g.posture_damping > 0.0)
        self._z_posture = np.zeros(robot.n_arm)
        self._q_error = np.zeros(robot.n_arm)
        self.observer = (TorqueObserver(robot.n_arm, self.dt, g.observer_time_constant)
                         if g is not None and g.observer_time_constant > 0.0 else None)
        self.predictor = (StatePredictor(robot, self.dt, int(g.latency_steps),
                                         model=self.model)
                          if g is not None and g.latency_steps > 0.0 else None)
        #: The compiled period (:mod:`~.control_step_numba`) on the numba route, else None.
        self.compiled = None
        if self.dynamics == "numba":
            from .control_compiled import CompiledStep  # needs numba

            self.compiled = CompiledStep(self)
        self.reset()

    @property
    def terms(self) -> str:
        """The terms of the law in use, for people (:func:`law_terms`)."""
        return law_terms(self.safety, self.guards)

    def set_gains(self, kp: float | np.ndarray | None = None, kd: float | np.ndarray | None = None,
                  ki: float | np.ndarray | None = None, w_t: float | None = None,
                  lambda0: float | None = None, effort_limits: float | np.ndarray | None = None,
                  check_only: bool = False) -> None:
        """
        Set gains, damping and torque limits between steps; None keeps a value.

        All values are checked before any is set, so a refused call changes nothing: the gains
        against Theorem 1 (``allow_unsafe_gains`` turns a violation into a warning), ``w_t > 0``
        and ``lambda0 >= 0`` (eq. 128), the limits positive, one or ``n_arm`` values. The
        integral ``F_i`` is kept: the next :meth:`step` uses the new values.

        :param check_only: Check the values and set nothing.
        :raises GainError: For a refused value, naming it and the condition.
        """
        new_kp, new_kd, new_ki = (getattr(self, name) if k is None else as_gain(k, name)
                                  for k, name in ((kp, "kp"), (kd, "kd"), (ki, "ki")))
        problems = check_gains(new_kp, new_kd, new_ki)
        if problems and not self.allow_unsafe_gains:
            raise GainError("gains refused (Theorem 1): " + "; ".join(problems)
                            + " (set allow_unsafe_gains to override: the scenario's "
                            "controller.allow_unsafe_gains, the controller node's parameter)")
        for name, val in (("w_t", w_t), ("lambda0", lambda0)):
            if val is not None and not (np.isfinite(val) and (val > 0.0 if name == "w_t"
                                                               else val >= 0.0)):
                raise GainError(f"{name} must be {'positive' if name == 'w_t' else '>= 0'} "
                                f"and finite, got {val}")
        tau_max = None
        if effort_limits is not None:
            n = self.robot.n_arm
            lim = np.asarray(effort_limits, dtype=float).ravel()
            if lim.size not in (1, n) or not np.all(lim > 0.0):
                raise GainError(f"effort_limits must be 1 or {n} positive numbers, got "
                                f"{lim.tolist()}")
            tau_max = np.broadcast_to(lim, (n,)).copy()
        if check_only:
            return
        if problems:
            warnings.warn("unsafe gains accepted: " + "; ".join(problems), stacklevel=2)
        self.kp, self.kd, self.ki = new_kp, new_kd, new_ki
        self.kp_inv = np.linalg.inv(self.kp)
        if w_t is not None:
            self.w_t = float(w_t)
        if lambda0 is not None:
            self.lambda0 = float(lambda0)
        if tau_max is not None:
            self.tau_max = tau_max

    def reset(self) -> None:
        """
        Clear the integral ``F_i`` (109), the observer's estimate (R2), the torques of R4.

        The posture of the task (R1) becomes the next measured joints unless one was given.
        """
        self.F_i = np.zeros(6)
        self.posture = None if self.fixed_posture is None else self.fixed_posture.copy()
        self._was_damped = True  # the first step evaluates the arm's Jacobian for S4
        if self.observer is not None:
            self.observer.reset()
        if self.predictor is not None:
            self.predictor.forget()

    def step(self, phi: np.ndarray, dphi: np.ndarray, ref: Reference,
             period: float | None = None) -> tuple[np.ndarray, dict]:
        """
        Return the arm torques for the measured state and the desired output, and telemetry.

        Implements U = U_pi + U_d + U_ff (105–110), tau = M J*◇ (U − 𝕁* dq − 𝕁_o B − J_o 𝔹)
        + C dq + E (95), then saturates at the URDF effort limits. Advances ``F_i`` by one
        period (explicit Euler of eq. 109). Non-finite inputs, a model that cannot be evaluated
        (singular base) or a non-finite result give zero torque and ``info["fault"]`` (a
        reason); the telemetry of such a step is NaN, and it is never published by the nodes.

        :param phi: Measured generalized coordinates, shape (n_dof,).
        :param dphi: Measured generalized velocities, shape (n_dof,).
        :param ref: Desired pose, body twist and body acceleration.
        :param period: The measured period since the previous step [s] (e.g. from the
            states' stamps), for the integral (109) and the observer (R2); None: ``dt``. One
            longer than :data:`~.control_defaults.MAX_STEP_PERIODS` ``dt`` is a gap: the
            integral advances by ``dt`` and the observer takes no sample across it.
        :returns: ``(tau, info)``: torques (n_arm,) and a dict with the
            :data:`TELEMETRY_FIELDS`, ``saturated`` (joint names), ``U``, ``V_e``, ``g_out``,
            ``V_out``, ``mu``, ``tau_demand`` and ``fault`` (str or None).
        """
        phi, dphi = np.asarray(phi, dtype=float), np.asarray(dphi, dtype=float)
        n = self.robot.n_dof
        if phi.shape != (n,) or dphi.shape != (n,):
            raise ValueError(f"phi and dphi must have shape ({n},), got {phi.shape}, "
                             f"{dphi.shape}")
        period = self.dt if period is None else float(period)
        if self.compiled is not None:
            return self._step_compiled(np.ascontiguousarray(phi), np.ascontiguousarray(dphi),
                                       ref, period)
        return self._step_python(phi, dphi, ref, period)

    @staticmethod
    def _finite(phi: np.ndarray, dphi: np.ndarray, ref: Reference) -> bool:
        """Return whether the inputs are finite (one sum per array: NaN or Inf makes it not)."""
        return math.isfinite(phi.sum() + dphi.sum() + ref.pose.sum() + ref.twist.sum()
                             + ref.accel.sum())

    def _predicted(self, phi: np.ndarray, dphi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the state of now for the law: predicted (R4) if set, else as measured."""
        if self.predictor is None:
            return phi, dphi
        d_hat = None if self.observer is None else self.observer.estimate
        return self.predictor.predict(phi, dphi, d_hat)

    def _step_compiled(self, phi: np.ndarray, dphi: np.ndarray, ref: Reference,
                       period: float) -> tuple[np.ndarray, dict]:
        """:meth:`step` as one compiled period (:mod:`.control_step_numba`), R4 around it."""
        if self.predictor is not None and not self._finite(phi, dphi, ref):
            return self._safe("non-finite measurement or reference")
        dq_measured = dphi[6:]
        phi, dphi = self._predicted(phi, dphi)
        c = self.compiled
        try:
            code = c.run(self, phi, dphi, dq_measured, ref, period)
        except np.linalg.LinAlgError as exc:
            stage = "model" if c.flags[STAGE] == STAGE_MODEL else "control law"
            return self._safe(f"{stage} evaluation failed: {exc}")
        if code == FAULT_SINGULAR_BASE:
            rot = self.robot.base_rot_index
            return self._safe(f"model evaluation failed: {SingularBaseError(float(phi[rot]))}")
        if code != STEP_DONE:
            return self._safe("non-finite measurement or reference" if code == FAULT_INPUT
                              else "non-finite torque demand")
        tau = c.tau.copy()
        if self.predictor is not None:
            if c.flags[GAP]:
                self.predictor.forget()
            self.predictor.remember(tau)
        return tau, self._info(c.extras.tolist(), c.tau_demand.copy(), c.g_out.copy(),
                               c.V_out.copy(), c.mu.copy())

    def _step_python(self, phi: np.ndarray, dphi: np.ndarray, ref: Reference,
                     period: float) -> tuple[np.ndarray, dict]:
        """:meth:`step` in Python (numpy and paper routes): the compiled period's reference."""
        if not self._finite(phi, dphi, ref):
            return self._safe("non-finite measurement or reference")
        dq_measured = dphi[6:]
        phi, dphi = self._predicted(phi, dphi)
        try:
            if self.fixed_mu is not None:
                mu, T = self.fixed_mu, self.model.control_terms(phi, dphi[6:], self.fixed_mu)
            else:
                mu, T = self.model.control_terms_measured(phi, dphi)
        except (np.linalg.LinAlgError, SingularBaseError) as exc:
            return self._safe(f"model evaluation failed: {exc}")
        out = self._out
        # The arm's Jacobian feeds the manipulability ascent (S4), which acts only while the
        # damping is on: computed when the last step was damped, else only if this one is.
        ascent = (self.guards is not None and self.guards.manipulability_gain > 0.0
                  and self.lambda0 > 0.0)
        J_arm = (self.model.output_jacobian(phi)[:, 6:] if ascent and self._was_damped
                 else self._no_jacobian)
        q, dq = phi[6:], dphi[6:]
        z_posture, posture_error = None, 0.0
        if self.posture_on:
            if self.posture is None:
                self.posture = q.copy()
            q_error, z_posture = self._q_error, self._z_posture
            posture_acceleration(q, self.posture, dq, self.guards.posture_gain,
                                 self.guards.posture_damping, q_error, z_posture)
            posture_error = math.sqrt(float(q_error @ q_error))
        try:
            self._evaluate_law(T, dq, J_arm, ref, z_posture)
            if ascent and J_arm is self._no_jacobian and out[L.DAMPING] > 0.0:
                J_arm = self.model.output_jacobian(phi)[:, 6:]  # the damping came on: again
                self._evaluate_law(T, dq, J_arm, ref, z_posture)
        except np.linalg.LinAlgError as exc:  # e.g. a huge finite velocity overflows a solve
            return self._safe(f"control law evaluation failed: {exc}")
        self._was_damped = bool(out[L.DAMPING] > 0.0)
        if not math.isfinite(out.sum()):
            return self._safe("non-finite torque demand")
        tau_demand = out[L.TAU:].copy()
        dt = period
        if dt > D.MAX_STEP_PERIODS * self.dt:  # a gap: nothing to integrate or pair across it
            dt = self.dt
            if self.observer is not None:
                self.observer.forget_previous()
            if self.predictor is not None:
                self.predictor.forget()
        if self.observer is not None:  # eq. (R2): tau = tau_law - d_hat, on the measured rates
            tau_demand -= self.observer.update(dq_measured, self.tau_max, dt)
        tau = np.minimum(np.maximum(tau_demand, -self.tau_max), self.tau_max)
        if self.observer is not None:
            self.observer.remember(dq_measured, T.M, T.h, tau)
        if self.predictor is not None:
            self.predictor.remember(tau)
        over = np.abs(tau_demand) > self.tau_max
        damped, clamped = out[L.DAMPING] > 0.0, out[L.ERROR_CLAMPED] > 0.0
        # eq. (S2): the safe law integrates only where the paper's law runs unmodified.
        frozen = ((self.integral_hold and damped)
                  or (self.guards is not None and (damped or clamped or bool(over.any()))))
        if not frozen:
            self.F_i = self.F_i + dt * (self.kp @ out[L.GRAD:L.GRAD + 6]
                                        + self.kd @ out[L.V_E:L.V_E + 6])
        elif self.guards is not None:  # eq. (S2): a frozen integral bleeds off
            self.F_i = self.F_i * (1.0 - dt * self.guards.integral_leak)
        disturbance_max = (0.0 if self.observer is None
                           else max(map(abs, self.observer.estimate.tolist())))
        extras = [float(np.abs(tau_demand).max()), float(over.sum()), float(frozen),
                  float(damped and clamped), posture_error, disturbance_max]
        return tau, self._info(extras, tau_demand, T.g_out, T.V_out, mu)

    def _info(self, extras: list, tau_demand: np.ndarray, g_out: np.ndarray,
              V_out: np.ndarray, mu: np.ndarray) -> dict:
        """Return a step's ``info`` from the law's vector, the :data:`EXTRAS` and the arrays."""
        out = self._out
        info = dict(zip(L.SCALAR_FIELDS, out[:L.V_E].tolist(), strict=True))
        info.update(zip(_VE_FIELDS, out[L.V_E:L.V_E + 6].tolist(), strict=True))
        info.update(zip(EXTRAS, extras, strict=True))
        names = self.robot.arm_joint_names
        saturated = ([n for n, o in zip(names, np.abs(tau_demand) > self.tau_max, strict=True)
                      if o] if info["saturated_count"] else [])
        disturbance = (np.zeros(self.robot.n_arm) if self.observer is None
                       else self.observer.estimate.copy())
        info.update(disturbance=disturbance,
                    saturated=saturated,
                    U=out[L.U:L.U + 6].copy(), V_e=out[L.V_E:L.V_E + 6].copy(), g_out=g_out,
                    V_out=V_out, mu=mu, tau_demand=tau_demand, fault=None)
        return info

    def _evaluate_law(self, T: ControlTerms, dq: np.ndarray, J_arm: np.ndarray, ref: Reference,
                      z_posture: np.ndarray | None) -> None:
        """Fill the output vector with the law at this state and the current gains."""
        control_law(T, dq, J_arm, ref, self.F_i, self.kp, self.kd, self.ki, self.kp_inv, self.w_t,
                 self.lambda0, self.literal, self.guards, self._out, z_posture)

    def _safe(self, fault: str) -> tuple[np.ndarray, dict]:
        """Zero torque and NaN telemetry for a step that cannot be computed (``F_i`` kept)."""
        zeros = np.zeros(self.robot.n_arm)
        if self.observer is not None:
            self.observer.forget_previous()
        if self.predictor is not None:
            self.predictor.forget()
        info = {f: float("nan") for f in TELEMETRY_FIELDS}
        info.update(disturbance=np.full(self.robot.n_arm, np.nan), saturated=[],
                    U=np.full(6, np.nan), V_e=np.full(6, np.nan),
                    g_out=np.full((4, 4), np.nan), V_out=np.full(6, np.nan),
                    mu=np.full(6, np.nan), tau_demand=zeros, fault=fault)
        return zeros, info
