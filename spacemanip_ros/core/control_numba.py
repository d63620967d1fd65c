"""
The control law of :mod:`~spacemanip_ros.core.control` as one compiled (numba) kernel.

Same equations as :func:`~spacemanip_ros.core.control.control_law` — pose error (97–99),
psi (103), its gradient (107, exact or printed), velocity error (104), Lyapunov function (111),
feedforward (110, corrected or printed), PID (105–109), manipulability (127), damping (128),
SR-inverse (126, plus sign) and the feedback linearization (95) — in one compiled call: the
numpy version spends ~200 µs in the overhead of ~80 small array calls, this one ~10 µs. Its
arithmetic is that of the earlier releases (``safety="off"`` reproduces them bit for bit); the
safe law has its own allocation-free kernel (:mod:`~spacemanip_ros.core.control_safe_numba`).
Tested against the numpy version (``test/unit/core/test_control.py``).
"""

from __future__ import annotations

import numba
import numpy as np

from . import control_layout as L

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _cross(a, b):  # pragma: no cover - compiled
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@_jit
def _sr_apply(J, JJt_damped, x):  # pragma: no cover - compiled
    """``J^T (J J^T + lambda 1)^-1 x`` with the damped Gram matrix given (eq. 126)."""
    return J.T @ np.linalg.solve(JJt_damped, x)


@_jit
def control_law_kernel(g_out, V_out, J_star, M, h, out_bias, dq, g_ref, V_ref, dV_ref, F_i, kp,
                       kd, ki, kp_inv, w_t, lambda0, literal, out):  # pragma: no cover - compiled
    """Fill ``out`` (layout of :mod:`~spacemanip_ros.core.control_layout`): the paper's law."""
    Rr, pr = g_ref[:3, :3], g_ref[:3, 3]
    R, p = g_out[:3, :3], g_out[:3, 3]
    Re = Rr.T @ R  # eq. (98)
    pe = Rr.T @ (p - pr)  # eq. (99)
    tr = Re[0, 0] + Re[1, 1] + Re[2, 2]
    psi = 0.5 * (3.0 - tr) + 0.5 * (pe @ pe)  # eq. (103)
    grad = np.empty(6)
    lin = pe if literal else Re.T @ pe  # eq. (107) printed / exact
    grad[:3] = lin
    grad[3] = 0.5 * (Re[2, 1] - Re[1, 2])
    grad[4] = 0.5 * (Re[0, 2] - Re[2, 0])
    grad[5] = 0.5 * (Re[1, 0] - Re[0, 1])
    # Ad_{g_e^-1} with g_e^-1 = (Re^T, -Re^T pe): [v; w] -> [Re^T v + q x Re^T w; Re^T w]
    Rt = Re.T
    q = -(Rt @ pe)
    W = np.empty(6)
    W[3:] = Rt @ V_ref[3:]
    W[:3] = Rt @ V_ref[:3] + _cross(q, W[3:])
    A = np.empty(6)
    A[3:] = Rt @ dV_ref[3:]
    A[:3] = Rt @ dV_ref[:3] + _cross(q, A[3:])
    Ve = V_out - W  # eq. (104)
    s = F_i + Ve
    VL = psi + 0.5 * (Ve @ (kp_inv @ Ve)) + 0.5 * (s @ (kp_inv @ s))  # eq. (111)
    v, w = V_out[:3], V_out[3:]
    adW = np.empty(6)  # ad_V W = [w x W_v + v x W_w; w x W_w]
    adW[:3] = _cross(w, W[:3]) + _cross(v, W[3:])
    adW[3:] = _cross(w, W[3:])
    sign = 1.0 if literal else -1.0
    U = -(kp @ grad) - (ki @ F_i) - (kd @ Ve) + sign * adW + A  # eqs. (105)-(110)
    JJt = J_star @ J_star.T
    eig, Q = np.linalg.eigh(JJt)  # telemetry: sigma_min and the self-motion speed
    det = np.linalg.det(JJt)
    wm = np.sqrt(det) if det > 0.0 else 0.0  # eq. (127)
    lam = lambda0 * (1.0 - wm / w_t) ** 2 if wm < w_t else 0.0  # eq. (128)
    x = U - out_bias
    if lam == 0.0 and J_star.shape[0] == J_star.shape[1]:
        ddq = np.linalg.solve(J_star, x)
    else:
        for i in range(6):
            JJt[i, i] += lam
        ddq = _sr_apply(J_star, JJt, x)  # eq. (126), plus sign
    tau = M @ ddq + h  # eq. (95)
    proj = Q.T @ (J_star @ dq)
    row = 0.0
    for i in range(6):
        if eig[i] > 1e-12 * max(eig[5], 1e-300):
            row += proj[i] ** 2 / eig[i]
    c = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
    out[L.PSI], out[L.LYAPUNOV], out[L.MANIPULABILITY], out[L.DAMPING] = psi, VL, wm, lam
    out[L.POSITION_ERROR], out[L.ROTATION_ERROR] = np.sqrt(pe @ pe), np.arccos(c)
    out[L.SIGMA_MIN] = np.sqrt(max(eig[0], 0.0))
    out[L.SELF_MOTION_SPEED] = np.sqrt(max(dq @ dq - row, 0.0))
    out[L.ERROR_CLAMPED], out[L.JOINT_DAMPING] = 0.0, 0.0
    out[L.V_E:L.V_E + 6], out[L.U:L.U + 6], out[L.GRAD:L.GRAD + 6] = Ve, U, grad
    out[L.TAU:] = tau
