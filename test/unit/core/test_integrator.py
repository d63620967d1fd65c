"""The plant integrator: momentum (66), energy (35) and the centre of mass under free floating."""

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.momentum import center_of_mass, kinetic_energy, spatial_momentum_of_bodies


def _start(robot):
    phi = np.zeros(13)
    phi[8], phi[9] = np.deg2rad(60.0), np.deg2rad(-90.0)
    dphi = np.zeros(13)
    dphi[3], dphi[6:] = 0.2, np.linspace(-0.3, 0.3, 7)  # base spin and arm motion: mu != 0
    return phi, dphi


TAU_SCALE = np.array([2.0, 2.0, 1.0, 1.0, 2e-3, 2e-3, 1e-3])  # the wrist bodies weigh 0.1 kg


def _torque(t):
    return TAU_SCALE * np.sin(3.0 * t + np.arange(7))


@pytest.mark.parametrize("route", ["fast", pytest.param("paper", marks=pytest.mark.slow)])
def test_projected_rk4_conserves_momentum_to_rounding(robot_true, route):
    """Projected RK4 keeps eq. 65's momentum to rounding (paper route ``slow``; fast stays)."""
    phi, dphi = _start(robot_true)
    plant = sm.Plant(robot_true, phi, dphi, substep=2e-3, dynamics=route)
    mu0 = plant.mu.copy()
    steps = 0
    for _ in range(50 if route == "fast" else 10):
        plant.step(_torque(plant.t), 0.01)
        # Independent route: the sum of body momenta, eqs. (58)-(60).
        P = spatial_momentum_of_bodies(robot_true, plant.phi, plant.dphi)
        assert np.abs(P - mu0).max() < 1e-13 * np.abs(mu0).max()
        steps += 1
    assert steps == (50 if route == "fast" else 10) and np.isclose(plant.t, steps * 0.01)


def test_plain_rk4_drift_shrinks_with_fourth_order(robot_true):
    """Without projection the momentum drifts by RK4's truncation error: ~h^4 per unit time."""
    phi, dphi = _start(robot_true)
    dphi[6:] *= 3.0  # a faster arm makes the drift measurable
    drift = []
    for h in (0.005, 0.0025):
        plant = sm.Plant(robot_true, phi, dphi, substep=h, project=False)
        for _ in range(50):
            plant.step(_torque(plant.t), 0.01)
        drift.append(np.abs(spatial_momentum_of_bodies(robot_true, plant.phi, plant.dphi)
                            - plant.mu).max())
    assert drift[1] > 0.0
    assert drift[0] / drift[1] > 8.0, drift  # ~16 for a fourth-order method


def test_energy_conserved_without_torque(robot_true):
    phi, dphi = _start(robot_true)
    plant = sm.Plant(robot_true, phi, dphi, substep=1e-3)
    K0 = kinetic_energy(robot_true, phi, dphi)
    c0 = center_of_mass(robot_true, phi)
    v_c = plant.mu[:3] / robot_true.total_mass
    for _ in range(100):
        plant.step(np.zeros(7), 0.01)
    K = kinetic_energy(robot_true, plant.phi, plant.dphi)
    assert abs(K - K0) < 1e-9 * K0
    # The centre of mass moves on a straight line at constant speed (no external force).
    assert np.allclose(center_of_mass(robot_true, plant.phi), c0 + v_c * plant.t, atol=1e-10)


def test_power_balance_over_a_run(robot_true):
    """Kinetic energy gained = work of the arm torques (trapezoidal quadrature, fine steps)."""
    phi, dphi = _start(robot_true)
    plant = sm.Plant(robot_true, phi, dphi, substep=5e-4)
    K0 = kinetic_energy(robot_true, phi, dphi)
    tau = np.array([1.0, -0.5, 0.3, 0.2, 0.01, -0.01, 0.005])
    work, dq_prev = 0.0, plant.dphi[6:].copy()
    for _ in range(200):
        plant.step(tau, 1e-3)
        work += tau @ (0.5 * (dq_prev + plant.dphi[6:])) * 1e-3
        dq_prev = plant.dphi[6:].copy()
    K = kinetic_energy(robot_true, plant.phi, plant.dphi)
    assert abs((K - K0) - work) < 1e-6 * max(1.0, abs(work))


def test_plant_rejects_bad_input(robot):
    plant = sm.Plant(robot, np.zeros(13), np.zeros(13))
    with pytest.raises(ValueError, match="tau_arm"):
        plant.step(np.full(7, np.nan), 0.01)
    with pytest.raises(ValueError, match="tau_arm"):
        plant.step(np.zeros(6), 0.01)
    with pytest.raises(ValueError, match="phi0"):
        sm.Plant(robot, np.zeros(12), np.zeros(13))
    plant.step(np.ones(7), 0.01)
    plant.reset(np.zeros(13), np.zeros(13))
    assert plant.t == 0.0 and np.all(plant.phi == 0.0) and np.all(plant.mu == 0.0)


@pytest.mark.parametrize("start", ["10.2.1", "random"])
def test_free_drift_for_5_s_conserves_momentum_and_energy(robot, start):
    """Zero torque for 5 s: momentum constant to 1e-9, kinetic energy to 1e-8 (relative).

    Checked every 0.05 s (100 samples; the independent momentum and energy cost 3x a plant
    step): sampled every step, the worst drifts are the same order (1e-15 to 1e-14), six
    orders of magnitude inside the bounds.
    """
    if start == "10.2.1":
        phi = np.zeros(13)
        phi[8], phi[9] = np.deg2rad(60.0), np.deg2rad(-90.0)
        dphi = np.zeros(13)
        dphi[3] = 0.2
    else:
        rng = np.random.default_rng(5)
        phi, dphi = rng.uniform(-0.5, 0.5, 13), rng.normal(0.0, 0.2, 13)
    plant = sm.Plant(robot, phi, dphi, substep=1e-3)
    P0 = spatial_momentum_of_bodies(robot, phi, dphi)
    K0 = kinetic_energy(robot, phi, dphi)
    worst_P = worst_K = 0.0
    for k in range(1, 501):
        plant.step(np.zeros(7), 0.01)
        if k % 5:
            continue
        P = spatial_momentum_of_bodies(robot, plant.phi, plant.dphi)
        worst_P = max(worst_P, np.abs(P - P0).max() / np.abs(P0).max())
        worst_K = max(worst_K, abs(kinetic_energy(robot, plant.phi, plant.dphi) - K0) / K0)
    assert np.isclose(plant.t, 5.0)
    assert worst_P < 1e-9 and worst_K < 1e-8, (worst_P, worst_K)
