"""
Offline closed loop (section 10): plant and controller stepped together, without ROS.

The plant is integrated between control instants, the controller runs at ``dt`` with
zero-order hold.

Semantics (the lockstep node set reproduces them): ``t_k = k dt`` for ``k = 0 .. K-1``;
``ref_k = traj(t_k)``; ``tau_k = controller(phi_k, dphi_k, ref_k)``; the plant then integrates
``dt`` holding ``tau_k``. The references of all ``K`` instants are sampled in one vectorised
call before the first step (:meth:`~spacemanip_ros.core.trajectory.Trajectory.samples`, the same
numbers as instant by instant), and every step writes into arrays allocated once.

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
from .trajectory import References, Trajectory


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


def _empty_result(refs: References, n: int, m: int, dt: float,
                  name: str) -> tuple[ClosedLoopResult, np.ndarray]:
    """
    Return the arrays of a run over the instants of ``refs``, allocated once, and its telemetry.

    The references are copied in. The telemetry is one (K, fields) array whose columns are the
    result's per-field arrays, so that a step writes all its fields at once (one row).
    """
    K = len(refs)
    tel = np.empty((K, len(TELEMETRY_FIELDS)))
    return ClosedLoopResult(
        t=np.arange(K) * dt, phi=np.empty((K, n)), dphi=np.empty((K, n)), tau=np.empty((K, m)),
        tau_demand=np.empty((K, m)), ee_pose=np.empty((K, 4, 4)), ee_twist=np.empty((K, 6)),
        ref_pose=refs.pose.copy(), ref_twist=refs.twist.copy(), ref_accel=refs.accel.copy(),
        mu_true=np.empty((K, 6)), mu_estimate=np.empty((K, 6)),
        telemetry=dict(zip(TELEMETRY_FIELDS, tel.T, strict=True)), name=name), tel


def sample_run(trajectory: Trajectory, dt: float, n_steps: int) -> References:
    """Return the references of a run's instants ``t_k = k dt``, ``k = 0 .. n_steps-1``."""
    return trajectory.samples(np.arange(n_steps) * dt)


def run_closed_loop(plant: Plant, controller: WorkspaceController,
                    trajectory: Trajectory | References, dt: float, n_steps: int,
                    name: str = "", sensor: SensorActuator | None = None) -> ClosedLoopResult:
    """
    Run ``n_steps`` control periods of ``dt`` and return every instant's arrays.

    Each step writes into the arrays allocated up front (:func:`_empty_result`), row ``k``.

    :param trajectory: The reference, or its samples at the run's instants already
        (:func:`sample_run`, e.g. shared by a campaign's runs; at least ``n_steps`` of them).
    :param sensor: Measurement and actuation models between plant and controller
        (:mod:`.measurement`); None: the controller sees the plant state, the plant gets the
        command. ``phi``/``dphi`` hold the true state, ``tau`` the command either way.
    """
    refs = (trajectory if isinstance(trajectory, References)
            else sample_run(trajectory, dt, n_steps))
    if len(refs) < n_steps:
        raise ValueError(f"{len(refs)} reference samples for {n_steps} steps")
    refs = References(refs.pose[:n_steps], refs.twist[:n_steps], refs.accel[:n_steps])
    out, tel = _empty_result(refs, plant.robot.n_dof, plant.robot.n_arm, dt, name)
    out.mu_true[:] = plant.mu  # conserved: the plant projects every sub-step onto it
    for k in range(n_steps):
        out.phi[k], out.dphi[k] = plant.phi, plant.dphi
        phi_m, dphi_m = ((plant.phi, plant.dphi) if sensor is None
                         else sensor.measure(k, plant.phi, plant.dphi))
        tau, info = controller.step(phi_m, dphi_m, refs[k])
        out.tau[k], out.tau_demand[k] = tau, info["tau_demand"]
        out.ee_pose[k], out.ee_twist[k] = info["g_out"], info["V_out"]
        out.mu_estimate[k] = info["mu"]
        tel[k] = _telemetry_of(info)  # every field in one write
        plant.step(tau if sensor is None else sensor.actuate(tau), dt)
        reason = plant.out_of_range()
        if reason:
            out.stopped, out.stopped_at = reason, k * dt + dt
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
