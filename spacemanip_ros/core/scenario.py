"""
Scenario files (``config/scenarios/*.yaml``): initial state, trajectory, gains, masses, times.

Every field is validated on load; errors name the file, the field (its key path) and the value.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
import yaml

from . import control_defaults as D
from .control import WorkspaceController, as_gain, check_gains
from .control_defaults import Guards, guards_from
from .errors import ScenarioError, URDFError
from .robot import (
    DEFAULT_OUTPUT_FRAME,
    DEFAULT_URDF,
    MASS_VARIANTS,
    RobotModel,
    config_path,
    load_robot,
)
from .terms import DYNAMICS
from .trajectory import Hold, Trajectory, Trapezoid


@dataclass
class Scenario:
    """A closed-loop run: plant and controller models, initial state, trajectory, gains."""

    name: str
    source_path: str
    urdf_path: str
    output_frame: str
    plant_masses: str | dict | None
    controller_masses: str | dict | None
    substep: float
    dt: float
    kp: np.ndarray
    kd: np.ndarray
    ki: np.ndarray
    w_t: float
    lambda0: float
    feedforward: str
    momentum: np.ndarray | None
    dynamics: str
    plant_dynamics: str
    phi0: np.ndarray
    dphi0: np.ndarray
    trajectory: dict
    duration: float
    description: str = ""
    allow_unsafe_gains: bool = False
    safety: str = D.SAFETY
    guards: Guards = field(default_factory=Guards)
    #: The plant's rotor (reflected) inertia per joint ``{joint: kg m^2}`` (key
    #: ``plant.armature``; None: none).
    plant_armature: dict | None = None
    #: The controller's estimate of it (key ``controller.armature``; None: the model has none,
    #: so a plant armature is then all model error).
    controller_armature: dict | None = None
    #: The posture ``q_c`` of the null-space posture task (eq. R1) [rad] (key
    #: ``controller.posture`` or ``controller.posture_deg``; None: the first measured joints).
    posture: np.ndarray | None = None
    _robots: dict = field(default_factory=dict, repr=False)

    def _robot(self, masses: str | dict | None, armature: dict | None = None) -> RobotModel:
        key = repr((masses, armature))
        if key not in self._robots:
            self._robots[key] = load_robot(self.urdf_path, self.output_frame, masses,
                                           armature=armature)
        return self._robots[key]

    def plant_robot(self) -> RobotModel:
        """Return the plant's model (the 'true' masses and the drives' rotor inertia)."""
        return self._robot(self.plant_masses, self.plant_armature)

    def controller_robot(self) -> RobotModel:
        """Return the controller's model (the estimated masses and rotor inertia)."""
        return self._robot(self.controller_masses, self.controller_armature)

    def make_trajectory(self, g_start: np.ndarray) -> Trajectory:
        """Return the scenario's trajectory starting at the output pose ``g_start``."""
        spec = self.trajectory
        if spec["type"] == "hold":
            return Hold(g_start)
        c = spec.get("time_scale", 1.0)  # s(c t): times / c, accelerations * c^2
        back = spec.get("return_time")
        return Trapezoid(g_start, spec["linear_accel"] * c * c, spec["angular_accel"] * c * c,
                         spec["accel_time"] / c, spec["blend_time"] / c, spec["cruise_time"] / c,
                         None if back is None else back / c)

    def make_controller(self, **overrides: object) -> WorkspaceController:
        """Return a fresh controller with the scenario's gains (keyword overrides allowed)."""
        kwargs = {"kp": self.kp, "kd": self.kd, "ki": self.ki, "dt": self.dt, "w_t": self.w_t,
                      "lambda0": self.lambda0, "feedforward": self.feedforward,
                      "momentum": self.momentum, "dynamics": self.dynamics, "safety": self.safety,
                      "guards": self.guards, "allow_unsafe_gains": self.allow_unsafe_gains,
                      "posture": self.posture}
        kwargs.update(overrides)
        return WorkspaceController(self.controller_robot(), **kwargs)

    @property
    def n_steps(self) -> int:
        """Number of control steps ``K = round(duration / dt)``."""
        return int(round(self.duration / self.dt))


def _get(d: dict, key: str, path: str, where: str, default: object = KeyError) -> object:
    if key not in d:
        if default is KeyError:
            raise ScenarioError(path, f"{where}.{key}".lstrip("."), "missing")
        return default
    return d[key]


def _section(doc: dict, key: str, path: str, required: bool = True) -> dict:
    """Return the top-level mapping ``key`` ({} when optional and absent)."""
    val = _get(doc, key, path, "", KeyError if required else {})
    if not isinstance(val, dict):
        raise ScenarioError(path, key, f"expected a mapping, got {val!r}")
    return val


def _text(val: object, path: str, name: str, what: str, empty_ok: bool = False) -> str:
    if not isinstance(val, str) or not (val or empty_ok):
        raise ScenarioError(path, name, f"expected {what}, got {val!r}")
    return val


def _flag(val: object, path: str, name: str) -> bool:
    if not isinstance(val, bool):
        raise ScenarioError(path, name, f"expected true or false, got {val!r}")
    return val


def _vec(val: object, n: int, path: str, name: str) -> np.ndarray:
    try:
        arr = np.asarray(val, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(path, name, f"expected {n} numbers, got {val!r}") from exc
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ScenarioError(path, name, f"expected {n} finite numbers, got {val!r}")
    return arr


def _angles(d: dict, key: str, n: int, path: str, where: str) -> np.ndarray:
    """Read ``key`` (radians) or ``key_deg`` (degrees); exactly one of them, default zeros."""
    has_rad, has_deg = key in d, f"{key}_deg" in d
    if has_rad and has_deg:
        raise ScenarioError(path, f"{where}.{key}", f"give {key} or {key}_deg, not both")
    if has_deg:
        return np.deg2rad(_vec(d[f"{key}_deg"], n, path, f"{where}.{key}_deg"))
    return _vec(d.get(key, [0.0] * n), n, path, f"{where}.{key}")


def _positive(val: object, path: str, name: str, allow_zero: bool = False) -> float:
    try:
        if isinstance(val, bool):  # YAML's yes/no/on/off: not a number here
            raise TypeError(val)
        x = float(val)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(path, name, f"expected a number, got {val!r}") from exc
    if not np.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ScenarioError(path, name, f"must be {'>= 0' if allow_zero else '> 0'}, got {x}")
    return x


def _masses(val: object, path: str, name: str) -> str | dict | None:
    if val is None or isinstance(val, dict):  # a mapping's links and kg: checked by load_robot
        return val
    if isinstance(val, str) and val in MASS_VARIANTS:
        return val
    raise ScenarioError(path, name, f"unknown mass variant {val!r} (known: {sorted(MASS_VARIANTS)}"
                        " or a mapping link -> kg)")


def load_scenario(name_or_path: str) -> Scenario:
    """
    Load a scenario by name (``config/scenarios/<name>.yaml``) or path.

    :raises ScenarioError: For a missing or invalid field, naming the file, the field's key path
        and the value; also when the URDF, output frame or a mass table cannot give the plant's
        and the controller's models (the URDF's error, naming the link or joint, follows).
    """
    path = name_or_path
    if not os.path.isfile(path):
        path = config_path("scenarios", f"{name_or_path}.yaml")
    if not os.path.isfile(path):
        raise ScenarioError(str(name_or_path), "file", "no such scenario file or name")
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        raise ScenarioError(path, "yaml", str(exc)) from exc
    if not isinstance(doc, dict):
        raise ScenarioError(path, "(top level)", f"expected a mapping, got {doc!r:.80}")

    robot_d = _section(doc, "robot", path, required=False)
    urdf = _text(_get(robot_d, "urdf", path, "robot", DEFAULT_URDF), path, "robot.urdf",
                 "a URDF path (a string)")
    urdf_path = urdf if os.path.isabs(urdf) else config_path(urdf)
    if not os.path.isfile(urdf_path):
        raise ScenarioError(path, "robot.urdf", f"no such file {urdf_path!r} (from {urdf!r})")
    output_frame = _text(_get(robot_d, "output_frame", path, "robot", DEFAULT_OUTPUT_FRAME),
                         path, "robot.output_frame", "a link name (a string)")
    plant_d = _section(doc, "plant", path, required=False)
    ctrl_d = _section(doc, "controller", path)
    init_d = _section(doc, "initial_state", path)
    traj_d = _section(doc, "trajectory", path)

    mom = _get(ctrl_d, "momentum", path, "controller", "estimate")
    momentum = None if mom == "estimate" else _vec(mom, 6, path, "controller.momentum")
    raw = {k: _get(ctrl_d, k, path, "controller") for k in ("kp", "kd", "ki")}
    kp, kd, ki = (_gain(val, path, f"controller.{k}") for k, val in raw.items())
    allow_unsafe = _flag(ctrl_d.get("allow_unsafe_gains", False), path,
                         "controller.allow_unsafe_gains")
    gains = ", ".join(f"controller.{k}" for k in raw)
    given = "given " + ", ".join(f"{k}={val!r}" for k, val in raw.items())
    try:
        problems = check_gains(kp, kd, ki)
    except np.linalg.LinAlgError as exc:  # e.g. 1e308 and 5e-324 overflow the eigenvalues
        raise ScenarioError(path, gains, f"Theorem 1's conditions cannot be evaluated ({exc}), "
                            f"{given}") from exc
    if problems and not allow_unsafe:
        raise ScenarioError(path, gains, "; ".join(problems) + f", {given} (set "
                            "controller.allow_unsafe_gains: true to override)")

    translation = _vec(init_d.get("base_translation", [0.0] * 3), 3, path,
                       "initial_state.base_translation")
    translation_rate = _vec(init_d.get("base_translation_rate", [0.0] * 3), 3, path,
                            "initial_state.base_translation_rate")
    rotation = _angles(init_d, "base_rotation", 3, path, "initial_state")
    rotation_rate = _angles(init_d, "base_rotation_rate", 3, path, "initial_state")
    scen = Scenario(
        name=_text(doc.get("name", os.path.splitext(os.path.basename(path))[0]), path, "name",
                   "a name (a string)"),
        description=_text(doc.get("description", ""), path, "description", "a string", True),
        source_path=os.path.abspath(path), urdf_path=urdf_path, output_frame=output_frame,
        plant_masses=_masses(plant_d.get("masses"), path, "plant.masses"),
        plant_armature=_armature(plant_d.get("armature"), path, "plant.armature"),
        controller_masses=_masses(ctrl_d.get("masses"), path, "controller.masses"),
        controller_armature=_armature(ctrl_d.get("armature"), path, "controller.armature"),
        substep=_positive(plant_d.get("substep", D.SUBSTEP), path, "plant.substep"),
        plant_dynamics=_dynamics(plant_d.get("dynamics", D.DYNAMICS), path, "plant.dynamics"),
        dt=_positive(_get(ctrl_d, "dt", path, "controller"), path, "controller.dt"),
        kp=kp, kd=kd, ki=ki,
        w_t=_positive(ctrl_d.get("w_t", D.W_T), path, "controller.w_t"),
        lambda0=_positive(ctrl_d.get("lambda0", D.LAMBDA0), path, "controller.lambda0", True),
        feedforward=_feedforward(ctrl_d.get("feedforward", D.FEEDFORWARD), path),
        momentum=momentum,
        dynamics=_dynamics(ctrl_d.get("dynamics", D.DYNAMICS), path, "controller.dynamics"),
        safety=_safety(ctrl_d.get("safety", D.SAFETY), path),
        guards=_guards(ctrl_d.get("guards"), path),
        phi0=np.concatenate([translation, rotation, np.zeros(0)]),
        dphi0=np.concatenate([translation_rate, rotation_rate]),
        trajectory={}, duration=_positive(_get(doc, "duration", path, ""), path, "duration"),
        allow_unsafe_gains=allow_unsafe)
    if scen.safety == "on" and not scen.dt * scen.guards.integral_leak <= 1.0:
        # The controller's own check (S2), here naming the scenario's fields.
        raise ScenarioError(path, "controller.dt", f"{scen.dt!r} s with controller.guards."
                            f"integral_leak = {scen.guards.integral_leak!r} 1/s: the frozen "
                            "integral's decay per step integral_leak * dt must be <= 1")
    robot = _load_robots(scen, path)
    if "posture" in ctrl_d or "posture_deg" in ctrl_d:
        scen.posture = _angles(ctrl_d, "posture", robot.n_arm, path, "controller")
    arm = _angles(init_d, "arm", robot.n_arm, path, "initial_state")
    arm_rate = _angles(init_d, "arm_rate", robot.n_arm, path, "initial_state")
    scen.phi0 = np.concatenate([scen.phi0, arm])
    scen.dphi0 = np.concatenate([scen.dphi0, arm_rate])
    scen.trajectory = _trajectory_spec(traj_d, path)
    return scen


def _gain(val: object, path: str, name: str) -> np.ndarray:
    try:
        return as_gain(val, name)
    except (TypeError, ValueError) as exc:  # GainError is a ValueError
        raise ScenarioError(path, name, f"expected a number, 6 numbers or a 6x6 matrix, got "
                            f"{val!r}") from exc


def _feedforward(val: object, path: str) -> str:
    if val not in ("corrected", "paper"):
        raise ScenarioError(path, "controller.feedforward",
                            f"must be 'corrected' or 'paper', got {val!r}")
    return str(val)


def _load_robots(scen: Scenario, path: str) -> RobotModel:
    """
    Load the controller's and the plant's models now: both are needed to run.

    A bad URDF, output frame or mass table is so refused on load, naming the scenario field.

    :returns: The controller's model.
    """
    for role, masses, armature in (("plant", scen.plant_masses, scen.plant_armature),
                                   ("controller", scen.controller_masses,
                                    scen.controller_armature)):
        try:
            scen._robot(masses, armature)
        except URDFError as exc:
            field = (f"{role}.masses" if exc.what.startswith("masses") else f"{role}.armature"
                     if exc.what.startswith("armature") else "robot.output_frame"
                     if exc.what.startswith("output frame") else "robot.urdf")
            raise ScenarioError(path, field, str(exc)) from exc
    return scen.controller_robot()


def _armature(val: object, path: str, name: str) -> dict | None:
    """Return ``plant.armature`` / ``controller.armature`` as ``{joint: kg m^2}``.

    The values are checked by ``load_robot``.
    """
    if val is None:
        return None
    if not isinstance(val, dict):
        raise ScenarioError(path, name, f"expected a mapping {{joint: kg m^2}}, got {val!r}")
    return dict(val)


def _dynamics(val: object, path: str, name: str) -> str:
    if val not in DYNAMICS:
        raise ScenarioError(path, name, f"must be one of {', '.join(DYNAMICS)}, got {val!r}")
    return str(val)


def _safety(val: object, path: str) -> str:
    # YAML 1.1 reads a bare on/off as a boolean: accept both spellings.
    val = {True: "on", False: "off"}.get(val, val) if isinstance(val, bool) else val
    if val not in D.SAFETY_CHOICES:
        raise ScenarioError(path, "controller.safety", f"must be 'on' or 'off', got {val!r}")
    return str(val)


def _guards(val: object, path: str) -> Guards:
    if val is not None and not isinstance(val, dict):
        raise ScenarioError(path, "controller.guards",
                            f"expected a mapping name -> value, got {val!r}")
    try:
        return guards_from(val)
    except (TypeError, ValueError) as exc:  # GainError is a ValueError
        raise ScenarioError(path, "controller.guards", str(exc)) from exc


def _trajectory_spec(d: dict, path: str) -> dict:
    kind = _get(d, "type", path, "trajectory")
    if kind == "hold":
        return {"type": "hold"}
    if kind != "trapezoid":
        raise ScenarioError(path, "trajectory.type", f"unknown type {kind!r} (trapezoid, hold)")
    spec = {
        "type": "trapezoid",
        "linear_accel": _vec(_get(d, "linear_accel", path, "trajectory"), 3, path,
                             "trajectory.linear_accel"),
        "angular_accel": _vec(_get(d, "angular_accel", path, "trajectory"), 3, path,
                              "trajectory.angular_accel"),
        "accel_time": _positive(_get(d, "accel_time", path, "trajectory"), path,
                                "trajectory.accel_time"),
        "blend_time": _positive(d.get("blend_time", 0.0), path, "trajectory.blend_time", True),
        "cruise_time": _positive(d.get("cruise_time", 0.0), path, "trajectory.cruise_time",
                                 True),
        "return_time": (None if d.get("return_time") is None else
                        _positive(d["return_time"], path, "trajectory.return_time")),
        "time_scale": _positive(d.get("time_scale", 1.0), path, "trajectory.time_scale"),
    }
    out_bound = 2.0 * (spec["accel_time"] + spec["blend_time"]) + spec["cruise_time"]
    if spec["return_time"] is not None and spec["return_time"] < out_bound:
        raise ScenarioError(path, "trajectory.return_time", f"must be >= the out-bound duration "
                            f"{out_bound:g} s, got {spec['return_time']:g}")
    return spec
