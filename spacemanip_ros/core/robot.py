"""
Robot model of a free-floating space manipulator, built from URDF (paper §3, §10.1).

The model is constant once built (a Pinocchio-style ``Model``): twists at the zero
configuration, rigid bodies (fixed joints merged) with their inertias in body frames at the
centres of mass aligned with the world frame at the zero configuration (eq. 130), and the
number of coordinates preceding each body (``l_k``).

URDF is parsed with the standard library's ``xml.etree.ElementTree``: the PyPI ROS wheels
ship no URDF parser (urdfdom is C++), and this package must validate every field itself to
report errors that name the file and the link or joint.
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from .errors import URDFError
from .lie import hat3, rot_from_rpy

PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _config_dir() -> str:
    """Return the package's ``config/`` folder (source tree or installed share/)."""
    candidates = [os.path.join(os.path.dirname(PACKAGE_DIR), "config")]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(os.path.join(get_package_share_directory("spacemanip_ros"), "config"))
    except (ImportError, LookupError, OSError):  # no ament index outside ROS: source tree
        pass
    for c in candidates:
        if os.path.isdir(os.path.join(c, "robots")):
            return c
    raise FileNotFoundError("spacemanip_ros config/ folder not found (looked in "
                            + ", ".join(candidates) + ")")


def config_path(*parts: str) -> str:
    """Return the path of a file under the package's ``config/`` folder."""
    return os.path.join(_config_dir(), *parts)


DEFAULT_URDF = "robots/paper_arm.urdf"
DEFAULT_OUTPUT_FRAME = "ee_output"
#: The paper's base coordinates: translations along z, y, x, then rotations about z, y, x.
PAPER_BASE_ORDER = ("tz", "ty", "tx", "rz", "ry", "rx")
#: Table 3: the true masses of the plant in section 10.2, by URDF link name.
TABLE3_TRUE_MASSES = {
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
MASS_VARIANTS = {"table2": None, "table3": TABLE3_TRUE_MASSES}

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class LinkInfo:
    """A URDF link: the body it belongs to and its frame relative to that body's frame."""

    name: str
    body: int
    g_body_link: np.ndarray  # (4, 4) link frame in the body frame
    mass: float
    box_size: np.ndarray | None  # (3,) visual box size (x, y, z), if any
    g_link_visual: np.ndarray  # (4, 4) visual origin in the link frame
    parent: str | None = None  # the URDF parent link (None: the root)
    joint: str | None = None  # the URDF joint from the parent (None: the root)


@dataclass(frozen=True)
class RobotModel:
    """
    Constant model of base + serial arm.

    Bodies are the rigid groups left after merging fixed joints; body 0 is the base.
    """

    urdf_path: str
    output_frame: str
    base_order: tuple[str, ...]
    n_dof: int
    n_arm: int
    arm_joint_names: tuple[str, ...]
    body_names: tuple[str, ...]  # URDF links carrying mass, in chain order
    xi: np.ndarray  # (n_dof, 6) twists [v; w] at the zero configuration, spatial frame
    body_groups: tuple[tuple[str, ...], ...]  # URDF links of each rigid body
    body_l: np.ndarray  # (n_bodies,) number of coordinates preceding each body (l_k)
    body_g0: np.ndarray  # (n_bodies, 4, 4) g_sk(0), eq. (130)
    body_D: np.ndarray  # (n_bodies, 6, 6) D_k, eq. (30), body frame at the CoM
    out_l: int  # number of coordinates preceding the output frame
    out_g0: np.ndarray  # (4, 4) g_sN(0)
    effort_limits: np.ndarray  # (n_arm,) |tau| bounds from <limit effort>
    velocity_limits: np.ndarray  # (n_arm,) |dq| bounds from <limit velocity>
    joint_damping: np.ndarray  # (n_arm,) viscous damping from <dynamics damping>
    joint_friction: np.ndarray  # (n_arm,) Coulomb friction from <dynamics friction>
    joint_armature: np.ndarray  # (n_arm,) rotor (reflected) inertia, load_robot(armature=...)
    links: dict = field(repr=False)  # name -> LinkInfo
    base_rot_index: int = 4  # coordinate whose ±pi/2 makes the Euler base singular

    @property
    def n_bodies(self) -> int:
        """Number of rigid bodies (base included) after merging fixed joints."""
        return len(self.body_groups)

    @property
    def total_mass(self) -> float:
        """Total mass of the system."""
        return float(self.body_D[:, 0, 0].sum())


def _floats(text: str | None, n: int, path: str, what: str, default: str) -> np.ndarray:
    try:
        vals = [float(s) for s in (text if text is not None else default).split()]
    except ValueError as exc:
        raise URDFError(path, what, f"cannot read numbers from {text!r}") from exc
    if len(vals) != n:
        raise URDFError(path, what, f"expected {n} numbers, got {text!r}")
    if not all(map(math.isfinite, vals)):
        raise URDFError(path, what, f"non-finite value in {text!r}")
    return np.array(vals)


def _origin(elem: ET.Element | None, path: str, what: str) -> np.ndarray:
    g = np.eye(4)
    if elem is None:
        return g
    g[:3, 3] = _floats(elem.get("xyz"), 3, path, what + " origin xyz", "0 0 0")
    rpy = _floats(elem.get("rpy"), 3, path, what + " origin rpy", "0 0 0")
    if rpy.any():  # rot_from_rpy of zeros is the identity exactly
        g[:3, :3] = rot_from_rpy(rpy)
    return g


def _read_inertial(link: ET.Element, path: str) -> tuple[float, np.ndarray, np.ndarray] | None:
    """Return (mass, CoM pose in link frame, 3x3 inertia in the CoM frame) or None."""
    name = link.get("name")
    inertial = link.find("inertial")
    if inertial is None:
        return None
    what = f"link '{name}'"
    mass_el = inertial.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        raise URDFError(path, what, "inertial has no <mass value=...>")
    mass = float(_floats(mass_el.get("value"), 1, path, what + " mass", "")[0])
    if mass <= 0.0:
        raise URDFError(path, what, f"non-positive mass {mass}")
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        raise URDFError(path, what, "inertial has no <inertia>")
    vals = {}
    for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
        raw = inertia_el.get(key, "0")
        vals[key] = float(_floats(raw, 1, path, f"{what} inertia {key}", "0")[0])
    inertia = np.array([[vals["ixx"], vals["ixy"], vals["ixz"]],
                        [vals["ixy"], vals["iyy"], vals["iyz"]],
                        [vals["ixz"], vals["iyz"], vals["izz"]]])
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] <= 0.0:
        raise URDFError(path, what, f"inertia not positive definite (eigenvalues {eig})")
    return mass, _origin(inertial.find("origin"), path, what + " inertial"), inertia


def _read_box(link: ET.Element, path: str) -> tuple[np.ndarray | None, np.ndarray]:
    visual = link.find("visual")
    if visual is None:
        return None, np.eye(4)
    box = visual.find("geometry/box")
    size = None if box is None else _floats(box.get("size"), 3, path,
                                             f"link '{link.get('name')}' visual box", "")
    return size, _origin(visual.find("origin"), path, f"link '{link.get('name')}' visual")


def _unit_axis(joint: ET.Element, path: str) -> np.ndarray:
    what = f"joint '{joint.get('name')}'"
    axis_el = joint.find("axis")
    axis = _floats(None if axis_el is None else axis_el.get("xyz"), 3, path, what + " axis",
                   "1 0 0")
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12:
        raise URDFError(path, what, "zero axis")
    if abs(norm - 1.0) > 1e-6:
        raise URDFError(path, what, f"axis {axis.tolist()} is not a unit vector (norm {norm:.6g})")
    return axis


def _screws(kind: str, w: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Twist of a 1-DOF screw: revolute ``[-w x r; w]`` or prismatic ``[w; 0]``."""
    if kind == "r":
        return np.concatenate([-np.cross(w, r), w])
    return np.concatenate([w, np.zeros(3)])


def _order_screws(order: tuple[str, ...], R: np.ndarray, r: np.ndarray) -> list[np.ndarray]:
    """Screws of a 6-DOF (floating) joint at pose (R, r), in the given coordinate order."""
    return [_screws("r" if tok[0] == "r" else "p", R[:, _AXES[tok[1]]], r) for tok in order]


def _validate_order(order: tuple[str, ...], path: str) -> None:
    if sorted(order) != sorted(PAPER_BASE_ORDER):
        raise URDFError(path, "base_order",
                        f"{order} is not a permutation of {PAPER_BASE_ORDER}")


@dataclass
class _Tree:
    """The parsed URDF: links and joints by name, parent/child relations, the root link."""

    links: dict[str, ET.Element]
    children_of: dict[str, list[ET.Element]]
    parent_of: dict[str, ET.Element]
    root_link: str


@dataclass
class _Chain:
    """
    Link poses at the zero configuration (base-link frame), coordinates and screws.

    Also the arm joints' limits, ``<dynamics>`` and (set from ``load_robot``'s argument) armature.
    """

    link_pose: dict[str, np.ndarray]
    link_l: dict[str, int]  # number of coordinates preceding each link
    group_of: dict[str, str]  # link -> head link of its rigid group
    visit_order: list[str]
    screws: list[np.ndarray] = field(default_factory=list)  # base-link frame
    names: list[str] = field(default_factory=list)
    effort: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    damping: list[float] = field(default_factory=list)
    friction: list[float] = field(default_factory=list)
    armature: np.ndarray = field(default_factory=lambda: np.zeros(0))


def load_robot(urdf_path: str | None = None, output_frame: str | None = None,
               masses: dict | str | None = None, base_order: tuple[str, ...] | None = None,
               urdf_xml: str | None = None,
               armature: Mapping[str, float] | Sequence[float] | None = None) -> RobotModel:
    """
    Build the robot model from a URDF file (or string), paper §3 and §10.1.

    Steps: read the XML, parse the link/joint tree, find the base, walk the serial chain
    (screws, limits, ``<dynamics>``), check it is serial, merge fixed-joint links into rigid
    bodies, express everything in the world frame at the base's centre of mass (eq. 130).

    :param urdf_path: URDF file; None → the paper's robot ``config/robots/paper_arm.urdf``.
    :param output_frame: Link name of the controlled output frame; None → ``ee_output``.
    :param masses: Per-link mass overrides ``{link: kg}`` (inertia scaled with mass, as
        eq. 129 implies), or a variant name: ``"table2"`` (as in the file) or ``"table3"``
        (the paper's true plant masses).
    :param base_order: The six base coordinates, a permutation of ``tx ty tz rx ry rz``;
        None → the paper's ``(tz, ty, tx, rz, ry, rx)``.
    :param urdf_xml: URDF text (as a ``robot_description`` parameter carries it) instead of a
        file; ``urdf_path`` is then only used in error messages.
    :param armature: Rotor (reflected) inertia of the arm joints, ``I_rotor N^2`` in kg m^2
        (kg for a prismatic joint), as MuJoCo's ``armature``: ``{joint: value}`` (joints not
        named get 0) or one value per arm joint in chain order; None → zeros. It is added to
        the joints' diagonal of ``bar M`` (see :func:`~spacemanip_ros.core.dynamics.add_armature`).
    :raises URDFError: For any field that cannot be used, naming the file and link/joint.
    """
    if urdf_xml is None:
        urdf_path = urdf_path or config_path(DEFAULT_URDF)
        try:
            with open(urdf_path, encoding="utf-8") as f:
                urdf_xml = f.read()
        except OSError as exc:
            raise URDFError(str(urdf_path), "file", f"cannot read: {exc.strerror}") from exc
    path = str(urdf_path or "<robot_description>")
    output_frame = output_frame or DEFAULT_OUTPUT_FRAME
    order = tuple(base_order) if base_order is not None else PAPER_BASE_ORDER
    _validate_order(order, path)
    masses = _mass_overrides(masses, path)
    tree = _parse_tree(urdf_xml, path)
    unknown_masses = set(masses or {}) - set(tree.links)
    if unknown_masses:
        raise URDFError(path, "masses", f"unknown link(s) {sorted(unknown_masses)}")
    base_link = _base_link(tree)
    chain = _walk_chain(tree, base_link, order, path)
    chain.armature = _armature(armature, chain.names, path)
    heads = _rigid_groups(tree, chain, path)
    if output_frame not in tree.links or output_frame not in chain.link_pose:
        raise URDFError(path, f"output frame '{output_frame}'", "unknown link "
                        f"(known: {sorted(chain.link_pose)})")
    robot = _assemble(tree, chain, heads, base_link, masses, order, output_frame, urdf_path,
                      path)
    for arr in (robot.xi, robot.body_l, robot.body_g0, robot.body_D, robot.out_g0,
                robot.effort_limits, robot.velocity_limits, robot.joint_damping,
                robot.joint_friction, robot.joint_armature):
        arr.setflags(write=False)
    return robot


def _mass_overrides(masses: dict | str | None, path: str) -> dict | None:
    """Resolve a mass variant name to its ``{link: kg}`` table; check a given table's values."""
    if isinstance(masses, str):
        if masses not in MASS_VARIANTS:
            raise URDFError(path, "masses", f"unknown mass variant '{masses}' "
                            f"(known: {sorted(MASS_VARIANTS)})")
        return MASS_VARIANTS[masses]
    for link, kg in (masses or {}).items():
        if isinstance(kg, bool) or not isinstance(kg, Real) or not 0.0 < kg < np.inf:
            raise URDFError(path, f"masses[{link!r}]", f"expected a positive, finite mass in "
                            f"kg, got {kg!r}")
    return masses


def _armature(armature: Mapping[str, float] | Sequence[float] | None, names: list[str],
              path: str) -> np.ndarray:
    """
    Return the arm joints' armature, shape (n_arm,), from a ``{joint: value}`` or a sequence.

    :raises URDFError: For an unknown joint, a sequence of the wrong length, or a value that is
        not a non-negative finite number (naming the joint and the value).
    """
    if armature is None:
        return np.zeros(len(names))
    if isinstance(armature, Mapping):
        unknown = sorted(set(armature) - set(names))
        if unknown:
            raise URDFError(path, "armature", f"unknown joint(s) {unknown} (arm joints: "
                            f"{names})")
        values = [armature.get(name, 0.0) for name in names]
    elif isinstance(armature, str | bytes) or not isinstance(armature, Sequence | np.ndarray):
        raise URDFError(path, "armature", "expected {joint: kg m^2} or one value per arm "
                        f"joint, got {armature!r}")
    elif len(armature) != len(names):
        raise URDFError(path, "armature", f"expected {len(names)} values (one per arm joint "
                        f"{names}), got {len(armature)}")
    else:
        values = list(armature)
    for name, val in zip(names, values, strict=True):
        if isinstance(val, bool) or not isinstance(val, Real) or not 0.0 <= val < np.inf:
            raise URDFError(path, f"armature[{name!r}]", "expected a non-negative, finite "
                            f"inertia in kg m^2, got {val!r}")
    return np.array(values, dtype=float)


def _parse_tree(urdf_xml: str, path: str) -> _Tree:
    """Parse the XML into links and joints; check names, references and the single root."""
    try:
        root = ET.fromstring(urdf_xml)
    except ET.ParseError as exc:
        raise URDFError(path, "xml", str(exc)) from exc
    if root.tag != "robot":
        raise URDFError(path, "xml", f"root element is <{root.tag}>, expected <robot>")
    links = {}
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise URDFError(path, "link", "a <link> has no name")
        if name in links:
            raise URDFError(path, f"link '{name}'", "defined twice")
        links[name] = el
    children_of: dict[str, list[ET.Element]] = {n: [] for n in links}
    parent_of: dict[str, ET.Element] = {}
    for el in root.findall("joint"):
        what = f"joint '{el.get('name')}'"
        p_el, c_el = el.find("parent"), el.find("child")
        if p_el is None or c_el is None:
            raise URDFError(path, what, "needs <parent link=...> and <child link=...>")
        parent, child = p_el.get("link"), c_el.get("link")
        for ln in (parent, child):
            if ln not in links:
                raise URDFError(path, what, f"refers to unknown link '{ln}'")
        if child in parent_of:
            raise URDFError(path, f"link '{child}'", "has two parent joints: not a tree")
        parent_of[child] = el
        children_of[parent].append(el)
    roots = [n for n in links if n not in parent_of]
    if len(roots) != 1:
        raise URDFError(path, "tree", f"expected one root link, found {roots}")
    return _Tree(links, children_of, parent_of, roots[0])


def _base_link(tree: _Tree) -> str:
    """
    Return the base link: the root, or the child of a 'world' root.

    An inertia-less root joined by one floating joint is a 'world' frame: use its child.
    """
    root_children = tree.children_of[tree.root_link]
    if (tree.links[tree.root_link].find("inertial") is None and len(root_children) == 1
            and root_children[0].get("type") == "floating"):
        return root_children[0].find("child").get("link")
    return tree.root_link


def _joint_screws(j: ET.Element, g: np.ndarray, order: tuple[str, ...],
                  path: str) -> list[tuple[str, np.ndarray]]:
    """Return ``(coordinate name, screw)`` of joint ``j`` at pose ``g`` (none if fixed)."""
    jname, jtype = j.get("name"), j.get("type")
    R, r = g[:3, :3], g[:3, 3]
    if jtype in ("revolute", "continuous"):
        return [(jname, _screws("r", R @ _unit_axis(j, path), r))]
    if jtype == "prismatic":
        return [(jname, _screws("p", R @ _unit_axis(j, path), r))]
    if jtype == "planar":
        n = R @ _unit_axis(j, path)
        e1 = np.cross(n, [1.0, 0, 0])
        if np.linalg.norm(e1) < 1e-6:
            e1 = np.cross(n, [0, 1.0, 0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        # As eq. (12) for SE(2): rotation first, then translations along y and x.
        return [(jname + "_rot", _screws("r", n, r)), (jname + "_y", _screws("p", e2, r)),
                (jname + "_x", _screws("p", e1, r))]
    if jtype == "floating":
        return [(f"{jname}_{tok}", s)
                for tok, s in zip(order, _order_screws(order, R, r), strict=True)]
    if jtype != "fixed":
        raise URDFError(path, f"joint '{jname}'", f"unsupported joint type '{jtype}'")
    return []


def _walk_chain(tree: _Tree, base_link: str, order: tuple[str, ...], path: str) -> _Chain:
    """
    Walk the tree from the base, collecting the chain.

    The chain holds each link's pose at the zero configuration (relative to the base link
    frame), the coordinates preceding it, the screws, limits and ``<dynamics>``.
    """
    chain = _Chain({base_link: np.eye(4)}, {base_link: 6}, {base_link: base_link}, [])
    stack = [base_link]
    while stack:
        name = stack.pop()
        chain.visit_order.append(name)
        moving = [j for j in tree.children_of[name] if j.get("type") != "fixed"]
        if len(moving) > 1:
            raise URDFError(path, f"link '{name}'",
                            "has more than one moving child joint: not a serial chain "
                            f"({[j.get('name') for j in moving]})")
        for j in tree.children_of[name]:
            child = j.find("child").get("link")
            g = chain.link_pose[name] @ _origin(j.find("origin"), path,
                                                f"joint '{j.get('name')}'")
            chain.link_pose[child] = g
            new = _joint_screws(j, g, order, path)
            damping, friction = _dynamics(j, path) if new else (0.0, 0.0)
            for sub_name, s in new:
                chain.names.append(sub_name)
                chain.screws.append(s)
                chain.effort.append(_limit(j, "effort", path))
                chain.speed.append(_limit(j, "velocity", path))
                chain.damping.append(damping)
                chain.friction.append(friction)
            chain.group_of[child] = child if new else chain.group_of[name]
            chain.link_l[child] = 6 + len(chain.screws) if new else chain.link_l[name]
            stack.append(child)
    return chain


def _rigid_groups(tree: _Tree, chain: _Chain, path: str) -> list[str]:
    """
    Return the head links of the rigid groups in visit order, checking the chain is serial.

    The chain is serial when each rigid group carries at most one moving child group.
    """
    heads = [n for n in chain.visit_order if chain.group_of[n] == n]
    child_groups: dict[str, list[str]] = {}
    for h in heads[1:]:
        parent = tree.parent_of[h].find("parent").get("link")
        child_groups.setdefault(chain.group_of[parent], []).append(h)
    for g, kids in child_groups.items():
        if len(kids) > 1:
            raise URDFError(path, f"link '{g}'", "moving joints branch from this body "
                            f"(towards {kids}): not a serial chain")
    return heads


def _merge_group(tree: _Tree, chain: _Chain, links: list[str], masses: dict | None,
                 link_mass: dict, body_names: list, path: str,
                 ) -> tuple[float, np.ndarray, np.ndarray]:
    """
    Merge the links of one rigid group: return its mass, centre of mass and inertia about it.

    The centre of mass and inertia are in the base-link frame. Each link's mass is recorded in
    ``link_mass`` and massive links in ``body_names``.
    """
    m_tot, first_moment, parts = 0.0, np.zeros(3), []
    for ln in links:
        inert = _read_inertial(tree.links[ln], path)
        if inert is None:
            link_mass[ln] = 0.0
            continue
        m, g_com, I_c = inert
        if masses and ln in masses:
            m_new = float(masses[ln])
            I_c = I_c * (m_new / m)
            m = m_new
        link_mass[ln] = m
        body_names.append(ln)
        g_w = chain.link_pose[ln] @ g_com
        parts.append((m, g_w[:3, 3], g_w[:3, :3] @ I_c @ g_w[:3, :3].T))
        m_tot += m
        first_moment += m * g_w[:3, 3]
    if m_tot <= 0.0:
        raise URDFError(path, f"link '{links[0]}'", "missing inertial: a moving body needs mass")
    c = first_moment / m_tot
    I_tot = np.zeros((3, 3))
    for m, p, I_w in parts:
        d = p - c
        I_tot += I_w + m * (d @ d * np.eye(3) - np.outer(d, d))
    return m_tot, c, I_tot


def _assemble(tree: _Tree, chain: _Chain, heads: list[str], base_link: str,
              masses: dict | None, order: tuple[str, ...], output_frame: str,
              urdf_path: str | None, path: str) -> RobotModel:
    """Merge the rigid bodies and express the model in the world frame (eq. 130)."""
    heads.sort(key=lambda h: chain.link_l[h])
    group_links = {h: [n for n in chain.visit_order if chain.group_of[n] == h] for h in heads}
    body_names: list[str] = []
    link_mass: dict[str, float] = {}
    bodies = [(h, *_merge_group(tree, chain, group_links[h], masses, link_mass, body_names,
                                path)) for h in heads]
    # World frame = base centre of mass at the zero configuration (eq. 130).
    c0 = next(c for h, _, c, _ in bodies if h == base_link)
    shift = np.eye(4)
    shift[:3, 3] = -c0
    xi_base = _order_screws(order, np.eye(3), np.zeros(3))
    xi = np.array(xi_base + [_shift_twist(s, c0) for s in chain.screws])
    body_l, body_g0, body_D, link_infos = [], [], [], {}
    for k, (h, m, c, I_w) in enumerate(bodies):
        g0 = np.eye(4)
        g0[:3, 3] = c - c0
        D = np.zeros((6, 6))
        D[:3, :3] = m * np.eye(3)
        D[3:, 3:] = I_w
        body_l.append(chain.link_l[h])
        body_g0.append(g0)
        body_D.append(D)
        for ln in group_links[h]:
            box, g_vis = _read_box(tree.links[ln], path)
            g_bl = np.eye(4)
            g_bl[:3, :3] = chain.link_pose[ln][:3, :3]
            g_bl[:3, 3] = chain.link_pose[ln][:3, 3] - c
            up = tree.parent_of.get(ln)
            link_infos[ln] = LinkInfo(ln, k, g_bl, link_mass[ln], box, g_vis,
                                      None if up is None else up.find("parent").get("link"),
                                      None if up is None else up.get("name"))
    return RobotModel(
        urdf_path=os.path.abspath(urdf_path) if urdf_path else path,
        output_frame=output_frame, base_order=order, n_dof=len(xi), n_arm=len(chain.screws),
        arm_joint_names=tuple(chain.names), body_names=tuple(body_names), xi=xi,
        body_groups=tuple(tuple(group_links[h]) for h in heads),
        body_l=np.array(body_l), body_g0=np.array(body_g0), body_D=np.array(body_D),
        out_l=chain.link_l[output_frame], out_g0=shift @ chain.link_pose[output_frame],
        effort_limits=np.array(chain.effort), velocity_limits=np.array(chain.speed),
        joint_damping=np.array(chain.damping), joint_friction=np.array(chain.friction),
        joint_armature=chain.armature,
        links=link_infos, base_rot_index=_second_rotation_index(order))


def _dynamics(joint: ET.Element, path: str) -> tuple[float, float]:
    """
    Return ``(damping, friction)`` of the joint's ``<dynamics>``; both 0 if absent.

    URDF units: viscous damping in N·m·s/rad or N·s/m, Coulomb friction in N·m or N.
    """
    el = joint.find("dynamics")
    if el is None:
        return 0.0, 0.0
    what = f"joint '{joint.get('name')}' dynamics"
    vals = []
    for key in ("damping", "friction"):
        val = float(_floats(el.get(key), 1, path, f"{what} {key}", "0")[0])
        if val < 0.0:
            raise URDFError(path, what, f"negative {key} {val}")
        vals.append(val)
    return vals[0], vals[1]


def _limit(joint: ET.Element, key: str, path: str) -> float:
    """
    Bound ``key`` (effort or velocity) of the moving joint's ``<limit>``: finite and positive.

    The URDF format requires ``<limit>`` on revolute and prismatic joints, and ``effort`` and
    ``velocity`` in every ``<limit>`` (urdfdom refuses the file otherwise). A continuous,
    planar or floating arm joint needs one here too: every torque the controller commands is
    bounded by the URDF effort limit, and a joint without one would be unbounded.
    """
    what = f"joint '{joint.get('name')}'"
    lim = joint.find("limit")
    if lim is None:
        kind = joint.get("type")
        why = ("required by URDF" if kind in ("revolute", "prismatic") else
               "required here: its torque would be unbounded")
        raise URDFError(path, what, f"{kind} joint without <limit effort=... velocity=...> "
                        f"({why})")
    if lim.get(key) is None:
        raise URDFError(path, what, f"<limit> without {key}=... (required by URDF)")
    val = float(_floats(lim.get(key), 1, path, f"{what} limit {key}", "")[0])
    if val <= 0.0:
        raise URDFError(path, what, f"non-positive {key} limit {val}")
    return val


def _shift_twist(xi: np.ndarray, c0: np.ndarray) -> np.ndarray:
    """Re-express a twist given in the base-link frame in the world frame at ``c0``."""
    v, w = xi[:3], xi[3:]
    return np.concatenate([v + hat3(w) @ c0, w])


def _second_rotation_index(order: tuple[str, ...]) -> int:
    rot = [i for i, tok in enumerate(order) if tok[0] == "r"]
    return rot[1]
