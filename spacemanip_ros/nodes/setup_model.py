"""
Resolution of the model-related node parameters.

A scenario supplies defaults, explicit parameters override them. Shared by the simulator,
trajectory and controller nodes (the parameters themselves: ``shared_params``). No ROS here.
"""

from __future__ import annotations

import numpy as np

import spacemanip_ros as sm
from spacemanip_ros.core.robot import RobotModel
from spacemanip_ros.core.scenario import Scenario, load_scenario


def from_scenario(value: object, scenario: Scenario | None, attr: str,
                  fallback: object) -> object:
    """
    Return a parameter's value, else the scenario's ``attr``, else ``fallback``.

    The one rule of every parameter that defaults to the scenario's value: such a parameter
    is declared without a value ("unset", None); a set value always wins, also one that
    equals a former sentinel (``duration:=0.0`` runs until stopped, even with a scenario).
    """
    if value is not None:
        return value
    return getattr(scenario, attr) if scenario is not None else fallback


def load_scenario_param(values: dict) -> Scenario | None:
    """Return the scenario named by the ``scenario`` parameter, or None."""
    name = values.get("scenario") or ""
    return load_scenario(name) if name else None


def load_model(values: dict, scenario: Scenario | None, masses_key: str,
               role: str) -> RobotModel:
    """
    Return the robot model from the parameters, falling back on the scenario.

    :param masses_key: Name of the masses parameter (``plant_masses``/``controller_masses``).
    :param role: ``"plant"`` or ``"controller"`` (which scenario model is the fallback; the
        ``<role>_armature`` parameter, else the scenario's, gives the rotor inertia).
    """
    masses = values.get(masses_key) or None
    armature = values.get(f"{role}_armature") or None
    explicit = values["robot_description"] or values["urdf_path"] or values["output_frame"]
    if scenario is not None and not explicit and masses is None and armature is None:
        return scenario.plant_robot() if role == "plant" else scenario.controller_robot()
    if armature is None and scenario is not None:
        armature = scenario.plant_armature if role == "plant" else scenario.controller_armature
    if masses is None:
        if scenario is not None:
            masses = scenario.plant_masses if role == "plant" else scenario.controller_masses
        else:
            masses = "table3" if role == "plant" else None
    urdf_path = values["urdf_path"] or (scenario.urdf_path if scenario is not None else None)
    output_frame = values["output_frame"] or (
        scenario.output_frame if scenario is not None else None)
    return sm.load_robot(urdf_path=None if values["robot_description"] else urdf_path,
                         output_frame=output_frame, masses=masses,
                         urdf_xml=values["robot_description"] or None, armature=armature)


def _angles(values: dict, key: str, n: int, fallback: np.ndarray) -> np.ndarray:
    deg, rad = values.get(f"{key}_deg"), values.get(key)
    for arr, scale in ((deg, np.pi / 180.0), (rad, 1.0)):
        if arr:
            if len(arr) != n:
                raise ValueError(f"parameter '{key}{'_deg' if arr is deg else ''}' = {arr}: "
                                 f"needs {n} numbers")
            return np.asarray(arr, dtype=float) * scale
    return fallback


#: The paper's arm joints and its section-10 posture (deg): the start without a scenario.
PAPER_ARM_JOINTS = ("shoulder_z", "shoulder_y", "shoulder_x", "elbow_x", "wrist_z", "wrist_y",
                    "wrist_x")
PAPER_ARM_DEG = (0.0, 0.0, 60.0, -90.0, 0.0, 0.0, 0.0)


def default_arm(robot: RobotModel) -> np.ndarray:
    """
    Return the arm's start without a scenario or arm parameters [rad].

    The paper's arm starts in its section-10 posture (elbow bent, far from the straight,
    singular zero configuration at full reach); another arm at zero.
    """
    if tuple(robot.arm_joint_names) == PAPER_ARM_JOINTS:
        return np.radians(PAPER_ARM_DEG)
    return np.zeros(robot.n_arm)


def initial_state(values: dict, robot: RobotModel,
                  scenario: Scenario | None) -> tuple[np.ndarray, np.ndarray]:
    """
    Return ``(phi0, dphi0)`` from the initial-state parameters and the scenario.

    Parameters take precedence over the scenario, part by part (base, arm, rates): the
    scenario's value of a part is used (and must fit the model) only where no parameter is set.
    """
    n, m = robot.n_dof, robot.n_arm
    phi, dphi = np.zeros(n), np.zeros(n)
    phi[6:] = default_arm(robot)
    for part, key, sl in (("phi", "arm", slice(6, n)), ("dphi", "arm_rate", slice(6, n)),
                          ("phi", "base", slice(0, 6)), ("dphi", "base_rate", slice(0, 6))):
        arr = phi if part == "phi" else dphi
        if scenario is not None and not (values.get(key) or values.get(f"{key}_deg")):
            src = scenario.phi0 if part == "phi" else scenario.dphi0
            if key.startswith("arm") and src.shape != (n,):  # the base's six always fit
                raise ValueError(f"scenario initial state has {src.size} coordinates, the model "
                                 f"{n}: set the parameter '{key}' (or '{key}_deg') for this "
                                 "model")
            arr[sl] = src[sl]
    phi[6:] = _angles(values, "arm", m, phi[6:])
    dphi[6:] = _angles(values, "arm_rate", m, dphi[6:])
    for key, arr in (("base", phi), ("base_rate", dphi)):
        if values.get(key):
            arr[:6] = values[key]
    return phi, dphi


def urdf_text(values: dict, robot: RobotModel) -> str:
    """Return the URDF in use: the ``robot_description`` parameter, else the model's file."""
    if values["robot_description"]:
        return values["robot_description"]
    with open(robot.urdf_path, encoding="utf-8") as f:
        return f.read()
