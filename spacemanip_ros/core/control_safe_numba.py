"""
The safe law (``safety="on"``) as one compiled kernel that allocates nothing.

Same equations as :func:`~spacemanip_ros.core.control.control_law` with guards: pose error
(97–99), psi (103), gradient (107), velocity error (104), V_L (111), feedforward (110), PID
(105–110) with the error clamp (S1), manipulability (127), damping (128), the damped inverse
(126) with joint damping and manipulability ascent through the damped null-space projector
(S3–S4), the posture task through the same projector (R1), the inverse weighted by the joints'
inertias (R3) and the feedback linearization (95). Every intermediate lives in caller-owned scratch
(:class:`Scratch`) and every product is a scalar loop; ``J* J*^T`` and ``J_a J_a^T`` are
decomposed by cyclic Jacobi rotations (``Q diag(e) Q^T``), which give ``w`` (``sqrt(prod e)``),
``sigma_min``, the damped inverse ``Q diag(1/(e + lambda)) Q^T`` and the self-motion speed in one
pass. The paper's law keeps its own kernel (:mod:`~spacemanip_ros.core.control_numba`), whose
arithmetic must stay bit-identical to the earlier releases. Tested against the numpy reference
(``test/unit/core/test_control.py``).
"""

from __future__ import annotations

import numba
import numpy as np

from . import control_layout as L

_jit = numba.njit(cache=True, nogil=True)


class Scratch:
    """Work arrays of :func:`safe_law_kernel` for an ``n``-joint arm (allocated once)."""

    def __init__(self, n: int) -> None:
        # R_e, J* J*^T, its eigenvectors, R_e^T, G, its eigenvectors, those of J* W^-1 J*^T
        self.m6 = np.zeros((7, 6, 6))
        self.v6 = np.zeros((14, 6))
        self.vn = np.zeros((5, n))
        self.m6n = np.zeros((2, 6, n))  # G^-1 J_a (S4), J* S (R3)
        self.zeros = np.zeros(n)  # z_posture when the posture task is off


@_jit
def _jacobi_eig(A, Q, e):  # pragma: no cover - compiled
    """Eigen-decompose the symmetric 6x6 ``A`` in place: ``A = Q diag(e) Q^T`` (Jacobi)."""
    n = 6
    for i in range(n):
        for j in range(n):
            Q[i, j] = 1.0 if i == j else 0.0
    for _ in range(50):
        off = 0.0
        for p in range(n):
            for q in range(p + 1, n):
                off += A[p, q] * A[p, q]
        scale = 0.0
        for p in range(n):
            scale += A[p, p] * A[p, p]
        if off <= 1e-32 * scale:
            break
        for p in range(n):
            for q in range(p + 1, n):
                if A[p, q] == 0.0:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * A[p, q])
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # A <- A R (columns p, q)
                    akp, akq = A[k, p], A[k, q]
                    A[k, p], A[k, q] = c * akp - s * akq, s * akp + c * akq
                for k in range(n):  # A <- R^T A (rows p, q)
                    apk, aqk = A[p, k], A[q, k]
                    A[p, k], A[q, k] = c * apk - s * aqk, s * apk + c * aqk
                for k in range(n):
                    qkp, qkq = Q[k, p], Q[k, q]
                    Q[k, p], Q[k, q] = c * qkp - s * qkq, s * qkp + c * qkq
    for i in range(n):
        e[i] = A[i, i]


@_jit
def _gram(J, A):  # pragma: no cover - compiled
    """Write the Gram matrix ``A = J J^T`` (6x6) into ``A``."""
    for i in range(6):
        for j in range(6):
            acc = 0.0
            for k in range(J.shape[1]):
                acc += J[i, k] * J[j, k]
            A[i, j] = acc


@_jit
def _apply_inverse(Q, e, lam, x, y):  # pragma: no cover - compiled
    """``y = Q diag(1 / (e + lam)) Q^T x`` (6-vectors)."""
    for i in range(6):
        y[i] = 0.0
    for k in range(6):
        c = 0.0
        for i in range(6):
            c += Q[i, k] * x[i]
        c /= e[k] + lam
        for i in range(6):
            y[i] += Q[i, k] * c


@_jit
def _allocation_scales(M, p, s):  # pragma: no cover - compiled
    """Write ``s = (M_jj / m)^(-p/2)``, ``m`` the M_jj's geometric mean (eq. R3)."""
    n = s.shape[0]
    mean_log = 0.0
    for j in range(n):
        mean_log += np.log(M[j, j])
    m = np.exp(mean_log / n)
    for j in range(n):
        s[j] = (M[j, j] / m) ** (-0.5 * p)


@_jit
def _mat_vec(A, x, y):  # pragma: no cover - compiled
    """``y = A x`` (``A`` may be a transposed view)."""
    for i in range(A.shape[0]):
        acc = 0.0
        for k in range(A.shape[1]):
            acc += A[i, k] * x[k]
        y[i] = acc


@_jit
def _transport(Rt, q, a, out):  # pragma: no cover - compiled
    """``out = Ad_{g_e^-1} a``: ``[Rt a_v + q x (Rt a_w); Rt a_w]``."""
    for i in range(3):
        out[3 + i] = Rt[i, 0] * a[3] + Rt[i, 1] * a[4] + Rt[i, 2] * a[5]
    for i in range(3):
        out[i] = Rt[i, 0] * a[0] + Rt[i, 1] * a[1] + Rt[i, 2] * a[2]
    out[0] += q[1] * out[5] - q[2] * out[4]
    out[1] += q[2] * out[3] - q[0] * out[5]
    out[2] += q[0] * out[4] - q[1] * out[3]


@_jit
def _manipulability_gradient(J_b, G, Qg, eg, P, out):  # pragma: no cover - compiled
    """
    Write ``d w_a / d q`` into ``out`` (eq. S4, as ``control.manipulability_gradient``).

    ``G, Qg, eg, P`` are scratch for ``J_b J_b^T``, its eigen-decomposition and ``G^-1 J_b``.
    """
    _gram(J_b, G)
    _jacobi_eig(G, Qg, eg)
    prod = 1.0
    for i in range(6):
        prod *= eg[i]
    if not prod > 0.0:
        out[:] = 0.0
        return
    w_a = np.sqrt(prod)
    for j in range(J_b.shape[1]):
        _apply_inverse(Qg, eg, 0.0, J_b[:, j], P[:, j])
    for i in range(J_b.shape[1]):
        vi0, vi1, vi2 = J_b[0, i], J_b[1, i], J_b[2, i]
        wi0, wi1, wi2 = J_b[3, i], J_b[4, i], J_b[5, i]
        acc = 0.0
        for j in range(i):  # ad_{J_j} J_i = [w_j x v_i + v_j x w_i; w_j x w_i]
            vj0, vj1, vj2 = J_b[0, j], J_b[1, j], J_b[2, j]
            wj0, wj1, wj2 = J_b[3, j], J_b[4, j], J_b[5, j]
            acc += P[0, j] * (wj1 * vi2 - wj2 * vi1 + vj1 * wi2 - vj2 * wi1)
            acc += P[1, j] * (wj2 * vi0 - wj0 * vi2 + vj2 * wi0 - vj0 * wi2)
            acc += P[2, j] * (wj0 * vi1 - wj1 * vi0 + vj0 * wi1 - vj1 * wi0)
            acc += P[3, j] * (wj1 * wi2 - wj2 * wi1)
            acc += P[4, j] * (wj2 * wi0 - wj0 * wi2)
            acc += P[5, j] * (wj0 * wi1 - wj1 * wi0)
        out[i] = w_a * acc


@_jit
def posture_kernel(q, q_c, dq, k_c, d_c, q_error, z):  # pragma: no cover - compiled
    """Write ``q - q_c`` and ``z_c = -k_c (q - q_c) - d_c dq`` (eq. R1) into ``q_error``, ``z``."""
    for i in range(q.shape[0]):
        e = q[i] - q_c[i]
        q_error[i] = e
        z[i] = -k_c * e - d_c * dq[i]


@_jit
def _task_acceleration(g_out, V_out, g_ref, V_ref, dV_ref, F_i, kp, kd, ki, kp_inv, literal,
                       guards, m6, v6):  # pragma: no cover - compiled
    """
    Write ``grad psi`` (clamped), ``V_e`` and ``U`` into ``v6[1], v6[4], v6[5]``.

    Eqs. (97)–(99) pose error, (103) psi, (107) gradient with the error clamp (S1), (104)
    velocity error, (111) V_L, (105)–(110) PID with the feedforward.

    :returns: ``(psi, V_L, |p_e|^2, trace R_e, clamped)``.
    """
    Re, Rt = m6[0], m6[3]
    pe, grad, W, Acc, Ve, U = v6[0], v6[1], v6[2], v6[3], v6[4], v6[5]
    q, s_, tmp = v6[9], v6[10], v6[11]
    for i in range(3):  # eqs. (98)-(99): R_e = Rr^T R, p_e = Rr^T (p - pr)
        for j in range(3):
            Re[i, j] = (g_ref[0, i] * g_out[0, j] + g_ref[1, i] * g_out[1, j]
                        + g_ref[2, i] * g_out[2, j])
        pe[i] = (g_ref[0, i] * (g_out[0, 3] - g_ref[0, 3])
                 + g_ref[1, i] * (g_out[1, 3] - g_ref[1, 3])
                 + g_ref[2, i] * (g_out[2, 3] - g_ref[2, 3]))
    tr = Re[0, 0] + Re[1, 1] + Re[2, 2]
    pp = pe[0] * pe[0] + pe[1] * pe[1] + pe[2] * pe[2]
    psi = 0.5 * (3.0 - tr) + 0.5 * pp  # eq. (103)
    for i in range(3):  # eq. (107): [R_e^T p_e (exact) or p_e (printed); skew(R_e)^v]
        grad[i] = pe[i] if literal else Re[0, i] * pe[0] + Re[1, i] * pe[1] + Re[2, i] * pe[2]
    grad[3] = 0.5 * (Re[2, 1] - Re[1, 2])
    grad[4] = 0.5 * (Re[0, 2] - Re[2, 0])
    grad[5] = 0.5 * (Re[1, 0] - Re[0, 1])
    n_p = np.sqrt(grad[0] ** 2 + grad[1] ** 2 + grad[2] ** 2)
    n_r = np.sqrt(grad[3] ** 2 + grad[4] ** 2 + grad[5] ** 2)
    c_p = min(1.0, guards[3] / n_p) if n_p > 0.0 else 1.0
    c_r = min(1.0, guards[4] / n_r) if n_r > 0.0 else 1.0
    c_u = min(c_p, c_r)  # eq. (S1)
    clamped = 1.0 if c_u < 1.0 else 0.0
    if c_u < 1.0:
        for i in range(6):
            grad[i] *= c_u
    for i in range(3):
        for j in range(3):
            Rt[i, j] = Re[j, i]
    for i in range(3):
        q[i] = -(Rt[i, 0] * pe[0] + Rt[i, 1] * pe[1] + Rt[i, 2] * pe[2])
    _transport(Rt, q, V_ref, W)
    _transport(Rt, q, dV_ref, Acc)
    for i in range(6):  # eq. (104)
        Ve[i] = V_out[i] - W[i]
        s_[i] = F_i[i] + Ve[i]
    VL = psi  # eq. (111)
    for i in range(6):
        for j in range(6):
            VL += 0.5 * kp_inv[i, j] * (Ve[i] * Ve[j] + s_[i] * s_[j])
    v, w = V_out[:3], V_out[3:]
    sign = 1.0 if literal else -1.0
    tmp[0] = w[1] * W[2] - w[2] * W[1] + v[1] * W[5] - v[2] * W[4]  # ad_V W
    tmp[1] = w[2] * W[0] - w[0] * W[2] + v[2] * W[3] - v[0] * W[5]
    tmp[2] = w[0] * W[1] - w[1] * W[0] + v[0] * W[4] - v[1] * W[3]
    tmp[3] = w[1] * W[5] - w[2] * W[4]
    tmp[4] = w[2] * W[3] - w[0] * W[5]
    tmp[5] = w[0] * W[4] - w[1] * W[3]
    for i in range(6):  # eqs. (105)-(110)
        acc = sign * tmp[i] + Acc[i]
        for j in range(6):
            acc -= kp[i, j] * grad[j] + ki[i, j] * F_i[j] + kd[i, j] * Ve[j]
        U[i] = acc
    return psi, VL, pp, tr, clamped


@_jit
def _damped_inverse(Q, e, lam, J, s, weighted, x, y, out):  # pragma: no cover - compiled
    """
    ``out = J^T (J J^T + lam 1)^-1 x`` from ``J J^T = Q diag(e) Q^T`` (eq. 126; ``y`` scratch).

    With ``weighted``, ``J`` is ``J* S`` and ``out`` is scaled by ``s``: eq. (R3).
    """
    _apply_inverse(Q, e, lam, x, y)
    _mat_vec(J.T, y, out)
    if weighted:
        for i in range(out.shape[0]):
            out[i] *= s[i]


@_jit
def _weighted_gram(J_star, M, p, A, Qw, ew, s, Js):  # pragma: no cover - compiled
    """Decompose ``(J* S)(J* S)^T = Qw diag(ew) Qw^T``, ``S = diag(s)`` of eq. (R3)."""
    _allocation_scales(M, p, s)
    for i in range(6):
        for j in range(J_star.shape[1]):
            Js[i, j] = J_star[i, j] * s[j]
    _gram(Js, A)
    _jacobi_eig(A, Qw, ew)


@_jit
def _joint_acceleration(J_star, M, out_bias, dq, J_arm, z_posture, w_t, lambda0, guards, m6,
                        v6, vn, m6n):  # pragma: no cover - compiled
    """
    Write the joint acceleration into ``vn[0]`` from ``U`` (``v6[5]``).

    Eqs. (127) manipulability, (128) damping, (126) the damped inverse, and the joint damping,
    manipulability ascent (S3–S4) and posture acceleration (R1) through the damped null-space
    projector; with ``guards[5] = p > 0`` the inverse and projector weighted by the joints'
    inertias (R3). ``J* J*^T = Q diag(e) Q^T`` is left in ``m6[2]``, ``v6[8]`` for the caller.

    :returns: ``(w, lambda, k_q, e_min, e_max)``.
    """
    n = J_star.shape[1]
    A, Qa, G, Qg = m6[1], m6[2], m6[4], m6[5]
    U, x, y, e, eg = v6[5], v6[6], v6[7], v6[8], v6[12]
    ddq, z, gw, tn, s = vn[0], vn[1], vn[2], vn[3], vn[4]
    _gram(J_star, A)
    _jacobi_eig(A, Qa, e)
    prod = 1.0
    e_min, e_max = e[0], e[0]
    for i in range(6):
        prod *= e[i]
        e_min, e_max = min(e_min, e[i]), max(e_max, e[i])
    wm = np.sqrt(prod) if prod > 0.0 else 0.0  # eq. (127)
    lam = lambda0 * (1.0 - wm / w_t) ** 2 if wm < w_t else 0.0  # eq. (128)
    ramp = lam / lambda0 if lambda0 > 0.0 else 0.0
    k_q = guards[0] + (guards[1] - guards[0]) * ramp
    weighted = guards[5] > 0.0
    Qi, ei, Ji = Qa, e, J_star  # the inverse's decomposition: J* J*^T, or (J* S)(J* S)^T
    if weighted:
        Qi, ei, Ji = m6[6], v6[13], m6n[1]
        _weighted_gram(J_star, M, guards[5], A, Qi, ei, s, Ji)
    for i in range(6):
        x[i] = U[i] - out_bias[i]
    _damped_inverse(Qi, ei, lam, Ji, s, weighted, x, y, ddq)  # eq. (126) / (R3)
    if not (lam == 0.0 and n == 6):  # eqs. (S3)-(S4); square and undamped: projector 0
        for i in range(n):
            z[i] = -k_q * dq[i] + z_posture[i]
        if guards[2] > 0.0 and ramp > 0.0:  # (S4) acts only while damped
            _manipulability_gradient(J_arm, G, Qg, eg, m6n[0], gw)
            for i in range(n):
                z[i] += guards[2] * ramp * gw[i]
        _mat_vec(J_star, z, x)
        _damped_inverse(Qi, ei, lam, Ji, s, weighted, x, y, tn)
        for i in range(n):
            ddq[i] += z[i] - tn[i]
    return wm, lam, k_q, e_min, e_max


@_jit
def safe_law_kernel(g_out, V_out, J_star, M, h, out_bias, dq, J_arm, z_posture, g_ref, V_ref,
                    dV_ref, F_i, kp, kd, ki, kp_inv, w_t, lambda0, literal, guards, m6, v6, vn,
                    m6n, out):  # pragma: no cover - compiled
    """
    Fill ``out`` (layout of :mod:`~spacemanip_ros.core.control_layout`) with the safe law.

    ``guards = [k_q0, k_q1, k_w, e_p, e_r, p]``; ``z_posture`` (n,): the posture task's
    acceleration (eq. R1; zeros: none), added to the null-space term; ``J_arm``: the arm's
    output body Jacobian, read only while the damping is on (S4); ``m6, v6, vn, m6n``: a
    :class:`Scratch`.
    """
    n = J_star.shape[1]
    psi, VL, pp, tr, clamped = _task_acceleration(g_out, V_out, g_ref, V_ref, dV_ref, F_i, kp,
                                                  kd, ki, kp_inv, literal, guards, m6, v6)
    wm, lam, k_q, e_min, e_max = _joint_acceleration(J_star, M, out_bias, dq, J_arm, z_posture,
                                                     w_t, lambda0, guards, m6, v6, vn, m6n)
    Qa, x, e, ddq = m6[2], v6[6], v6[8], vn[0]
    _mat_vec(J_star, dq, x)  # self-motion speed: |dq|^2 - (J dq)^T (J J^T)^+ (J dq)
    row = 0.0
    for k in range(6):
        if e[k] > 1e-12 * max(e_max, 1e-300):
            c = 0.0
            for i in range(6):
                c += Qa[i, k] * x[i]
            row += c * c / e[k]
    dqq = 0.0
    for i in range(n):
        dqq += dq[i] * dq[i]
    for i in range(n):  # eq. (95)
        acc = h[i]
        for k in range(n):
            acc += M[i, k] * ddq[k]
        out[L.TAU + i] = acc
    c = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
    out[L.PSI], out[L.LYAPUNOV], out[L.MANIPULABILITY], out[L.DAMPING] = psi, VL, wm, lam
    out[L.POSITION_ERROR], out[L.ROTATION_ERROR] = np.sqrt(pp), np.arccos(c)
    out[L.SIGMA_MIN] = np.sqrt(max(e_min, 0.0))
    out[L.SELF_MOTION_SPEED] = np.sqrt(max(dqq - row, 0.0))
    out[L.ERROR_CLAMPED], out[L.JOINT_DAMPING] = clamped, k_q
    for i in range(6):
        out[L.V_E + i], out[L.U + i], out[L.GRAD + i] = v6[4][i], v6[5][i], v6[1][i]
