"""A campaign run replayed through the three nodes (lockstep, recorded) equals its offline replay.

The dispersed plant, initial state and the seeded sensor/actuator model all reach the simulator
node.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from support_campaigns import write
from support_nodes import dds_env
from support_paths import ROOT

import spacemanip_ros as sm
from spacemanip_ros.core.control import law_terms
from spacemanip_ros.core.dispersion import run_draw
from spacemanip_ros.core.dispersion_file import load_dispersions
from spacemanip_ros.tools import campaign

EVERYTHING = """
links:
  '*': {mass_scale: {dist: uniform, low: 0.9, high: 1.1},
        inertia_scale: {dist: uniform, low: 0.9, high: 1.1}}
  link2: {com_offset: {dist: normal, sigma: 0.01}}
initial_state:
  joint_offset: {dist: normal, sigma: 0.01}
  base_linear_rate: {dist: normal, sigma: 0.005}
  base_angular_rate: {dist: normal, sigma: 0.005}
sensors:
  joint_position_sigma: {dist: fixed, value: 1.0e-4}
  joint_velocity_sigma: {dist: fixed, value: 2.0e-3}
  base_position_sigma: {dist: fixed, value: 1.0e-3}
  base_attitude_sigma: {dist: fixed, value: 1.0e-4}
  base_linear_velocity_sigma: {dist: fixed, value: 5.0e-4}
  base_angular_velocity_sigma: {dist: fixed, value: 5.0e-5}
  delay_steps: {dist: fixed, value: 1}
  torque_scale: {dist: normal, mean: 1.0, sigma: 0.03}
joints:
  wrist_y: {torque_bias: {dist: normal, sigma: 0.02},
            armature: {dist: uniform, low: 0.016, high: 0.024}}
  elbow_x: {armature: {dist: uniform, low: 0.112, high: 0.168}}
"""


def _local_ros(monkeypatch, domain: int) -> None:
    """Give this process the DDS child environment (the replay's nodes inherit it)."""
    for key, value in dds_env(domain).items():
        monkeypatch.setenv(key, value)
    monkeypatch.delenv("ROS_LOCALHOST_ONLY", raising=False)


@pytest.mark.dds
def test_ros_replay_matches_the_offline_replay(tmp_path, monkeypatch, domain):
    _local_ros(monkeypatch, domain)
    path = write(tmp_path, "everything.yaml", EVERYTHING)
    out = os.path.join(tmp_path, "camp")
    # The geared arm: the controller's model has the drives' rotor inertia, the plant the drawn.
    campaign.run_campaign("trapezoid_geared", path, 2, seed=4, output=out, workers=1,
                          duration=0.5, figures=False)
    task = campaign.task_of(out)
    res = campaign.replay_ros(task, 1, os.path.join(out, "replay-1"))
    assert res["steps"] == res["offline_steps"] == 50
    assert res["max_torque_difference"] <= 1e-9, res
    # The draw matters: the nominal run's torques differ from the recorded ones.
    scen = sm.load_scenario("trapezoid_geared")
    scen.duration = 0.5
    nominal = sm.run_scenario(scen)
    _, offline = campaign.replay_offline(task, 1)
    assert float(np.abs(nominal.tau - offline.tau).max()) > 1e-3
    spec = load_dispersions(path, scen.plant_robot())
    assert spec.sensors and spec.draw(task.seed, 1).armature  # sensors and rotor inertia drawn
    assert os.path.isfile(os.path.join(res["bag"], "metadata.yaml"))


@pytest.mark.dds
def test_ros_replay_with_latency_compensation_matches_the_offline_replay(tmp_path, monkeypatch,
                                                                         domain):
    """The same through the nodes with R4 on (``latency_steps`` 1, the draw's delay 1).

    The controller node takes ``guards.latency_steps`` from the scenario file as the offline
    controller does, and predicts from the same measured states and torques sent.
    """
    _local_ros(monkeypatch, domain)
    path = write(tmp_path, "everything.yaml", EVERYTHING)
    with open(os.path.join(ROOT, "config", "scenarios", "trapezoid_geared.yaml")) as f:
        text = f.read().replace('  safety: "on"', '  guards: {latency_steps: 1}\n  safety: "on"',
                                1)
    scenario = write(tmp_path, "geared_latency.yaml", text)
    scen = sm.load_scenario(scenario)
    assert "latency compensation R4" in law_terms(scen.safety, scen.guards)
    out = os.path.join(tmp_path, "camp")
    campaign.run_campaign(scenario, path, 2, seed=4, output=out, workers=1, duration=0.5,
                          figures=False)
    task = campaign.task_of(out)
    res = campaign.replay_ros(task, 1, os.path.join(out, "replay-1"))
    assert res["steps"] == res["offline_steps"] == 50
    assert res["max_torque_difference"] <= 1e-9, res
    # R4 acts: the same draw without it gives other torques.
    _, offline = campaign.replay_offline(task, 1)
    spec = load_dispersions(path, scen.plant_robot())
    without = scen.make_controller(guards={**scen.guards.as_dict(), "latency_steps": 0})
    plain, _ = run_draw(scen, spec.draw(task.seed, 1), n_steps=50,
                        nominal_plant=spec.nominal_plant, controller=without)
    assert float(np.abs(plain.tau - offline.tau).max()) > 1e-3
