"""
The momentum reduction cross-checked against Pinocchio: control terms and controller torques.

``benchmarks/pinocchio_controller.py`` reduces Pinocchio's full dynamics of the same URDF on
the momentum level set by the paper's equations (65, 68–73, 84–92); its terms must equal the
fast route's (CRBA + RNEA in the world frame, the reduction folded into the recursions), and
the controller on them must give the numpy route's torques, for every law.
"""

from __future__ import annotations

import numpy as np
import pytest
from support_numerics import assert_close_rel, random_state
from support_robots import ARMATURE

import spacemanip_ros as sm
from benchmarks.pinocchio_controller import PinocchioController, PinocchioTerms
from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.core.fast import FastModel

TERMS = ("M", "h", "J_star", "out_bias", "V_out", "g_out")
#: The laws: keyword arguments of the controller.
LAWS = {"default": {}, "safe": {"guards": {**D.Guards().as_dict(), **D.ROBUST_TERMS_OFF}},
        "paper": {"safety": "off"}}


@pytest.fixture(scope="module", params=["bare", "armature"])
def robot_pair(request):
    """Return the paper's robot (without or with the arm's armature) and its Pinocchio terms."""
    robot = sm.load_robot(armature=ARMATURE if request.param == "armature" else None)
    return robot, PinocchioTerms(robot)


@pytest.mark.parametrize("seed", range(6))
def test_pinocchio_terms_equal_the_fast_route(robot_pair, seed):
    robot, pin_terms = robot_pair
    phi, dphi = random_state(robot, seed, spread=1.0)
    mu, T = pin_terms.control_terms_measured(phi, dphi)
    mu_ref, T_ref = FastModel(robot).control_terms_measured(phi, dphi)
    assert_close_rel(mu, mu_ref, 1e-10, "mu")
    for name in TERMS:
        assert_close_rel(getattr(T, name), getattr(T_ref, name), 1e-10, name)
    assert np.array_equal(T.dphi, dphi)  # a measured velocity is on its own level set (68)
    assert_close_rel(pin_terms.output_jacobian(phi), FastModel(robot).output_jacobian(phi),
                     1e-10, "J_out")


def damped_state(robot) -> tuple[np.ndarray, np.ndarray, sm.Reference]:
    """Return a state near the straight elbow (the damped inverse on) and a target beyond reach."""
    phi = np.zeros(robot.n_dof)
    phi[8], phi[9] = np.deg2rad(10.0), np.deg2rad(-3.0)
    g = sm.forward_kinematics(robot, phi)
    g[:3, 3] *= 1.5
    return phi, np.full(robot.n_dof, 0.1), sm.Reference(g, np.zeros(6), np.zeros(6))


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("state", ["generic", "damped"])
def test_pinocchio_controller_gives_the_numpy_routes_torques(robot_pair, law, state):
    robot, _ = robot_pair
    if state == "damped":
        phi, dphi, ref = damped_state(robot)
    else:
        phi, dphi = random_state(robot, 7)
        phi[8], phi[9] = np.deg2rad(60.0), np.deg2rad(-90.0)  # 10.2.1's elbow: undamped
        ref = sm.Reference(sm.forward_kinematics(robot, phi + 0.05), np.full(6, 0.01),
                           np.full(6, 0.02))
    ctrl = PinocchioController(robot, D.KP, D.KD, D.KI, **LAWS[law])
    ref_ctrl = sm.WorkspaceController(robot, D.KP, D.KD, D.KI, dynamics="numpy", **LAWS[law])
    for k in range(4):  # successive steps: the integral, the posture and the observer move
        x = phi + 0.01 * k
        tau, info = ctrl.step(x, dphi, ref)
        tau_ref, info_ref = ref_ctrl.step(x, dphi, ref)
        assert info["fault"] is None
        assert np.abs(tau - tau_ref).max() <= 1e-9, f"step {k}: {tau - tau_ref}"
        assert_close_rel(info["tau_demand"], info_ref["tau_demand"], 1e-10, "tau_demand")
    assert (info["damping"] > 0.0) == (state == "damped")
