"""
Armature (rotor reflected inertia) of the arm joints, ``load_robot(armature=...)``.

A geared drive adds ``I_rotor N^2`` to its joint's diagonal of ``bar M`` (MuJoCo's
``armature``): on every route, against Pinocchio's ``model.armature``, in the plant's free
motion (momentum unchanged, energy ``1/2 dphi^T bar M dphi`` with the rotors conserved), and
zero armature leaves every result bit for bit as without it.
"""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest
from support_robots import ARMATURE, pinocchio_model

from benchmarks.chain_urdf import write_chain_urdf
from spacemanip_ros.core.errors import URDFError
from spacemanip_ros.core.kinematics import Kinematics
from spacemanip_ros.core.model import dynamics_model
from spacemanip_ros.core.momentum import kinetic_energy, spatial_momentum_of_bodies
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.robot import load_robot

ROUTES = ("paper", "numpy", "numba")
SEEDS = (0, 1, 2)


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-0.6, 0.6, robot.n_dof)
    return phi, rng.normal(0.0, 0.5, robot.n_dof), rng.normal(size=robot.n_arm)


@pytest.fixture(scope="module", params=["paper", "chain9"])
def robots(request, tmp_path_factory):
    """Return ``(without, with armature)`` of the paper's robot and of a 9-joint chain."""
    if request.param == "paper":
        path, armature = None, dict(zip(load_robot().arm_joint_names, ARMATURE, strict=True))
    else:
        path = write_chain_urdf(os.path.join(tmp_path_factory.mktemp("urdf"), "chain9.urdf"), 9)
        armature = np.linspace(0.02, 0.14, 9)
    return load_robot(path), load_robot(path, armature=armature)


@pytest.mark.parametrize("route", ROUTES)
@pytest.mark.parametrize("seed", SEEDS)
def test_mass_matrix_gains_the_armature_on_the_arm_diagonal(robots, route, seed):
    bare, geared = robots
    phi, _, _ = _state(bare, seed)
    expected = dynamics_model(bare, route).mass_matrix(phi)
    expected += np.diag(np.concatenate([np.zeros(6), geared.joint_armature]))
    assert np.abs(dynamics_model(geared, route).mass_matrix(phi) - expected).max() < 1e-12


@pytest.mark.parametrize("seed", SEEDS)
def test_routes_agree_with_armature(robots, seed):
    """Forward dynamics (eq. 51) and the controller's reduced ``M``, ``h`` (eqs. 83–84)."""
    bare, geared = robots
    phi, dphi, tau = _state(geared, seed)
    mu = dynamics_model(geared, "paper").momentum(phi, dphi)
    ref = dynamics_model(geared, "paper")
    ref_fd, ref_terms = ref.forward_dynamics(phi, dphi, tau), ref.control_terms(phi, dphi[6:], mu)
    # The reduced inertia gains exactly A (the base rows of bar M carry none); h is unchanged.
    bare_terms = dynamics_model(bare, "paper").control_terms(phi, dphi[6:], mu)
    assert np.abs(ref_terms.M - bare_terms.M - np.diag(geared.joint_armature)).max() < 1e-12
    assert np.abs(ref_terms.h - bare_terms.h).max() < 1e-12
    assert np.abs(ref_fd - dynamics_model(bare, "paper").forward_dynamics(phi, dphi, tau)
                  ).max() > 1e-3  # the armature matters here
    for route in ROUTES[1:]:
        model = dynamics_model(geared, route)
        assert np.abs(model.forward_dynamics(phi, dphi, tau) - ref_fd).max() < 1e-10, route
        for terms in (model.control_terms(phi, dphi[6:], mu),
                      model.control_terms_measured(phi, dphi)[1]):
            assert np.abs(terms.M - ref_terms.M).max() < 1e-10, route
            assert np.abs(terms.h - ref_terms.h).max() < 1e-10, route


@pytest.mark.parametrize("route", ["numba", pytest.param("numpy", marks=pytest.mark.slow)])
def test_free_motion_with_armature_conserves_momentum_and_energy(route):
    """
    Zero torque for 1 s: momentum (eq. 65) to 1e-10 and energy with the rotors to 1e-9.

    The numpy route is ``slow`` (about 1 s); the quick check keeps the numba route.
    """
    robot = load_robot(masses="table3", armature=ARMATURE)
    phi, dphi, _ = _state(robot, 5)
    plant = Plant(robot, phi, dphi, substep=1e-3, dynamics=route)
    P0, K0 = spatial_momentum_of_bodies(robot, phi, dphi), kinetic_energy(robot, phi, dphi)
    assert np.isclose(K0, 0.5 * dphi @ dynamics_model(robot, "paper").mass_matrix(phi) @ dphi,
                      rtol=1e-12)
    assert np.abs(plant.mu - P0).max() < 1e-12 * np.abs(P0).max()  # the model's momentum
    for _ in range(100):
        plant.step(np.zeros(robot.n_arm), 0.01)
    assert not plant.stopped
    P = spatial_momentum_of_bodies(robot, plant.phi, plant.dphi)
    assert np.abs(P - P0).max() < 1e-10 * np.abs(P0).max()
    assert abs(kinetic_energy(robot, plant.phi, plant.dphi) - K0) < 1e-9 * K0
    # The rotors hold energy that the bodies alone would not conserve.
    dq = plant.dphi[6:]
    assert abs(0.5 * dq @ (robot.joint_armature * dq) - 0.5 * dphi[6:] @ (
        robot.joint_armature * dphi[6:])) > 1e-5 * K0


@pytest.mark.parametrize("seed", SEEDS)
def test_pinocchio_armature_agrees(robot, seed):
    """Pinocchio's ``model.armature`` (coordinates as in test_pinocchio: phi = q)."""
    geared = load_robot(armature=ARMATURE)
    model = pinocchio_model(robot)
    model.armature[6:] = ARMATURE
    data = model.createData()
    phi, dphi, tau = _state(robot, seed)
    M_pin = pin.crba(model, data, phi)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    ddphi_pin = pin.aba(model, data, phi, dphi, np.concatenate([np.zeros(6), tau]))
    for route in ROUTES:
        m = dynamics_model(geared, route)
        assert np.abs(m.mass_matrix(phi) - M_pin).max() < 1e-9 * np.abs(M_pin).max(), route
        ddphi = m.forward_dynamics(phi, dphi, tau)
        assert np.abs(ddphi - ddphi_pin).max() < 1e-9 * np.abs(ddphi_pin).max(), route


@pytest.mark.parametrize(("armature", "message"), [
    ({"shoulder_z": 0.1, "elbow": 0.1}, r"armature: unknown joint\(s\) \['elbow'\]"),
    ({"wrist_y": -0.01}, r"armature\['wrist_y'\]: .*got -0\.01"),
    ({"wrist_x": float("nan")}, r"armature\['wrist_x'\]: .*got nan"),
    ({"wrist_x": float("inf")}, r"armature\['wrist_x'\]: .*got inf"),
    ({"wrist_x": True}, r"armature\['wrist_x'\]: .*got True"),
    ({"wrist_x": "0.1"}, r"armature\['wrist_x'\]: .*got '0\.1'"),
    ((0.1,) * 6, r"armature: expected 7 values .*got 6"),
    ((0.1, 0.1, -0.2, 0.1, 0.1, 0.1, 0.1), r"armature\['shoulder_x'\]: .*got -0\.2"),
    ("0.1", r"armature: expected \{joint: kg m\^2\} .*got '0\.1'"),
])
def test_bad_armature_is_refused_naming_it(armature, message):
    with pytest.raises(URDFError, match=message):
        load_robot(armature=armature)


def test_armature_by_name_or_sequence_and_read_only(robot):
    by_name = load_robot(armature={"elbow_x": 0.05, "wrist_z": 0.02})
    expected = np.zeros(robot.n_arm)
    expected[list(robot.arm_joint_names).index("elbow_x")] = 0.05
    expected[list(robot.arm_joint_names).index("wrist_z")] = 0.02
    assert np.array_equal(by_name.joint_armature, expected)
    assert np.array_equal(load_robot(armature=np.array(expected)).joint_armature, expected)
    assert robot.joint_armature.shape == (robot.n_arm,) and not robot.joint_armature.any()
    with pytest.raises(ValueError, match="read-only"):
        by_name.joint_armature[0] = 1.0


def _bits(model, robot, seed):
    """Every term the plant and the controller use, at one state, as one byte string."""
    phi, dphi, tau = _state(robot, seed)
    terms = model.control_terms(phi, dphi[6:], model.momentum(phi, dphi))
    mu, measured = model.control_terms_measured(phi, dphi)
    arrays = (model.mass_matrix(phi), model.forward_dynamics(phi, dphi, tau), mu,
              *model.momentum_map(phi, mu), terms.M, terms.h, terms.J_star, terms.out_bias,
              measured.M, measured.h, np.array(kinetic_energy(robot, phi, dphi)))
    return b"".join(a.tobytes() for a in arrays)


@pytest.mark.parametrize("route", [pytest.param("paper", marks=pytest.mark.slow), "numpy",
                                   "numba"])
def test_zero_armature_is_bit_identical(robot, route):
    """
    A zero armature (array, mapping, empty mapping) gives the same bits as none, on each route.

    The paper's route is ``slow`` (about 1 s); the quick check keeps the numpy and numba routes.
    """
    zero = dict.fromkeys(robot.arm_joint_names, 0.0)
    for same in (load_robot(armature=np.zeros(robot.n_arm)), load_robot(armature=zero),
                 load_robot(armature={})):
        for seed in SEEDS:
            assert _bits(dynamics_model(same, route), same, seed) == _bits(
                dynamics_model(robot, route), robot, seed)
    phi, dphi, tau = _state(robot, 0)
    plants = [Plant(r, phi, dphi, dynamics=route) for r in (robot, load_robot(armature=zero))]
    for plant in plants:
        for _ in range(3):
            plant.step(tau, 0.01)
    assert plants[0].phi.tobytes() == plants[1].phi.tobytes()
    assert plants[0].dphi.tobytes() == plants[1].dphi.tobytes()


def test_zero_armature_leaves_the_formulas_untouched(robot):
    """Without armature ``bar M`` and ``K`` are the plain sums of eqs. (29)–(39), same bits."""
    phi, dphi, _ = _state(robot, 1)
    kin = Kinematics(robot, phi)
    M = sum(J.T @ D @ J for J, D in zip(kin.J_body, robot.body_D, strict=True))
    assert dynamics_model(robot, "paper").mass_matrix(phi).tobytes() == M.tobytes()
    K = 0.5 * float(sum((J @ dphi) @ D @ (J @ dphi)
                        for J, D in zip(kin.J_body, robot.body_D, strict=True)))
    assert kinetic_energy(robot, phi, dphi) == K
