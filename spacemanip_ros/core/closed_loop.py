"""
Offline closed loop (section 10): plant and controller stepped together, without ROS.

The plant is integrated between control instants, the controller runs at ``dt`` with
zero-order hold.

Semantics (the lockstep node set reproduces them): ``t_k = k dt`` for ``k = 0 .. K-1``;
``ref_k = traj(t_k)``; ``tau_k = controller(phi_k, dphi_k, ref_k)``; the plant then integrates
``dt`` holding ``tau_k``.

A run stops early, with ``stopped`` saying why, when the plant state is no longer finite or
an arm joint exceeds its URDF velocity limit (a real arm's speed protection would trip; past it
the fixed-step plant is no longer accurate either). The arrays then hold the steps done.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass

import numpy as np

from .control import TELEMETRY_FIELDS, WorkspaceController
from .kinematics import forward_kinematics
from .measurement import SensorActuator
from .plant import Plant
from .scenario import Scenario
from .trajectory import Trajectory


@dataclass
class ClosedLoopResult:
    """Arrays over the K control instants of a run."""

    t: np.ndarray  # (K,)
    phi: np.ndarray  # (K, n_dof)
    dphi: np.ndarray  # (K, n_dof)
    tau: np.ndarray  # (K, n_arm) applied (saturated)
    tau_demand: np.ndarray  # (K, n_arm) before saturation
    ee_pose: np.ndarray  # (K, 4, 4) output pose (controller's kinematics)
    ee_twist: np.ndarray  # (K, 6) output body twist
    ref_pose: np.ndarray  # (K, 4, 4)
    ref_twist: np.ndarray  # (K, 6)
    ref_accel: np.ndarray  # (K, 6)
    mu_true: np.ndarray  # (K, 6) plant momentum
    mu_estimate: np.ndarray  # (K, 6) the controller's momentum
    telemetry: dict  # name -> (K,)
    name: str = ""
    stopped: str = ""  # why the run ended early ("" if it ran to the end)
    stopped_at: float = float("nan")  # time of the last completed step when stopped

    def truncate(self, n: int) -> None:
        """Keep the first ``n`` instants of every array."""
        for key, val in vars(self).items():
            if isinstance(val, np.ndarray):
                setattr(self, key, val[:n])
        self.telemetry = {k: v[:n] for k, v in self.telemetry.items()}


#: The telemetry of one step's ``info`` as a tuple in :data:`TELEMETRY_FIELDS` order.
_telemetry_of = operator.itemgetter(*TELEMETRY_FIELDS)


def _empty_result(n_steps: int, n: int, m: int, dt: float,
                  name: str) -> tuple[ClosedLoopResult, np.ndarray]:
    """
    Return the arrays of a run of ``n_steps`` instants, allocated once, and its telemetry.

    The telemetry is one (fields, K) array whose rows are the result's per-field arrays, so
    that a step writes all its fields at once.
    """
    K = n_steps
    tel = np.empty((len(TELEMETRY_FIELDS), K))
    return ClosedLoopResult(
        t=np.arange(K) * dt, phi=np.empty((K, n)), dphi=np.empty((K, n)), tau=np.empty((K, m)),
        tau_demand=np.empty((K, m)), ee_pose=np.empty((K, 4, 4)), ee_twist=np.empty((K, 6)),
        ref_pose=np.empty((K, 4, 4)), ref_twist=np.empty((K, 6)), ref_accel=np.empty((K, 6)),
        mu_true=np.empty((K, 6)), mu_estimate=np.empty((K, 6)),
        telemetry=dict(zip(TELEMETRY_FIELDS, tel, strict=True)), name=name), tel


def run_closed_loop(plant: Plant, controller: WorkspaceController, trajectory: Trajectory,
                    dt: float, n_steps: int, name: str = "",
                    sensor: SensorActuator | None = None) -> ClosedLoopResult:
    """
    Run ``n_steps`` control periods of ``dt`` and return every instant's arrays.

    Each step writes into the arrays allocated up front (:func:`_empty_result`), row ``k``.

    :param sensor: Measurement and actuation models between plant and controller
        (:mod:`.measurement`); None: the controller sees the plant state, the plant gets the
        command. ``phi``/``dphi`` hold the true state, ``tau`` the command either way.
    """
    out, tel = _empty_result(n_steps, plant.robot.n_dof, plant.robot.n_arm, dt, name)
    for k in range(n_steps):
        t_k = k * dt
        ref = trajectory.sample(t_k)
        out.phi[k], out.dphi[k] = plant.phi, plant.dphi
        phi_m, dphi_m = ((plant.phi, plant.dphi) if sensor is None
                         else sensor.measure(k, plant.phi, plant.dphi))
        tau, info = controller.step(phi_m, dphi_m, ref)
        out.tau[k], out.tau_demand[k] = tau, info["tau_demand"]
        out.ee_pose[k], out.ee_twist[k] = info["g_out"], info["V_out"]
        out.ref_pose[k], out.ref_twist[k], out.ref_accel[k] = ref.pose, ref.twist, ref.accel
        out.mu_true[k], out.mu_estimate[k] = plant.mu, info["mu"]
        tel[:, k] = _telemetry_of(info)  # every field in one write
        plant.step(tau if sensor is None else sensor.actuate(tau), dt)
        reason = plant.out_of_range()
        if reason:
            out.stopped, out.stopped_at = reason, t_k + dt
            out.truncate(k + 1)
            break
    return out


def run_scenario(scenario: Scenario, **controller_overrides: object) -> ClosedLoopResult:
    """
    Run a scenario offline: plant with the scenario's plant masses, controller with its own.

    :param controller_overrides: Passed to :meth:`Scenario.make_controller` (e.g.
        ``lambda0=0.0`` for the plain pseudo-inverse, ``feedforward="paper"``).
    """
    plant = Plant(scenario.plant_robot(), scenario.phi0, scenario.dphi0, scenario.substep,
                  dynamics=scenario.plant_dynamics)
    ctrl = scenario.make_controller(**controller_overrides)
    traj = scenario.make_trajectory(forward_kinematics(scenario.controller_robot(),
                                                       scenario.phi0))
    return run_closed_loop(plant, ctrl, traj, scenario.dt, scenario.n_steps, scenario.name)
