"""
Plant on the fast route (numba, the default, and numpy) against the paper's route.

Also joint dissipation from URDF ``<dynamics>``, and divergence ends in a stop reason, never a
raw exception.
"""

from __future__ import annotations

import numpy as np
import pytest
from support_robots import ARMATURE, DAMPING, FRICTION, robot_with_dynamics

from spacemanip_ros.core.errors import PlantDivergedError, SpacemanipError
from spacemanip_ros.core.fast import FastModel
from spacemanip_ros.core.momentum import kinetic_energy, spatial_momentum
from spacemanip_ros.core.paper import PaperModel
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.robot import load_robot
from spacemanip_ros.core.terms import DYNAMICS


@pytest.fixture(scope="module")
def robot():
    return load_robot(masses="table3")


def _initial(robot, seed=0):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-0.8, 0.8, robot.n_dof)
    dphi = 0.2 * rng.normal(size=robot.n_dof)
    return phi, dphi, rng.normal(size=robot.n_arm)


def test_default_dynamics_is_fast(robot):
    phi, dphi, _ = _initial(robot)
    plant = Plant(robot, phi, dphi)
    assert plant.dynamics in ("numba", "numpy") and isinstance(plant.model, FastModel)
    assert plant.model.dynamics == plant.dynamics
    assert isinstance(Plant(robot, phi, dphi, dynamics="paper").model, PaperModel)
    assert Plant(robot, phi, dphi, dynamics="numpy").model.dynamics == "numpy"


def test_unknown_dynamics_raises(robot):
    phi, dphi, _ = _initial(robot)
    with pytest.raises(ValueError, match="dynamics 'quick'.*fast, paper, numba, numpy"):
        Plant(robot, phi, dphi, dynamics="quick")


@pytest.mark.parametrize("project", [True, False])
@pytest.mark.parametrize("dynamics", ["numba", "numpy"])
def test_fast_backends_agree_with_paper_over_a_step(robot, project, dynamics):
    """Each fast backend (compiled loop for numba, Python loop for numpy) vs the paper's."""
    phi, dphi, tau = _initial(robot, 3)
    fast = Plant(robot, phi, dphi, project=project, dynamics=dynamics)
    paper = Plant(robot, phi, dphi, project=project, dynamics="paper")
    assert np.allclose(fast.mu, paper.mu, rtol=1e-12, atol=1e-12)
    for _ in range(2):
        fast.step(tau, 0.01)
        paper.step(tau, 0.01)
    for a, b in ((fast.phi, paper.phi), (fast.dphi, paper.dphi)):
        assert np.linalg.norm(a - b) < 1e-10 * np.linalg.norm(b)
    assert fast.t == pytest.approx(paper.t)


def test_fast_plant_conserves_momentum_and_energy(robot):
    phi, dphi, _ = _initial(robot, 5)
    plant = Plant(robot, phi, dphi)
    e0 = kinetic_energy(robot, phi, dphi)
    for _ in range(20):
        plant.step(np.zeros(robot.n_arm), 0.01)
    mu = spatial_momentum(robot, plant.phi, plant.dphi)
    assert np.linalg.norm(mu - plant.mu) < 1e-11 * np.linalg.norm(plant.mu)
    assert abs(kinetic_energy(robot, plant.phi, plant.dphi) - e0) < 1e-8 * e0


def test_zero_dynamics_leave_the_plant_bit_identical(robot):
    """``<dynamics damping="0" friction="0">`` integrates exactly as no ``<dynamics>``."""
    zero = robot_with_dynamics([0.0] * 7, [0.0] * 7)
    assert np.array_equal(zero.xi, robot.xi) and np.array_equal(zero.body_D, robot.body_D)
    phi, dphi, tau = _initial(robot, 7)
    for dynamics in ("numba", "numpy"):
        a, b = Plant(robot, phi, dphi, dynamics=dynamics), Plant(zero, phi, dphi,
                                                                 dynamics=dynamics)
        assert a.dissipation == () and b.dissipation == ()
        for _ in range(5):
            a.step(tau, 0.01)
            b.step(tau, 0.01)
        assert a.phi.tobytes() == b.phi.tobytes() and a.dphi.tobytes() == b.dphi.tobytes()


@pytest.mark.parametrize("armature", [None, ARMATURE], ids=["bare", "armature"])
@pytest.mark.parametrize("dynamics", ["numba", pytest.param("numpy", marks=pytest.mark.slow),
                                      pytest.param("paper", marks=pytest.mark.slow)])
def test_energy_lost_equals_dissipated_power(dynamics, armature):
    """
    Zero arm torque: the kinetic energy lost equals the power dissipated in the joints.

    ``dK/dt = -dq . (d dq + f tanh(dq / v_f))``. The kinetic energy lost over the run equals the
    integral of that power (Simpson's rule on 1 ms samples, error ~1e-12 relative); momentum
    stays conserved (the dissipation is internal). With armature, ``K`` includes the rotors'.
    The numpy and paper routes are ``slow`` (2-4 s each); the fast run keeps the same balance on
    the plant's default route (numba), and test_fast_backends_agree_with_paper_over_a_step ties
    the routes together.
    """
    robot = robot_with_dynamics(DAMPING, FRICTION, armature)
    rng = np.random.default_rng(11)
    phi = rng.uniform(-0.6, 0.6, robot.n_dof)
    dphi = np.concatenate([0.05 * rng.normal(size=6), rng.uniform(0.5, 1.0, 7)
                           * np.sign(rng.normal(size=7))])
    plant = Plant(robot, phi, dphi, substep=2.5e-4, dynamics=dynamics, friction_velocity=0.05)
    n = 40 if dynamics == "paper" else 200
    power, energy = [], []
    for k in range(n + 1):
        dq = plant.dphi[6:]
        power.append(dq @ plant.joint_dissipation(dq))
        energy.append(kinetic_energy(robot, plant.phi, plant.dphi))
        if k < n:
            plant.step(np.zeros(7), 1e-3)
    power = np.array(power)
    lost = energy[0] - energy[-1]
    simpson = 1e-3 / 3.0 * (power[0] + power[-1] + 4.0 * power[1:-1:2].sum()
                            + 2.0 * power[2:-1:2].sum())
    assert np.all(power > 0.0) and lost > 1e-3 * energy[0]
    assert abs(lost - simpson) < 1e-7 * lost, (lost, simpson)
    mu = spatial_momentum(robot, plant.phi, plant.dphi)
    assert np.abs(mu - plant.mu).max() < 1e-11 * np.abs(plant.mu).max()


@pytest.mark.parametrize("armature", [None, ARMATURE], ids=["bare", "armature"])
def test_dissipative_routes_agree(armature):
    """The compiled dissipative step equals the Python loop and the paper's route."""
    robot = robot_with_dynamics(DAMPING, FRICTION, armature)
    phi, dphi, tau = _initial(robot, 4)
    plants = [Plant(robot, phi, dphi, dynamics=d) for d in ("numba", "numpy", "paper")]
    for p in plants:
        p.step(tau, 0.01)
    for p in plants[1:]:
        assert np.linalg.norm(p.dphi - plants[0].dphi) < 1e-10 * np.linalg.norm(p.dphi)


def test_coulomb_friction_is_the_smooth_sign(robot):
    fr = robot_with_dynamics([0.0] * 7, [1.0] * 7)
    plant = Plant(fr, *_initial(fr)[:2], friction_velocity=0.01)
    dq = np.array([-1.0, -0.03, -0.01, 0.0, 0.01, 0.03, 1.0])
    f = plant.joint_dissipation(dq)
    assert np.allclose(f, np.tanh(dq / 0.01)) and f[3] == 0.0
    assert np.all(np.abs(f[[0, 1, 5, 6]] - np.sign(dq[[0, 1, 5, 6]])) < 5e-3)
    with pytest.raises(ValueError, match="friction_velocity"):
        Plant(fr, *_initial(fr)[:2], friction_velocity=0.0)


@pytest.mark.parametrize("dynamics", DYNAMICS)
def test_divergence_ends_in_a_stop_reason(robot, dynamics):
    """
    50 N m on the 0.1 kg wrist blows the state up within a few steps: the plant stops cleanly.

    It stops with a reason, keeps its last finite state and refuses further steps with a
    SpacemanipError (on main the compiled route raised numpy's LinAlgError out of the step).
    """
    phi = np.zeros(robot.n_dof)
    phi[8], phi[9] = 1.0, -1.5
    plant = Plant(robot, phi, np.zeros(robot.n_dof), dynamics=dynamics)
    tau = np.array([0.0, 0.0, 0.0, 0.0, 50.0, -50.0, 50.0])
    for _ in range(50):
        plant.step(tau, 0.01)
        if plant.stopped:
            break
    assert plant.stopped and plant.out_of_range() == plant.stopped
    assert np.all(np.isfinite(plant.phi)) and np.all(np.isfinite(plant.dphi))
    with pytest.raises(PlantDivergedError) as err:
        plant.step(tau, 0.01)
    assert isinstance(err.value, SpacemanipError) and plant.stopped in str(err.value)
    plant.reset(phi, np.zeros(robot.n_dof))
    assert plant.stopped == "" and plant.t == 0.0
