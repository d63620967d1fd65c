"""
The paper's free-floating space manipulator as a MuJoCo model, built from its URDF.

An outside plant: this module does not use ``spacemanip_ros``. It reads the package's URDF
(``config/robots/paper_arm.urdf``) and scenario file with the standard library and PyYAML,
writes an MJCF model (base: a free body without gravity; the URDF's revolute joints as hinges;
fixed joints as welded child bodies; a massless leaf link as a site) and integrates it with
MuJoCo's RK4.

Conventions kept from the plant contract (``docs/plant_contract.md``): the base frame is at the
base's centre of mass, the base twist is the body twist ``[v; w]`` in base axes. MuJoCo's free
joint velocity is ``[linear velocity of the body origin in world axes; angular velocity in
body axes]``, so only the linear part needs rotating.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import yaml

#: Table 3 of the paper: the plant's true masses [kg] by URDF link (inertias scale with mass).
TABLE3_MASSES = {
    "base_link": 228.91,
    "shoulder_z_link": 0.442,
    "shoulder_y_link": 0.408,
    "shoulder_x_link": 0.443,
    "link1": 2.215,
    "link2": 2.367,
    "wrist_z_link": 0.0881,
    "wrist_y_link": 0.119,
    "wrist_x_link": 0.0891,
    "end_effector": 0.585,
}
MASS_TABLES: dict[str, Mapping[str, float]] = {"table2": {}, "table3": TABLE3_MASSES}
HINGE_TYPES = ("revolute", "continuous")


def _floats(text: str | None, default: str) -> np.ndarray:
    """Return the numbers of a URDF attribute (``"0 0.5 0.5"``), or of ``default`` if absent."""
    return np.array([float(v) for v in (text or default).split()])


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """Return the rotation of URDF fixed-axis roll, pitch, yaw: ``Rz(y) Ry(p) Rx(r)``."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _quat(R: np.ndarray) -> np.ndarray:
    """Return MuJoCo's ``(w, x, y, z)`` quaternion of a rotation matrix."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _vec_text(v: Sequence[float]) -> str:
    """Return a vector as MJCF text, every digit kept."""
    return " ".join(repr(float(x)) for x in v)


def _inertial(link: ET.Element, scale_to: float | None) -> ET.Element:
    """
    Return the MJCF ``<inertial>`` of a URDF link, its mass replaced by ``scale_to`` if given.

    The inertia is rotated into the link frame (``fullinertia`` carries no orientation) and
    scaled with the mass, as eq. (129) of the paper implies.
    """
    el = link.find("inertial")
    origin = el.find("origin")
    xyz = _floats(None if origin is None else origin.get("xyz"), "0 0 0")
    rpy = _floats(None if origin is None else origin.get("rpy"), "0 0 0")
    mass = float(el.find("mass").get("value"))
    i = {k: float(el.find("inertia").get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]],
                        [i["ixz"], i["iyz"], i["izz"]]])
    R = _rpy_matrix(rpy)
    factor = 1.0 if scale_to is None else scale_to / mass
    full = factor * R @ inertia @ R.T
    return ET.Element("inertial", pos=_vec_text(xyz), mass=repr(mass * factor),
                      fullinertia=_vec_text([full[0, 0], full[1, 1], full[2, 2], full[0, 1],
                                             full[0, 2], full[1, 2]]))


def _add_child(body: ET.Element, joint: ET.Element, links: dict[str, ET.Element],
               children: dict[str, list[ET.Element]], masses: Mapping[str, float]) -> None:
    """Add the URDF ``joint``'s child link (and its subtree) under the MJCF ``body``."""
    name, jtype = joint.get("name"), joint.get("type")
    child = joint.find("child").get("link")
    origin = joint.find("origin")
    pos = _floats(None if origin is None else origin.get("xyz"), "0 0 0")
    rot = _rpy_matrix(_floats(None if origin is None else origin.get("rpy"), "0 0 0"))
    if links[child].find("inertial") is None:
        if jtype != "fixed" or children[child]:
            raise ValueError(f"link '{child}': a massless link must be a fixed leaf (a site)")
        ET.SubElement(body, "site", name=child, pos=_vec_text(pos), quat=_vec_text(_quat(rot)))
        return
    sub = ET.SubElement(body, "body", name=child, pos=_vec_text(pos), quat=_vec_text(_quat(rot)))
    if jtype in HINGE_TYPES:
        axis_el = joint.find("axis")  # URDF's default axis is x
        axis = _floats(None if axis_el is None else axis_el.get("xyz"), "1 0 0")
        ET.SubElement(sub, "joint", name=name, type="hinge", axis=_vec_text(axis))
    elif jtype != "fixed":
        raise ValueError(f"joint '{name}': type '{jtype}' is not supported by this example")
    if joint.find("dynamics") is not None:
        raise ValueError(f"joint '{name}': <dynamics> is not modelled by this example")
    sub.append(_inertial(links[child], masses.get(child)))
    for j in children[child]:
        _add_child(sub, j, links, children, masses)


def mjcf_from_urdf(urdf_path: str, masses: Mapping[str, float], timestep: float) -> str:
    """
    Return the MJCF text of a URDF serial arm on a free-floating base, in orbit (no gravity).

    :param masses: ``{link: kg}`` replacing the URDF's masses (inertias scaled alike).
    :param timestep: MuJoCo's RK4 step [s].
    :raises ValueError: For a URDF this example does not model (base CoM off its frame,
        unsupported joint, joint dynamics), naming the link or joint.
    """
    robot = ET.parse(urdf_path).getroot()
    links = {el.get("name"): el for el in robot.findall("link")}
    children: dict[str, list[ET.Element]] = {n: [] for n in links}
    has_parent = set()
    for j in robot.findall("joint"):
        children[j.find("parent").get("link")].append(j)
        has_parent.add(j.find("child").get("link"))
    (base,) = set(links) - has_parent
    origin = links[base].find("inertial/origin")
    if origin is not None and np.any(_floats(origin.get("xyz"), "0 0 0") != 0.0):
        raise ValueError(f"link '{base}': the base frame must be at its centre of mass")
    mj = ET.Element("mujoco", model=robot.get("name", "robot"))
    ET.SubElement(mj, "compiler", angle="radian", inertiafromgeom="false")
    option = ET.SubElement(mj, "option", timestep=repr(timestep), integrator="RK4",
                           gravity="0 0 0")
    ET.SubElement(option, "flag", contact="disable")
    body = ET.SubElement(ET.SubElement(mj, "worldbody"), "body", name=base)
    ET.SubElement(body, "freejoint", name="base_free")
    body.append(_inertial(links[base], masses.get(base)))
    for j in children[base]:
        _add_child(body, j, links, children, masses)
    return ET.tostring(mj, encoding="unicode")


def arm_joint_names(urdf_path: str) -> tuple[str, ...]:
    """Return the URDF's revolute joints in chain (file) order, the command's order."""
    robot = ET.parse(urdf_path).getroot()
    return tuple(j.get("name") for j in robot.findall("joint") if j.get("type") in HINGE_TYPES)


def _euler_zyx(angles: Sequence[float]) -> np.ndarray:
    """Return ``Rz(a) Ry(b) Rx(c)`` of the base rotations about z, y, x (paper's order)."""
    a, b, c = angles
    return _rpy_matrix(np.array([c, b, a]))


def base_body_twist(rot_zyx: Sequence[float], trans_rate_zyx: Sequence[float],
                    rot_rate_zyx: Sequence[float]) -> np.ndarray:
    """
    Return the base body twist ``[v; w]`` of the paper's base coordinate rates.

    The base coordinates are translations along z, y, x, then rotations about z, y, x
    (``R = Rz Ry Rx``): the spatial angular velocity is ``dz e_z + dy Rz e_y + dx Rz Ry e_x``,
    the body twist is both velocities in base axes.
    """
    a, b, _ = rot_zyx
    Rz, Rzy = _euler_zyx([a, 0.0, 0.0]), _euler_zyx([a, b, 0.0])
    da, db, dc = rot_rate_zyx
    w_s = da * np.array([0.0, 0.0, 1.0]) + db * Rz[:, 1] + dc * Rzy[:, 0]
    R = _euler_zyx(rot_zyx)
    v_s = np.asarray(trans_rate_zyx, dtype=float)[::-1]
    return np.concatenate([R.T @ v_s, R.T @ w_s])


@dataclass(frozen=True)
class InitialState:
    """A scenario's initial state: base pose and body twist, arm angles and rates."""

    base_position: np.ndarray  # (3,) world
    base_rotation: np.ndarray  # (3, 3) world <- base
    base_twist: np.ndarray  # (6,) body twist [v; w] in base axes
    arm_q: np.ndarray  # (n_arm,) rad
    arm_dq: np.ndarray  # (n_arm,) rad/s


@dataclass(frozen=True)
class Scenario:
    """What the plant takes from a package scenario file: robot, masses, period, start."""

    urdf_path: str
    masses: Mapping[str, float]
    dt: float
    duration: float
    initial: InitialState


def load_scenario(path: str) -> Scenario:
    """Read a package scenario file (``config/scenarios/*.yaml``) as plain numbers."""
    with open(path, encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    s = doc["initial_state"]
    rot = np.radians(s["base_rotation_deg"])
    initial = InitialState(
        base_position=np.asarray(s["base_translation"], dtype=float)[::-1],
        base_rotation=_euler_zyx(rot),
        base_twist=base_body_twist(rot, s["base_translation_rate"], s["base_rotation_rate"]),
        arm_q=np.radians(s["arm_deg"]), arm_dq=np.radians(s["arm_rate_deg"]))
    config_dir = os.path.dirname(os.path.dirname(os.path.abspath(path)))
    return Scenario(urdf_path=os.path.join(config_dir, doc["robot"]["urdf"]),
                    masses=MASS_TABLES[doc["plant"]["masses"]], dt=float(doc["controller"]["dt"]),
                    duration=float(doc["duration"]), initial=initial)


class MujocoPlant:
    """
    The MuJoCo model of a URDF arm on a free-floating base, stepped with zero-order hold.

    :param urdf_path: The robot.
    :param masses: ``{link: kg}`` replacing the URDF's masses (e.g. :data:`TABLE3_MASSES`).
    :param timestep: MuJoCo's RK4 step [s]; a control period is a whole number of them.
    """

    def __init__(self, urdf_path: str, masses: Mapping[str, float], timestep: float) -> None:
        self.model = mujoco.MjModel.from_xml_string(mjcf_from_urdf(urdf_path, masses, timestep))
        self.data = mujoco.MjData(self.model)
        self.joint_names = arm_joint_names(urdf_path)
        ids = [self.model.joint(n).id for n in self.joint_names]
        self._qpos = np.array([self.model.jnt_qposadr[i] for i in ids])
        self._dof = np.array([self.model.jnt_dofadr[i] for i in ids])
        self._base = self.model.jnt_bodyid[self.model.joint("base_free").id]

    @property
    def time(self) -> float:
        """Return the simulated time [s]."""
        return float(self.data.time)

    def set_state(self, initial: InitialState) -> None:
        """Set the base pose and body twist and the arm's angles and rates; time 0."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:3] = initial.base_position
        self.data.qpos[3:7] = _quat(initial.base_rotation)
        self.data.qvel[:3] = initial.base_rotation @ initial.base_twist[:3]
        self.data.qvel[3:6] = initial.base_twist[3:]
        self.data.qpos[self._qpos] = initial.arm_q
        self.data.qvel[self._dof] = initial.arm_dq
        mujoco.mj_forward(self.model, self.data)

    def step(self, tau: Sequence[float], dt: float) -> None:
        """Apply the arm torques ``tau`` (URDF joint order) for ``dt`` seconds, held."""
        n = round(dt / self.model.opt.timestep)
        if abs(n * self.model.opt.timestep - dt) > 1e-12 * dt:
            raise ValueError(f"dt {dt} s is not a multiple of the timestep")
        self.data.qfrc_applied[:] = 0.0
        self.data.qfrc_applied[self._dof] = tau
        mujoco.mj_step(self.model, self.data, nstep=n)
        mujoco.mj_kinematics(self.model, self.data)

    def arm_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the arm joints' angles and rates, URDF order."""
        return self.data.qpos[self._qpos].copy(), self.data.qvel[self._dof].copy()

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the base CoM position in world and its orientation ``(x, y, z, w)``."""
        w, x, y, z = self.data.qpos[3:7]
        return self.data.qpos[:3].copy(), np.array([x, y, z, w])

    def base_twist(self) -> np.ndarray:
        """Return the base body twist ``[v; w]`` in base axes (REP 105)."""
        R = self.data.xmat[self._base].reshape(3, 3)
        return np.concatenate([R.T @ self.data.qvel[:3], self.data.qvel[3:6]])

    def site_pose(self, name: str) -> np.ndarray:
        """Return the (4, 4) pose in world of the site ``name`` (a massless URDF link)."""
        g = np.eye(4)
        g[:3, :3] = self.data.site(name).xmat.reshape(3, 3)
        g[:3, 3] = self.data.site(name).xpos
        return g
