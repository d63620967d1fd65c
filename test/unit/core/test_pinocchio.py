"""
Cross-check against an independent rigid-body engine: Pinocchio, on the same URDF.

Pinocchio builds its own model from the same URDF, with the base as an explicit chain of six
1-DOF joints on massless links in the paper's order (translations z, y, x, then rotations z, y,
x — a composite base joint has a wrong Coriolis matrix in pin 4.1.0,
stack-of-tasks/pinocchio#2053).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from support_robots import BASE_CHAIN, pinocchio_model

import spacemanip_ros as sm
from spacemanip_ros.core.fast import FastModel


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
