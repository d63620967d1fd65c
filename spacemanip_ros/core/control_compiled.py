"""
The arguments of the compiled controller period, owned by one controller (numba route).

:class:`CompiledStep` holds what :func:`~.control_step_numba.controller_step` reads and
writes besides the state of the call: the robot's arrays, the law's configuration (fixed at
construction: the law, the guards, the hold, the posture task, the momentum, the period), the
observer's arrays (those of the controller's own :class:`~.observer.TorqueObserver`), the
kernels' scratch and the output buffers. The gains are read from the controller at every call,
so :meth:`~.control.WorkspaceController.set_gains` needs no hook.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from . import control_defaults as D
from .control_layout import EXTRAS, FLAGS, OBSERVER_PAIRED, POSTURE_SET, WAS_DAMPED
from .control_numba import Scratch as PaperScratch
from .control_safe_numba import Scratch as SafeScratch
from .control_step_numba import controller_step
from .fast_numba import ControlWork

if TYPE_CHECKING:
    from .control import WorkspaceController


class CompiledStep:
    """The compiled period's arguments for ``ctrl`` (a numba-route controller)."""

    def __init__(self, ctrl: WorkspaceController) -> None:
        n = ctrl.robot.n_arm
        g, obs = ctrl.guards, ctrl.observer
        self.model = ctrl.model.step_arrays()
        guards = np.zeros(6) if g is None else np.array(g.kernel_vector())
        fixed = ctrl.fixed_mu is not None
        self.config = (ctrl.literal, g is not None, guards, 0.0 if g is None else g.integral_leak,
                       ctrl.integral_hold, ctrl.posture_on,
                       0.0 if g is None else g.posture_gain,
                       0.0 if g is None else g.posture_damping, fixed,
                       np.ascontiguousarray(ctrl.fixed_mu) if fixed else np.zeros(6), ctrl.dt,
                       D.MAX_STEP_PERIODS, obs is not None)
        self.observer = (obs.arrays() if obs is not None else
                         (np.zeros(n), np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(n),
                          np.zeros(n), 1.0, 1.0))
        safe, paper = SafeScratch(n), PaperScratch(n)
        terms = ControlWork(ctrl.robot.n_dof)
        out_l = int(ctrl.robot.out_l)
        jacobian = (np.zeros((4, 4)), np.zeros((6, 6)), np.zeros(3), np.zeros((6, out_l)),
                    np.zeros((6, out_l)))
        self.scratch = (safe.m6, safe.v6, safe.vn, safe.m6n, paper.m3, paper.v3, paper.v6,
                        paper.m6, paper.vn, paper.la, paper.lf, paper.li, np.zeros(n),
                        np.zeros(n), np.zeros(n), np.zeros((6, n)), np.zeros((6, n)),
                        np.zeros(6), terms.terms, terms.work, jacobian, np.zeros(n),
                        np.zeros(6), np.zeros(6))
        #: The kernel's flags (:data:`~.control_layout.FLAGS`) after the last call.
        self.flags = np.zeros(len(FLAGS))
        self._posture = np.zeros(n)  # the posture the first step sets, until it is kept
        #: Outputs of the last call: torque, demand, output pose, twist, momentum, extras.
        self.tau, self.tau_demand = np.zeros(n), np.zeros(n)
        self.g_out, self.V_out, self.mu = np.zeros((4, 4)), np.zeros(6), np.zeros(6)
        self.extras = np.zeros(len(EXTRAS))
        self._warm_up(ctrl)

    def _warm_up(self, ctrl: WorkspaceController) -> None:
        """
        Compile (or load from numba's cache) the kernel now, not in a control loop.

        One call at the zero state on copies of every array the kernel updates, so that
        ``ctrl``'s integral, posture, flags and observer are untouched.
        """
        n = ctrl.robot.n_dof
        zeros = np.zeros(n)
        observer = tuple(x.copy() if isinstance(x, np.ndarray) else x for x in self.observer)
        controller_step(zeros, zeros, zeros[6:], np.eye(4), np.zeros(6), np.zeros(6), ctrl.dt,
                        np.zeros(6), self._posture.copy(), self.flags.copy(), self.model,
                        self.gains(ctrl), self.config, observer, self.scratch, ctrl._out,
                        self.tau, self.tau_demand, self.g_out, self.V_out, self.mu,
                        self.extras)

    def gains(self, ctrl: WorkspaceController) -> tuple:
        """Return the kernel's ``gains`` tuple from ``ctrl``'s current gains and limits."""
        return (ctrl.kp, ctrl.kd, ctrl.ki, ctrl.kp_inv, ctrl.w_t, ctrl.lambda0, ctrl.tau_max)

    def arguments(self, ctrl: WorkspaceController, period: float) -> tuple:
        """
        Return the kernel's arguments after the call's state, with ``ctrl``'s state flagged.

        ``(period, F_i, posture, flags, model, gains, config, observer, scratch, out, tau,
        tau_demand, g_out, V_out, mu, extras)``; call :meth:`copy_back` after the kernel.
        """
        f, obs = self.flags, ctrl.observer
        f[WAS_DAMPED] = ctrl._was_damped
        f[POSTURE_SET] = ctrl.posture is not None
        f[OBSERVER_PAIRED] = obs is not None and obs.paired
        posture = self._posture if ctrl.posture is None else ctrl.posture
        return (period, ctrl.F_i, posture, f, self.model, self.gains(ctrl), self.config,
                self.observer, self.scratch, ctrl._out, self.tau, self.tau_demand, self.g_out,
                self.V_out, self.mu, self.extras)

    def copy_back(self, ctrl: WorkspaceController) -> None:
        """Set ``ctrl``'s damped flag, posture and observer pairing from the kernel's flags."""
        f = self.flags
        ctrl._was_damped = bool(f[WAS_DAMPED])
        if ctrl.posture is None and f[POSTURE_SET]:
            ctrl.posture = self._posture.copy()
        if ctrl.observer is not None:
            ctrl.observer.paired = bool(f[OBSERVER_PAIRED])

    def run(self, ctrl: WorkspaceController, phi: np.ndarray, dphi: np.ndarray,
            dq_measured: np.ndarray, ref: object, period: float) -> int:
        """
        Run the kernel on ``ctrl``'s state and return its code.

        ``ctrl``'s ``F_i`` and observer are updated in place; its damped flag, posture and the
        observer's pairing are copied back, also when the kernel raises.
        """
        args = self.arguments(ctrl, period)
        try:
            return controller_step(phi, dphi, dq_measured,
                                   np.ascontiguousarray(ref.pose, dtype=float),
                                   np.ascontiguousarray(ref.twist, dtype=float),
                                   np.ascontiguousarray(ref.accel, dtype=float), *args)
        finally:
            self.copy_back(ctrl)
