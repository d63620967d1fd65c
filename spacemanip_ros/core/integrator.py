"""
The one fixed-step integrator of the plant: a classical fourth-order Runge–Kutta step.

It integrates eq. (51) written as first-order ODE ``d/dt (phi, dphi) = (dphi, ddphi)``.

:func:`make_rk4_step` builds the step as plain Python that numba can also compile: the Python
plant loop builds it around a Python forward-dynamics function, the compiled plant loop
(:mod:`~spacemanip_ros.core.fast_numba`) compiles it around a compiled one, so both routes take
the same arithmetic (same operations in the same order) from one source.

A plant's sub-step loop reports how it ended with one of the ``STEP_*`` codes below (the
compiled loop cannot raise the plant's errors itself, so both loops return a code).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: The sub-steps ran and the state is finite.
STEP_OK = 0
#: A sub-step reached the base Euler singularity (the state is the one that reached it).
STEP_SINGULAR_BASE = 1
#: The state after the sub-steps is not finite.
STEP_NOT_FINITE = 2
#: The held torque is not finite (nothing was integrated).
STEP_BAD_TORQUE = 3


def make_rk4_step(fd: Callable) -> Callable:
    """
    Return ``rk4_step(phi, dphi, tau, h, args) -> (phi, dphi)``, one RK4 step of length ``h``.

    The step integrates ``ddphi = fd(phi, dphi, tau, *args)`` held at the zero-order-hold
    torque ``tau``.

    A closure over ``fd`` (not a function argument) so that numba compiles the call to a
    compiled ``fd`` directly and can cache the kernels that use the step.

    :param fd: Forward dynamics, eq. (51): ``fd(phi, dphi, tau, *args) -> ddphi``; ``args``
        are its extra arguments (work arrays of the compiled kernels, or ``()``).
    """

    def rk4_step(phi: np.ndarray, dphi: np.ndarray, tau: np.ndarray, h: float,
                 args: tuple) -> tuple[np.ndarray, np.ndarray]:
        a1 = fd(phi, dphi, tau, *args)
        v2 = dphi + 0.5 * h * a1
        a2 = fd(phi + 0.5 * h * dphi, v2, tau, *args)
        v3 = dphi + 0.5 * h * a2
        a3 = fd(phi + 0.5 * h * v2, v3, tau, *args)
        v4 = dphi + h * a3
        a4 = fd(phi + h * v3, v4, tau, *args)
        phi_new = phi + h / 6.0 * (dphi + 2.0 * v2 + 2.0 * v3 + v4)
        dphi_new = dphi + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return phi_new, dphi_new

    return rk4_step
