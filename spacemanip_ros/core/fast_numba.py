"""
Compiled (numba) kernels of the fast path, one kernel call per public term.

The algorithms of :mod:`~spacemanip_ros.core.fast` written as scalar loops.

Same mathematics as the numpy backend (:class:`~spacemanip_ros.core.fast.NumpyData`): world-frame
CRBA for ``bar M`` (Featherstone 2008, §6.2), RNEA with zero acceleration for ``bar C dphi``
(§5.3), ``sum_i F_i dphi_i`` for the momentum (eq. 65) and the level-set reduction of eqs.
(68), (83)–(91). The numpy backend spends most of its time in numpy's per-call overhead (a few
microseconds for each of ~60 small batched operations); here the recursions are plain loops
and the whole control step is one call. Twists ``[v; w]``, wrenches ``[f; n]``.

Importing this module needs numba; :class:`~spacemanip_ros.core.fast.FastModel` falls back to
the numpy backend without it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numba
import numpy as np

from . import lapack_numba as lapack
from .integrator import (
    STEP_BAD_TORQUE,
    STEP_NOT_FINITE,
    STEP_OK,
    STEP_SINGULAR_BASE,
    make_rk4_step,
)
from .robot import RobotModel

_jit = numba.njit(cache=True, fastmath=False, nogil=True)


@_jit
def _cross(a, b, out):  # pragma: no cover - compiled
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@_jit
def _kinematics(phi, xi, P, J):  # pragma: no cover - compiled
    """Prefix products ``P[i] = E_1 ... E_i`` (eqs. 5, 14) and spatial Jacobian rows (20)."""
    n = phi.shape[0]
    P[0] = 0.0
    for a in range(4):
        P[0, a, a] = 1.0
    E = np.zeros((4, 4))
    E[3, 3] = 1.0
    u = np.empty(3)
    for i in range(n):
        v, w = xi[i, :3], xi[i, 3:]
        R, p = P[i, :3, :3], P[i, :3, 3]
        for a in range(3):  # J_i = Ad_{P_i} xi_i = [R v + p x R w; R w]
            J[i, 3 + a] = R[a, 0] * w[0] + R[a, 1] * w[1] + R[a, 2] * w[2]
        _cross(p, J[i, 3:], u)
        for a in range(3):
            J[i, a] = R[a, 0] * v[0] + R[a, 1] * v[1] + R[a, 2] * v[2] + u[a]
        t = phi[i]
        s, c1 = np.sin(t), 1.0 - np.cos(t)
        ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
        wv = w[0] * v[0] + w[1] * v[1] + w[2] * v[2]
        _cross(w, v, u)  # K v; K^2 = w w^T - |w|^2 I
        for a in range(3):
            for b in range(3):
                E[a, b] = c1 * w[a] * w[b]
            E[a, a] += 1.0 - c1 * ww
            E[a, 3] = t * v[a] + c1 * u[a] + (t - s) * (w[a] * wv - ww * v[a])
        E[0, 1] -= s * w[2]
        E[0, 2] += s * w[1]
        E[1, 0] += s * w[2]
        E[1, 2] -= s * w[0]
        E[2, 0] -= s * w[1]
        E[2, 1] += s * w[0]
        for a in range(3):
            for b in range(4):
                P[i + 1, a, b] = (P[i, a, 0] * E[0, b] + P[i, a, 1] * E[1, b]
                                  + P[i, a, 2] * E[2, b])
            P[i + 1, a, 3] += P[i, a, 3]
        P[i + 1, 3] = P[i, 3]


@_jit
def _crba(phi, xi, body_l, c0, mass, I_com, first_body, P, J, I_body, I_comp,
          F):  # pragma: no cover - compiled
    """Kinematics, world inertias, composite inertias and ``F_i = I^c_i J_i`` (CRBA)."""
    _kinematics(phi, xi, P, J)
    nb = body_l.shape[0]
    c = np.empty(3)
    RI = np.empty((3, 3))
    for k in range(nb):
        g = P[body_l[k]]
        for a in range(3):
            c[a] = g[a, 0] * c0[k, 0] + g[a, 1] * c0[k, 1] + g[a, 2] * c0[k, 2] + g[a, 3]
        for a in range(3):
            for b in range(3):
                RI[a, b] = g[a, 0] * I_com[k, 0, b] + g[a, 1] * I_com[k, 1, b] \
                    + g[a, 2] * I_com[k, 2, b]
        m = mass[k]
        Ik = I_body[k]
        Ik[:] = 0.0
        for a in range(3):
            Ik[a, a] = m
            for b in range(3):  # R I R^T - m c~ c~ = R I R^T + m (|c|^2 1 - c c^T)
                Ik[3 + a, 3 + b] = (RI[a, 0] * g[b, 0] + RI[a, 1] * g[b, 1]
                                    + RI[a, 2] * g[b, 2] - m * c[a] * c[b])
            Ik[3 + a, 3 + a] += m * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
        for a, b, e in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):  # m c~: (a, b) = -m c_e
            Ik[3 + a, b] = -m * c[e]
            Ik[3 + b, a] = m * c[e]
            Ik[a, 3 + b] = m * c[e]
            Ik[b, 3 + a] = -m * c[e]
    I_comp[nb] = 0.0
    for k in range(nb - 1, -1, -1):  # suffix sums, element by element (no temporaries)
        for a in range(6):
            for b in range(6):
                I_comp[k, a, b] = I_comp[k + 1, a, b] + I_body[k, a, b]
    n = phi.shape[0]
    for i in range(n):
        Ic = I_comp[first_body[i]]
        for a in range(6):
            acc = 0.0
            for b in range(6):
                acc += Ic[a, b] * J[i, b]
            F[i, a] = acc


@_jit
def _rnea(J, dphi, body_l, first_body, I_body, VA, f_comp, out):  # pragma: no cover
    """``out = bar C dphi`` by RNEA with zero acceleration (eq. 48); fills ``VA``, ``f_comp``."""
    n = J.shape[0]
    V = np.zeros(6)
    A = np.zeros(6)
    u = np.empty(3)
    u2 = np.empty(3)
    for i in range(n):
        VA[i, :, 0] = V
        VA[i, :, 1] = A
        Ji = J[i]
        d = dphi[i]
        _cross(V[3:], Ji[:3], u)  # ad_V J = [w x v_J + v x w_J; w x w_J]
        _cross(V[:3], Ji[3:], u2)
        for a in range(3):
            A[a] += (u[a] + u2[a]) * d
        _cross(V[3:], Ji[3:], u)
        for a in range(3):
            A[3 + a] += u[a] * d
        for a in range(6):
            V[a] += Ji[a] * d
    VA[n, :, 0] = V
    VA[n, :, 1] = A
    nb = body_l.shape[0]
    h = np.empty(6)
    f = np.empty(6)
    f_comp[nb] = 0.0
    for k in range(nb - 1, -1, -1):
        Ik = I_body[k]
        Vk, Ak = VA[body_l[k], :, 0], VA[body_l[k], :, 1]
        for a in range(6):
            acc_h = 0.0
            acc_f = 0.0
            for b in range(6):
                acc_h += Ik[a, b] * Vk[b]
                acc_f += Ik[a, b] * Ak[b]
            h[a] = acc_h
            f[a] = acc_f
        _cross(Vk[3:], h[:3], u)  # -ad_V^T h = [w x h_f; w x h_n + v x h_f]
        for a in range(3):
            f[a] += u[a]
        _cross(Vk[3:], h[3:], u)
        _cross(Vk[:3], h[:3], u2)
        for a in range(3):
            f[3 + a] += u[a] + u2[a]
        for a in range(6):
            f_comp[k, a] = f_comp[k + 1, a] + f[a]
    for i in range(n):
        fc = f_comp[first_body[i]]
        acc = 0.0
        for a in range(6):
            acc += J[i, a] * fc[a]
        out[i] = acc


@_jit
def _mass(J, F, armature, lo, out):  # pragma: no cover - compiled
    """
    ``out = [J_i^T I^c_max(i,j) J_j] + diag(armature)`` for coordinates ``lo..n-1`` (CRBA).

    ``armature`` (n,) is zero on the base coordinates (``NumbaData.armature``); adding its
    exact zeros leaves a robot without armature bit for bit as before.
    """
    n = J.shape[0]
    for i in range(lo, n):
        for j in range(i, n):
            acc = 0.0
            for a in range(6):
                acc += J[i, a] * F[j, a]
            out[i - lo, j - lo] = acc
            out[j - lo, i - lo] = acc
        out[i - lo, i - lo] += armature[i]


@_jit
def _output_into(P, out_l, out_g0, g, A, u):  # pragma: no cover - compiled
    """Write ``g_out = P[l_N] g_N(0)`` (eq. 14) and ``Ad_{g_out^-1}`` into ``g``, ``A``."""
    np.dot(P[out_l], out_g0, g)
    A[:] = 0.0
    for a in range(3):
        for b in range(3):
            A[a, b] = g[b, a]
            A[3 + a, 3 + b] = g[b, a]
        _cross(g[:3, 3], g[:3, a], u)  # row a of -R^T p~ is (p x R e_a)^T
        A[a, 3:] = u


@_jit
def _output(P, out_l, out_g0):  # pragma: no cover - compiled
    """``g_out = P[l_N] g_N(0)`` (eq. 14) and ``Ad_{g_out^-1} = [[R^T, -R^T p~], [0, R^T]]``."""
    g, A = np.empty((4, 4)), np.empty((6, 6))
    _output_into(P, out_l, out_g0, g, A, np.empty(3))
    return g, A


class ControlWork:
    """
    Caller-owned arrays of :func:`_control_into` for an ``n``-coordinate robot.

    ``terms``: its outputs ``(M, h, J_star, out_bias, V_out, g_out, dphi, mu)``; ``work``: its
    intermediates, with two 6 x 6 LAPACK workspaces (``I^c_0``'s inverse, the base rows' solve).
    """

    def __init__(self, n: int) -> None:
        na = n - 6
        self.terms = (np.empty((na, na)), np.empty(na), np.empty((6, na)), np.empty(6),
                      np.empty(6), np.empty((4, 4)), np.empty(n), np.empty(6))
        inverse, solve = lapack.Workspace(6), lapack.Workspace(6)
        self.work = (np.empty((6, na)), np.empty((6, na)), np.empty((6, n)), np.empty(n),
                     np.empty(6), np.empty((na, na)), np.empty(na), np.empty((6, na + 2)),
                     np.empty((6, na + 2)), np.empty((6, 6)), np.empty(3), np.empty(6),
                     np.empty(6), np.empty((6, 6)), inverse.a, inverse.f, inverse.i, solve.a,
                     solve.f, solve.i)

    def fresh_terms(self) -> tuple:
        """Return new arrays shaped as :attr:`terms` (results that alias nothing)."""
        return tuple(np.empty_like(t) for t in self.terms)


@_jit
def _control_into(phi, v, mu, measured, out_l, out_g0, xi, body_l, c0, mass, I_com,
                  first_body, P, J, I_body, I_comp, F, VA, f_comp, armature, la, lf, li, terms,
                  work):  # pragma: no cover - compiled
    """
    Compute the level-set reduction, eqs. (68), (83)–(91): see ``FastModel.control_terms``.

    ``v`` is ``dq`` with ``mu`` given, or (``measured``) the measured ``dphi``, whose momentum
    ``sum F_i dphi_i`` (eq. 65) is then ``mu`` and which is on that level set by construction.
    Writes ``(M, h, J_star, out_bias, V_out, g_out, dphi, mu)`` into ``terms`` and allocates
    nothing (:class:`ControlWork`): every product is ``np.dot`` into a work array on the
    operands ``@`` had, the inverse and the solve are ``lapack_numba``'s, so the bits are those
    of ``@`` and ``np.linalg`` (tests).
    """
    n = phi.shape[0]
    na = n - 6
    M, h, J_star, out_bias, V_out, g, dphi, mu_out = terms
    FmT, Y, FT, b, y0, FmY, Fmy0, X, AX, A, u, t6, s6, J0T, wa, wf, wi, sa, sf, si = work
    _crba(phi, xi, body_l, c0, mass, I_com, first_body, P, J, I_body, I_comp, F)
    lapack.inv(I_comp[0], wa, wf, wi)  # I0_inv, Fortran-ordered (as np.linalg.inv's)
    for a in range(6):
        for j in range(na):
            FmT[a, j] = F[6 + j, a]
    np.dot(wa, FmT, Y)  # J_0 S
    if measured:
        dphi[:] = v
        for a in range(6):
            for j in range(n):
                FT[a, j] = F[j, a]
        np.dot(FT, v, mu_out)
    else:
        dphi[6:] = v
        mu_out[:] = mu
        np.dot(wa, mu, t6)
        np.dot(Y, v, s6)
        for a in range(6):
            t6[a] -= s6[a]
            for c in range(6):
                J0T[a, c] = J[c, a]
        lapack.solve(J0T, t6, sa, sf, si)
        dphi[:6] = sf[:6]
    _rnea(J, dphi, body_l, first_body, I_body, VA, f_comp, b)
    np.dot(wa, f_comp[0], y0)  # -J_0 ddtheta at ddq = 0
    _mass(J, F, armature, 6, M)
    np.dot(F[6:], Y, FmY)
    M -= FmY
    np.dot(F[6:], y0, Fmy0)
    for j in range(na):
        h[j] = b[6 + j] - Fmy0[j]
    _output_into(P, out_l, out_g0, g, A, u)
    for a in range(6):
        for j in range(na):
            X[a, j] = -Y[a, j] + (J[6 + j, a] if 6 + j < out_l else 0.0)
        X[a, na] = VA[out_l, a, 0]
        X[a, na + 1] = VA[out_l, a, 1] - y0[a]
    np.dot(A, X, AX)
    J_star[:] = AX[:, :na]
    out_bias[:] = AX[:, na + 1]
    V_out[:] = AX[:, na]


@_jit
def _forward(phi, dphi, tau_arm, xi, body_l, c0, mass, I_com, first_body, P, J, I_body,
             I_comp, F, VA, f_comp, armature, la, lf, li):  # pragma: no cover - compiled
    """
    ``ddphi = bar M^-1 ([0; tau_m] - bar C dphi)``, eq. (51): CRBA + RNEA + one solve.

    The solve is LAPACK's ``dgesv`` into the workspace ``la, lf, li``
    (:mod:`~spacemanip_ros.core.lapack_numba`: ``np.linalg.solve``'s bits, nothing allocated
    but the result).
    """
    n = phi.shape[0]
    _crba(phi, xi, body_l, c0, mass, I_com, first_body, P, J, I_body, I_comp, F)
    rhs = np.empty(n)
    _rnea(J, dphi, body_l, first_body, I_body, VA, f_comp, rhs)
    M = np.empty((n, n))
    _mass(J, F, armature, 0, M)
    rhs[:6] = -rhs[:6]
    rhs[6:] = tau_arm - rhs[6:]
    lapack.solve(M, rhs, la, lf, li)
    return lf[:n].copy()


@_jit
def _forward_dissipative(phi, dphi, tau_arm, damping, friction, v_friction, xi, body_l, c0,
                         mass, I_com, first_body, P, J, I_body, I_comp, F, VA, f_comp,
                         armature, la, lf, li):  # pragma: no cover - compiled
    """
    Return :func:`_forward` with the joint torque ``tau_arm`` minus the joint dissipation.

    The dissipation is ``Plant.dissipation``: viscous ``damping dq`` + Coulomb
    ``friction tanh(dq / v)``.
    """
    dq = dphi[6:]
    tau = tau_arm - damping * dq - friction * np.tanh(dq / v_friction)
    return _forward(phi, dphi, tau, xi, body_l, c0, mass, I_com, first_body, P, J, I_body,
                    I_comp, F, VA, f_comp, armature, la, lf, li)


#: The one RK4 step compiled around each forward dynamics (closures: compiled into the cached
#: :func:`_substeps`, not cached by themselves).
_rk4_forward = numba.njit(cache=False, fastmath=False, nogil=True)(make_rk4_step(_forward))
_rk4_dissipative = numba.njit(cache=False, fastmath=False, nogil=True)(
    make_rk4_step(_forward_dissipative))


@_jit
def _all_finite(x):  # pragma: no cover - compiled
    """Return whether every entry of the vector ``x`` is finite."""
    for v in x:  # noqa: SIM110 - a loop: numba compiles it without a temporary array
        if not np.isfinite(v):
            return False
    return True


@_jit
def _project(phi, dphi, mu, xi, body_l, c0, mass, I_com, first_body, P, J, I_body, I_comp,
             F):  # pragma: no cover - compiled
    """
    Set ``dphi``'s base part on the level set of ``mu``: eq. (68), ``dtheta = B - S dq``.

    As ``FastModel.momentum_map``: ``dtheta = (I^c_0 J_0^T)^-1 (mu - F_m^T dq)``.
    """
    n = phi.shape[0]
    _crba(phi, xi, body_l, c0, mass, I_com, first_body, P, J, I_body, I_comp, F)
    rhs = mu - np.ascontiguousarray(F[6:n].T) @ dphi[6:]
    dphi[:6] = np.linalg.solve(I_comp[0] @ np.ascontiguousarray(J[:6].T), rhs)


@_jit
def _substeps(xi, body_l, c0, mass, I_com, first_body, P, J, I_body, I_comp, F, VA, f_comp,
              armature, la, lf, li, rot, cos_min, dissipative, damping, friction, v_friction,
              state, phi, dphi, tau_arm, h, n_sub, mu, project):  # pragma: no cover - compiled
    """
    Take ``n_sub`` RK4 steps of eq. (51), write ``[phi; dphi]`` to ``state`` and return a code.

    The RK4 step is :func:`~spacemanip_ros.core.integrator.make_rk4_step` around
    :func:`_forward_dissipative` (``dissipative``: ``damping dq + friction tanh(dq /
    v_friction)`` off the torque, ``Plant.dissipation``) or :func:`_forward`. Each step is
    followed (``project``) by :func:`_project` onto ``mu``, eq. (68). The code is one of
    :mod:`~spacemanip_ros.core.integrator`'s ``STEP_*``: ``STEP_SINGULAR_BASE`` where the
    base Euler angle ``phi[rot]`` has ``|cos| < cos_min`` (that state is written, unprojected).
    Robot arrays and work arrays come first so that ``functools.partial`` binds them
    (``NumbaData.substeps``). The armature enters ``bar M`` of eq. (51) only: the projection's
    base rows carry none (see ``_mass``).
    """
    if not _all_finite(tau_arm):
        return STEP_BAD_TORQUE
    a = (xi, body_l, c0, mass, I_com, first_body, P, J, I_body, I_comp, F, VA, f_comp, armature,
         la, lf, li)
    code = STEP_OK
    for _ in range(n_sub):
        if dissipative:
            phi, dphi = _rk4_dissipative(phi, dphi, tau_arm, h,
                                         (damping, friction, v_friction) + a)
        else:
            phi, dphi = _rk4_forward(phi, dphi, tau_arm, h, a)
        if project:
            if abs(np.cos(phi[rot])) < cos_min:
                code = STEP_SINGULAR_BASE
                break
            _project(phi, dphi, mu, *a[:11])
    state[0] = phi
    state[1] = dphi
    if code == STEP_OK and not (_all_finite(phi) and _all_finite(dphi)):
        code = STEP_NOT_FINITE
    return code


class NumbaData:
    """Work arrays of one :class:`RobotModel` and the compiled kernels (numba backend)."""

    def __init__(self, robot: RobotModel) -> None:
        n, nb = robot.n_dof, robot.n_bodies
        self.n, self.n_arm = n, robot.n_arm
        body_l = np.ascontiguousarray(robot.body_l, dtype=np.int64)
        self.out = (int(robot.out_l), np.ascontiguousarray(robot.out_g0, dtype=float))
        self.J = np.empty((n, 6))
        self.F = np.empty((n, 6))
        self.I_comp = np.empty((nb + 1, 6, 6))
        self.VA = np.empty((n + 1, 6, 2))
        self.f_comp = np.empty((nb + 1, 6))
        self.I_body = np.empty((nb, 6, 6))
        self.first_body = np.searchsorted(body_l, np.arange(n), side="right")
        self.P = np.empty((n + 1, 4, 4))
        self._zero6 = np.zeros(6)
        self._zero_arm = np.zeros(self.n_arm)
        self.args = (np.ascontiguousarray(robot.xi, dtype=float), body_l,
                     np.ascontiguousarray(robot.body_g0[:, :3, 3]),
                     np.ascontiguousarray(robot.body_D[:, 0, 0]),
                     np.ascontiguousarray(robot.body_D[:, 3:, 3:]), self.first_body, self.P,
                     self.J, self.I_body, self.I_comp, self.F)
        #: The armature on ``bar M``'s diagonal, zeros on the base coordinates (``_mass``).
        self.armature = np.concatenate([np.zeros(6), robot.joint_armature])
        #: The workspace of the forward dynamics' solve (``lapack_numba``, n x n).
        self.lapack = lapack.Workspace(n)
        self.dyn_args = self.args + (self.VA, self.f_comp, self.armature, self.lapack.a,
                                     self.lapack.f, self.lapack.i)
        self.rnea_args = (body_l, self.first_body, self.I_body, self.VA, self.f_comp)
        #: The control terms' caller-owned intermediates (:func:`_control_into`).
        self.control_work = ControlWork(n)
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile (or load from numba's cache) every kernel now, not in a control loop."""
        zeros = np.zeros(self.n)
        self.bias(zeros, zeros)
        self.mass(self.J, self.F)
        self.output_jacobian(zeros)
        self.forward_dynamics(zeros, zeros, zeros[6:])
        self.control_terms(zeros, zeros[6:], zeros[:6])
        self.control_terms(zeros, zeros, None)
        self.substeps(4, 1e-6, ())(np.empty((2, self.n)), zeros, zeros, zeros[6:], 1e-3, 1,
                                  zeros[:6], True)

    def crba(self, phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``J_s`` (n, 6), ``F`` (n, 6) and ``I^c_0`` (6, 6) (views of work arrays)."""
        _crba(phi, *self.args)
        return self.J, self.F, self.I_comp[0]

    def mass(self, J: np.ndarray, F: np.ndarray) -> np.ndarray:
        """Return ``bar M`` from :meth:`crba`'s ``J`` and ``F``, shape (n, n)."""
        M = np.empty((self.n, self.n))
        _mass(J, F, self.armature, 0, M)
        return M

    def bias(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Return ``bar C dphi`` (RNEA), shape (n,)."""
        _crba(phi, *self.args)
        b = np.empty(self.n)
        _rnea(self.J, dphi, *self.rnea_args, b)
        return b

    def output_jacobian(self, phi: np.ndarray) -> np.ndarray:
        """Return ``J_N^b`` (eq. 27), shape (6, n)."""
        _kinematics(phi, self.args[0], self.P, self.J)
        out = np.zeros((6, self.n))
        l = self.out[0]
        out[:, :l] = _output(self.P, *self.out)[1] @ self.J[:l].T
        return out

    def forward_dynamics(self, phi: np.ndarray, dphi: np.ndarray,
                         tau_arm: np.ndarray) -> np.ndarray:
        """Return ``ddphi`` of eq. (51)."""
        return _forward(phi, dphi, tau_arm, *self.dyn_args)

    def control_terms(self, phi: np.ndarray, v: np.ndarray, mu: np.ndarray | None) -> tuple:
        """
        Return ``(M, h, J_star, out_bias, V_out, g_out, dphi, mu)`` of eqs. (68)–(91).

        ``v`` is ``dq`` with ``mu`` given, or the measured ``dphi`` with ``mu=None``.
        """
        measured = mu is None
        terms = self.control_work.fresh_terms()
        _control_into(phi, v, self._zero6 if measured else mu, measured, *self.out,
                      *self.dyn_args, terms, self.control_work.work)
        return terms

    def substeps(self, rot: int, cos_min: float, dissipation: tuple) -> Callable:
        """
        Return ``substeps(state, phi, dphi, tau_arm, h, n_sub, mu, project) -> code``.

        :func:`_substeps` bound to this robot's arrays, these work arrays and the plant's
        constants: the base Euler angle's index ``rot`` and singular bound ``cos_min``, and
        ``dissipation``, ``()`` or ``(damping, friction, v_friction)`` of the arm joints.
        """
        if dissipation:
            damping, friction, v_f = dissipation
            args = (np.ascontiguousarray(damping, dtype=float),
                    np.ascontiguousarray(friction, dtype=float), float(v_f))
        else:
            args = (self._zero_arm, self._zero_arm, 1.0)
        return functools.partial(_substeps, *self.dyn_args, int(rot), float(cos_min),
                                 bool(dissipation), *args)
