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

Joint dissipation (URDF ``<dynamics damping friction>``, :class:`RobotModel` ``joint_damping``
and ``joint_friction``) enters as a generalized force on the arm coordinates,
``tau_m <- tau_m - d dq - f tanh(dq / v_f)``: viscous damping and Coulomb friction smoothed
over the velocity scale ``v_f`` (``friction_velocity``, default 0.01 rad/s or m/s). The sign
function of ideal Coulomb friction is discontinuous at ``dq = 0``, which a fixed-step RK4
cannot follow (it chatters at the step frequency); the tanh is smooth, equals ``sign(dq)`` to
within 0.5 % above ``3 v_f`` and dissipates ``f dq tanh(dq / v_f) >= 0`` always. Its slope at
rest, ``f / v_f``, acts like a damping: RK4 stays stable while ``h (d + f / v_f) / m_j`` is
below ~2.78 (``m_j`` the smallest effective inertia of a joint), so a large ``f`` needs a
larger ``v_f`` or a smaller ``substep``. Joint dissipation is internal to the system: the total
momentum, and so the projection, are unchanged. Without dissipation (the paper's robot) the
integration is exactly that of the frictionless plant.

Joint armature (rotor reflected inertia, :class:`RobotModel` ``joint_armature``) is part of the
model's ``bar M`` (:func:`~spacemanip_ros.core.dynamics.add_armature`): its energy
``1/2 dq^T A dq`` depends on the arm rates only, so the base rows of ``bar M``, the total
momentum (eq. 65) and the projection are unchanged, and the conserved energy includes it.

Divergence: a step that meets a singular matrix or the base Euler singularity, or ends in a
non-finite state, leaves the state at its last valid value and sets :attr:`Plant.stopped`,
which :meth:`Plant.out_of_range` reports; stepping a stopped plant raises
:class:`~spacemanip_ros.core.errors.PlantDivergedError`. No numpy or numba exception escapes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .errors import PlantDivergedError, SingularBaseError
from .integrator import make_rk4_step
from .model import DynamicsModel, dynamics_model
from .robot import RobotModel

#: Signature of a forward-dynamics function: (phi, dphi, tau_arm) -> ddphi.
ForwardDynamics = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
#: Default velocity scale of the smoothed Coulomb friction (rad/s or m/s).
FRICTION_VELOCITY = 1e-2


class Plant:
    """
    Full free-floating multibody plant with zero-order-hold arm torques.

    :param robot: Plant model (e.g. with the paper's true masses, Table 3).
    :param phi0: Initial generalized coordinates, shape (n_dof,).
    :param dphi0: Initial generalized velocities, shape (n_dof,); they fix the momentum.
    :param substep: Largest integration step in seconds.
    :param project: Project onto the momentum level set after every sub-step.
    :param forward: Forward-dynamics function ``(phi, dphi, tau_arm) -> ddphi`` used instead
        of that of ``dynamics`` (joint dissipation is added to its ``tau_arm``).
    :param dynamics: The route of the plant's model
        (:func:`~spacemanip_ros.core.model.dynamics_model`): ``"fast"`` (default: CRBA +
        RNEA, numba where installed), ``"numba"`` or ``"numpy"`` (a fast backend), or
        ``"paper"`` (``dM/dphi`` tensors, eqs. 43–51, 65, 69–70); the model is the attribute
        ``model`` and its resolved route ``dynamics``.
    :param friction_velocity: Velocity scale ``v_f`` of the smoothed Coulomb friction.
    """

    def __init__(self, robot: RobotModel, phi0: np.ndarray, dphi0: np.ndarray,
                 substep: float = 1e-3, project: bool = True,
                 forward: ForwardDynamics | None = None, dynamics: str = "fast",
                 friction_velocity: float = FRICTION_VELOCITY) -> None:
        if not substep > 0.0:
            raise ValueError(f"substep must be positive, got {substep}")
        if not friction_velocity > 0.0:
            raise ValueError(f"friction_velocity must be positive, got {friction_velocity}")
        self.robot = robot
        self.substep = float(substep)
        self.project = project
        self.model: DynamicsModel = dynamics_model(robot, dynamics)
        self.dynamics = self.model.dynamics
        self.friction_velocity = float(friction_velocity)
        dissipative = bool(np.any(robot.joint_damping > 0.0) or np.any(robot.joint_friction > 0.0))
        #: ``()`` or ``(damping, friction, v_f)`` of the arm joints.
        self.dissipation = ((np.array(robot.joint_damping), np.array(robot.joint_friction),
                             self.friction_velocity) if dissipative else ())
        # The whole step in one compiled call where the fast path runs on numba.
        self._compiled = forward is None and self.dynamics == "numba"
        self.fd = forward if forward is not None else self.model.forward_dynamics
        self.reset(phi0, dphi0)

    def joint_dissipation(self, dq: np.ndarray) -> np.ndarray:
        """
        Return the joint dissipation torque ``d dq + f tanh(dq / v_f)``, shape (n_arm,).

        It is subtracted from the arm torque; its power ``dq . (...)`` is the energy lost per
        second.
        """
        if not self.dissipation:
            return np.zeros(self.robot.n_arm)
        damping, friction, v_f = self.dissipation
        return damping * dq + friction * np.tanh(dq / v_f)

    def _fd(self, phi: np.ndarray, dphi: np.ndarray, tau_arm: np.ndarray) -> np.ndarray:
        """Forward dynamics with the joint dissipation (same arithmetic as the compiled one)."""
        damping, friction, v_f = self.dissipation
        dq = dphi[6:]
        return self.fd(phi, dphi, tau_arm - damping * dq - friction * np.tanh(dq / v_f))

    def project_velocity(self, phi: np.ndarray, dphi: np.ndarray) -> np.ndarray:
        """Return ``dphi`` with the base part replaced by ``B - S dq`` (eq. 68) for ``mu``."""
        S, B = self.model.momentum_map(phi, self.mu)
        out = dphi.copy()
        out[:6] = B - S @ dphi[6:]
        return out

    def _integrate(self, tau: np.ndarray, h: float, n_sub: int) -> tuple[np.ndarray, np.ndarray]:
        """Return the state after ``n_sub`` (projected) RK4 steps of ``h``."""
        if self._compiled:
            return self.model.integrate(self.phi, self.dphi, tau, h, n_sub, self.mu,
                                       self.project, self.dissipation)
        rk4_step = make_rk4_step(self._fd if self.dissipation else self.fd)
        phi, dphi = self.phi, self.dphi
        for _ in range(n_sub):
            phi, dphi = rk4_step(phi, dphi, tau, h, ())
            if self.project:
                dphi = self.project_velocity(phi, dphi)
        return phi, dphi

    def step(self, tau_arm: np.ndarray, dt: float) -> None:
        """
        Advance the state by ``dt`` seconds holding ``tau_arm`` constant (zero-order hold).

        On divergence the state stays at its last valid value and :attr:`stopped` says why.

        :param tau_arm: Arm torques, shape (n_arm,), finite.
        :raises PlantDivergedError: If the plant has stopped (see :attr:`stopped`).
        """
        if self.stopped:
            raise PlantDivergedError(self.stopped)
        tau = np.asarray(tau_arm, dtype=float)
        if tau.shape != (self.robot.n_arm,) or not np.all(np.isfinite(tau)):
            raise ValueError(f"tau_arm must be {self.robot.n_arm} finite numbers, got {tau}")
        n_sub = max(1, int(np.ceil(dt / self.substep - 1e-9)))
        h = dt / n_sub
        try:
            with np.errstate(all="ignore"):  # a diverging state is reported, not warned
                phi, dphi = self._integrate(tau, h, n_sub)
        except (np.linalg.LinAlgError, SingularBaseError, ZeroDivisionError) as exc:
            self.stopped = f"plant diverged at t = {self.t:.2f} s: {exc}"
            return
        if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(dphi))):
            self.stopped = f"plant state not finite at t = {self.t + dt:.2f} s"
            return
        self.phi, self.dphi = phi, dphi
        self.t += dt

    def out_of_range(self) -> str:
        """
        Return why the state is no longer valid ("" while it is); simulators stop on it.

        Either the plant diverged (:attr:`stopped`), or an arm joint is above its URDF velocity
        limit (a real arm's speed protection would trip; past it the fixed-step integration is
        not accurate either).
        """
        if self.stopped:
            return self.stopped
        over = np.abs(self.dphi[6:]) > self.robot.velocity_limits
        if over.any():
            names = [n for n, o in zip(self.robot.arm_joint_names, over, strict=True) if o]
            return f"joint velocity limit exceeded at t = {self.t:.2f} s: {', '.join(names)}"
        return ""

    def reset(self, phi0: np.ndarray, dphi0: np.ndarray) -> None:
        """Set a new state and the momentum it carries (eq. 65); time restarts at 0."""
        phi, dphi = np.array(phi0, dtype=float), np.array(dphi0, dtype=float)
        for name, arr in (("phi0", phi), ("dphi0", dphi)):
            if arr.shape != (self.robot.n_dof,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be {self.robot.n_dof} finite numbers, got {arr}")
        self.phi, self.dphi = phi, dphi
        self.mu = self.model.momentum(phi, dphi)
        self.t = 0.0
        #: Why the plant stopped ("" while it runs): set by a diverging :meth:`step`.
        self.stopped = ""
