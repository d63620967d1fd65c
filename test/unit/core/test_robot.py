"""Robot model from URDF: the paper's robot (Table 2, §10.1), mass variants and validation."""

import os
import re

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.robot import config_path

TABLE2 = {  # link: (index k, (l, w, h) along y, x, z, mass)
    "base_link": (0, (1.0, 1.0, 1.0), 200.0),
    "shoulder_z_link": (1, (0.05, 0.1, 0.1), 0.5),
    "shoulder_y_link": (2, (0.05, 0.1, 0.1), 0.5),
    "shoulder_x_link": (3, (0.05, 0.1, 0.1), 0.5),
    "link1": (4, (2.0, 0.1, 0.1), 2.0),
    "link2": (5, (2.0, 0.1, 0.1), 2.0),
    "wrist_z_link": (6, (0.04, 0.04, 0.04), 0.1),
    "wrist_y_link": (7, (0.04, 0.04, 0.04), 0.1),
    "wrist_x_link": (8, (0.04, 0.04, 0.04), 0.1),
    "end_effector": (9, (0.05, 0.05, 0.05), 0.5),
}


def test_paper_robot_structure(robot):
    assert robot.n_dof == 13 and robot.n_arm == 7  # N_D = 13 (the text's "N_D = 7" is N_DM)
    assert robot.body_names == tuple(TABLE2)
    assert robot.arm_joint_names == ("shoulder_z", "shoulder_y", "shoulder_x", "elbow_x",
                                     "wrist_z", "wrist_y", "wrist_x")
    assert robot.output_frame == "ee_output"
    assert os.path.samefile(robot.urdf_path, config_path("robots/paper_arm.urdf"))
    # Bodies 3+4 and 8+9 are merged by their fixed joints: 8 rigid bodies, 10 URDF bodies.
    assert robot.n_bodies == 8
    assert np.isclose(robot.total_mass, sum(m for _, _, m in TABLE2.values()))


def test_twists_match_section_10_1(robot):
    """Axes w_i and points r_i of section 10.1; translations along z, y, x first."""
    ez, ey, ex = np.eye(3)[2], np.eye(3)[1], np.eye(3)[0]
    r = {7: [0, .5, .5], 8: [.1, .5, .5], 9: [.1, .5, .6], 10: [.1, 2.5, .6],
         11: [.1, 4.5, .6], 12: [.14, 4.5, .6], 13: [.14, 4.5, .64]}
    w = {4: ez, 7: ez, 11: ez, 5: ey, 8: ey, 12: ey, 6: ex, 9: ex, 10: ex, 13: ex}
    for i, v in ((1, ez), (2, ey), (3, ex)):
        assert np.allclose(robot.xi[i - 1], np.concatenate([v, np.zeros(3)]))
    for i, wi in w.items():
        ri = np.array(r.get(i, [0.0, 0.0, 0.0]))
        assert np.allclose(robot.xi[i - 1], np.concatenate([-np.cross(wi, ri), wi])), i


def test_inertias_follow_eq_129_from_table_2():
    robot = sm.load_robot()
    for link, (_, (l, w, h), m) in TABLE2.items():  # noqa: E741 - l, w, h: Table 2's box sizes
        info = robot.links[link]
        assert np.isclose(info.mass, m)
        assert np.allclose(info.box_size, [w, l, h])  # URDF box (x, y, z) = (w, l, h)
    # Unmerged bodies: D_k = diag(m, m, m, Ix, Iy, Iz) of eq. (30) with eq. (129).
    for k, group in enumerate(robot.body_groups):
        masses = [g for g in group if g in TABLE2]
        if len(masses) != 1:
            continue
        _, (l, w, h), m = TABLE2[masses[0]]  # noqa: E741 - l, w, h: Table 2's box sizes
        expected = np.diag([m, m, m, m / 12 * (l * l + h * h), m / 12 * (w * w + h * h),
                            m / 12 * (l * l + w * w)])
        assert np.allclose(robot.body_D[k], expected, rtol=1e-9, atol=1e-12), masses[0]


def test_table3_variant_scales_mass_and_inertia(robot):
    true = sm.load_robot(masses="table3")
    assert np.isclose(true.total_mass, sum(sm.TABLE3_TRUE_MASSES.values()))
    k = true.body_groups.index(("link2",))
    ratio = sm.TABLE3_TRUE_MASSES["link2"] / 2.0
    assert np.allclose(true.body_D[k], robot.body_D[k] * ratio)
    one = sm.load_robot(masses={"base_link": 100.0})
    assert np.isclose(one.body_D[0, 0, 0], 100.0)
    assert np.allclose(one.body_D[0, 3:, 3:], robot.body_D[0, 3:, 3:] / 2.0)


def test_merged_body_has_composite_inertia(robot):
    """Shoulder body 3 + link 1: mass, centre of mass and parallel-axis inertia."""
    k = robot.body_groups.index(("shoulder_x_link", "link1"))
    m3, m4 = 0.5, 2.0
    c = (m3 * np.array([0.1, 0.5, 0.6]) + m4 * np.array([0.1, 1.5, 0.6])) / (m3 + m4)
    assert np.allclose(robot.body_g0[k][:3, 3], c)
    d3, d4 = np.array([0.1, 0.5, 0.6]) - c, np.array([0.1, 1.5, 0.6]) - c
    I3 = np.diag([m3 / 12 * (0.05 ** 2 + 0.01), m3 / 12 * 0.02, m3 / 12 * (0.05 ** 2 + 0.01)])
    I4 = np.diag([m4 / 12 * 4.01, m4 / 12 * 0.02, m4 / 12 * 4.01])
    pa = sum(m * (d @ d * np.eye(3) - np.outer(d, d)) for m, d in ((m3, d3), (m4, d4)))
    assert np.allclose(robot.body_D[k][3:, 3:], I3 + I4 + pa)


URDF_HEAD = '<robot name="t">'
BASE = ('<link name="base"><inertial><mass value="10"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>')


def _link(name, mass="1", inertia='ixx="0.1" iyy="0.1" izz="0.1"'):
    return (f'<link name="{name}"><inertial><mass value="{mass}"/>'
            f'<inertia {inertia} ixy="0" ixz="0" iyz="0"/></inertial></link>')


def _joint(name, parent, child, jtype="revolute", axis="0 0 1", xyz="0 1 0", extra=""):
    return (f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>'
            f'<limit effort="10" velocity="1" lower="-1" upper="1"/>{extra}</joint>')


def _urdf(*parts, tip="a"):
    return (URDF_HEAD + BASE + "".join(parts) + '<link name="tool"/>'
            + _joint("tool_mount", tip, "tool", "fixed") + "</robot>")


@pytest.mark.parametrize("xml, pattern", [
    (_urdf('<link name="a"/>', _joint("j1", "base", "a")), r"link 'a'.*missing inertial"),
    (_urdf(_link("a", mass="0"), _joint("j1", "base", "a")), r"link 'a'.*non-positive mass"),
    (_urdf(_link("a", inertia='ixx="0.1" iyy="-0.1" izz="0.1"'), _joint("j1", "base", "a")),
     r"link 'a'.*not positive definite"),
    (_urdf(_link("a"), _joint("j1", "base", "a", axis="0 0 0")), r"joint 'j1'.*zero axis"),
    (_urdf(_link("a"), _joint("j1", "base", "a", axis="0 0 2")), r"joint 'j1'.*not a unit"),
    (_urdf(_link("a"), _joint("j1", "base", "a", jtype="screw")),
     r"joint 'j1'.*unsupported joint type 'screw'"),
    (_urdf(_link("a"), _link("b"), _joint("j1", "base", "a"), _joint("j2", "base", "b")),
     r"not a serial chain"),
    (_urdf(_link("a"), _link("b"), _link("c"), _joint("j1", "base", "a"),
           _joint("f", "base", "b", "fixed"), _joint("j3", "b", "c")), r"not a serial chain"),
    (_urdf(_link("a"), _joint("j1", "base", "nope")), r"unknown link 'nope'"),
    ("<robot><link name='x'>", r"xml"),
    (_urdf(_link("a"), _joint("j1", "base", "a", extra='<dynamics damping="-1"/>')),
     r"joint 'j1' dynamics.*negative damping"),
    (_urdf(_link("a"), _joint("j1", "base", "a", extra='<dynamics friction="x"/>')),
     r"joint 'j1' dynamics friction.*cannot read"),
])
def test_invalid_urdf_names_the_problem(tmp_path, xml, pattern):
    path = tmp_path / "bad.urdf"
    path.write_text(xml)
    with pytest.raises(sm.URDFError) as err:
        sm.load_robot(str(path), output_frame="tool")
    assert re.search(pattern, str(err.value)), str(err.value)
    assert str(path) in str(err.value)


def test_unknown_output_frame_and_masses(robot):
    with pytest.raises(sm.URDFError, match="output frame 'nowhere'"):
        sm.load_robot(output_frame="nowhere")
    with pytest.raises(sm.URDFError, match="unknown mass variant 'table9'"):
        sm.load_robot(masses="table9")
    with pytest.raises(sm.URDFError, match=r"unknown link\(s\) \['ghost'\]"):
        sm.load_robot(masses={"ghost": 1.0})
    for bad in (-1.0, 0, float("nan"), float("inf"), "2.0", True, None):
        with pytest.raises(sm.URDFError, match=r"masses\['link1'\]: expected a positive, "
                           rf"finite mass in kg, got {re.escape(repr(bad))}"):
            sm.load_robot(masses={"link1": bad})
    with pytest.raises(sm.URDFError, match="cannot read"):
        sm.load_robot("/nonexistent/robot.urdf")


def test_multi_dof_joints_expand_to_screws():
    """Planar (3 screws, eq. 12 for SE(2)), floating (6) and prismatic joints, eq. (13)."""
    xml = _urdf(_link("a"), _link("b"), _link("c"),
                _joint("pl", "base", "a", "planar", axis="0 0 1"),
                _joint("fl", "a", "b", "floating", xyz="0 0.5 0"),
                _joint("pr", "b", "c", "prismatic", axis="1 0 0"), tip="c")
    r = sm.load_robot(urdf_xml=xml, output_frame="tool")
    assert r.n_arm == 3 + 6 + 1
    assert r.arm_joint_names[:3] == ("pl_rot", "pl_y", "pl_x")
    assert r.arm_joint_names[3:9] == tuple(f"fl_{t}" for t in ("tz", "ty", "tx", "rz", "ry", "rx"))
    phi = np.zeros(r.n_dof)
    phi[6 + 9] = 0.3  # prismatic along x
    phi[6 + 4] = 0.2  # floating joint translation along y
    g = sm.forward_kinematics(r, phi)
    assert np.allclose(g[:3, 3] - sm.forward_kinematics(r, np.zeros(r.n_dof))[:3, 3],
                       [0.3, 0.2, 0.0])


def test_world_root_with_floating_joint_is_the_base():
    xml = ('<robot name="w"><link name="world"/>'
           '<joint name="float" type="floating"><parent link="world"/><child link="base"/>'
           '</joint>' + BASE + _link("a") + _joint("j1", "base", "a") + '<link name="tool"/>'
           + _joint("t", "a", "tool", "fixed") + "</robot>")
    r = sm.load_robot(urdf_xml=xml, output_frame="tool")
    assert r.n_arm == 1 and r.body_names == ("base", "a")


def test_base_order_is_configurable():
    r = sm.load_robot(base_order=("tx", "ty", "tz", "rx", "ry", "rz"))
    assert np.allclose(r.xi[0], [1, 0, 0, 0, 0, 0]) and np.allclose(r.xi[5], [0, 0, 0, 0, 0, 1])
    with pytest.raises(sm.URDFError, match="base_order"):
        sm.load_robot(base_order=("tx", "tx", "tz", "rx", "ry", "rz"))


def test_joint_dynamics_are_read_per_coordinate(robot):
    """URDF ``<dynamics damping friction>``: per joint, copied to each of its coordinates."""
    assert np.all(robot.joint_damping == 0.0) and np.all(robot.joint_friction == 0.0)
    xml = _urdf(_link("a"), _link("b"), _link("c"),
                _joint("j1", "base", "a", extra='<dynamics damping="0.5" friction="0.25"/>'),
                _joint("pl", "a", "b", "planar", extra='<dynamics damping="2"/>'),
                _joint("j3", "b", "c"), tip="c")
    r = sm.load_robot(urdf_xml=xml, output_frame="tool")
    assert r.joint_damping.tolist() == [0.5, 2.0, 2.0, 2.0, 0.0]
    assert r.joint_friction.tolist() == [0.25, 0.0, 0.0, 0.0, 0.0]
