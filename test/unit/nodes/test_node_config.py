"""The nodes' configuration (``nodes/node_config.py``) in process: parameters + scenario."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.nodes.node_config import (
    ControllerConfig,
    LiveGains,
    SimulatorConfig,
    scalar_or_list,
    sensor_model,
)

GUARDS = tuple(D.Guards().as_dict())
#: The controllers built here: numpy route, the paper's law (nothing to compile: milliseconds).
NUMPY = {"dynamics": "numpy", "safety": "off"}


def controller_values(**set_values: object) -> dict:
    """Return the controller's parameter values as the node holds them: all unset but those."""
    values = dict.fromkeys(("kp", "kd", "ki", "effort_limits", "dt", "w_t", "lambda0",
                            "feedforward", "dynamics", "safety", "momentum", "posture"))
    values.update({f"guards.{k}": None for k in GUARDS}, allow_unsafe_gains=False)
    values.update(set_values)
    return values


def scenario(**fields: object) -> SimpleNamespace:
    """Return a stand-in scenario: the fields the controller's configuration reads, no defaults."""
    base = {"kp": 70.0, "kd": 20.0, "ki": 5.0, "dt": 0.02, "w_t": 2.0, "lambda0": 100.0,
            "feedforward": "paper", "dynamics": "numpy", "safety": "off",
            "guards": D.Guards(integral_leak=0.5), "allow_unsafe_gains": False,
            "momentum": np.arange(6.0), "posture": None}
    base.update(fields)
    return SimpleNamespace(**base)


@pytest.fixture(scope="module")
def robot():
    return sm.load_scenario("trapezoid").controller_robot()


def test_unset_parameters_without_a_scenario_are_the_package_defaults():
    c = ControllerConfig.from_params(controller_values(), None)
    assert (c.kp, c.kd, c.ki, c.dt, c.w_t, c.lambda0) == (D.KP, D.KD, D.KI, D.DT, D.W_T,
                                                          D.LAMBDA0)
    assert (c.feedforward, c.dynamics, c.safety) == (D.FEEDFORWARD, D.DYNAMICS, D.SAFETY)
    assert c.momentum is None and c.posture is None and c.effort_limits is None
    assert c.guards == D.Guards().as_dict() and c.allow_unsafe_gains is False


def test_a_set_value_wins_over_the_scenario_even_a_former_sentinel():
    scen = scenario()
    c = ControllerConfig.from_params(controller_values(), scen)
    assert (c.kp, c.dt, c.lambda0, c.safety, c.dynamics) == (70.0, 0.02, 100.0, "off", "numpy")
    assert np.array_equal(c.momentum, np.arange(6.0))
    assert c.guards["integral_leak"] == 0.5
    c = ControllerConfig.from_params(controller_values(
        kp=[80.0], kd=[1.0, 2, 3, 4, 5, 6], lambda0=0.0, momentum=[1.0] * 6,
        **{"guards.integral_leak": 0.25}), scen)
    assert c.kp == 80.0  # a list of one is a scalar
    assert np.array_equal(c.kd, [1, 2, 3, 4, 5, 6])
    assert c.lambda0 == 0.0  # set: the plain pseudo-inverse, not the scenario's 100
    assert np.array_equal(c.momentum, np.ones(6))
    assert c.guards["integral_leak"] == 0.25
    zero = ControllerConfig.from_params(controller_values(**{"guards.integral_leak": 0.0}), scen)
    assert zero.guards["integral_leak"] == 0.0  # set to 0: off, not the scenario's
    assert c.guards["posture_gain"] == D.Guards(integral_leak=0.5).posture_gain


#: Each scalar field: a value set as a parameter, one the scenario gives, the package default.
FIELDS = {"kp": (80.0, 70.0, D.KP), "kd": (1.0, 20.0, D.KD), "ki": (2.0, 5.0, D.KI),
          "dt": (0.005, 0.02, D.DT), "w_t": (1.5, 2.0, D.W_T),
          "lambda0": (50.0, 100.0, D.LAMBDA0),
          "feedforward": ("corrected", "paper", D.FEEDFORWARD),
          "dynamics": ("numba", "numpy", D.DYNAMICS), "safety": ("on", "off", D.SAFETY)}


@pytest.mark.parametrize("name", FIELDS)
def test_each_field_is_the_parameter_else_the_scenario_else_the_default(name: str) -> None:
    set_value, from_scenario, default = FIELDS[name]
    assert set_value != from_scenario != default  # each rule told from the next
    assert getattr(ControllerConfig.from_params(controller_values(**{name: set_value}),
                                                scenario()), name) == set_value
    assert getattr(ControllerConfig.from_params(controller_values(), scenario()), name) \
        == from_scenario
    assert getattr(ControllerConfig.from_params(controller_values(), None), name) == default


def test_an_empty_list_is_unset():
    c = ControllerConfig.from_params(controller_values(kp=[], momentum=[], posture=[],
                                                       effort_limits=[]), scenario())
    assert c.kp == 70.0 and np.array_equal(c.momentum, np.arange(6.0))
    assert c.posture is None and c.effort_limits is None
    assert scalar_or_list([]) is None and scalar_or_list([2.0]) == 2.0
    assert scalar_or_list([1.0, 2.0]) == [1.0, 2.0] and scalar_or_list("x") == "x"


def test_allow_unsafe_gains_from_either_source():
    assert ControllerConfig.from_params(controller_values(allow_unsafe_gains=True),
                                        None).allow_unsafe_gains
    assert ControllerConfig.from_params(controller_values(),
                                        scenario(allow_unsafe_gains=True)).allow_unsafe_gains


def test_the_controller_built_from_a_configuration(robot):
    c = ControllerConfig.from_params(controller_values(kp=[1.0, 2, 3, 4, 5, 6], ki=[2.0],
                                                       effort_limits=[7.5], **NUMPY), None)
    ctrl = c.make_controller(robot)
    assert np.array_equal(np.diag(ctrl.kp), [1, 2, 3, 4, 5, 6])
    assert np.array_equal(ctrl.ki, 2.0 * np.eye(6)) and ctrl.dt == D.DT
    assert np.array_equal(ctrl.tau_max, np.full(robot.n_arm, 7.5))
    urdf = ControllerConfig.from_params(controller_values(**NUMPY), None).make_controller(robot)
    assert np.array_equal(urdf.tau_max, robot.effort_limits)


def test_live_gains_are_checked_held_and_applied(robot):
    gains = LiveGains(ControllerConfig.from_params(controller_values(**NUMPY), None)
                      .make_controller(robot))
    values = controller_values(**gains.in_use())
    assert values["kp"] == [D.KP] * 6 and values["effort_limits"] == list(robot.effort_limits)
    assert gains.refusal(values) is None
    assert gains.refusal({**values, "kd": [], "effort_limits": []}) == (
        "kd, effort_limits: a value is needed while configured (no unset)")
    refused = gains.refusal({**values, "ki": [20.0]})  # Kd = 15 < Ki: Theorem 1
    assert refused is not None and "Kd - Ki" in refused
    gains.changed({"kp", "input_timeout"})
    assert gains.pending == {"kp"}  # only the run-time parameters
    assert gains.apply({**values, "kp": [90.0]}) == ["kp"]
    assert np.array_equal(gains.ctrl.kp, 90.0 * np.eye(6)) and gains.pending == set()
    assert gains.apply({**values, "kp": [10.0]}) == []  # nothing pending: nothing set
    assert gains.ctrl.kp[0, 0] == 90.0


def simulator_values(**set_values: object) -> dict:
    """Return the simulator's parameter values as the node holds them: all unset but those."""
    values = {"scenario": "", "robot_description": "", "urdf_path": "", "output_frame": "",
              "plant_masses": None, "plant_armature": None}
    values.update(dict.fromkeys(("arm_deg", "arm", "arm_rate_deg", "arm_rate", "base",
                                 "base_rate", "dt", "substep", "duration", "dynamics",
                                 "limit_action")))
    values.update(set_values)
    return values


def test_simulator_run_length_and_limit_action():
    c = SimulatorConfig.from_params(simulator_values())
    assert (c.dt, c.substep, c.dynamics, c.n_steps) == (D.DT, D.SUBSTEP, D.DYNAMICS, None)
    assert c.brake  # open-ended, no scenario: brake
    assert np.allclose(np.degrees(c.phi0[6:]), [0, 0, 60, -90, 0, 0, 0])  # section 10's arm
    assert not SimulatorConfig.from_params(simulator_values(duration=1.0)).brake
    assert SimulatorConfig.from_params(simulator_values(dt=0.001, duration=0.0106)
                                       ).n_steps == 11  # rounded, not truncated
    assert not SimulatorConfig.from_params(simulator_values(limit_action="stop")).brake
    assert "velocity limit: brake" in c.summary("lockstep", "'world' -> 'base_link'", True)


def test_simulator_configuration_from_a_scenario():
    scen = sm.load_scenario("trapezoid")
    c = SimulatorConfig.from_params(simulator_values(scenario="trapezoid"))
    assert (c.dt, c.substep, c.n_steps) == (scen.dt, 0.005, 345)  # 3.45 s of 10 ms
    assert not c.brake and np.array_equal(c.phi0, scen.phi0)
    assert c.robot.total_mass == pytest.approx(scen.plant_robot().total_mass)  # Table 3
    assert c.robot.total_mass != pytest.approx(scen.controller_robot().total_mass)
    c = SimulatorConfig.from_params(simulator_values(scenario="trapezoid", duration=0.0,
                                                     limit_action="brake", base=[0.1] * 6))
    assert c.n_steps is None and c.brake  # set duration 0: until stopped, even with a scenario
    assert np.array_equal(c.phi0[:6], [0.1] * 6) and np.array_equal(c.phi0[6:], scen.phi0[6:])


def test_sensor_model_of_the_measurement_parameters():
    values = {f"measurement.{k}": 0.0 for k in sm.core.measurement.SIGMA_FIELDS}
    values.update({"measurement.delay_steps": 2, "measurement.torque_scale": [1.1],
                   "measurement.torque_bias": None, "measurement.seed": 7})
    model = sensor_model(values)
    assert model.delay_steps == 2 and model.seed == 7
    assert model.torque_scale == (1.1,) and model.torque_bias == ()
