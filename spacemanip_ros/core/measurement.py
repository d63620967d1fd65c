"""
Measurement and actuation models between the plant and the controller (not in the paper).

What the controller sees at control instant ``t_k``:

* the plant state of instant ``k - d`` (``d = delay_steps`` control periods; the initial state
  while ``k < d``), with
* Gaussian noise: joint positions and velocities (``sigma`` per joint, rad and rad/s); the base
  pose as a navigation filter reports it — position in ``world`` and a small rotation
  ``exp(hat(delta))`` applied in the base body frame — and the base body twist ``[v; w]`` in
  ``base_link``; the noisy pose and twist are converted back to the base coordinates ``theta``
  and their rates (what the controller node does with ``/base/odom``).

What the plant receives for a command ``tau``: ``clip(scale * tau + bias, -effort, effort)`` per
joint (an actuator's gain error and offset; it cannot exceed the URDF effort limit).

Noise is reproducible and independent of who asks: the sample of instant ``k`` is row
``k mod 256`` of a block of standard normals drawn from ``SeedSequence(seed, spawn_key=(k //
256,))``, so the offline loop and the simulator node (which may re-send a state) see the same
numbers. Every quantity is off by default, and a model that is off returns its inputs unchanged
(the paper's scenarios stay bit-for-bit).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from .base_state import (
    base_body_twist,
    base_coordinates_from_pose,
    base_pose,
    base_rates_from_body_twist,
)
from .lie import exp_so3
from .robot import RobotModel

#: Standard normals drawn per block of control instants.
NOISE_BLOCK = 256
#: Scalar noise fields of :class:`SensorActuatorModel` (standard deviations).
SIGMA_FIELDS = ("joint_position_sigma", "joint_velocity_sigma", "base_position_sigma",
                "base_attitude_sigma", "base_linear_velocity_sigma", "base_angular_velocity_sigma")


@dataclass(frozen=True)
class SensorActuatorModel:
    """
    Parameters of the measurement and actuation models (all off by default).

    :param joint_position_sigma: Joint angle noise [rad], every joint.
    :param joint_velocity_sigma: Joint rate noise [rad/s].
    :param base_position_sigma: Base CoM position noise per world axis [m].
    :param base_attitude_sigma: Base attitude noise per body axis (small rotation) [rad].
    :param base_linear_velocity_sigma: Base body linear velocity noise per axis [m/s].
    :param base_angular_velocity_sigma: Base body angular velocity noise per axis [rad/s].
    :param delay_steps: Measurement delay in control periods (>= 0).
    :param torque_scale: Actuator gain per joint, shape (n_arm,) (empty: 1).
    :param torque_bias: Actuator offset per joint [Nm], shape (n_arm,) (empty: 0).
    :param seed: Seed of the noise stream.
    """

    joint_position_sigma: float = 0.0
    joint_velocity_sigma: float = 0.0
    base_position_sigma: float = 0.0
    base_attitude_sigma: float = 0.0
    base_linear_velocity_sigma: float = 0.0
    base_angular_velocity_sigma: float = 0.0
    delay_steps: int = 0
    torque_scale: tuple[float, ...] = ()
    torque_bias: tuple[float, ...] = ()
    seed: int = 0

    def __post_init__(self) -> None:
        for name in SIGMA_FIELDS:
            val = getattr(self, name)
            if not (np.isfinite(val) and val >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {val!r}")
        if int(self.delay_steps) != self.delay_steps or self.delay_steps < 0:
            raise ValueError(f"delay_steps must be an integer >= 0, got {self.delay_steps!r}")
        for name in ("torque_scale", "torque_bias"):
            if not np.all(np.isfinite(np.asarray(getattr(self, name), dtype=float))):
                raise ValueError(f"{name} must be finite numbers, got {getattr(self, name)!r}")
        if not 0 <= int(self.seed) < 2 ** 63:
            raise ValueError(f"seed must be in [0, 2**63), got {self.seed!r}")

    @property
    def noisy(self) -> bool:
        """True when any noise standard deviation is positive."""
        return any(getattr(self, name) > 0.0 for name in SIGMA_FIELDS)

    @property
    def actuated(self) -> bool:
        """True when the actuator model changes a torque."""
        return (any(s != 1.0 for s in self.torque_scale)
                or any(b != 0.0 for b in self.torque_bias))

    @property
    def active(self) -> bool:
        """True when the model changes anything (noise, delay or actuation)."""
        return self.noisy or self.delay_steps > 0 or self.actuated


@dataclass
class SensorActuator:
    """
    Runtime state of a :class:`SensorActuatorModel` for one robot (delay line, noise block).

    :param model: The model parameters.
    :param robot: The plant's model (base conversions, joint count, effort limits).
    """

    model: SensorActuatorModel
    robot: RobotModel
    _history: deque = field(init=False, repr=False)
    _block: tuple[int, np.ndarray] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.robot.n_arm
        for name in ("torque_scale", "torque_bias"):
            val = getattr(self.model, name)
            if len(val) not in (0, n):
                raise ValueError(f"{name} needs {n} numbers (one per arm joint), got {len(val)}")
        self.scale = np.asarray(self.model.torque_scale or [1.0] * n, dtype=float)
        self.bias = np.asarray(self.model.torque_bias or [0.0] * n, dtype=float)
        m = self.model
        self.sigma = np.concatenate([
            np.full(n, m.joint_position_sigma), np.full(n, m.joint_velocity_sigma),
            np.full(3, m.base_position_sigma), np.full(3, m.base_attitude_sigma),
            np.full(3, m.base_linear_velocity_sigma), np.full(3, m.base_angular_velocity_sigma)])
        self.reset()

    def reset(self) -> None:
        """Forget the delay line (a new run starts at instant 0)."""
        self._history = deque(maxlen=self.model.delay_steps + 1)
        self._block = (-1, np.empty(0))

    def noise(self, k: int) -> np.ndarray:
        """Return the noise sample of instant ``k``: [q, dq, base p, base rot, v, w] * sigma."""
        b = k // NOISE_BLOCK
        if self._block[0] != b:
            ss = np.random.SeedSequence(int(self.model.seed), spawn_key=(b,))
            self._block = (b, np.random.default_rng(ss).standard_normal(
                (NOISE_BLOCK, self.sigma.size)))
        return self._block[1][k % NOISE_BLOCK] * self.sigma

    def measure(self, k: int, phi: np.ndarray, dphi: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """
        Return what the controller sees at instant ``k`` of the true state ``(phi, dphi)``.

        Call once per instant, in order (the delay line holds the last ``d + 1`` states).

        :returns: ``(phi_m, dphi_m)``, shapes (n_dof,); the inputs themselves when off.
        """
        if self.model.delay_steps == 0 and not self.model.noisy:
            return phi, dphi
        self._history.append((np.array(phi, dtype=float), np.array(dphi, dtype=float)))
        phi_d, dphi_d = self._history[0]
        if not self.model.noisy:
            return phi_d, dphi_d
        n = self.robot.n_arm
        z = self.noise(k)
        phi_m, dphi_m = phi_d.copy(), dphi_d.copy()
        phi_m[6:] += z[:n]
        dphi_m[6:] += z[n:2 * n]
        zb = z[2 * n:]
        if np.any(zb != 0.0):
            theta, dtheta = phi_d[:6], dphi_d[:6]
            g = base_pose(self.robot, theta)
            V = base_body_twist(self.robot, theta, dtheta) + zb[6:12]
            g[:3, 3] += zb[0:3]
            angle = float(np.linalg.norm(zb[3:6]))
            if angle > 0.0:
                g[:3, :3] = g[:3, :3] @ exp_so3(zb[3:6] / angle, angle)
            phi_m[:6] = base_coordinates_from_pose(self.robot, g, theta_hint=theta)
            dphi_m[:6] = base_rates_from_body_twist(self.robot, phi_m[:6], V)
        return phi_m, dphi_m

    def actuate(self, tau: np.ndarray) -> np.ndarray:
        """Return the torque the plant receives for the command ``tau``, shape (n_arm,)."""
        if not self.model.actuated:
            return tau
        lim = self.robot.effort_limits
        return np.clip(self.scale * tau + self.bias, -lim, lim)
