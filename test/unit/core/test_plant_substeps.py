"""
The plant's compiled sub-step loop (``FastModel.substeps``) against the Python loops.

The compiled loop takes every RK4 sub-step of a plant step (four stages of eq. 51 and the
momentum projection of eq. 68) in one call, writing into arrays the plant owns. Over a few
hundred sub-steps it must follow the numpy backend's Python loop and the paper's route to
1e-10, keep the momentum (the independent body sum, eqs. 58–60), and end a step the way the
Python loop does: a torque refused, the base Euler singularity reported, the state kept.
"""

from __future__ import annotations

import numpy as np
import pytest
from support_robots import ARMATURE, DAMPING, FRICTION, robot_with_dynamics

from spacemanip_ros.core import fast
from spacemanip_ros.core.momentum import spatial_momentum_of_bodies
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.robot import load_robot
from spacemanip_ros.core.terms import DYNAMICS

#: Torque amplitudes per arm joint: the wrist bodies weigh 0.1 kg (without armature the wrist
#: reaches 8 rad/s, below its 10 rad/s limit).
TAU_SCALE = np.array([0.6, 0.6, 0.3, 0.3, 6e-4, 6e-4, 3e-4])
#: 400 sub-steps of 5 ms (the scenarios' sub-step): 2 s of motion.
N_STEPS, DT = 200, 0.01


def _robot(kind: str):
    if kind == "dissipative":
        return robot_with_dynamics(DAMPING, FRICTION, ARMATURE)
    return load_robot(masses="table3", armature=ARMATURE if kind == "armature" else None)


def _start(robot, seed: int = 2) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.6, 0.6, robot.n_dof), 0.2 * rng.normal(size=robot.n_dof)


def _torque(k: int) -> np.ndarray:
    return TAU_SCALE * np.sin(0.05 * k + np.arange(7))


def _trajectories(robot, routes: tuple[str, ...], n_steps: int) -> dict[str, np.ndarray]:
    """Return per route the states ``[phi, dphi]`` after each of ``n_steps`` plant steps."""
    phi, dphi = _start(robot)
    out = {}
    for route in routes:
        plant = Plant(robot, phi, dphi, substep=5e-3, dynamics=route)
        states = []
        for k in range(n_steps):
            plant.step(_torque(k), DT)
            assert plant.out_of_range() == "", plant.out_of_range()  # valid to the end
            states.append(np.concatenate([plant.phi, plant.dphi]))
        out[route] = np.array(states)
    return out


def _assert_close(a: np.ndarray, b: np.ndarray) -> None:
    """Every state of ``a`` equals ``b``'s to 1e-10 relative to the state's size."""
    err = np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)
    assert err.max() < 1e-10, (err.argmax(), err.max())


@pytest.mark.parametrize("kind", ["bare", "armature", "dissipative"])
def test_compiled_substeps_follow_the_python_loop_for_400_substeps(kind):
    """Compiled loop (one call per step) against numpy (Python RK4 loop, numpy projection)."""
    robot = _robot(kind)
    runs = _trajectories(robot, ("numba", "numpy"), N_STEPS)
    moved = np.abs(runs["numpy"][-1] - np.concatenate(_start(robot))).max()
    assert moved > 0.1  # the arm moved: the comparison is not between two resting states
    _assert_close(runs["numba"], runs["numpy"])
    phi0, dphi0 = _start(robot)
    mu0 = spatial_momentum_of_bodies(robot, phi0, dphi0)
    for state in runs["numba"][::20]:
        mu = spatial_momentum_of_bodies(robot, state[:13], state[13:])
        assert np.abs(mu - mu0).max() < 1e-12 * np.abs(mu0).max()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["bare", "armature"])
def test_compiled_substeps_follow_the_paper_route_for_300_substeps(kind):
    """
    Compiled loop against the paper's route (eqs. 43–51, 65, 69–70).

    The fast subset keeps ``test_plant_routes.test_fast_backends_agree_with_paper_over_a_step``
    (20 sub-steps against the paper) and the 400 sub-steps against the numpy loop above.
    """
    runs = _trajectories(_robot(kind), ("numba", "paper"), 150)
    _assert_close(runs["numba"], runs["paper"])


@pytest.mark.parametrize("dynamics", DYNAMICS)
@pytest.mark.parametrize("tau", [np.full(7, np.nan), np.r_[np.zeros(6), np.inf], np.zeros(6)],
                         ids=["nan", "inf", "short"])
def test_a_bad_torque_is_refused_and_the_state_kept(dynamics, tau):
    robot = load_robot(masses="table3")
    phi, dphi = _start(robot)
    plant = Plant(robot, phi, dphi, dynamics=dynamics)
    with pytest.raises(ValueError, match="tau_arm must be 7 finite numbers"):
        plant.step(tau, DT)
    assert plant.stopped == "" and plant.t == 0.0
    assert np.array_equal(plant.phi, phi) and np.array_equal(plant.dphi, dphi)
    plant.step(np.zeros(7), DT)  # and it still steps
    assert plant.t == DT and not np.array_equal(plant.phi, phi)


def test_the_base_singularity_stops_both_fast_routes_alike(monkeypatch):
    """
    With the singular band widened to ``|cos phi[4]| < 0.999``, the first sub-step ends in it.

    Both fast routes stop with the same reason: the singular angle the sub-step reached, which
    is not the angle of the kept state.
    """
    monkeypatch.setattr(fast, "BASE_SINGULARITY_COS", 0.999)
    robot = load_robot(masses="table3")
    phi, dphi = _start(robot)
    dphi[4] = 1.0  # phi[4] moves by 5 mrad in the first sub-step
    plants = [Plant(robot, phi, dphi, substep=5e-3, dynamics=d) for d in ("numba", "numpy")]
    for plant in plants:
        plant.step(np.zeros(7), DT)
        assert plant.stopped.startswith("plant diverged at t = 0.00 s: base parameterization")
        assert plant.out_of_range() == plant.stopped
        assert np.array_equal(plant.phi, phi) and plant.t == 0.0
    assert plants[0].stopped == plants[1].stopped
    assert f"{phi[4]:.6f} rad" not in plants[0].stopped


def test_each_step_returns_fresh_state_arrays():
    """A caller holding the previous state (the controller, the loop's records) keeps it."""
    robot = load_robot(masses="table3")
    plant = Plant(robot, *_start(robot))
    plant.step(np.zeros(7), DT)
    held = plant.phi, plant.dphi
    copies = held[0].copy(), held[1].copy()
    plant.step(np.ones(7), DT)
    assert np.array_equal(held[0], copies[0]) and np.array_equal(held[1], copies[1])
    assert not np.array_equal(plant.phi, held[0])
