"""
The control law of :mod:`~spacemanip_ros.core.control` as one compiled (numba) kernel.

Same equations as :func:`~spacemanip_ros.core.control.control_law` — pose error (97–99),
psi (103), its gradient (107, exact or printed), velocity error (104), Lyapunov function (111),
feedforward (110, corrected or printed), PID (105–109), manipulability (127), damping (128),
SR-inverse (126, plus sign) and the feedback linearization (95) — written as scalar loops: the
numpy version spends ~200 µs in the overhead of ~80 small array calls, this one ~5 µs.
Tested against the numpy version (``test/test_control.py``).
"""

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _cross(a, b):  # pragma: no cover - compiled
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@_jit
def control_law_kernel(g_out, V_out, J_star, M, h, out_bias, g_ref, V_ref, dV_ref, F_i, kp, kd,
                       ki, kp_inv, w_t, lambda0, literal, out):  # pragma: no cover - compiled
    """Fill ``out`` = [psi, V_L, w, lambda, |p_e|, angle(R_e), V_e, U, grad, tau_demand]."""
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
    det = np.linalg.det(JJt)
    wm = np.sqrt(det) if det > 0.0 else 0.0  # eq. (127)
    lam = lambda0 * (1.0 - wm / w_t) ** 2 if wm < w_t else 0.0  # eq. (128)
    x = U - out_bias
    if lam == 0.0 and J_star.shape[0] == J_star.shape[1]:
        ddq = np.linalg.solve(J_star, x)
    else:
        for i in range(6):
            JJt[i, i] += lam
        ddq = J_star.T @ np.linalg.solve(JJt, x)  # eq. (126), plus sign
    tau = M @ ddq + h  # eq. (95)
    c = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
    out[0], out[1], out[2], out[3] = psi, VL, wm, lam
    out[4], out[5] = np.sqrt(pe @ pe), np.arccos(c)
    out[6:12], out[12:18], out[18:24] = Ve, U, grad
    out[24:] = tau
