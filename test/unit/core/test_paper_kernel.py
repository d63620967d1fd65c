"""
The paper's law kernel (``safety="off"``): the earlier kernel's bits, no allocation of its own.

It fills the same bits as the kernel of the earlier releases (whose LAPACK calls went through
``np.linalg``) and allocates nothing.

The oracle is the kernel of commit 5a87907 verbatim (products with ``@`` into fresh arrays),
compiled here (numba's disk cache beside this file: 15 s the first time); both run on random
inputs (6- and 7-joint Jacobians, damped and undamped, exact and printed gradient) and must
fill the output vector with identical bits.
"""

import inspect
import os
import sys

import numpy as np
import pytest
import support_paths

import spacemanip_ros as sm
from spacemanip_ros.core import control_layout as L
from spacemanip_ros.core.lie import exp_se3_general

numba = pytest.importorskip("numba")
# The oracle is the earlier kernel as it was, with its products on non-contiguous slices.
pytestmark = pytest.mark.filterwarnings("ignore::numba.NumbaPerformanceWarning")

ROOT = support_paths.ROOT

@numba.njit(cache=True)
def _old_cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


@numba.njit(cache=True)
def _old_sr_apply(J, JJt_damped, x):
    """``J^T (J J^T + lambda 1)^-1 x`` with the damped Gram matrix given (eq. 126)."""
    return J.T @ np.linalg.solve(JJt_damped, x)


@numba.njit(cache=True)
def old_kernel(g_out, V_out, J_star, M, h, out_bias, dq, g_ref, V_ref, dV_ref, F_i, kp,
               kd, ki, kp_inv, w_t, lambda0, literal, out):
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
    W[:3] = Rt @ V_ref[:3] + _old_cross(q, W[3:])
    A = np.empty(6)
    A[3:] = Rt @ dV_ref[3:]
    A[:3] = Rt @ dV_ref[:3] + _old_cross(q, A[3:])
    Ve = V_out - W  # eq. (104)
    s = F_i + Ve
    VL = psi + 0.5 * (Ve @ (kp_inv @ Ve)) + 0.5 * (s @ (kp_inv @ s))  # eq. (111)
    v, w = V_out[:3], V_out[3:]
    adW = np.empty(6)  # ad_V W = [w x W_v + v x W_w; w x W_w]
    adW[:3] = _old_cross(w, W[:3]) + _old_cross(v, W[3:])
    adW[3:] = _old_cross(w, W[3:])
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
        ddq = _old_sr_apply(J_star, JJt, x)  # eq. (126), plus sign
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


def _inputs(rng, n):
    """Random kernel inputs for an ``n``-joint arm (the kernel needs no physics)."""
    g_out = exp_se3_general(rng.normal(0.0, 1.0, 6))
    J = rng.normal(0.0, 0.5, (6, n))
    B = rng.normal(size=(n, n))
    M = B @ B.T + n * np.eye(n)
    kp = np.diag(rng.uniform(30, 60, 6))
    return (g_out, rng.normal(size=6), J, M, rng.normal(size=n), rng.normal(size=6),
            rng.normal(size=n), g_out @ exp_se3_general(rng.normal(0.0, 0.3, 6)),
            rng.normal(size=6), rng.normal(size=6), rng.normal(size=6), kp,
            np.diag(rng.uniform(15, 20, 6)), np.diag(rng.uniform(1, 10, 6)), np.linalg.inv(kp))


@pytest.mark.parametrize("n", [6, 7])
@pytest.mark.parametrize("literal", [False, True])
def test_the_kernel_fills_the_same_bits_as_the_earlier_kernel(n, literal):
    from spacemanip_ros.core.control_numba import Scratch, control_law_kernel  # noqa: PLC0415

    rng = np.random.default_rng(n + 10 * literal)
    work = Scratch(n)
    damped = 0
    for _ in range(40):
        args = _inputs(rng, n)
        w = np.sqrt(np.linalg.det(args[2] @ args[2].T))
        for w_t, lambda0 in ((0.5 * w, 200.0), (2.0 * w, 200.0), (2.0 * w, 0.0)):
            want, got = np.empty(L.size(n)), np.full(L.size(n), np.nan)
            old_kernel(*args, w_t, lambda0, literal, want)
            control_law_kernel(*args, w_t, lambda0, literal, work.m3, work.v3, work.v6, work.m6,
                               work.vn, work.la, work.lf, work.li, got)
            assert np.array_equal(got, want)
            damped += want[L.DAMPING] > 0.0
    assert damped == 40  # one case of every three is damped


def test_the_kernel_allocates_nothing_of_its_own(monkeypatch):
    """
    One call allocates only its array arguments' wrappers (numba boxes each, no data copied).

    Its LAPACK calls (eigh, det, solve) write into the scratch (``lapack_numba``); through
    ``np.linalg`` they allocated 13 arrays per call. Counted in this process as test_safety.py
    counts the safe kernel's.
    """
    from numba.core.runtime import _nrt_python as nrt  # noqa: PLC0415 - numba optional

    from spacemanip_ros.core.control_numba import control_law_kernel  # noqa: PLC0415

    monkeypatch.setenv("NUMBA_NRT_STATS", "1")
    monkeypatch.setattr(sys, "path", [os.path.join(ROOT, "benchmarks"), *sys.path])
    from bench_controller import law_allocations  # noqa: PLC0415 - benchmarks/ is on sys.path

    was_on = nrt.memsys_stats_enabled()
    nrt.memsys_enable_stats()
    try:
        allocations, boxed = law_allocations(sm.load_robot(), "off")
    finally:
        if not was_on:
            nrt.memsys_disable_stats()
    n_args = len(inspect.signature(control_law_kernel.py_func).parameters)
    n_scalars = 3  # w_t, lambda0, literal
    assert boxed == n_args - n_scalars
    assert allocations == boxed
