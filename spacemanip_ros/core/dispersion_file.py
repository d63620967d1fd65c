"""
Dispersion files (``config/campaigns/*.yaml``): loading and validation.

A file loads into a :class:`~.dispersion.DispersionSpec`; every error names the file, the key
and the value, and comes before any run.

File layout (every key optional except that distributions need their parameters)::

    name: ...                         description: ...
    nominal_plant: plant | controller # the model the link factors multiply (default: plant)
    success: {final_position_error: m, final_rotation_error: rad, max_torque: Nm,
              max_joint_speed: rad/s}           # all must hold, and the run must not stop early
    converge: {position_error: m, rotation_error: rad}   # thresholds of the time to converge
    links:                            # '*' = every link carrying mass; a link name overrides it
      '*': {mass_scale: D, inertia_scale: D, com_offset: D}   # com_offset per link axis [m],
                                                              # not on the base (refused there)
    initial_state: {base_linear_rate: D, base_angular_rate: D, joint_offset: D}
    sensors: {joint_position_sigma: D, ..., delay_steps: D, torque_scale: D, torque_bias: D}
    joints:                           # '*' = every arm joint; a joint name overrides it
      '*': {torque_scale: D, torque_bias: D, armature: D}     # gain, offset [Nm], kg m^2

with each ``D`` one of ``{dist: uniform, low: a, high: b}``, ``{dist: normal, mean: m, sigma:
s}`` (mean defaults to the nominal value: 1 for scales, 0 otherwise) or ``{dist: fixed, value:
v}``. Vectors (``com_offset``, rates, joint offsets) draw each component independently from
``D``.

The actuator fields are per joint: ``joints`` sizes them joint by joint (e.g. a shoulder drive's
offset ten times a wrist's); ``sensors.torque_scale`` / ``sensors.torque_bias`` are the
every-joint shorthand (``joints.'*'``), and giving a field in both places is refused. A drawn
``armature`` (the plant's rotor inertia, >= 0) replaces the scenario's ``plant.armature`` on
that joint; the controller's model never has it.

``nominal_plant`` says which of the scenario's two models the link dispersions are about:
``plant`` (its plant masses, e.g. Table 3: the truth dispersed) or ``controller`` (the
controller's estimate, e.g. Table 2: every plant within the factors of what the controller
believes, which is what "the controller is robust to +-20 %" means). The controller always keeps
its own model.
"""

from __future__ import annotations

import os

import numpy as np
import yaml

from .dispersion import JOINT_FIELDS, LINK_FIELDS, NOMINAL_PLANTS, DispersionSpec, Dist
from .errors import SpacemanipError
from .measurement import SIGMA_FIELDS
from .robot import RobotModel, config_path

INITIAL_FIELDS = ("base_linear_rate", "base_angular_rate", "joint_offset")
#: The actuator fields ``sensors`` also takes, as the every-joint shorthand of ``joints``.
SENSOR_JOINT_FIELDS = ("torque_scale", "torque_bias")
SENSOR_FIELDS = (*SIGMA_FIELDS, "delay_steps", *SENSOR_JOINT_FIELDS)
SUCCESS_FIELDS = ("final_position_error", "final_rotation_error", "max_torque",
                  "max_joint_speed")
CONVERGE_FIELDS = ("position_error", "rotation_error")
TOP_FIELDS = ("name", "description", "nominal_plant", "success", "converge", "links",
              "initial_state", "sensors", "joints")
#: Thresholds of the time to converge when the file gives none [m, rad].
DEFAULT_CONVERGE = {"position_error": 1e-3, "rotation_error": 1e-3}
_SCALES = ("mass_scale", "inertia_scale", "torque_scale")


class DispersionError(SpacemanipError):
    """A dispersion file that cannot be used; names the file, the key and the value."""

    def __init__(self, path: str, key: str, value: object, message: str) -> None:
        self.path, self.key, self.value = path, key, value
        super().__init__(f"{path}: {key} = {value!r}: {message}")


def _number(path: str, key: str, val: object) -> float:
    """Return a finite number; also ``1e-3`` written without a dot (a string to YAML 1.1)."""
    x = None
    if isinstance(val, (int, float)) and not isinstance(val, bool):
        x = float(val)
    elif isinstance(val, str):
        try:
            x = float(val)
        except ValueError:
            x = None
    if x is None or not np.isfinite(x):
        raise DispersionError(path, key, val, "expected a finite number")
    return x


def _dist(path: str, key: str, d: object, field_name: str) -> Dist:
    if not isinstance(d, dict) or "dist" not in d:
        raise DispersionError(path, key, d, "expected {dist: uniform|normal|fixed, ...}")
    kind = d["dist"]
    allowed = {"uniform": ("low", "high"), "normal": ("mean", "sigma"), "fixed": ("value",)}
    if kind not in allowed:
        raise DispersionError(path, f"{key}.dist", kind, "unknown distribution (uniform, "
                              "normal, fixed)")
    for k in d:
        if k != "dist" and k not in allowed[kind]:
            raise DispersionError(path, f"{key}.{k}", d[k], f"unknown key for {kind} "
                                  f"(allowed: {', '.join(allowed[kind])})")
    nominal = 1.0 if field_name in _SCALES else 0.0
    if kind == "uniform":
        for k in ("low", "high"):
            if k not in d:
                raise DispersionError(path, f"{key}.{k}", None, "missing")
        dist = Dist("uniform", _number(path, f"{key}.low", d["low"]),
                    _number(path, f"{key}.high", d["high"]))
        if dist.b < dist.a:
            raise DispersionError(path, f"{key}.high", d["high"], f"below low = {d['low']}")
    elif kind == "normal":
        if "sigma" not in d:
            raise DispersionError(path, f"{key}.sigma", None, "missing")
        dist = Dist("normal", _number(path, f"{key}.mean", d.get("mean", nominal)),
                    _number(path, f"{key}.sigma", d["sigma"]))
        if dist.b < 0.0:
            raise DispersionError(path, f"{key}.sigma", d["sigma"], "a standard deviation "
                                  "must be >= 0")
    else:
        if "value" not in d:
            raise DispersionError(path, f"{key}.value", None, "missing")
        dist = Dist("fixed", _number(path, f"{key}.value", d["value"]))
    _check_support(path, key, d, dist, field_name)
    return dist


def _check_support(path: str, key: str, d: dict, dist: Dist, field_name: str) -> None:
    """Refuse distributions whose draws the models cannot take (masses <= 0, sigma < 0)."""
    low = dist.a if dist.kind != "normal" else dist.a - 6.0 * dist.b
    if field_name in ("mass_scale", "inertia_scale") and not low > 0.0:
        raise DispersionError(path, key, d, "a scale must stay > 0 (normal: mean - 6 sigma)")
    if field_name == "armature" and not low >= 0.0:
        raise DispersionError(path, key, d, "a rotor inertia must stay >= 0 (normal: mean - 6 "
                              "sigma)")
    if field_name in SIGMA_FIELDS:
        if dist.kind == "normal":
            raise DispersionError(path, key, d, "a noise standard deviation takes fixed or "
                                  "uniform (a normal one could draw < 0)")
        if dist.a < 0.0:
            raise DispersionError(path, key, d, "a standard deviation must be >= 0")
    if field_name == "delay_steps" and (dist.kind == "normal" or dist.a < 0
                                        or int(dist.a) != dist.a or int(dist.b) != dist.b):
        raise DispersionError(path, key, d, "delay_steps takes fixed or uniform integers "
                              ">= 0 (control periods)")


def _mapping(path: str, key: str, val: object, allowed: tuple[str, ...]) -> dict:
    if val is None:
        return {}
    if not isinstance(val, dict):
        raise DispersionError(path, key, val, "expected a mapping")
    for k in val:
        if k not in allowed:
            where = f"{key}.{k}" if key else str(k)
            raise DispersionError(path, where, val[k],
                                  f"unknown key (known: {', '.join(allowed)})")
    return val


def _bounds(path: str, key: str, val: object, allowed: tuple[str, ...]) -> dict:
    out = {}
    for k, v in _mapping(path, key, val, allowed).items():
        x = _number(path, f"{key}.{k}", v)
        if not x > 0.0:
            raise DispersionError(path, f"{key}.{k}", v, "must be > 0")
        out[k] = x
    return out


def _nominal_plant(path: str, val: object) -> str:
    if val is None:
        return "plant"
    if val not in NOMINAL_PLANTS:
        raise DispersionError(path, "nominal_plant", val, "expected one of "
                              f"{', '.join(NOMINAL_PLANTS)} (the scenario model the link "
                              "factors multiply)")
    return str(val)


def resolve_path(name_or_path: str) -> str:
    """Return the file of a dispersion name (``config/campaigns/<name>.yaml``) or path."""
    if os.path.isfile(name_or_path):
        return name_or_path
    path = config_path("campaigns", f"{name_or_path}.yaml")
    if not os.path.isfile(path):
        raise DispersionError(str(name_or_path), "file", name_or_path,
                              "no such dispersion file or name")
    return path


def load_dispersions(name_or_path: str, robot: RobotModel) -> DispersionSpec:
    """
    Load and validate a dispersion file against the plant's ``robot``.

    The link names are checked against ``robot``; the scenario's plant and controller models
    come from one URDF, so they have the same links.

    :raises DispersionError: For an unknown key or link, a bad distribution or bound, naming the
        file, the key and the value (before any run).
    """
    path = resolve_path(name_or_path)
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        raise DispersionError(path, "yaml", None, str(exc)) from exc
    doc = _mapping(path, "", doc if doc is not None else {}, TOP_FIELDS)
    links_doc = _mapping(path, "links", doc.get("links"), ("*", *robot.body_names))
    links: dict = {}
    wildcard = _mapping(path, "links.*", links_doc.get("*"), LINK_FIELDS)
    base_links = {n for n in robot.body_names if robot.links[n].body == 0}
    for link in robot.body_names:
        own = _mapping(path, f"links.{link}", links_doc.get(link), LINK_FIELDS)
        if link in base_links and "com_offset" in own:
            raise DispersionError(path, f"links.{link}.com_offset", own["com_offset"],
                                  "the base's centre of mass is the origin of the base "
                                  "coordinates (eq. 130), so an offset would move the measured "
                                  "base pose, not only the mass (disperse the other links' "
                                  "centres of mass, or sensors.base_position_sigma)")
        fields = {}
        for name in LINK_FIELDS:
            if name in own:
                fields[name] = _dist(path, f"links.{link}.{name}", own[name], name)
            elif name in wildcard and not (name == "com_offset" and link in base_links):
                fields[name] = _dist(path, f"links.*.{name}", wildcard[name], name)
        if fields:
            links[link] = fields
    initial = {k: _dist(path, f"initial_state.{k}", v, k) for k, v in
               _mapping(path, "initial_state", doc.get("initial_state"), INITIAL_FIELDS).items()}
    sensors = {k: _dist(path, f"sensors.{k}", v, k) for k, v in
               _mapping(path, "sensors", doc.get("sensors"), SENSOR_FIELDS).items()}
    joints = _joints(path, doc.get("joints"), robot.arm_joint_names,
                     {k: sensors.pop(k) for k in SENSOR_JOINT_FIELDS if k in sensors})
    converge = dict(DEFAULT_CONVERGE)
    converge.update(_bounds(path, "converge", doc.get("converge"), CONVERGE_FIELDS))
    return DispersionSpec(
        path=os.path.abspath(path),
        name=str(doc.get("name", os.path.splitext(os.path.basename(path))[0])),
        description=str(doc.get("description", "")), links=links, initial=initial,
        sensors=sensors, success=_bounds(path, "success", doc.get("success"), SUCCESS_FIELDS),
        converge=converge, arm_joint_names=tuple(robot.arm_joint_names),
        base_order=tuple(robot.base_order),
        nominal_plant=_nominal_plant(path, doc.get("nominal_plant")), joints=joints)


def _joints(path: str, val: object, joint_names: list[str], every_joint: dict) -> dict:
    """
    Return ``{field: (Dist per arm joint)}`` from the ``joints`` section.

    ``every_joint`` holds the fields ``sensors`` gave for all joints; a field given there and
    in ``joints`` is refused. A joint's own entry overrides ``'*'``. A joint left out gets the
    nominal gain 1 and offset 0 (a fixed draw, no randomness), and no armature entry (None: it
    keeps the plant's).
    """
    doc = _mapping(path, "joints", val, ("*", *joint_names))
    own = {j: _mapping(path, f"joints.{j}", doc.get(j), JOINT_FIELDS) for j in ("*", *joint_names)}
    out = {}
    for name in JOINT_FIELDS:
        where = [j for j in own if name in own[j]]
        if name in every_joint and where:
            raise DispersionError(path, f"joints.{where[0]}.{name}", own[where[0]][name],
                                  f"also given as sensors.{name} (the every-joint shorthand): "
                                  "give it in one place")
        default = every_joint.get(name)
        if "*" in where:
            default = _dist(path, f"joints.*.{name}", own["*"][name], name)
        dists = tuple(_dist(path, f"joints.{j}.{name}", own[j][name], name) if name in own[j]
                      else default for j in joint_names)
        if any(d is not None for d in dists):  # an undispersed joint keeps its nominal
            nominal = None if name == "armature" else Dist(
                "fixed", 1.0 if name == "torque_scale" else 0.0)
            out[name] = tuple(nominal if d is None else d for d in dists)
    return out

