"""
A node's configuration, without ROS: its parameter values and the scenario, resolved once.

Every parameter that defaults to the scenario's value is resolved by the one rule
:func:`.setup_model.from_scenario` (a set value wins, else the scenario's, else the package
default). ``None`` is the only "unset": a list parameter given empty is unset too, and a list
of one number is a scalar (one gain for every axis, one limit for every joint). The node reads
its ``ParamTable.values`` (a plain dict) into these frozen dataclasses and builds its core
objects from them; tested in process (``test/unit/nodes/test_node_config.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.core.control import WorkspaceController
from spacemanip_ros.core.measurement import SIGMA_FIELDS, SensorActuatorModel
from spacemanip_ros.core.robot import RobotModel
from spacemanip_ros.core.scenario import Scenario

from .setup_model import from_scenario, initial_state, load_model, load_scenario_param

#: Run-time settable parameters of the controller (applied at the next control step).
LIVE = ("kp", "kd", "ki", "w_t", "lambda0", "effort_limits")
#: The live parameters that cannot be unset while the controller is configured.
LIVE_REQUIRED = ("kp", "kd", "ki", "effort_limits")
#: A gain: a scalar, 6 diagonal values or a 6x6 matrix (``core.control.as_gain``).
Gain = float | np.ndarray


def scalar_or_list(value: object) -> object:
    """Return a parameter value with a list of one as its number and an empty list as None."""
    if isinstance(value, list):
        return None if not value else value[0] if len(value) == 1 else value
    return value


def _array(value: list | np.ndarray | None) -> np.ndarray | None:
    """Return a set list parameter (or scenario vector) as floats; None (or empty) as None."""
    return None if value is None or len(value) == 0 else np.asarray(value, dtype=float)


@dataclass(frozen=True)
class ControllerConfig:
    """The controller node's law: gains, periods, choices (``None``: see each field)."""

    kp: Gain
    kd: Gain
    ki: Gain
    dt: float
    w_t: float
    lambda0: float
    feedforward: str
    dynamics: str
    safety: str
    guards: dict
    allow_unsafe_gains: bool
    momentum: np.ndarray | None  # None: estimated from each state
    posture: np.ndarray | None  # None: the first measured joints
    effort_limits: np.ndarray | None  # None: the URDF's

    @classmethod
    def from_params(cls, values: dict, scenario: Scenario | None) -> ControllerConfig:
        """Return the configuration of the parameter values ``values`` over ``scenario``."""

        def pick(name: str, fallback: object) -> object:
            value = scalar_or_list(values[name])
            if isinstance(value, list):
                value = np.asarray(value, dtype=float)
            return from_scenario(value, scenario, name, fallback)

        guards = (scenario.guards if scenario is not None else D.Guards()).as_dict()
        guards.update({k: values[f"guards.{k}"] for k in guards
                       if values[f"guards.{k}"] is not None})
        return cls(
            kp=pick("kp", D.KP), kd=pick("kd", D.KD), ki=pick("ki", D.KI), dt=pick("dt", D.DT),
            w_t=pick("w_t", D.W_T), lambda0=pick("lambda0", D.LAMBDA0),
            feedforward=pick("feedforward", D.FEEDFORWARD),
            dynamics=pick("dynamics", D.DYNAMICS), safety=pick("safety", D.SAFETY),
            guards=guards, allow_unsafe_gains=bool(
                values["allow_unsafe_gains"]
                or (scenario is not None and scenario.allow_unsafe_gains)),
            momentum=_array(values["momentum"] or (
                scenario.momentum if scenario is not None else None)),
            posture=_array(values["posture"] or (
                scenario.posture if scenario is not None else None)),
            effort_limits=_array(values["effort_limits"]))

    def make_controller(self, robot: RobotModel) -> WorkspaceController:
        """
        Return the controller of this configuration for the model ``robot``.

        :raises ValueError: A ``GainError`` naming what the law refuses (Theorem 1 and others).
        """
        ctrl = WorkspaceController(
            robot, kp=self.kp, kd=self.kd, ki=self.ki, dt=self.dt, w_t=self.w_t,
            lambda0=self.lambda0, feedforward=self.feedforward, momentum=self.momentum,
            dynamics=self.dynamics, safety=self.safety, posture=self.posture,
            guards=dict(self.guards), allow_unsafe_gains=self.allow_unsafe_gains)
        if self.effort_limits is not None:
            ctrl.set_gains(effort_limits=self.effort_limits)
        return ctrl


class LiveGains:
    """
    The run-time parameters of a configured controller: checked, held, applied.

    A set is checked with the whole law (Theorem 1, limits) before it is accepted, held
    pending, and applied at the next control step (never between the halves of a step).

    :param ctrl: The configured controller.
    """

    def __init__(self, ctrl: WorkspaceController) -> None:
        self.ctrl = ctrl
        self.pending: set[str] = set()

    @staticmethod
    def gain_args(values: dict, names: tuple[str, ...] | set[str]) -> dict:
        """Return the parameters ``names`` of ``values`` as ``set_gains`` arguments."""
        return {k: scalar_or_list(values[k]) for k in names}

    def refusal(self, values: dict) -> str | None:
        """Return why the parameter values ``values`` are refused, or None."""
        unset = [k for k in LIVE_REQUIRED if not values[k]]
        if unset:
            return f"{', '.join(unset)}: a value is needed while configured (no unset)"
        try:
            self.ctrl.set_gains(**self.gain_args(values, LIVE), check_only=True)
        except ValueError as exc:  # GainError is a ValueError
            return str(exc)
        return None

    def changed(self, names: set[str]) -> None:
        """Hold the live parameters among ``names`` (changed at run time) for the next step."""
        self.pending |= names & set(LIVE)

    def apply(self, values: dict) -> list[str]:
        """Apply the pending parameters of ``values``; return their names (sorted)."""
        names = sorted(self.pending)
        if names:
            self.ctrl.set_gains(**self.gain_args(values, self.pending))
        self.pending = set()
        return names

    def in_use(self) -> dict[str, float | list[float]]:
        """Return the live parameters' values in use (to write back for ``ros2 param get``)."""
        c = self.ctrl
        values: dict[str, float | list[float]] = {
            k: [float(x) for x in np.diag(getattr(c, k))] for k in ("kp", "kd", "ki")}
        values.update(w_t=c.w_t, lambda0=c.lambda0,
                      effort_limits=[float(x) for x in c.tau_max])
        return values


@dataclass(frozen=True)
class SimulatorConfig:
    """The simulator node's run: the plant's model and start, periods, length, limit action."""

    robot: RobotModel
    phi0: np.ndarray
    dphi0: np.ndarray
    dt: float
    substep: float
    dynamics: str
    n_steps: int | None  # None: until stopped
    brake: bool  # a joint over its velocity limit: zero torque (else the run stops)

    @classmethod
    def from_params(cls, values: dict) -> SimulatorConfig:
        """
        Return the configuration of the parameter values ``values`` (and their scenario).

        :raises ValueError: A ``SpacemanipError`` naming the bad file, field or parameter.
        :raises OSError: An unreadable URDF or scenario file.
        """
        scenario = load_scenario_param(values)
        robot = load_model(values, scenario, "plant_masses", "plant")
        phi0, dphi0 = initial_state(values, robot, scenario)
        dt = from_scenario(values["dt"], scenario, "dt", D.DT)
        duration = from_scenario(values["duration"], scenario, "duration", 0.0)
        n_steps = int(round(duration / dt)) if duration > 0.0 else None
        action = values["limit_action"]
        return cls(robot=robot, phi0=phi0, dphi0=dphi0, dt=dt,
                   substep=from_scenario(values["substep"], scenario, "substep", D.SUBSTEP),
                   dynamics=from_scenario(values["dynamics"], scenario, "plant_dynamics",
                                          D.DYNAMICS), n_steps=n_steps,
                   brake=action == "brake" or (action is None and scenario is None
                                               and n_steps is None))

    def summary(self, mode: str, frames: str, tf: bool) -> str:
        """Return the configure line (``frames``: world -> base frame names)."""
        steps = self.n_steps if self.n_steps is not None else "unbounded"
        return (f"{self.robot.n_arm}-joint arm, dt={self.dt} s, mode={mode}, steps={steps}, "
                f"frames {frames}, TF {'on' if tf else 'off'}, velocity limit: "
                f"{'brake' if self.brake else 'stop'}")


def sensor_model(values: dict) -> SensorActuatorModel:
    """Return the measurement model of the ``measurement.*`` parameters."""
    return SensorActuatorModel(
        **{name: values[f"measurement.{name}"] for name in SIGMA_FIELDS},
        delay_steps=values["measurement.delay_steps"],
        torque_scale=tuple(values["measurement.torque_scale"] or ()),
        torque_bias=tuple(values["measurement.torque_bias"] or ()),
        seed=values["measurement.seed"])
