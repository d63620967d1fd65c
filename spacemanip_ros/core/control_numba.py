"""
The control law of :mod:`~spacemanip_ros.core.control` as one compiled (numba) kernel.

Same equations as :func:`~spacemanip_ros.core.control.control_law` — pose error (97–99),
psi (103), its gradient (107, exact or printed), velocity error (104), Lyapunov function (111),
feedforward (110, corrected or printed), PID (105–109), manipulability (127), damping (128),
SR-inverse (126, plus sign) and the feedback linearization (95) — in one compiled call: the
numpy version spends ~200 µs in the overhead of ~80 small array calls, this one ~10 µs. Its
arithmetic is that of the earlier releases bit for bit (``safety="off"`` reproduces them;
``test/unit/core/test_paper_kernel.py``): every product is the same BLAS call on the same operands
(``np.dot`` into caller-owned scratch, :class:`Scratch`, instead of ``@`` into a fresh array),
every elementwise step the same expression, and ``eigh``, ``det`` and ``solve`` stay LAPACK's,
called as numba calls them but into the scratch (:mod:`~spacemanip_ros.core.lapack_numba`), so
the kernel allocates nothing; the safe law has its own kernel, allocation-free too
(:mod:`~spacemanip_ros.core.control_safe_numba`). Tested against the numpy version
(``test/unit/core/test_control.py``).
"""

from __future__ import annotations

import numba
import numpy as np

from . import control_layout as L
from . import lapack_numba as lapack

_jit = numba.njit(cache=True, nogil=True)


class Scratch:
    """Work arrays of :func:`control_law_kernel` for an ``n``-joint arm (allocated once)."""

    def __init__(self, n: int) -> None:
        self.m3 = np.zeros((3, 3, 3))  # R_ref^T, R, R_e
        self.v3 = np.zeros((9, 3))
        self.v6 = np.zeros((13, 6))
        self.m6 = np.zeros((6, 6))  # J* J*^T (damped in place)
        self.vn = np.zeros((2, n))
        lp = lapack.Workspace(6)  # eigh, det and solve of J* J^T (6 x 6)
        self.la, self.lf, self.li = lp.a, lp.f, lp.i


@_jit
def _cross(a, b, out):  # pragma: no cover - compiled
    """Write ``a x b`` (3-vectors) into ``out``."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@_jit
def _adjoint_inv(Rt, q, V, v_in, rv, c, out):  # pragma: no cover - compiled
    """
    Write ``Ad_{g_e^-1} V`` into ``out`` (6,) for ``g_e^-1 = (R_t, q)`` (eq. 9).

    That is ``[R_t v + q x R_t w; R_t w]``; ``v_in``, ``rv``, ``c`` are 3-vector scratch.
    """
    for i in range(3):
        v_in[i] = V[3 + i]
    np.dot(Rt, v_in, rv)
    for i in range(3):
        out[3 + i] = rv[i]
    _cross(q, rv, c)
    for i in range(3):
        v_in[i] = V[i]
    np.dot(Rt, v_in, rv)
    for i in range(3):
        out[i] = rv[i] + c[i]


@_jit
def control_law_kernel(g_out, V_out, J_star, M, h, out_bias, dq, g_ref, V_ref, dV_ref, F_i, kp,
                       kd, ki, kp_inv, w_t, lambda0, literal, m3, v3, v6, m6, vn, la, lf, li,
                       out):  # pragma: no cover - compiled
    """Fill ``out`` (layout of :mod:`~spacemanip_ros.core.control_layout`): the paper's law."""
    RrT, R, Re = m3[0], m3[1], m3[2]
    d, pe, rtp, q, v_in, rv, c, c2, c3 = v3[0], v3[1], v3[2], v3[3], v3[4], v3[5], v3[6], v3[7], \
        v3[8]
    grad, W, A, Ve, s, k6, adW, U, x, kg, kf, kdv, jdq = v6[0], v6[1], v6[2], v6[3], v6[4], \
        v6[5], v6[6], v6[7], v6[8], v6[9], v6[10], v6[11], v6[12]
    ddq, Mddq = vn[0], vn[1]
    for i in range(3):
        d[i] = g_out[i, 3] - g_ref[i, 3]
        for j in range(3):
            RrT[i, j] = g_ref[j, i]
            R[i, j] = g_out[i, j]
    np.dot(RrT, R, Re)  # eq. (98)
    np.dot(RrT, d, pe)  # eq. (99)
    tr = Re[0, 0] + Re[1, 1] + Re[2, 2]
    psi = 0.5 * (3.0 - tr) + 0.5 * np.dot(pe, pe)  # eq. (103)
    Rt = Re.T
    np.dot(Rt, pe, rtp)
    for i in range(3):
        grad[i] = pe[i] if literal else rtp[i]  # eq. (107) printed / exact
        q[i] = -rtp[i]  # g_e^-1 = (R_e^T, -R_e^T p_e)
    grad[3] = 0.5 * (Re[2, 1] - Re[1, 2])
    grad[4] = 0.5 * (Re[0, 2] - Re[2, 0])
    grad[5] = 0.5 * (Re[1, 0] - Re[0, 1])
    _adjoint_inv(Rt, q, V_ref, v_in, rv, c, W)
    _adjoint_inv(Rt, q, dV_ref, v_in, rv, c, A)
    for i in range(6):
        Ve[i] = V_out[i] - W[i]  # eq. (104)
        s[i] = F_i[i] + Ve[i]
    np.dot(kp_inv, Ve, k6)
    VL = np.dot(Ve, k6)
    np.dot(kp_inv, s, k6)
    VL = psi + 0.5 * VL + 0.5 * np.dot(s, k6)  # eq. (111)
    _cross(V_out[3:], W[:3], c)  # ad_V W = [w x W_v + v x W_w; w x W_w]
    _cross(V_out[:3], W[3:], c2)
    _cross(V_out[3:], W[3:], c3)
    for i in range(3):
        adW[i] = c[i] + c2[i]
        adW[3 + i] = c3[i]
    sign = 1.0 if literal else -1.0
    np.dot(kp, grad, kg)
    np.dot(ki, F_i, kf)
    np.dot(kd, Ve, kdv)
    for i in range(6):
        U[i] = -kg[i] - kf[i] - kdv[i] + sign * adW[i] + A[i]  # eqs. (105)-(110)
    JJt = m6
    np.dot(J_star, J_star.T, JJt)
    lapack.eigh(JJt, la, lf, li)  # telemetry: sigma_min and the self-motion speed
    eig, Q = lf[6:12], la
    np.dot(J_star, dq, jdq)
    np.dot(Q.T, jdq, k6)  # the projection of J* dq on the eigenvectors
    row = 0.0
    for i in range(6):
        if eig[i] > 1e-12 * max(eig[5], 1e-300):
            row += k6[i] ** 2 / eig[i]
    det = lapack.det(JJt, la, li)  # (overwrites Q, used above)
    wm = np.sqrt(det) if det > 0.0 else 0.0  # eq. (127)
    lam = lambda0 * (1.0 - wm / w_t) ** 2 if wm < w_t else 0.0  # eq. (128)
    for i in range(6):
        x[i] = U[i] - out_bias[i]
    if lam == 0.0 and J_star.shape[0] == J_star.shape[1]:
        lapack.solve(J_star, x, la, lf, li)
        ddq[:] = lf[:6]
    else:
        for i in range(6):
            JJt[i, i] += lam
        lapack.solve(JJt, x, la, lf, li)
        np.dot(J_star.T, lf[:6], ddq)  # eq. (126), plus sign
    np.dot(M, ddq, Mddq)
    for i in range(ddq.shape[0]):
        out[L.TAU + i] = Mddq[i] + h[i]  # eq. (95)
    cr = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
    out[L.PSI], out[L.LYAPUNOV], out[L.MANIPULABILITY], out[L.DAMPING] = psi, VL, wm, lam
    out[L.POSITION_ERROR], out[L.ROTATION_ERROR] = np.sqrt(np.dot(pe, pe)), np.arccos(cr)
    out[L.SIGMA_MIN] = np.sqrt(max(eig[0], 0.0))
    out[L.SELF_MOTION_SPEED] = np.sqrt(max(np.dot(dq, dq) - row, 0.0))
    out[L.ERROR_CLAMPED], out[L.JOINT_DAMPING] = 0.0, 0.0
    for i in range(6):
        out[L.V_E + i], out[L.U + i], out[L.GRAD + i] = Ve[i], U[i], grad[i]
