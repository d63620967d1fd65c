"""
The one dynamics interface (core/model.py): every route answers every method of the protocol.

Equality of the routes method by method, against the paper's functions, is test_fast.py's job
(on the paper's robot and generated chains). Here: each route implements the protocol with the
same signatures; physics every route must satisfy through the interface alone (the momentum of
the level-set velocity of eq. 68 is mu, eq. (51) conserves momentum and balances power, and
is consistent with the mass matrix and bias it reports); and the one name ``dynamics`` selects
the route in the plant, the controller and both scenario keys.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import yaml

import spacemanip_ros as sm
from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.core.errors import GainError, ScenarioError
from spacemanip_ros.core.fast import FastModel
from spacemanip_ros.core.model import DynamicsModel, dynamics_model
from spacemanip_ros.core.paper import PaperModel
from spacemanip_ros.core.terms import DYNAMICS, resolve_dynamics

METHODS = [name for name, _ in inspect.getmembers(DynamicsModel, inspect.isfunction)
           if not name.startswith("_")]


@pytest.fixture(scope="module")
def robot():
    return sm.load_robot()


@pytest.fixture(scope="module", params=DYNAMICS)
def model(request, robot):
    return dynamics_model(robot, request.param)


def _state(robot, seed):
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-1.0, 1.0, robot.n_dof)
    dphi = 0.5 * rng.normal(size=robot.n_dof)
    return phi, dphi, rng.normal(size=6), rng.normal(size=robot.n_arm)


def test_the_protocol_has_the_eight_methods():
    assert sorted(METHODS) == sorted([
        "mass_matrix", "bias", "output_jacobian", "momentum", "momentum_map",
        "forward_dynamics", "control_terms", "control_terms_measured"])


@pytest.mark.parametrize("cls", [PaperModel, FastModel])
def test_both_classes_implement_the_protocol_with_its_signatures(cls):
    for name in METHODS:
        expected = inspect.signature(getattr(DynamicsModel, name))
        assert list(inspect.signature(getattr(cls, name)).parameters) == list(
            expected.parameters), f"{cls.__name__}.{name}"


def test_every_name_gives_a_model_of_its_route(model, robot):
    assert isinstance(model, DynamicsModel) and model.robot is robot
    assert model.dynamics in ("paper", "numba", "numpy")
    assert isinstance(model, PaperModel) == (model.dynamics == "paper")


def test_an_unknown_name_is_refused_naming_the_choices(robot):
    with pytest.raises(ValueError, match="unknown dynamics 'quick'.*fast, paper, numba, numpy"):
        dynamics_model(robot, "quick")


@pytest.mark.parametrize("seed", [0, 1])
def test_level_set_velocity_carries_the_momentum(model, robot, seed):
    """Eqs. (68)–(70): ``dtheta = B - S dq`` gives the full velocity whose momentum is mu."""
    phi, dphi, mu, _ = _state(robot, seed)
    S, B = model.momentum_map(phi, mu)
    v = np.concatenate([B - S @ dphi[6:], dphi[6:]])
    assert np.abs(model.momentum(phi, v) - mu).max() < 1e-10 * np.abs(mu).max()
    terms = model.control_terms(phi, dphi[6:], mu)
    assert np.abs(terms.dphi - v).max() < 1e-12 * np.abs(v).max()
    mu_measured, measured = model.control_terms_measured(phi, dphi)
    assert np.abs(mu_measured - model.momentum(phi, dphi)).max() < 1e-12 * np.abs(mu).max()
    assert np.abs(measured.dphi - dphi).max() < 1e-10  # a measured state is on its level set
    # eq. (89): the output twist is the body Jacobian times the level-set velocity
    assert np.abs(measured.V_out - model.output_jacobian(phi) @ dphi).max() < 1e-10


@pytest.mark.parametrize("seed", [0, 1])
def test_forward_dynamics_is_eq_51_of_the_reported_terms(model, robot, seed):
    phi, dphi, _, tau = _state(robot, seed)
    ddphi = model.forward_dynamics(phi, dphi, tau)
    rhs = np.concatenate([np.zeros(6), tau]) - model.bias(phi, dphi)
    assert np.abs(model.mass_matrix(phi) @ ddphi - rhs).max() < 1e-10 * np.abs(rhs).max()


@pytest.mark.parametrize("seed", [0, 1])
def test_forward_dynamics_conserves_momentum_and_balances_power(model, robot, seed):
    """Forward dynamics conserve the momentum and balance the power of the torques.

    Along ``(phi + t dphi, dphi + t ddphi)``: dP/dt = 0 (no external force on the system) and
    dK/dt = dq . tau (the torques' power), by 4th-order central differences.
    """
    phi, dphi, _, tau = _state(robot, seed)
    ddphi = model.forward_dynamics(phi, dphi, tau)

    def ddt(f, h=1e-4):  # truncation ~ h^4 (7e-8 here), rounding ~ eps |P| / h
        def at(t):
            return f(phi + t * dphi + 0.5 * t * t * ddphi, dphi + t * ddphi)
        return (8 * (at(h) - at(-h)) - (at(2 * h) - at(-2 * h))) / (12 * h)

    P = model.momentum(phi, dphi)
    assert np.abs(ddt(model.momentum)).max() < 1e-7 * max(1.0, np.abs(P).max())
    K = 0.5 * dphi @ model.mass_matrix(phi) @ dphi
    power = ddt(lambda p, v: 0.5 * v @ model.mass_matrix(p) @ v)
    assert abs(power - dphi[6:] @ tau) < 1e-7 * max(1.0, K)


def test_plant_and_controller_hold_the_named_route(robot):
    phi, dphi, _, _ = _state(robot, 0)
    for name in DYNAMICS:
        route = resolve_dynamics(name)
        assert sm.Plant(robot, phi, dphi, dynamics=name).model.dynamics == route
        ctrl = sm.WorkspaceController(robot, D.KP, D.KD, D.KI, dynamics=name)
        assert ctrl.model.dynamics == ctrl.dynamics == route
    with pytest.raises(GainError, match="dynamics must be one of fast, paper, numba, numpy"):
        sm.WorkspaceController(robot, D.KP, D.KD, D.KI, dynamics="quick")


def test_controller_torque_is_the_same_on_every_route(robot):
    """The compiled law on the numba route, the numpy law on the others: same torque."""
    scen = sm.load_scenario("trapezoid")
    ref_robot = scen.controller_robot()
    g = sm.forward_kinematics(ref_robot, scen.phi0)
    ref = sm.Reference(g, np.full(6, 0.01), np.zeros(6))
    dphi = scen.dphi0 + 0.05
    taus = {name: sm.WorkspaceController(ref_robot, D.KP, D.KD, D.KI, dynamics=name)
            .step(scen.phi0, dphi, ref)[0] for name in DYNAMICS}
    for name, tau in taus.items():
        assert np.abs(tau - taus["paper"]).max() < 1e-9, name


def _scenario_file(tmp_path, section, value):
    with open(sm.load_scenario("trapezoid").source_path, encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    doc[section]["dynamics"] = value
    path = tmp_path / f"{section}_{value}.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("section", ["plant", "controller"])
def test_scenario_keys_name_the_route(tmp_path, section):
    scen = sm.load_scenario(_scenario_file(tmp_path, section, "numpy"))
    assert getattr(scen, "plant_dynamics" if section == "plant" else "dynamics") == "numpy"
    with pytest.raises(ScenarioError, match=f"{section}.dynamics: must be one of fast, paper"):
        sm.load_scenario(_scenario_file(tmp_path, section, "quick"))


def test_closed_loop_with_the_paper_plant_equals_the_fast_plant(tmp_path):
    """The plant's route from the scenario key: the same 0.2 s of 10.2.1 on both routes."""
    runs = []
    for value in ("paper", "fast"):
        scen = sm.load_scenario(_scenario_file(tmp_path, "plant", value))
        scen.duration = 0.2
        runs.append(sm.run_scenario(scen))
    assert len(runs[0].t) == len(runs[1].t) == 20
    assert np.abs(runs[0].ee_pose - runs[1].ee_pose).max() < 1e-10
    assert np.abs(runs[0].tau - runs[1].tau).max() < 1e-8
