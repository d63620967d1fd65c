"""
Dispersions: what is uncertain in a campaign, the draws of one run and the models they give.

What is uncertain and how it is distributed is a validated :class:`DispersionSpec`; a run's
draws give its plant, initial state and sensor models.

The controller keeps the scenario's nominal model: only the plant (masses, inertias, centres of
mass), the initial state and the sensor/actuator models between them are dispersed. The mass
properties are drawn about one of the scenario's two models (``nominal_plant``): its plant
(``"plant"``, e.g. Table 3 for 10.2.1: a dispersion about the truth) or its controller
(``"controller"``, e.g. Table 2: every plant within the factors of the estimate).

Run ``i`` of a campaign with seed ``S`` draws from ``numpy.random.SeedSequence(S,
spawn_key=(i,))`` — what ``SeedSequence(S).spawn(N)[i]`` gives, without depending on ``N`` — in
a fixed order (links in chain order, then the initial state, then the sensors' noise and delay,
then the actuators' gain, offset and armature, each joint by joint), so a draw depends only on
``(S, i)``: not on the worker, the engine or the order runs are computed in.

The file format and its validation: :mod:`.dispersion_file`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from .closed_loop import ClosedLoopResult, run_closed_loop, sample_run
from .control import WorkspaceController
from .kinematics import forward_kinematics
from .measurement import SIGMA_FIELDS, SensorActuator, SensorActuatorModel
from .plant import Plant
from .robot import RobotModel, load_robot
from .scenario import Scenario

LINK_FIELDS = ("mass_scale", "inertia_scale", "com_offset")
#: Per-joint actuator fields (file key ``joints``): gain, offset [Nm], rotor inertia [kg m^2].
JOINT_FIELDS = ("torque_scale", "torque_bias", "armature")
#: The scenario models a file's link dispersions can be about (key ``nominal_plant``).
NOMINAL_PLANTS = ("plant", "controller")
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


@dataclass(frozen=True)
class Dist:
    """One distribution of a dispersed quantity: its ``kind`` and parameters ``a, b``.

    ``uniform`` (a = low, b = high), ``normal`` (a = mean, b = sigma), ``fixed`` (a = value).
    """

    kind: str
    a: float
    b: float = 0.0

    def draw(self, rng: np.random.Generator, size: int | None = None) -> float | np.ndarray:
        """Draw one value (or ``size`` independent values); ``fixed`` consumes no randomness."""
        if self.kind == "uniform":
            return rng.uniform(self.a, self.b, size)
        if self.kind == "normal":
            return rng.normal(self.a, self.b, size)
        return self.a if size is None else np.full(size, self.a)


@dataclass(frozen=True)
class DispersionSpec:
    """A validated dispersion file, resolved against the plant's robot model."""

    path: str
    name: str
    description: str
    links: dict  # link -> {field: Dist}, links in chain order
    initial: dict  # field -> Dist
    sensors: dict  # field -> Dist (noise, delay)
    success: dict  # field -> bound
    converge: dict  # field -> threshold
    arm_joint_names: tuple[str, ...]
    base_order: tuple[str, ...]
    nominal_plant: str = "plant"  # one of NOMINAL_PLANTS: the model the link factors multiply
    joints: dict = field(default_factory=dict)  # JOINT_FIELDS name -> (n_arm,) Dist | None

    def draw(self, seed: int, index: int) -> Draw:
        """Return the draw of run ``index`` of a campaign with ``seed`` (depends on both only)."""
        rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))
        n = len(self.arm_joint_names)
        d = Draw(index=int(index), phi0_offset=np.zeros(6 + n), dphi0_offset=np.zeros(6 + n),
                 base_order=self.base_order, arm_joint_names=self.arm_joint_names)
        for link, fields in self.links.items():
            for name in LINK_FIELDS:
                if name in fields:
                    val = fields[name].draw(rng, 3 if name == "com_offset" else None)
                    getattr(d, name)[link] = (np.asarray(val, dtype=float) if name == "com_offset"
                                              else float(val))
        for name, sl, size in (("base_linear_rate", slice(0, 3), 3),
                               ("base_angular_rate", slice(3, 6), 3),
                               ("joint_offset", None, n)):
            if name in self.initial:
                val = np.asarray(self.initial[name].draw(rng, size), dtype=float)
                if sl is None:
                    d.phi0_offset[6:6 + n] = val
                else:
                    d.dphi0_offset[sl] = val
        sensor: dict = {}
        for name in SIGMA_FIELDS:
            if name in self.sensors:
                sensor[name] = float(self.sensors[name].draw(rng))
        if "delay_steps" in self.sensors:
            dist = self.sensors["delay_steps"]
            sensor["delay_steps"] = (int(rng.integers(int(dist.a), int(dist.b) + 1))
                                     if dist.kind == "uniform" else int(dist.a))
        for name in ("torque_scale", "torque_bias"):  # joint by joint, in chain order
            if name in self.joints:
                sensor[name] = tuple(float(dist.draw(rng)) for dist in self.joints[name])
        if "armature" in self.joints:
            d.armature = {j: float(dist.draw(rng)) for j, dist in
                          zip(self.arm_joint_names, self.joints["armature"], strict=True)
                          if dist is not None}
        if self.sensors or self.joints:
            sensor["seed"] = int(rng.integers(2 ** 63 - 1))
        d.sensor = SensorActuatorModel(**sensor)
        return d


@dataclass
class Draw:
    """The values drawn for one run (nominal where nothing is dispersed)."""

    index: int
    mass_scale: dict = field(default_factory=dict)  # link -> factor
    inertia_scale: dict = field(default_factory=dict)  # link -> factor
    com_offset: dict = field(default_factory=dict)  # link -> (3,) [m], link frame
    armature: dict = field(default_factory=dict)  # joint -> plant rotor inertia [kg m^2]
    phi0_offset: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n_dof,) + phi0
    dphi0_offset: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n_dof,) + dphi0
    sensor: SensorActuatorModel = field(default_factory=SensorActuatorModel)
    base_order: tuple[str, ...] = ()
    arm_joint_names: tuple[str, ...] = ()

    @property
    def changes_plant(self) -> bool:
        """True when a mass, an inertia, a centre of mass or an armature is drawn."""
        return (any(v != 1.0 for v in self.mass_scale.values())
                or any(v != 1.0 for v in self.inertia_scale.values())
                or any(np.any(v != 0.0) for v in self.com_offset.values())
                or bool(self.armature))

    def values(self) -> dict:
        """Return the drawn values as flat named columns (in draw order)."""
        out: dict = {}
        for name in LINK_FIELDS:
            for link, val in getattr(self, name).items():
                if name == "com_offset":
                    out.update({f"com_offset.{link}.{ax}": float(v)
                                for ax, v in zip("xyz", val, strict=True)})
                else:
                    out[f"{name}.{link}"] = val
        for i, tok in enumerate(self.base_order):
            if self.dphi0_offset[i] != 0.0:
                out[f"base_rate.{tok}"] = float(self.dphi0_offset[i])
        for j, name in enumerate(self.arm_joint_names):
            if self.phi0_offset[6 + j] != 0.0:
                out[f"joint_offset.{name}"] = float(self.phi0_offset[6 + j])
        s = self.sensor
        for name in (*SIGMA_FIELDS, "delay_steps"):
            out[f"sensors.{name}"] = float(getattr(s, name))
        for name in ("torque_scale", "torque_bias"):
            for j, val in enumerate(getattr(s, name)):
                out[f"{name}.{self.arm_joint_names[j]}"] = val
        out.update({f"armature.{j}": v for j, v in self.armature.items()})
        out["sensors.seed"] = int(s.seed)
        return out


# ---- applying a draw -------------------------------------------------------------------------

def dispersed_urdf(nominal: RobotModel, draw: Draw) -> str:
    """
    Return the URDF of the plant ``nominal`` with the draw's mass properties in ``<inertial>``.

    The draw's masses, inertias and centres of mass are written into its ``<inertial>`` elements:
    masses as the nominal model carries them (e.g. Table 3's) times the mass scale; inertias
    scaled with the nominal mass, as eq. 129 implies, times the inertia scale; CoM origins moved
    by the offset, in the link frame.
    """
    root = ET.parse(nominal.urdf_path).getroot()
    for link in root.findall("link"):
        name = link.get("name")
        inertial = link.find("inertial")
        if inertial is None or name not in nominal.links:
            continue
        mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
        m_file = float(mass_el.get("value"))
        m_nominal = float(nominal.links[name].mass)
        mass_el.set("value", repr(m_nominal * draw.mass_scale.get(name, 1.0)))
        ratio = m_nominal / m_file
        s_inertia = draw.inertia_scale.get(name, 1.0)
        for key in _INERTIA_KEYS:
            val = float(inertia_el.get(key, "0"))
            inertia_el.set(key, repr(val * ratio * s_inertia))
        if name in draw.com_offset:
            origin = inertial.find("origin")
            if origin is None:
                origin = ET.SubElement(inertial, "origin")
            xyz = np.array([float(s) for s in origin.get("xyz", "0 0 0").split()])
            origin.set("xyz", " ".join(repr(float(v)) for v in xyz + draw.com_offset[name]))
    return ET.tostring(root, encoding="unicode")


def nominal_plant_robot(scenario: Scenario, nominal_plant: str = "plant") -> RobotModel:
    """
    Return the model a draw's mass properties are applied to.

    :param nominal_plant: ``"plant"``: the scenario's plant model (its true masses);
        ``"controller"``: the controller's model (its estimate).
    :raises ValueError: For another name.
    """
    if nominal_plant == "plant":
        return scenario.plant_robot()
    if nominal_plant == "controller":
        return scenario.controller_robot()
    raise ValueError(f"nominal_plant must be one of {', '.join(NOMINAL_PLANTS)}, got "
                     f"{nominal_plant!r}")


def dispersed_robot(nominal: RobotModel, draw: Draw) -> RobotModel:
    """
    Return the plant model of a draw (``nominal`` itself when the draw leaves it unchanged).

    The draw's armature replaces the nominal's on the joints it names; the others keep the
    nominal's (e.g. the scenario's ``plant.armature``).
    """
    if not draw.changes_plant:
        return nominal
    armature = dict(zip(nominal.arm_joint_names, nominal.joint_armature, strict=True))
    armature.update(draw.armature)
    return load_robot(urdf_path=nominal.urdf_path, output_frame=nominal.output_frame,
                      base_order=nominal.base_order, urdf_xml=dispersed_urdf(nominal, draw),
                      armature=armature)


def initial_state(scenario: Scenario, draw: Draw) -> tuple[np.ndarray, np.ndarray]:
    """Return the draw's ``(phi0, dphi0)``: the scenario's plus the drawn offsets."""
    if not (np.any(draw.phi0_offset) or np.any(draw.dphi0_offset)):
        return scenario.phi0.copy(), scenario.dphi0.copy()
    return scenario.phi0 + draw.phi0_offset, scenario.dphi0 + draw.dphi0_offset


def run_draw(scenario: Scenario, draw: Draw, n_steps: int | None = None,
             trajectories: dict | None = None, nominal_plant: str = "plant",
             controller: WorkspaceController | None = None,
             ) -> tuple[ClosedLoopResult, RobotModel]:
    """
    Run a scenario offline with a draw (as :func:`run_scenario`).

    The run has the dispersed plant (on the scenario's plant route) and initial state, the
    draw's sensor and actuator models and the scenario's nominal controller.

    The trajectory starts at the output pose of the draw's true initial state (the controller's
    kinematics), as the trajectory node does with the initial-state parameters.

    :param n_steps: Control periods to run (None: the scenario's).
    :param trajectories: A cache ``{(start pose bytes, steps): References}`` of the sampled
        trajectories shared by the runs of one scenario (None: sample afresh).
    :param nominal_plant: The model the draw's mass properties multiply
        (:func:`nominal_plant_robot`).
    :param controller: The controller to run (None: a fresh ``scenario.make_controller()``).
    :returns: The closed-loop arrays and the plant model they ran on.
    """
    robot = dispersed_robot(nominal_plant_robot(scenario, nominal_plant), draw)
    phi0, dphi0 = initial_state(scenario, draw)
    plant = Plant(robot, phi0, dphi0, scenario.substep, dynamics=scenario.plant_dynamics)
    g_start = forward_kinematics(scenario.controller_robot(), phi0)
    steps = scenario.n_steps if n_steps is None else n_steps
    traj = scenario.make_trajectory(g_start)
    if trajectories is not None:
        key = (g_start.tobytes(), steps)
        if key not in trajectories:
            trajectories[key] = sample_run(traj, scenario.dt, steps)
        traj = trajectories[key]
    sensor = SensorActuator(draw.sensor, robot) if draw.sensor.active else None
    ctrl = scenario.make_controller() if controller is None else controller
    result = run_closed_loop(plant, ctrl, traj, scenario.dt, steps, scenario.name, sensor)
    return result, robot
