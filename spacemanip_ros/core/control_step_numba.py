"""
One period of the workspace controller as one compiled call (the numba route's step).

:meth:`WorkspaceController.step <spacemanip_ros.core.control.WorkspaceController.step>` on the
numba route calls :func:`controller_step`; on the numpy and paper routes it runs the same
sequence in Python, which is the reference the tests hold this kernel to. The sequence:
the input check, the control terms of the measured state (eqs. 65, 68, 83–91), the arm's
Jacobian for the manipulability ascent (S4) when the last step was damped, the posture task
(R1), the law (the paper's kernel of :mod:`~.control_numba`, or the safe kernel of
:mod:`~.control_safe_numba`, evaluated again with the Jacobian if the damping came on), the
observer (R2b–R2c) on the measured rates, the saturation at the effort limits, the integral
(109) with its freeze and leak (S2) and the telemetry that is not in the law's vector.

Nothing Python-level happens inside, so a closed loop can call it from compiled code (no boxing
of its arguments). State lives in caller-owned arrays that the kernel updates in place: ``F_i``,
the posture, the observer's arrays and ``flags`` (:data:`~.control_layout.FLAGS`: was the last
step damped, is the observer's previous period paired, is the posture set, the stage a LAPACK
error came from, was the period a gap, how often the arm's Jacobian was evaluated).
A step that returns a fault code has changed no state but the ``WAS_DAMPED`` flag (as the
Python step) and the posture (set from a state whose terms were computed).
"""

from __future__ import annotations

import numba
import numpy as np

from . import control_layout as L
from .control_layout import (
    FAULT_INPUT,
    FAULT_SINGULAR_BASE,
    FAULT_TORQUE,
    GAP,
    JACOBIANS,
    OBSERVER_PAIRED,
    POSTURE_SET,
    STAGE,
    STAGE_LAW,
    STAGE_MODEL,
    STEP_DONE,
    WAS_DAMPED,
)
from .control_numba import control_law_kernel
from .control_safe_numba import posture_kernel, safe_law_kernel
from .fast_numba import _control_into, _kinematics, _output_into

_jit = numba.njit(cache=True, nogil=True)

@_jit
def observer_step(estimate, M, h, tau, dq_prev, dq, inv_dt, alpha, limits,
                  sample):  # pragma: no cover - compiled
    """Advance ``estimate`` in place by eqs. (R2b)–(R2c), clipped to ``limits``."""
    n = estimate.shape[0]
    for i in range(n):
        sample[i] = (dq[i] - dq_prev[i]) * inv_dt
    for i in range(n):
        r = h[i] - tau[i]
        for j in range(n):
            r += M[i, j] * sample[j]
        e = estimate[i] + alpha * (r - estimate[i])
        estimate[i] = min(max(e, -limits[i]), limits[i])


@_jit
def _arm_jacobian(phi, out_l, out_g0, xi, P, J, work, J_arm):  # pragma: no cover - compiled
    """
    Write the arm's columns of ``J_N^b`` (eq. 27) into ``J_arm`` (6, n_arm).

    ``work``: ``(g (4, 4), Ad (6, 6), u (3), J^T (6, out_l), product (6, out_l))``; the product
    is ``np.dot`` on the operands of ``NumbaData.output_jacobian``'s ``@`` (the same bits).
    """
    g, A, u, JT, R = work
    _kinematics(phi, xi, P, J)
    _output_into(P, out_l, out_g0, g, A, u)
    for a in range(6):
        for j in range(out_l):
            JT[a, j] = J[j, a]
    np.dot(A, JT, R)
    for a in range(6):
        for j in range(J_arm.shape[1]):
            J_arm[a, j] = R[a, 6 + j] if 6 + j < out_l else 0.0


@_jit
def _law(safe, T, dq, J_arm, z_posture, g_ref, V_ref, dV_ref, F_i, gains, config, scratch,
         out):  # pragma: no cover - compiled
    """Fill ``out`` with the paper's law or (``safe``) the safe law at these terms."""
    M, h, J_star, out_bias, V_out, g_out = T
    kp, kd, ki, kp_inv, w_t, lambda0, _ = gains
    literal, guards = config[0], config[2]
    m6, v6, vn, m6n, m3, v3, pv6, pm6, pvn, la, lf, li = scratch[:12]
    if safe:
        safe_law_kernel(g_out, V_out, J_star, M, h, out_bias, dq, J_arm, z_posture, g_ref,
                        V_ref, dV_ref, F_i, kp, kd, ki, kp_inv, w_t, lambda0, literal, guards,
                        m6, v6, vn, m6n, out)
    else:
        control_law_kernel(g_out, V_out, J_star, M, h, out_bias, dq, g_ref, V_ref, dV_ref, F_i,
                           kp, kd, ki, kp_inv, w_t, lambda0, literal, m3, v3, pv6, pm6, pvn, la,
                           lf, li, out)


@_jit
def _sum(x):  # pragma: no cover - compiled
    """Return the sum of the entries of ``x`` (finite iff they are, barring overflow)."""
    s = 0.0
    for v in x.ravel():
        s += v
    return s


@_jit
def controller_step(phi, dphi, dq_measured, g_ref, V_ref, dV_ref, period, F_i, posture, flags,
                    model, gains, config, observer, scratch, out, tau, tau_demand, g_out_o,
                    V_out_o, mu_o, extras):  # pragma: no cover - compiled
    """
    Run one control period; return :data:`~.control_layout.STEP_DONE` or a fault code.

    :param phi, dphi: The state the law acts on (measured, or predicted by R4).
    :param dq_measured: The measured arm rates (the observer's, R2b).
    :param period: The period since the previous step [s] (the controller's ``dt`` if unknown).
    :param model: ``(rot, cos_min, out_l, out_g0) + NumbaData.dyn_args`` of the controller's
        robot (:meth:`~spacemanip_ros.core.fast.FastModel.step_arrays`).
    :param gains: ``(kp, kd, ki, kp_inv, w_t, lambda0, tau_max)``.
    :param config: ``(literal, safe, guards, integral_leak, integral_hold, posture_on, k_c,
        d_c, fixed_mu_on, fixed_mu, dt, max_periods, observer_on)``.
    :param observer: ``(estimate, M, h, dq, tau, sample, T_o, alpha)`` of R2 (the previous
        period's terms, rates and torque).
    :param scratch: The safe kernel's ``m6, v6, vn, m6n``, the paper's kernel's ``m3, v3, v6,
        m6, vn, la, lf, li``, then ``q_error, z_posture, zeros (n_arm), J_arm, no_jacobian
        (6, n_arm), zeros (6)``, the control terms' ``terms`` and ``work``
        (:class:`~.fast_numba.ControlWork`), :func:`_arm_jacobian`'s work, ``v_arm``
        (n_arm) and two 6-vectors: every array the period writes, so that it allocates nothing.
    :returns: The code; ``out`` holds the law's vector, ``tau`` the saturated torque,
        ``tau_demand`` the demand (observer's estimate off), ``g_out_o``, ``V_out_o``,
        ``mu_o`` the output pose, twist and momentum, ``extras`` the
        :data:`~.control_layout.EXTRAS`.
    """
    rot, cos_min, out_l, out_g0 = model[0], model[1], model[2], model[3]
    dyn = model[4:]
    kp, kd, _, _, _, lambda0, tau_max = gains
    (_, safe, guards, leak, hold, posture_on, k_c, d_c, fixed_mu_on, fixed_mu, dt, max_periods,
     observer_on) = config
    estimate, M_prev, h_prev, dq_prev, tau_prev, sample, T_o, alpha = observer
    (q_error, z_posture, zeros, J_arm, no_jacobian, zero6, terms, control_work, jacobian_work,
     v_arm, t6a, t6b) = scratch[12:]
    if not np.isfinite(_sum(phi) + _sum(dphi) + _sum(g_ref) + _sum(V_ref) + _sum(dV_ref)):
        return FAULT_INPUT
    if abs(np.cos(phi[rot])) < cos_min:
        return FAULT_SINGULAR_BASE
    flags[STAGE] = STAGE_MODEL
    n = dq_measured.shape[0]
    if fixed_mu_on:
        for i in range(n):
            v_arm[i] = dphi[6 + i]
        _control_into(phi, v_arm, fixed_mu, False, out_l, out_g0, *dyn, terms, control_work)
    else:
        _control_into(phi, dphi, zero6, True, out_l, out_g0, *dyn, terms, control_work)
    M, h, J_star, out_bias, V_out, g_out, _, mu = terms
    T = (M, h, J_star, out_bias, V_out, g_out)
    q, dq = phi[6:], dphi[6:]
    ascent = safe and guards[2] > 0.0 and lambda0 > 0.0
    jacobian = no_jacobian
    flags[JACOBIANS] = 0.0
    if ascent and flags[WAS_DAMPED] > 0.0:
        _arm_jacobian(phi, out_l, out_g0, dyn[0], dyn[6], dyn[7], jacobian_work, J_arm)
        jacobian = J_arm
        flags[JACOBIANS] = 1.0
    z, posture_error = zeros, 0.0
    if posture_on:
        if flags[POSTURE_SET] == 0.0:
            posture[:] = q
            flags[POSTURE_SET] = 1.0
        posture_kernel(q, posture, dq, k_c, d_c, q_error, z_posture)
        z, posture_error = z_posture, np.sqrt(np.dot(q_error, q_error))
    flags[STAGE] = STAGE_LAW
    _law(safe, T, dq, jacobian, z, g_ref, V_ref, dV_ref, F_i, gains, config, scratch, out)
    if ascent and flags[WAS_DAMPED] == 0.0 and out[L.DAMPING] > 0.0:  # the damping came on
        _arm_jacobian(phi, out_l, out_g0, dyn[0], dyn[6], dyn[7], jacobian_work, J_arm)
        flags[JACOBIANS] += 1.0
        _law(safe, T, dq, J_arm, z, g_ref, V_ref, dV_ref, F_i, gains, config, scratch, out)
    flags[STAGE] = 0.0
    damped, clamped = out[L.DAMPING] > 0.0, out[L.ERROR_CLAMPED] > 0.0
    flags[WAS_DAMPED] = 1.0 if damped else 0.0
    if not np.isfinite(_sum(out)):
        return FAULT_TORQUE
    for i in range(n):
        tau_demand[i] = out[L.TAU + i]
    step = period
    flags[GAP] = 0.0
    if step > max_periods * dt:  # a gap: nothing to integrate or pair across it
        step = dt
        flags[OBSERVER_PAIRED] = 0.0
        flags[GAP] = 1.0
    if observer_on:  # eq. (R2): tau = tau_law - d_hat, on the measured rates
        if flags[OBSERVER_PAIRED] > 0.0:
            if step == dt:
                inv_dt, a = 1.0 / dt, alpha
            else:
                inv_dt, a = 1.0 / step, step / (T_o + step)
            observer_step(estimate, M_prev, h_prev, tau_prev, dq_prev, dq_measured, inv_dt, a,
                          tau_max, sample)
        for i in range(n):
            tau_demand[i] -= estimate[i]
    over, demand_max, disturbance_max = 0, 0.0, 0.0
    for i in range(n):
        tau[i] = min(max(tau_demand[i], -tau_max[i]), tau_max[i])
        a_i = abs(tau_demand[i])
        demand_max = max(demand_max, a_i)
        over += a_i > tau_max[i]
        if observer_on:
            disturbance_max = max(disturbance_max, abs(estimate[i]))
    if observer_on:
        dq_prev[:], M_prev[:], h_prev[:], tau_prev[:] = dq_measured, M, h, tau
        flags[OBSERVER_PAIRED] = 1.0
    # eq. (S2): the safe law integrates only where the paper's law runs unmodified.
    frozen = (hold and damped) or (safe and (damped or clamped or over > 0))
    if not frozen:  # eq. (109), explicit Euler
        np.dot(kp, out[L.GRAD:L.GRAD + 6], t6a)
        np.dot(kd, out[L.V_E:L.V_E + 6], t6b)
        for i in range(6):
            F_i[i] += step * (t6a[i] + t6b[i])
    elif safe:  # eq. (S2): a frozen integral bleeds off
        F_i *= 1.0 - step * leak
    g_out_o[:], V_out_o[:], mu_o[:] = g_out, V_out, mu
    extras[0], extras[1], extras[2] = demand_max, float(over), 1.0 if frozen else 0.0
    extras[3], extras[4] = 1.0 if damped and clamped else 0.0, posture_error
    extras[5] = disturbance_max
    return STEP_DONE
