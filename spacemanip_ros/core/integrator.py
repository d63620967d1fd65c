"""
The one fixed-step integrator of the plant: a classical fourth-order Runge–Kutta step of
eq. (51) written as first-order ODE ``d/dt (phi, dphi) = (dphi, ddphi)``.

:func:`rk4_step` is plain Python that numba can also compile: the Python plant loop calls it
with a Python forward-dynamics function, the compiled plant loop
(:mod:`~spacemanip_ros.core.fast_numba`) compiles this very function with a compiled one, so
both routes take the same arithmetic (same operations in the same order) from one source.
"""

from __future__ import annotations

from typing import Callable

import numpy as np


def rk4_step(fd: Callable, phi: np.ndarray, dphi: np.ndarray, tau: np.ndarray, h: float,
             args: tuple) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(phi, dphi)`` after one RK4 step of length ``h`` with ``ddphi = fd(phi, dphi,
    tau, *args)`` held at the zero-order-hold torque ``tau``.

    :param fd: Forward dynamics, eq. (51): ``fd(phi, dphi, tau, *args) -> ddphi``.
    :param args: Extra arguments of ``fd`` (work arrays of the compiled kernels, or ``()``).
    """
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
