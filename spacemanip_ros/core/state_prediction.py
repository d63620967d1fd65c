"""
Latency compensation of the measured state (eq. R4; not in the paper).

A sensor chain with a latency of ``m`` control periods hands the controller at instant ``k`` the
state of instant ``k - m`` (bus transfer, state estimation). The law then acts on a pose and
rates ``m`` periods old, and with a few % of actuator gain error the minimum-norm allocation of
eq. (95) lets the hand's rotation ring (docs/robustness.md). The controller knows what it sent
since, so it predicts the state of now with its own free-floating model: the plant's projected
RK4 (eqs. 65–70, momentum conserved) on the controller's robot, from the measured state, with
the torques of the last ``m`` periods and the torque-error estimate of R2,

    (phi_hat_k, dphi_hat_k) = F_model(phi_meas_k, dphi_meas_k;
                                      tau_{k-m} + d_hat, ..., tau_{k-1} + d_hat)            (R4)

each torque held over its period. The whole state is predicted (base and arm together): the
output twist ``J*(q) dq`` needs the joints and rates of one instant, and predicting the rates
alone (a first prototype) left 0.3 mm per period of latency on 10.2.1. The observer (R2) keeps
the measured rates, which its residual pairs with the torques sent.
"""

from __future__ import annotations

import numpy as np

from .errors import PlantDivergedError, SingularBaseError
from .model import DynamicsModel
from .plant import Plant
from .robot import RobotModel

#: RK4 sub-step of the prediction [s] (two per 10 ms period; vs the scenarios' plant sub-step
#: 5 ms: the same integrator as the plant, so the prediction is exact on the model itself).
PREDICTION_SUBSTEP = 0.005


class StatePredictor:
    """
    Eq. (R4) for a robot model and a latency of ``steps`` periods, one call per step.

    The prediction needs the torques of the last ``steps`` consecutive periods: after
    construction and after :meth:`forget` (a reset, a gap, a faulted step) it returns the
    measured state until that many have been remembered again; so it does when the model
    cannot be integrated from the measured state (the measured state is then the best one).

    :param robot: The controller's model of the robot (its masses, not the plant's).
    :param dt: Control period [s]: each remembered torque is held over one.
    :param steps: Latency ``m`` [control periods], >= 1.
    :param dynamics: The model's route (:func:`~spacemanip_ros.core.model.dynamics_model`).
    :param model: The controller's model of ``robot`` to predict with (None: a new one of
        ``dynamics``); the controller passes its own, which it uses between predictions only.
    """

    def __init__(self, robot: RobotModel, dt: float, steps: int, dynamics: str = "fast",
                 model: DynamicsModel | None = None) -> None:
        if int(steps) != steps or steps < 1:
            raise ValueError(f"latency steps must be an integer >= 1, got {steps}")
        self.dt, self.steps = float(dt), int(steps)
        self._sent = np.zeros((self.steps, robot.n_arm))  # ring of the last `steps` torques
        self._count = 0
        self._model = Plant(robot, np.zeros(robot.n_dof), np.zeros(robot.n_dof),
                            PREDICTION_SUBSTEP, dynamics=dynamics, model=model)

    def forget(self) -> None:
        """Drop the remembered torques (nothing is predicted across a gap)."""
        self._count = 0

    def predict(self, phi: np.ndarray, dphi: np.ndarray, d_hat: np.ndarray | None
                ) -> tuple[np.ndarray, np.ndarray]:
        """Return the state of now (eq. R4), or ``(phi, dphi)`` themselves when it cannot."""
        if self._count < self.steps:
            return phi, dphi
        model = self._model
        first = self._count % self.steps  # the oldest torque in the ring
        try:
            model.reset(phi, dphi)
            for j in range(self.steps):
                tau = self._sent[(first + j) % self.steps]
                model.step(tau if d_hat is None else tau + d_hat, self.dt)
        except (PlantDivergedError, SingularBaseError, ValueError, np.linalg.LinAlgError):
            return phi, dphi
        return (phi, dphi) if model.stopped else (model.phi, model.dphi)

    def remember(self, tau_sent: np.ndarray) -> None:
        """Keep the torque sent in this period, for the next :meth:`predict`."""
        self._sent[self._count % self.steps] = tau_sent
        self._count += 1
