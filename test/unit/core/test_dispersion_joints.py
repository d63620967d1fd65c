"""The ``joints`` section of dispersion files: per-joint actuator sizing and rotor inertia."""

from __future__ import annotations

import os

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.dispersion import dispersed_robot
from spacemanip_ros.core.dispersion_file import DispersionError, load_dispersions
from spacemanip_ros.core.dynamics import mass_matrix


def write(tmp_path, text: str) -> str:
    path = os.path.join(tmp_path, "d.yaml")
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


@pytest.fixture(scope="module")
def robot():
    return sm.load_scenario("trapezoid").plant_robot()


def test_a_joint_entry_overrides_the_wildcard(tmp_path, robot):
    path = write(tmp_path, """
joints:
  '*': {torque_bias: {dist: normal, sigma: 0.2}}
  wrist_x: {torque_bias: {dist: normal, sigma: 0.002}, torque_scale: {dist: fixed, value: 1.1}}
""")
    spec = load_dispersions(path, robot)
    bias = np.array([spec.draw(3, i).sensor.torque_bias for i in range(400)])
    sd = bias.std(axis=0)
    names = list(robot.arm_joint_names)
    w = names.index("wrist_x")
    assert np.all(np.abs(np.delete(sd, w) - 0.2) < 0.03), sd   # 400 draws: sd within ~10 %
    assert abs(sd[w] - 0.002) < 3e-4, sd
    scale = spec.draw(3, 0).sensor.torque_scale
    assert scale[w] == 1.1 and all(s == 1.0 for j, s in enumerate(scale) if j != w)


def test_the_sensors_shorthand_draws_what_the_wildcard_draws(tmp_path, robot):
    """``sensors.torque_bias`` is ``joints.'*'.torque_bias``: the same values, bit for bit."""
    dist = "{dist: normal, sigma: 0.2}"
    a = load_dispersions(write(tmp_path, f"sensors:\n  torque_bias: {dist}\n"), robot)
    b = load_dispersions(write(tmp_path, f"joints:\n  '*': {{torque_bias: {dist}}}\n"), robot)
    for i in range(5):
        assert a.draw(1, i).values() == b.draw(1, i).values()
    assert a.draw(1, 0).values() != a.draw(1, 1).values()


def test_drawn_armature_reaches_the_plant_and_keeps_the_others(tmp_path, robot):
    base = sm.load_robot(armature={"shoulder_z": 0.5})  # as a scenario's plant.armature
    path = write(tmp_path, """
joints:
  wrist_y: {armature: {dist: uniform, low: 0.02, high: 0.04}}
""")
    spec = load_dispersions(path, base)
    d = spec.draw(0, 2)
    assert set(d.armature) == {"wrist_y"} and 0.02 <= d.armature["wrist_y"] <= 0.04
    plant = dispersed_robot(base, d)
    arm = dict(zip(plant.arm_joint_names, plant.joint_armature, strict=True))
    assert arm["wrist_y"] == d.armature["wrist_y"] and arm["shoulder_z"] == 0.5
    # The joint-space inertia grows by exactly the drawn rotor inertia on that joint.
    phi = np.zeros(plant.n_dof)
    dM = mass_matrix(plant, phi) - mass_matrix(base, phi)
    j = 6 + list(plant.arm_joint_names).index("wrist_y")
    expect = np.zeros_like(dM)
    expect[j, j] = d.armature["wrist_y"]
    np.testing.assert_allclose(dM, expect, atol=1e-12)
    assert d.values()["armature.wrist_y"] == d.armature["wrist_y"]


def test_a_mass_draw_keeps_the_scenario_armature(tmp_path):
    base = sm.load_robot(armature={"elbow_x": 0.3})
    path = write(tmp_path, "links:\n  '*': {mass_scale: {dist: uniform, low: 0.9, high: 1.1}}\n")
    plant = dispersed_robot(base, load_dispersions(path, base).draw(0, 0))
    assert plant is not base
    np.testing.assert_array_equal(plant.joint_armature, base.joint_armature)


BAD = [
    ("joints:\n  no_joint: {torque_bias: {dist: fixed, value: 0.1}}\n", "joints.no_joint",
     "torque_bias"),
    ("joints:\n  wrist_x: {friction: {dist: fixed, value: 0.1}}\n", "joints.wrist_x.friction",
     "0.1"),
    ("joints:\n  wrist_x: {armature: {dist: normal, mean: 0.01, sigma: 0.01}}\n",
     "joints.wrist_x.armature", "0.01"),
    ("sensors:\n  torque_bias: {dist: normal, sigma: 0.2}\n"
     "joints:\n  wrist_x: {torque_bias: {dist: normal, sigma: 0.02}}\n",
     "joints.wrist_x.torque_bias", "sensors.torque_bias"),
]


@pytest.mark.parametrize("text, key, value", BAD)
def test_bad_joint_sections_name_file_key_and_value(tmp_path, robot, text, key, value):
    path = write(tmp_path, text)
    with pytest.raises(DispersionError) as info:
        load_dispersions(path, robot)
    msg = str(info.value)
    assert path in msg and key in msg and value in msg, msg
