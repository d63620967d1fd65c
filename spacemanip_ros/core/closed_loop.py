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

from . import control_layout as L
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
    Where the controller's period and the plant's sub-steps are both compiled and nothing
    stands between them (no sensor model, no state prediction R4), the steps run as one
    compiled call (:mod:`.closed_loop_numba`, the same kernels in the same order: the same
    bits); a step that is not plain (a fault, a stop) is taken over by the Python step.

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
    compiled = (controller.compiled is not None and controller.predictor is None
                and sensor is None and plant.compiled_substeps is not None
                and not plant.stopped)
    k = 0
    while k < n_steps:
        controlled = False
        if compiled:
            k, controlled, integrated = _compiled_steps(plant, controller, refs, k, n_steps,
                                                        dt, out, tel)
            if k == n_steps:
                break
            if integrated:  # a joint over its velocity limit: the stop below
                reason = plant.out_of_range()
                out.stopped, out.stopped_at = reason, k * dt + dt
                out.truncate(k + 1)
                break
        if _python_step(plant, controller, refs, k, dt, out, tel, sensor, controlled):
            break
        k += 1
    return out


def _python_step(plant: Plant, controller: WorkspaceController, refs: References, k: int,
                 dt: float, out: ClosedLoopResult, tel: np.ndarray,
                 sensor: SensorActuator | None, controlled: bool) -> bool:
    """
    Run step ``k`` (from its plant step on if ``controlled``); return whether the run stopped.

    A stop truncates ``out`` after row ``k``.
    """
    if not controlled:
        out.phi[k], out.dphi[k] = plant.phi, plant.dphi
        phi_m, dphi_m = ((plant.phi, plant.dphi) if sensor is None
                         else sensor.measure(k, plant.phi, plant.dphi))
        tau, info = controller.step(phi_m, dphi_m, refs[k])
        out.tau[k], out.tau_demand[k] = tau, info["tau_demand"]
        out.ee_pose[k], out.ee_twist[k] = info["g_out"], info["V_out"]
        out.mu_estimate[k] = info["mu"]
        tel[k] = _telemetry_of(info)  # every field in one write
    tau = out.tau[k]
    plant.step(tau if sensor is None else sensor.actuate(tau), dt)
    reason = plant.out_of_range()
    if reason:
        out.stopped, out.stopped_at = reason, k * dt + dt
        out.truncate(k + 1)
    return bool(reason)


#: For each telemetry column, its index in the law's vector, or ``-1 - j`` for ``EXTRAS[j]``.
_TEL_SOURCE = np.array([
    L.SCALAR_FIELDS.index(f) if f in L.SCALAR_FIELDS
    else L.V_E + TELEMETRY_FIELDS[6:12].index(f) if f in TELEMETRY_FIELDS[6:12]
    else -1 - L.EXTRAS.index(f) for f in TELEMETRY_FIELDS], dtype=np.int64)


def _compiled_steps(plant: Plant, controller: WorkspaceController, refs: References, k0: int,
                    n_steps: int, dt: float, out: ClosedLoopResult,
                    tel: np.ndarray) -> tuple[int, bool, bool]:
    """
    Run steps from ``k0`` as one compiled call; return where it stopped and how far.

    ``(k, controlled, integrated)``: ``k`` is ``n_steps``, or the step the Python step takes
    over: from its start, from its plant step (``controlled``: its rows are written), or only
    its stop (``integrated``: the plant state is that after it). The plant's state and time and
    the controller's flags are those of the steps done.
    """
    from .closed_loop_numba import CONTROLLED, INTEGRATED, run_steps  # needs numba

    c = controller.compiled
    phi, dphi = plant.phi.copy(), plant.dphi.copy()
    h, n_sub = plant.substep_plan(dt)
    progress = np.zeros(2, dtype=np.int64)
    plant_args = (plant.compiled_substeps, np.empty((2, phi.size)), phi, dphi, plant.mu,
                  plant.project, np.ascontiguousarray(plant.robot.velocity_limits, dtype=float))
    rows = (out.phi, out.dphi, out.tau, out.tau_demand, out.ee_pose, out.ee_twist,
            out.mu_estimate, tel)
    try:
        run_steps(k0, n_steps, dt, h, n_sub, refs.pose, refs.twist, refs.accel,
                  c.arguments(controller, controller.dt), plant_args, _TEL_SOURCE, rows,
                  progress)
    except (np.linalg.LinAlgError, ZeroDivisionError):
        pass  # the Python step takes the step over and meets the error where it handles it
    finally:
        c.copy_back(controller)
    k, stage = int(progress[0]), int(progress[1])
    for _ in range(k0, k + (stage == INTEGRATED)):  # the time as plant.step adds it up
        plant.t += dt
    plant.phi, plant.dphi = phi, dphi
    return k, stage == CONTROLLED, stage == INTEGRATED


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
