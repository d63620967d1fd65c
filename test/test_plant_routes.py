"""Plant on the fast route (default) against the paper's route."""

from __future__ import annotations

import numpy as np
import pytest

from spacemanip_ros.core.momentum import kinetic_energy, spatial_momentum
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.robot import load_robot


@pytest.fixture(scope="module")
def robot():
    return load_robot(masses="table3")


def _initial(robot, seed=0):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-0.8, 0.8, robot.n_dof)
    dphi = 0.2 * rng.normal(size=robot.n_dof)
    return phi, dphi, rng.normal(size=robot.n_arm)


def test_default_route_is_fast(robot):
    phi, dphi, _ = _initial(robot)
    plant = Plant(robot, phi, dphi)
    assert plant.route == "fast" and plant.fast is not None
    assert Plant(robot, phi, dphi, route="paper").fast is None


def test_unknown_route_raises(robot):
    phi, dphi, _ = _initial(robot)
    with pytest.raises(ValueError, match="route"):
        Plant(robot, phi, dphi, route="quick")


@pytest.mark.parametrize("project", [True, False])
def test_routes_agree_over_a_step(robot, project):
    phi, dphi, tau = _initial(robot, 3)
    fast = Plant(robot, phi, dphi, project=project)
    paper = Plant(robot, phi, dphi, project=project, route="paper")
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
