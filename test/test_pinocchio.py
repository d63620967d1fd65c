"""
Cross-check against an independent rigid-body engine: Pinocchio, on the same URDF.

Pinocchio builds its own model from the same URDF, with the base as an explicit chain of six
1-DOF joints on massless links in the paper's order (translations z, y, x, then rotations z, y,
x — a composite base joint has a wrong Coriolis matrix in pin 4.1.0,
stack-of-tasks/pinocchio#2053).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.fast import FastModel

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


@pytest.fixture(scope="module")
def models(robot):
    model = pinocchio_model(robot)
    assert model.nq == model.nv == robot.n_dof == 13
    names = [model.names[i] for i in range(1, model.njoints)]
    assert names == [f"base_{n}" for n, _, _ in BASE_CHAIN] + list(robot.arm_joint_names)
    return model, model.createData(), model.getFrameId(robot.output_frame)


@pytest.mark.parametrize("seed", range(5))
def test_pinocchio_agrees_on_M_bias_pose_and_jacobian(robot, models, seed):
    model, data, fid = models
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-1.0, 1.0, 13)
    dphi = rng.normal(0.0, 0.5, 13)
    if seed == 0:  # section 10.2.1's initial state
        phi = np.zeros(13)
        phi[8], phi[9] = np.deg2rad(60.0), np.deg2rad(-90.0)
        dphi = np.zeros(13)
        dphi[3] = 0.2
    M_pin = pin.crba(model, data, phi)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    b_pin = pin.rnea(model, data, phi, dphi, np.zeros(13))
    pin.forwardKinematics(model, data, phi)
    pin.updateFramePlacements(model, data)
    g_pin = data.oMf[fid].homogeneous
    J_pin = pin.computeFrameJacobian(model, data, phi, fid, pin.ReferenceFrame.LOCAL)
    M = sm.mass_matrix(robot, phi)
    scale = np.abs(M).max()
    assert np.abs(M - M_pin).max() < 1e-9 * scale
    bias = sm.coriolis_matrix(robot, phi, dphi) @ dphi
    assert np.abs(bias - b_pin).max() < 1e-9 * max(1.0, np.abs(b_pin).max())
    assert np.abs(FastModel(robot).bias(phi, dphi) - b_pin).max() < 1e-9 * max(
        1.0, np.abs(b_pin).max())
    assert np.abs(sm.forward_kinematics(robot, phi) - g_pin).max() < 1e-9
    assert np.abs(sm.body_jacobian(robot, phi) - J_pin).max() < 1e-9
