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

import math
from collections.abc import Callable

import numpy as np

from .errors import PlantDivergedError, SingularBaseError
from .integrator import (
    STEP_BAD_TORQUE,
    STEP_NOT_FINITE,
    STEP_OK,
    STEP_SINGULAR_BASE,
    make_rk4_step,
)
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
    :param model: A model of ``robot`` to step with instead of a new one of ``dynamics`` (e.g.
        the controller's own, for its prediction R4; its work arrays are then shared: one
        caller at a time).
    """

    def __init__(self, robot: RobotModel, phi0: np.ndarray, dphi0: np.ndarray,
                 substep: float = 1e-3, project: bool = True,
                 forward: ForwardDynamics | None = None, dynamics: str = "fast",
                 friction_velocity: float = FRICTION_VELOCITY,
                 model: DynamicsModel | None = None) -> None:
        if not substep > 0.0:
            raise ValueError(f"substep must be positive, got {substep}")
        if not friction_velocity > 0.0:
            raise ValueError(f"friction_velocity must be positive, got {friction_velocity}")
        self.robot = robot
        self.substep = float(substep)
        self.project = project
        self.model: DynamicsModel = dynamics_model(robot, dynamics) if model is None else model
        self.dynamics = self.model.dynamics
        self.friction_velocity = float(friction_velocity)
        dissipative = bool(np.any(robot.joint_damping > 0.0) or np.any(robot.joint_friction > 0.0))
        #: ``()`` or ``(damping, friction, v_f)`` of the arm joints.
        self.dissipation = ((np.array(robot.joint_damping), np.array(robot.joint_friction),
                             self.friction_velocity) if dissipative else ())
        # The whole step in one compiled call where the fast path runs on numba (else None).
        self._substeps = (self.model.substeps(self.dissipation)
                          if forward is None and self.dynamics == "numba" else None)
        #: Scratch: the state ``[phi; dphi]`` a step ends in.
        self._state = np.empty((2, robot.n_dof))
        self._tau_shape = (robot.n_arm,)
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

    def _integrate(self, tau: np.ndarray, h: float, n_sub: int) -> int:
        """
        Write the state after ``n_sub`` (projected) RK4 steps of ``h`` to ``_state``.

        Returns a :mod:`~spacemanip_ros.core.integrator` ``STEP_*`` code; raises
        :class:`SingularBaseError` at the base Euler singularity.
        """
        if self._substeps is not None:
            code = self._substeps(self._state, self.phi, self.dphi, tau, h, n_sub, self.mu,
                                  self.project)
            if code == STEP_SINGULAR_BASE:
                raise SingularBaseError(float(self._state[0, self.robot.base_rot_index]))
            return code
        if not np.all(np.isfinite(tau)):
            return STEP_BAD_TORQUE
        rk4_step = make_rk4_step(self._fd if self.dissipation else self.fd)
        phi, dphi = self.phi, self.dphi
        with np.errstate(all="ignore"):  # a diverging state is reported, not warned
            for _ in range(n_sub):
                phi, dphi = rk4_step(phi, dphi, tau, h, ())
                if self.project:
                    dphi = self.project_velocity(phi, dphi)
        self._state[0], self._state[1] = phi, dphi
        return STEP_OK if np.all(np.isfinite(self._state)) else STEP_NOT_FINITE

    def step(self, tau_arm: np.ndarray, dt: float) -> None:
        """
        Advance the state by ``dt`` seconds holding ``tau_arm`` constant (zero-order hold).

        On divergence the state stays at its last valid value and :attr:`stopped` says why.

        :param tau_arm: Arm torques, shape (n_arm,), finite.
        :raises PlantDivergedError: If the plant has stopped (see :attr:`stopped`).
        """
        if self.stopped:
            raise PlantDivergedError(self.stopped)
        tau = np.ascontiguousarray(tau_arm, dtype=float)
        if tau.shape != self._tau_shape:
            raise self._torque_error(tau)
        h, n_sub = self.substep_plan(dt)
        try:
            code = self._integrate(tau, h, n_sub)
        except (np.linalg.LinAlgError, SingularBaseError, ZeroDivisionError) as exc:
            self.stopped = f"plant diverged at t = {self.t:.2f} s: {exc}"
            return
        if code == STEP_BAD_TORQUE:
            raise self._torque_error(tau)
        if code == STEP_NOT_FINITE:
            self.stopped = f"plant state not finite at t = {self.t + dt:.2f} s"
            return
        new = self._state.copy()  # fresh arrays: callers may keep the previous state's
        self.phi, self.dphi = new[0], new[1]
        self.t += dt

    def substep_plan(self, dt: float) -> tuple[float, int]:
        """Return ``(h, n_sub)``: the sub-step and the number of them :meth:`step` takes."""
        n_sub = max(1, math.ceil(dt / self.substep - 1e-9))
        return dt / n_sub, n_sub

    @property
    def compiled_substeps(self) -> tuple | None:
        """
        The compiled sub-steps' bound arguments (robot arrays, constants), None if not compiled.

        The leading arguments of :func:`~spacemanip_ros.core.fast_numba._substeps` that
        :meth:`step` calls it with, for a compiled loop to call it the same way
        (:mod:`~spacemanip_ros.core.closed_loop_numba`).
        """
        return None if self._substeps is None else self._substeps.args

    def _torque_error(self, tau: np.ndarray) -> ValueError:
        """Return the error that refuses ``tau`` (wrong shape or not finite)."""
        return ValueError(f"tau_arm must be {self.robot.n_arm} finite numbers, got {tau}")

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
