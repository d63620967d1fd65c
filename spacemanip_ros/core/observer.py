"""
Joint torque-error observer of the robust law (eq. R2; not in the paper).

The controller's reduced arm dynamics (eqs. 83–84) are ``M(q) ddq + h = tau`` with
``h = C dq + E``. The plant differs from them by a generalized torque error ``d``: model error
(masses, inertias, the momentum they imply), actuator gain and offset:

    M ddq + h = tau_sent + d                                                   (R2a)

The observer is the first-order filter ``T_o dd/dt + d_hat = M ddq + h - tau_sent`` of that
residual, discretized over one control period ``dt`` with the torque sent in it (zero-order
hold) and the measured joint rates at its ends:

    r_k     = M_{k-1} (dq_k - dq_{k-1}) / dt + h_{k-1} - tau_{k-1}                  (R2b)
    d_hat_k = d_hat_{k-1} + alpha (r_k - d_hat_{k-1}),   alpha = dt / (T_o + dt)      (R2c)

and clipped to the effort limits, so that the compensation ``tau = tau_law - d_hat`` can never
ask more than a joint can give. It needs no acceleration sensor: ``r_k`` is the generalized-
momentum change ``M (dq_k - dq_{k-1})`` of the period, which is what De Luca's momentum residual
integrates too (the two agree to first order in ``dt``; this form needs no ``dM/dt``, which the
reduced dynamics with ``E`` do not give in closed form). ``T_o`` trades noise for bandwidth:
white joint-rate noise ``sigma`` enters ``d_hat`` with standard deviation ``alpha sqrt(2 / (2 -
alpha)) M sigma / dt`` (the residual differences the rates), and a measurement delay of ``m``
periods pairs ``r_k`` with a torque ``m`` periods too new, which the filter tolerates while
``T_o`` is longer than the delay (docs/robustness.md).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable

import numpy as np


def observer_step(estimate: np.ndarray, M: np.ndarray, h: np.ndarray, tau: np.ndarray,
                  dq_prev: np.ndarray, dq: np.ndarray, inv_dt: float, alpha: float,
                  limits: np.ndarray, sample: np.ndarray) -> None:
    """Advance ``estimate`` in place by eqs. (R2b)–(R2c), clipped to ``limits`` (numpy)."""
    np.subtract(dq, dq_prev, out=sample)
    sample *= inv_dt
    sample[:] = M @ sample
    sample += h
    sample -= tau
    sample -= estimate
    sample *= alpha
    estimate += sample
    np.clip(estimate, -limits, limits, out=estimate)


def _compiled_step() -> Callable | None:
    """Return the compiled :func:`observer_step` (one call, no temporaries), None without numba."""
    if importlib.util.find_spec("numba") is None:
        return None
    from .control_step_numba import observer_step as step

    return step


class TorqueObserver:
    """
    The observer of eqs. (R2b)–(R2c) for an ``n``-joint arm, one :meth:`update` per period.

    :param n: Number of arm joints.
    :param dt: Control period [s].
    :param time_constant: ``T_o`` [s] (> 0).
    :param compiled: Use the compiled step (numba) when it is installed; False: numpy. Both
        compute the same to rounding (``test_robust``).
    """

    _compiled: Callable | None = None

    def __init__(self, n: int, dt: float, time_constant: float, compiled: bool = True) -> None:
        if not time_constant > 0.0:
            raise ValueError(f"observer time constant must be > 0, got {time_constant}")
        self.time_constant = float(time_constant)
        self.alpha = dt / (time_constant + dt)
        self.dt = float(dt)
        self.estimate = np.zeros(n)
        self._M, self._h = np.zeros((n, n)), np.zeros(n)
        self._dq, self._tau = np.zeros(n), np.zeros(n)
        self._sample = np.zeros(n)
        #: Whether the previous period is remembered (an update pairs a sample with it).
        self.paired = False
        if compiled and TorqueObserver._compiled is None:
            TorqueObserver._compiled = _compiled_step() or observer_step
        self._step = TorqueObserver._compiled if compiled else observer_step

    def arrays(self) -> tuple:
        """Return ``(estimate, M, h, dq, tau, sample, T_o, alpha)`` for a compiled step to update.

        The arrays are this observer's own (the previous period's terms, rates and torque), so
        the compiled controller step (:mod:`~.control_step_numba`) advances this observer; it
        keeps :attr:`paired` in its flags, which the controller copies back.
        """
        return (self.estimate, self._M, self._h, self._dq, self._tau, self._sample,
                self.time_constant, self.alpha)

    def reset(self) -> None:
        """Forget the estimate and the previous period (a new run, or a controller reset)."""
        self.estimate[:] = 0.0
        self.paired = False

    def forget_previous(self) -> None:
        """Keep the estimate but pair no sample across a gap (a faulted or skipped step)."""
        self.paired = False

    def update(self, dq: np.ndarray, limits: np.ndarray, period: float | None = None
               ) -> np.ndarray:
        """
        Advance the estimate with the rates ``dq`` measured now (eqs. R2b–R2c) and return it.

        ``period`` is the time since the remembered rates [s] (None: ``dt``); ``alpha`` of
        (R2c) follows it, ``dt / (T_o + dt)`` with the period as ``dt``.

        The estimate is clipped to the effort ``limits`` (n,). Without a remembered previous
        period (the first step, after a reset or a gap) the
        estimate is kept as it is.
        """
        if self.paired:
            if period is None or period == self.dt:
                inv_dt, alpha = 1.0 / self.dt, self.alpha
            else:
                inv_dt, alpha = 1.0 / period, period / (self.time_constant + period)
            self._step(self.estimate, self._M, self._h, self._tau, self._dq, dq, inv_dt, alpha,
                       limits, self._sample)
        return self.estimate

    def remember(self, dq: np.ndarray, M: np.ndarray, h: np.ndarray, tau_sent: np.ndarray
                 ) -> None:
        """Keep this period's rates, model terms and the torque sent, for the next update."""
        self._dq[:], self._M[:], self._h[:], self._tau[:] = dq, M, h, tau_sent
        self.paired = True
