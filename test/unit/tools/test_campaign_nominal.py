"""
Campaigns: the model a dispersion is about, the law option, and the dispersed plant as physics.

``nominal_plant`` chooses the scenario model the link factors multiply. The dispersed plant is
checked against an independent route for its masses (the loader's own mass overrides), against
Pinocchio on the written URDF for its dynamics, and against the conservation of momentum and
energy for its free motion.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from support_robots import pinocchio_model

import spacemanip_ros as sm
from spacemanip_ros.core import dispersion
from spacemanip_ros.core.dispersion import (
    Draw,
    dispersed_robot,
    dispersed_urdf,
    nominal_plant_robot,
    run_draw,
)
from spacemanip_ros.core.dispersion_file import DispersionError, load_dispersions
from spacemanip_ros.core.errors import SpacemanipError
from spacemanip_ros.core.momentum import center_of_mass, kinetic_energy, spatial_momentum_of_bodies
from spacemanip_ros.core.robot import TABLE3_TRUE_MASSES, load_robot
from spacemanip_ros.tools import campaign


@pytest.fixture(scope="module")
def scenario():
    return sm.load_scenario("trapezoid")


def write(tmp_path, name: str, text: str) -> str:
    path = os.path.join(tmp_path, name)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


def draw_of(robot, index: int = 0, **kw) -> Draw:
    n = robot.n_dof
    return Draw(index, phi0_offset=np.zeros(n), dphi0_offset=np.zeros(n), **kw)


def file_masses(robot) -> dict:
    """Return the ``<mass>`` of every link in the robot's URDF file, read directly."""
    root = ET.parse(robot.urdf_path).getroot()
    return {ln.get("name"): float(ln.find("inertial/mass").get("value"))
            for ln in root.findall("link") if ln.find("inertial") is not None}


def extreme_draw(robot) -> Draw:
    """Return a draw far from the nominal: every mass, inertia and CoM (not the base's)."""
    rng = np.random.default_rng(11)
    names = robot.body_names
    return draw_of(robot, mass_scale={n: float(rng.choice([0.7, 1.3])) for n in names},
                   inertia_scale={n: float(rng.choice([0.6, 1.4])) for n in names},
                   com_offset={n: rng.uniform(-0.02, 0.02, 3) for n in names
                               if robot.links[n].body != 0})


# ---- the file key ----------------------------------------------------------------------------

def test_nominal_plant_defaults_to_the_plant_and_is_read(tmp_path, scenario):
    rob = scenario.plant_robot()
    assert load_dispersions(write(tmp_path, "a.yaml", "name: a\n"), rob).nominal_plant == "plant"
    for which in ("plant", "controller"):
        path = write(tmp_path, f"{which}.yaml", f"nominal_plant: {which}\n")
        assert load_dispersions(path, rob).nominal_plant == which


@pytest.mark.parametrize("value", ["ctrl", "Table2", "1", "[plant]", "{a: 1}"])
def test_a_bad_nominal_plant_is_refused_naming_file_key_and_value(tmp_path, scenario, value):
    path = write(tmp_path, "bad.yaml", f"nominal_plant: {value}\n")
    with pytest.raises(DispersionError) as info:
        load_dispersions(path, scenario.plant_robot())
    msg = str(info.value)
    assert path in msg and "nominal_plant" in msg and "plant, controller" in msg, msg
    assert info.value.key == "nominal_plant" and str(info.value.value) in msg


def test_nominal_plant_robot_picks_the_scenario_model(scenario):
    assert nominal_plant_robot(scenario, "plant") is scenario.plant_robot()
    assert nominal_plant_robot(scenario, "controller") is scenario.controller_robot()
    with pytest.raises(ValueError, match="nominal_plant"):
        nominal_plant_robot(scenario, "truth")


def test_a_base_centre_of_mass_offset_is_refused_and_the_wildcard_skips_the_base(tmp_path,
                                                                                 scenario):
    rob = scenario.plant_robot()
    path = write(tmp_path, "base.yaml",
                 "links:\n  base_link: {com_offset: {dist: normal, sigma: 0.01}}\n")
    with pytest.raises(DispersionError) as info:
        load_dispersions(path, rob)
    msg = str(info.value)
    assert path in msg and "links.base_link.com_offset" in msg and "0.01" in msg, msg
    # Why: the base CoM is the origin of the base coordinates, so the same state would put the
    # plant's output 1 cm from where the controller's kinematics put it.
    moved = dispersed_robot(rob, draw_of(rob, com_offset={"base_link": np.array([0.01, 0, 0])}))
    gap = sm.forward_kinematics(moved, scenario.phi0) - sm.forward_kinematics(rob, scenario.phi0)
    assert np.linalg.norm(gap[:3, 3]) == pytest.approx(0.01, rel=1e-12)
    spec = load_dispersions(write(tmp_path, "all.yaml", "links:\n  '*': {com_offset: "
                                  "{dist: uniform, low: -0.01, high: 0.01}}\n"), rob)
    assert "base_link" not in spec.links and len(spec.links) == len(rob.body_names) - 1
    other = dispersed_robot(rob, spec.draw(0, 0))
    assert np.array_equal(other.xi, rob.xi) and np.array_equal(other.out_g0, rob.out_g0)


# ---- the shipped table3_masses ---------------------------------------------------------------

@pytest.mark.slow
def test_table3_masses_draws_every_plant_within_20_percent_of_the_estimate(scenario):
    """
    The file's width argument: Table 3 lies inside the box, and every draw does too.

    ``slow`` (300 robots built, ~3 s): the fast run keeps test_campaign.py's
    test_mass_inertia_and_com_dispersions_act_as_stated (a draw scales the masses as stated).
    """
    spec = load_dispersions("table3_masses", scenario.plant_robot())
    assert spec.nominal_plant == "controller"
    ctrl = scenario.controller_robot()
    est = {n: ctrl.links[n].mass for n in ctrl.body_names}
    table3 = np.array([TABLE3_TRUE_MASSES[n] / est[n] for n in ctrl.body_names])
    assert 0.8 < table3.min() < 0.82 and 1.18 < table3.max() < 1.2, table3  # 0.816 .. 1.19
    lo, hi, count = np.inf, -np.inf, 0
    for i in range(300):
        rob = dispersed_robot(nominal_plant_robot(scenario, spec.nominal_plant),
                              spec.draw(1, i))
        ratio = np.array([rob.links[n].mass / est[n] for n in ctrl.body_names])
        lo, hi, count = min(lo, ratio.min()), max(hi, ratio.max()), count + 1
    assert count == 300 and 0.8 <= lo < 0.81 and 1.19 < hi <= 1.2, (lo, hi)


@pytest.mark.slow
def test_the_same_factors_about_the_plant_reach_far_beyond_the_paper(scenario):
    """
    Scaling Table 3 by U(0.8, 1.2), as the file did, gives ratios to the estimate ~0.65-1.43.

    ``slow`` (300 robots built, ~3 s), as the test above.
    """
    spec = load_dispersions("table3_masses", scenario.plant_robot())
    ctrl = scenario.controller_robot()
    ratios = []
    for i in range(300):
        rob = dispersed_robot(scenario.plant_robot(), spec.draw(1, i))
        ratios += [rob.links[n].mass / ctrl.links[n].mass for n in ctrl.body_names]
    assert min(ratios) < 0.67 and max(ratios) > 1.4, (min(ratios), max(ratios))


# ---- zero dispersion and the plant route -----------------------------------------------------

ZERO_ABOUT_CONTROLLER = """
nominal_plant: controller
links:
  '*': {mass_scale: {dist: fixed, value: 1.0}, inertia_scale: {dist: normal, sigma: 0.0}}
"""


def test_zero_dispersion_about_the_controller_is_the_perfect_model_run_bit_for_bit(tmp_path):
    perfect = sm.load_scenario("trapezoid")
    perfect.plant_masses = perfect.controller_masses  # the plant is the controller's model
    nominal = sm.run_scenario(perfect)
    task = campaign.make_task("trapezoid", write(tmp_path, "z.yaml", ZERO_ABOUT_CONTROLLER), 2)
    row, res = campaign.run_one(task, 0)
    compared = 0
    for name, val in vars(nominal).items():
        if isinstance(val, np.ndarray):
            assert np.array_equal(getattr(res, name), val), name
            compared += 1
    assert compared >= 10 and row["success"] and row["final_position_error"] < 1e-6
    # ... and not the scenario's own (Table 3) plant: the mass difference shows.
    assert not np.array_equal(res.tau, sm.run_scenario(sm.load_scenario("trapezoid")).tau)


def test_run_draw_integrates_on_the_scenarios_plant_route(monkeypatch, scenario):
    seen = []
    real = dispersion.Plant

    def spy(*args, **kwargs):
        seen.append(kwargs.get("dynamics"))
        return real(*args, **kwargs)

    monkeypatch.setattr(dispersion, "Plant", spy)
    scen = sm.load_scenario("trapezoid")
    scen.plant_dynamics = "numpy"
    res, _ = run_draw(scen, draw_of(scen.plant_robot()), n_steps=3)
    assert seen == ["numpy"] and res.tau.shape == (3, 7)


# ---- the dispersed plant as a physical model -------------------------------------------------

@pytest.mark.parametrize("nominal", ["plant", "controller"])
def test_dispersed_masses_equal_the_loaders_own_mass_overrides(scenario, nominal):
    """
    Compare with an independent route, the loader's mass overrides.

    ``load_robot(masses=...)`` scales each link's inertia with its mass, as a draw does when its
    inertia factor equals its mass factor (a mass factor alone keeps the nominal inertia).
    """
    nom = nominal_plant_robot(scenario, nominal)
    rng = np.random.default_rng(3)
    scale = {n: float(rng.uniform(0.8, 1.2)) for n in nom.body_names}
    rob = dispersed_robot(nom, draw_of(nom, mass_scale=scale, inertia_scale=scale))
    base = TABLE3_TRUE_MASSES if nominal == "plant" else file_masses(nom)
    other = load_robot(nom.urdf_path, nom.output_frame,
                       masses={n: base[n] * scale[n] for n in nom.body_names})
    for name in ("xi", "body_D", "body_g0", "out_g0"):
        assert np.allclose(getattr(rob, name), getattr(other, name), rtol=1e-13, atol=1e-15), name
    assert rob.total_mass == pytest.approx(sum(base[n] * scale[n] for n in nom.body_names),
                                           rel=1e-14)


def test_an_end_effector_mass_change_stays_on_the_wrist_body_at_its_centre(scenario):
    """The end-effector is merged into wrist_x's body; both centres of mass sit at r_13."""
    nom = scenario.plant_robot()
    k = nom.links["end_effector"].body
    assert nom.links["wrist_x_link"].body == k
    rob = dispersed_robot(nom, draw_of(nom, mass_scale={"end_effector": 0.94}))
    m_ee = TABLE3_TRUE_MASSES["end_effector"]
    assert rob.body_D[k][0, 0] == pytest.approx(nom.body_D[k][0, 0] - 0.06 * m_ee, rel=1e-14)
    assert np.allclose(rob.body_g0[k], nom.body_g0[k], atol=1e-15)  # the CoM did not move
    assert np.allclose(rob.body_g0[k][:3, 3], [0.14, 4.5, 0.64], atol=1e-12)  # r_13
    others = [j for j in range(nom.n_bodies) if j != k]
    assert np.array_equal(rob.body_D[others], nom.body_D[others])
    # A mass factor alone keeps the rotational inertia about r_13; an inertia factor changes
    # the end-effector's share only (its file inertia for 0.5 kg, scaled to Table 3: eq. 129).
    assert np.allclose(rob.body_D[k][3:, 3:], nom.body_D[k][3:, 3:], rtol=1e-14, atol=0.0)
    rob = dispersed_robot(nom, draw_of(nom, inertia_scale={"end_effector": 0.94}))
    I_ee = 0.000208333333333 * m_ee / 0.5
    assert np.allclose(nom.body_D[k][3:, 3:] - rob.body_D[k][3:, 3:], 0.06 * I_ee * np.eye(3),
                       rtol=0.0, atol=1e-15)
    assert rob.body_D[k][0, 0] == nom.body_D[k][0, 0]


def test_dispersed_plant_agrees_with_pinocchio_on_the_written_urdf(tmp_path, scenario):
    nom = scenario.controller_robot()
    xml = dispersed_urdf(nom, extreme_draw(nom))
    path = write(tmp_path, "plant.urdf", xml)
    rob = load_robot(urdf_path=nom.urdf_path, output_frame=nom.output_frame, urdf_xml=xml)
    model = pinocchio_model(SimpleNamespace(urdf_path=path))
    data = model.createData()
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(3):
        phi, dphi = rng.uniform(-0.6, 0.6, 13), rng.normal(0.0, 0.5, 13)
        M_pin = pin.crba(model, data, phi)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        b_pin = pin.rnea(model, data, phi, dphi, np.zeros(13))
        M = sm.mass_matrix(rob, phi)
        assert np.abs(M - M_pin).max() < 1e-9 * np.abs(M).max()
        bias = sm.coriolis_matrix(rob, phi, dphi) @ dphi
        assert np.abs(bias - b_pin).max() < 1e-9 * max(1.0, np.abs(b_pin).max())
        assert np.linalg.eigvalsh(M)[0] > 0.0
        checked += 1
    assert checked == 3
    assert sum(pin_in.mass for pin_in in model.inertias) == pytest.approx(rob.total_mass,
                                                                          rel=1e-12)


def test_dispersed_plant_conserves_momentum_and_energy_without_torque(scenario):
    nom = scenario.controller_robot()
    rob = dispersed_robot(nom, extreme_draw(nom))
    for D in rob.body_D:  # every body: positive mass, inertia positive definite
        assert D[0, 0] > 0.0 and np.linalg.eigvalsh(D[3:, 3:])[0] > 0.0
        ev = np.linalg.eigvalsh(D[3:, 3:])
        assert ev[2] <= ev[0] + ev[1] + 1e-15  # the triangle inequality of a rigid body
    phi, dphi = scenario.phi0.copy(), scenario.dphi0.copy()
    dphi[6:] = np.linspace(-0.3, 0.3, 7)
    plant = sm.Plant(rob, phi, dphi, substep=1e-3)
    P0, K0 = spatial_momentum_of_bodies(rob, phi, dphi), kinetic_energy(rob, phi, dphi)
    c0, v_c = center_of_mass(rob, phi), P0[:3] / rob.total_mass
    steps = 0
    for _ in range(200):
        plant.step(np.zeros(7), 0.01)
        steps += 1
    P = spatial_momentum_of_bodies(rob, plant.phi, plant.dphi)
    assert steps == 200 and np.abs(P - P0).max() < 1e-9 * np.abs(P0).max()
    assert abs(kinetic_energy(rob, plant.phi, plant.dphi) - K0) < 1e-8 * K0
    assert np.allclose(center_of_mass(rob, plant.phi), c0 + v_c * plant.t, atol=1e-9)


# ---- the law option and the ROS replay -------------------------------------------------------

def test_campaign_safety_option_runs_the_chosen_law(tmp_path, scenario):
    with pytest.raises(SpacemanipError, match="safety"):
        campaign.make_task("trapezoid", "table3_masses", 1, safety="maybe")
    kw = {"runs": 2, "seed": 1, "workers": 1, "duration": 0.4, "figures": False}
    off = campaign.run_campaign("trapezoid", "table3_masses", safety="off",
                                output=str(tmp_path / "off"), **kw)
    on = campaign.run_campaign("trapezoid", "table3_masses", **kw)
    assert off.meta["law"] == "off" and on.meta["law"] == "on"
    runs = {}
    for law, summary in (("off", off), ("on", on)):
        scen = sm.load_scenario("trapezoid")
        scen.safety, scen.duration = law, 0.4
        spec = load_dispersions("table3_masses", scen.plant_robot())
        runs[law], _ = run_draw(scen, spec.draw(1, 1), nominal_plant="controller")
        # each row is the run of its own law (bit for bit: one build, one machine)
        assert summary.rows[1]["max_torque"] == float(np.abs(runs[law].tau).max())
        assert summary.rows[1]["max_position_error"] == float(
            np.max(runs[law].telemetry["position_error"]))
    # the laws differ where the mechanism guarantees it: the safe law's null-space damping acts
    # from the second command on (the first, where no guard acts, may be the same float)
    assert np.abs(runs["off"].tau[1:] - runs["on"].tau[1:]).max() > 1e-6
    text = (tmp_path / "off" / "summary.md").read_text(encoding="utf-8")
    assert "Controller law: safety off" in text and "scenario's controller model" in text
    assert campaign.task_of(str(tmp_path / "off")).safety == "off"  # replay keeps the law
    assert campaign.parse_args(["x", "-o", "d", "--safety", "off"]).safety == "off"
    with pytest.raises(SystemExit):
        campaign.parse_args(["x", "-o", "d", "--safety", "paper"])


def test_ros_replay_parameters_use_the_files_nominal_and_the_law(tmp_path, scenario):
    task = campaign.make_task("trapezoid", "table3_masses", 1, safety="off")
    spec = load_dispersions("table3_masses", scenario.plant_robot())
    draw = spec.draw(1, 4)
    params = campaign.ros_overrides(task, 4, str(tmp_path))
    assert params["controller"] == {"safety": "off"}
    written = file_masses(SimpleNamespace(urdf_path=params["simulator"]["urdf_path"]))
    est = file_masses(scenario.controller_robot())  # Table 2, as in the URDF
    for name, s in draw.mass_scale.items():
        assert written[name] == pytest.approx(est[name] * s, rel=1e-15), name
    assert "controller" not in campaign.ros_overrides(
        campaign.make_task("trapezoid", "table3_masses", 1), 4, str(tmp_path))
