"""
Robot variants and an independent reference model (a support module, not a test module).

:func:`pinocchio_model` builds Pinocchio's model of a robot's URDF (the independent engine the
dynamics are cross-checked against); :data:`ARMATURE`, :data:`DAMPING`, :data:`FRICTION` and
:func:`robot_with_dynamics` give the paper's arm rotor inertias and URDF ``<dynamics>``.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import pinocchio as pin

from spacemanip_ros.core.robot import config_path, load_robot

#: The base as six 1-DOF joints on massless links, in the paper's order (a composite base joint
#: has a wrong Coriolis matrix in pin 4.1.0, stack-of-tasks/pinocchio#2053).
BASE_CHAIN = (("tz", "prismatic", "0 0 1"), ("ty", "prismatic", "0 1 0"),
              ("tx", "prismatic", "1 0 0"), ("rz", "revolute", "0 0 1"),
              ("ry", "revolute", "0 1 0"), ("rx", "revolute", "1 0 0"))


def pinocchio_model(robot):
    """Pinocchio model of the same URDF with the six base screws as explicit joints."""
    root = ET.parse(robot.urdf_path).getroot()
    parent = "world"
    ET.SubElement(root, "link", name="world")
    for i, (name, kind, axis) in enumerate(BASE_CHAIN):
        child = "base_link" if i == 5 else f"base_{name}_link"
        if i < 5:
            ET.SubElement(root, "link", name=child)
        j = ET.SubElement(root, "joint", name=f"base_{name}", type=kind)
        ET.SubElement(j, "parent", link=parent)
        ET.SubElement(j, "child", link=child)
        ET.SubElement(j, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(j, "axis", xyz=axis)
        ET.SubElement(j, "limit", lower="-1e3", upper="1e3", effort="1e3", velocity="1e3")
        parent = child
    model = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    model.gravity.setZero()
    return model


#: Reflected rotor inertias of the paper's arm joints [kg m^2], the range of N = 100 drives.
ARMATURE = (0.14, 0.12, 0.10, 0.08, 0.04, 0.03, 0.02)

#: Per arm joint: URDF damping (N m s/rad) and Coulomb friction (N m); the wrist bodies weigh
#: 0.1 kg, so their values are small enough for RK4 at the test's sub-step (see plant.py).
DAMPING = (0.4, 0.3, 0.2, 0.1, 2e-4, 2e-4, 1e-4)
FRICTION = (0.2, 0.1, 0.1, 0.05, 1e-4, 1e-4, 5e-5)


def robot_with_dynamics(damping, friction, armature=None):
    """Return the paper's plant with a ``<dynamics>`` element in each arm joint (and armature)."""
    with open(config_path("robots/paper_arm.urdf"), encoding="utf-8") as f:
        xml = f.read()
    values = zip(damping, friction, strict=True)
    tag = '<dynamics damping="{}" friction="{}"/>'
    xml = re.sub(r"(<limit [^>]*/>)", lambda m: m.group(1) + tag.format(*next(values)), xml)
    return load_robot(urdf_xml=xml, masses="table3", armature=armature)
