"""
The free-floating plant: forward dynamics of the full system (eq. 51) and its integrator.

Integrator: classical fourth-order Runge–Kutta on ``(phi, dphi)`` with fixed sub-steps, each
followed by a projection of the base velocity onto the momentum level set of eq. (66)
(``dtheta <- B - S dq``, eq. 68, with the momentum of the initial state). RK4 alone lets the
momentum — an exact first integral of the free-floating system — drift by the local
truncation error of every step; the projection restores it to rounding error without changing
the order of the method (the correction is itself O(h^5) per step). Set ``project=False`` to get
plain RK4 (tests use it to measure the drift the projection removes). Energy is not projected:
its conservation under zero torque is the independent accuracy check.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .dynamics import Dynamics
from .fast import FastModel
from .kinematics import Kinematics
from .momentum import spatial_momentum
from .reduction import momentum_map
from .robot import RobotModel

#: Signature of a forward-dynamics function: (phi, dphi, tau_arm) -> ddphi.
ForwardDynamics = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def paper_forward_dynamics(robot: RobotModel) -> ForwardDynamics:
    """Return eq. (51) solved for ``ddphi`` with the paper's route (``dM/dphi`` tensors)."""

    def fd(phi: np.ndarray, dphi: np.ndarray, tau_arm: np.ndarray) -> np.ndarray:
        dyn = Dynamics(robot, phi)
        tau = np.concatenate([np.zeros(6), tau_arm])
        return np.linalg.solve(dyn.M, tau - dyn.bias(dphi))

    return fd


class Plant:
    """
    Full free-floating multibody plant with zero-order-hold arm torques.

    :param robot: Plant model (e.g. with the paper's true masses, Table 3).
    :param phi0: Initial generalized coordinates, shape (n_dof,).
    :param dphi0: Initial generalized velocities, shape (n_dof,); they fix the momentum.
    :param substep: Largest integration step in seconds.
    :param project: Project onto the momentum level set after every sub-step.
    :param dynamics: Forward-dynamics function; None → that of ``route``.
    :param route: ``"fast"`` (default): forward dynamics, momentum and projection from
        :class:`~spacemanip_ros.core.fast.FastModel` (CRBA + RNEA); ``"paper"``: the paper's
        route (``dM/dphi`` tensors, eqs. 43–51, 65, 69–70).
    """

    def __init__(self, robot: RobotModel, phi0: np.ndarray, dphi0: np.ndarray,
                 substep: float = 1e-3, project: bool = True,
                 dynamics: ForwardDynamics | None = None, route: str = "fast") -> None:
        if not substep > 0.0:
            raise ValueError(f"substep must be positive, got {substep}")
        if route not in ("fast", "paper"):
            raise ValueError(f"unknown route '{route}' (use 'fast' or 'paper')")
        self.robot = robot
        self.substep = float(substep)
        self.project = project
        self.route = route
        self.fast = FastModel(robot) if route == "fast" else None
        # The whole step in one compiled call where the fast path runs on numba.
        self._compiled = (dynamics is None and self.fast is not None
                          and self.fast.backend == "numba")
        if dynamics is None:
            dynamics = (self.fast.forward_dynamics if self.fast is not None
                        else paper_forward_dynamics(robot))
        self.fd = dynamics
        self.reset(phi0, dphi0)

    def _rk4(self, phi: np.ndarray, dphi: np.ndarray, tau: np.ndarray,
             h: float) -> tuple[np.ndarray, np.ndarray]:
        fd = self.fd
        a1 = fd(phi, dphi, tau)
        v2 = dphi + 0.5 * h * a1
        a2 = fd(phi + 0.5 * h * dphi, v2, tau)
        v3 = dphi + 0.5 * h * a2
        a3 = fd(phi + 0.5 * h * v2, v3, tau)
        v4 = dphi + h * a3
        a4 = fd(phi + h * v3, v4, tau)
        phi_new = phi + h / 6.0 * (dphi + 2.0 * v2 + 2.0 * v3 + v4)
        dphi_new = dphi + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return phi_new, dphi_new

    def project_velocity(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Return ``dphi`` with the base part replaced by ``B - S dq`` (eq. 68) for ``mu``."""
        if self.fast is not None:
            S, B = self.fast.momentum_map(phi, self.mu)
        else:
            kin = Kinematics(self.robot, phi)
            M = sum(J.T @ D @ J for J, D in zip(kin.J_body, self.robot.body_D))
            S, B = momentum_map(kin, M, self.mu)
        out = dphi.copy()
        out[:6] = B - S @ dphi[6:]
        return out

    def step(self, tau_arm: np.ndarray, dt: float) -> None:
        """
        Advance the state by ``dt`` seconds holding ``tau_arm`` constant (zero-order hold).

        :param tau_arm: Arm torques, shape (n_arm,), finite.
        """
        tau = np.asarray(tau_arm, dtype=float)
        if tau.shape != (self.robot.n_arm,) or not np.all(np.isfinite(tau)):
            raise ValueError(f"tau_arm must be {self.robot.n_arm} finite numbers, got {tau}")
        n_sub = max(1, int(np.ceil(dt / self.substep - 1e-9)))
        h = dt / n_sub
        if self._compiled:
            self.phi, self.dphi = self.fast.integrate(self.phi, self.dphi, tau, h, n_sub,
                                                      self.mu, self.project)
            self.t += dt
            return
        for _ in range(n_sub):
            self.phi, self.dphi = self._rk4(self.phi, self.dphi, tau, h)
            if self.project:
                self.dphi = self.project_velocity(self.phi, self.dphi)
        self.t += dt

    def out_of_range(self) -> str:
        """
        Return why the state is no longer valid ("" while it is): not finite, or an arm joint
        above its URDF velocity limit (a real arm's speed protection would trip; past it the
        fixed-step integration is not accurate either). Simulators stop on it.
        """
        if not (np.all(np.isfinite(self.phi)) and np.all(np.isfinite(self.dphi))):
            return "plant state not finite"
        over = np.abs(self.dphi[6:]) > self.robot.velocity_limits
        if over.any():
            names = [n for n, o in zip(self.robot.arm_joint_names, over) if o]
            return f"joint velocity limit exceeded at t = {self.t:.2f} s: {', '.join(names)}"
        return ""

    def reset(self, phi0: np.ndarray, dphi0: np.ndarray) -> None:
        """Set a new state and the momentum it carries (eq. 65); time restarts at 0."""
        phi, dphi = np.array(phi0, dtype=float), np.array(dphi0, dtype=float)
        for name, arr in (("phi0", phi), ("dphi0", dphi)):
            if arr.shape != (self.robot.n_dof,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be {self.robot.n_dof} finite numbers, got {arr}")
        self.phi, self.dphi = phi, dphi
        self.mu = (self.fast.momentum(phi, dphi) if self.fast is not None
                   else spatial_momentum(self.robot, phi, dphi))
        self.t = 0.0
