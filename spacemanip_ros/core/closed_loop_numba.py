"""
The offline closed loop's steps as one compiled call (controller period + plant sub-steps).

:func:`run_steps` runs the steps ``k0 .. K-1`` of :func:`~.closed_loop.run_closed_loop` where
the controller's period and the plant's sub-steps are both compiled: each step records the
plant state, runs :func:`~.control_step_numba.controller_step` on it, writes the step's rows
and integrates the plant over ``dt`` with :func:`~.fast_numba._substeps` holding the torque.
The arithmetic is that of the Python loop (the same kernels in the same order), so its results
are the same bits. It stops at the first step that is not plain, with ``progress`` saying how
far that step got, and the Python loop takes that step over: a controller fault (its code, or
a LAPACK error raised inside), a plant that does not return ``STEP_OK`` (or raises), a joint
over its velocity limit. Stages of ``progress[1]``: :data:`BEFORE_CONTROL` (the step's
controller did not complete), :data:`CONTROLLED` (its rows are written, the plant step did not
complete), :data:`INTEGRATED` (the plant state is that after the step).
"""

from __future__ import annotations

import numba

from .control_layout import STEP_DONE
from .control_step_numba import controller_step
from .fast_numba import _substeps
from .integrator import STEP_OK

_jit = numba.njit(cache=True, nogil=True)

#: ``progress[1]``: how far the step ``progress[0]`` got.
BEFORE_CONTROL, CONTROLLED, INTEGRATED = 0, 1, 2


@_jit
def run_steps(k0, K, dt, h, n_sub, pose, twist, accel, ctrl, plant, tel_source, rows,
              progress):  # pragma: no cover - compiled
    """
    Run the steps ``k0 .. K-1``; return the number of steps completed plainly (from 0).

    :param pose, twist, accel: The references of every instant, (K, 4, 4), (K, 6), (K, 6).
    :param ctrl: ``(period, F_i, posture, flags, model, gains, config, observer, scratch, out,
        tau, tau_demand, g_out, V_out, mu, extras)``: the controller's
        :class:`~.control_compiled.CompiledStep` arguments after the state ones.
    :param plant: ``(substep_args, state, phi, dphi, mu, project, velocity_limits)``: the
        plant's bound :func:`~.fast_numba._substeps` arguments, its state buffer (2, n), its
        state, momentum and projection flag, and the arm's velocity limits.
    :param tel_source: For each telemetry column, the index into the law's vector ``out``
        (>= 0) or ``-1 - j`` for ``extras[j]``.
    :param rows: ``(phi, dphi, tau, tau_demand, ee_pose, ee_twist, mu_estimate, tel)`` of the
        run, written at row ``k``.
    """
    (period, F_i, posture, flags, model, gains, config, observer, scratch, out, tau, tau_demand,
     g_out, V_out, mu, extras) = ctrl
    substep_args, state, phi, dphi, mu_plant, project, limits = plant
    r_phi, r_dphi, r_tau, r_demand, r_pose, r_twist, r_mu, r_tel = rows
    n = phi.shape[0]
    for k in range(k0, K):
        progress[0], progress[1] = k, BEFORE_CONTROL
        r_phi[k], r_dphi[k] = phi, dphi
        code = controller_step(phi, dphi, dphi[6:], pose[k], twist[k], accel[k], period, F_i,
                               posture, flags, model, gains, config, observer, scratch, out,
                               tau, tau_demand, g_out, V_out, mu, extras)
        if code != STEP_DONE:
            return k
        r_tau[k], r_demand[k], r_pose[k], r_twist[k], r_mu[k] = tau, tau_demand, g_out, V_out, mu
        for j in range(tel_source.shape[0]):
            s = tel_source[j]
            r_tel[k, j] = out[s] if s >= 0 else extras[-1 - s]
        progress[1] = CONTROLLED
        if _substeps(*substep_args, state, phi, dphi, tau, h, n_sub, mu_plant,
                     project) != STEP_OK:
            return k
        phi[:], dphi[:] = state[0], state[1]
        progress[1] = INTEGRATED
        for i in range(n - 6):
            if abs(dphi[6 + i]) > limits[i]:
                return k
    progress[0], progress[1] = K, BEFORE_CONTROL
    return K
