"""Campaigns: sensor/actuator models, dispersion files and draws, the local runner, results."""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from support_campaigns import SHORT, tables_equal, write

import spacemanip_ros as sm
from spacemanip_ros.core.base_state import base_pose
from spacemanip_ros.core.closed_loop import run_closed_loop
from spacemanip_ros.core.dispersion import (
    Draw,
    dispersed_robot,
    dispersed_urdf,
    run_draw,
)
from spacemanip_ros.core.dispersion_file import DispersionError, load_dispersions
from spacemanip_ros.core.lie import log_so3
from spacemanip_ros.core.measurement import SensorActuator, SensorActuatorModel
from spacemanip_ros.core.robot import load_robot
from spacemanip_ros.tools import campaign, campaign_report


@pytest.fixture(scope="module")
def scenario():
    return sm.load_scenario("trapezoid")


def _draw(robot, **kw) -> Draw:
    n = robot.n_dof
    return Draw(0, phi0_offset=np.zeros(n), dphi0_offset=np.zeros(n), **kw)


# ---- measurement and actuation ---------------------------------------------------------------

def test_sensor_model_off_returns_its_inputs(robot_true):
    sens = SensorActuator(SensorActuatorModel(), robot_true)
    phi, dphi, tau = np.ones(13), np.ones(13), np.ones(7)
    m_phi, m_dphi = sens.measure(0, phi, dphi)
    assert m_phi is phi and m_dphi is dphi and sens.actuate(tau) is tau
    assert not SensorActuatorModel().active


def test_delay_gives_the_state_of_k_minus_d(robot_true):
    sens = SensorActuator(SensorActuatorModel(delay_steps=2), robot_true)
    seen = []
    for k in range(6):
        phi = np.full(13, float(k))
        seen.append(sens.measure(k, phi, -phi)[0][0])
    assert seen == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]
    sens.reset()
    assert sens.measure(0, np.full(13, 9.0), np.zeros(13))[0][0] == 9.0


def test_noise_statistics_and_reproducibility(robot_true):
    model = SensorActuatorModel(joint_position_sigma=1e-3, joint_velocity_sigma=2e-3,
                                base_position_sigma=3e-3, base_attitude_sigma=4e-3,
                                base_linear_velocity_sigma=5e-3,
                                base_angular_velocity_sigma=6e-3, seed=11)
    a, b = SensorActuator(model, robot_true), SensorActuator(model, robot_true)
    z = np.array([a.noise(k) for k in range(4000)])
    sig = np.array([1e-3] * 7 + [2e-3] * 7 + [3e-3] * 3 + [4e-3] * 3 + [5e-3] * 3 + [6e-3] * 3)
    assert np.all(np.abs(z.std(axis=0) / sig - 1.0) < 0.06)
    assert np.all(np.abs(z.mean(axis=0)) < 4 * sig / np.sqrt(4000))
    # Any instant, asked in any order by another object, gives the same sample.
    assert np.array_equal(b.noise(3999), z[3999]) and np.array_equal(b.noise(7), z[7])
    other = SensorActuator(SensorActuatorModel(joint_position_sigma=1e-3, seed=12), robot_true)
    assert not np.array_equal(other.noise(7)[:7], z[7, :7])


def test_base_noise_is_applied_to_the_pose_and_body_twist(robot_true):
    model = SensorActuatorModel(base_position_sigma=1e-2, base_attitude_sigma=2e-2,
                                base_linear_velocity_sigma=3e-2,
                                base_angular_velocity_sigma=4e-2, seed=5)
    sens = SensorActuator(model, robot_true)
    phi = np.concatenate([[0.1, -0.2, 0.3, 0.4, -0.3, 0.2], np.full(7, 0.1)])
    dphi = np.concatenate([[0.01, 0.02, -0.03, 0.2, -0.1, 0.05], np.zeros(7)])
    phi_m, dphi_m = sens.measure(0, phi, dphi)
    z = sens.noise(0)[14:]
    g, g_m = base_pose(robot_true, phi[:6]), base_pose(robot_true, phi_m[:6])
    assert np.allclose(g_m[:3, 3] - g[:3, 3], z[:3], atol=1e-12)
    assert np.allclose(log_so3(g[:3, :3].T @ g_m[:3, :3]), z[3:6], atol=1e-12)
    V = sm.base_body_twist(robot_true, phi[:6], dphi[:6])
    V_m = sm.base_body_twist(robot_true, phi_m[:6], dphi_m[:6])
    assert np.allclose(V_m - V, z[6:12], atol=1e-12)
    assert np.array_equal(phi_m[6:], phi[6:]) and np.array_equal(dphi_m[6:], dphi[6:])


def test_actuator_scale_bias_and_limit(robot_true):
    scale, bias = tuple(np.linspace(0.9, 1.1, 7)), tuple(np.linspace(-1, 1, 7))
    sens = SensorActuator(SensorActuatorModel(torque_scale=scale, torque_bias=bias), robot_true)
    tau = np.array([10.0, -20.0, 30.0, 199.0, -5.0, 99.9, 0.0])
    expected = np.clip(np.array(scale) * tau + np.array(bias), -robot_true.effort_limits,
                       robot_true.effort_limits)
    assert np.array_equal(sens.actuate(tau), expected)
    assert np.all(np.abs(sens.actuate(tau * 10)) <= robot_true.effort_limits)
    with pytest.raises(ValueError, match="torque_scale needs 7"):
        SensorActuator(SensorActuatorModel(torque_scale=(1.0, 1.0)), robot_true)


@pytest.mark.parametrize("kwargs, what", [({"joint_position_sigma": -1.0}, "joint_position"),
                                          ({"delay_steps": -1}, "delay_steps"),
                                          ({"delay_steps": 1.5}, "delay_steps"),
                                          ({"torque_bias": (float("nan"),)}, "torque_bias")])
def test_sensor_model_refuses_bad_values(kwargs, what):
    with pytest.raises(ValueError, match=what):
        SensorActuatorModel(**kwargs)


def test_offline_loop_with_a_sensor_that_is_off_is_bit_for_bit(scenario):
    def run(with_sensor: bool):
        plant = sm.Plant(scenario.plant_robot(), scenario.phi0, scenario.dphi0,
                         scenario.substep)
        traj = scenario.make_trajectory(sm.forward_kinematics(scenario.controller_robot(),
                                                              scenario.phi0))
        sens = SensorActuator(SensorActuatorModel(), plant.robot) if with_sensor else None
        return run_closed_loop(plant, scenario.make_controller(), traj, scenario.dt, 60,
                               sensor=sens)

    a, b = run(False), run(True)
    assert np.array_equal(a.tau, b.tau) and np.array_equal(a.phi, b.phi)


def test_delay_changes_the_commands_as_a_delayed_state_would(scenario):
    """With a 1-period delay, the controller's first two commands answer the initial state."""
    draw = _draw(scenario.plant_robot(), sensor=SensorActuatorModel(delay_steps=1))
    res, _ = run_draw(scenario, draw, n_steps=5)
    nominal, _ = run_draw(scenario, _draw(scenario.plant_robot()), n_steps=5)
    assert np.array_equal(res.mu_estimate[1], nominal.mu_estimate[0])
    assert not np.array_equal(res.tau[2], nominal.tau[2])


# ---- dispersed robots ------------------------------------------------------------------------

def test_dispersed_urdf_with_nominal_values_rebuilds_the_nominal_plant(scenario):
    nom = scenario.plant_robot()
    draw = _draw(nom, mass_scale=dict.fromkeys(nom.body_names, 1.0))
    rebuilt = load_robot(urdf_path=nom.urdf_path, output_frame=nom.output_frame,
                         urdf_xml=dispersed_urdf(nom, draw))
    for name in ("xi", "body_D", "body_g0", "out_g0", "effort_limits"):
        assert np.array_equal(getattr(rebuilt, name), getattr(nom, name)), name
    assert dispersed_robot(nom, draw) is nom


def test_mass_inertia_and_com_dispersions_act_as_stated(scenario):
    nom = scenario.plant_robot()
    link = "link2"
    k = nom.links[link].body
    assert nom.body_groups[k] == (link,)
    offset = np.array([0.01, -0.02, 0.03])
    draw = _draw(nom, mass_scale={link: 1.1}, inertia_scale={link: 0.8},
                 com_offset={link: offset})
    rob = dispersed_robot(nom, draw)
    m0 = nom.links[link].mass
    assert rob.links[link].mass == pytest.approx(1.1 * m0, rel=1e-15)
    assert rob.total_mass == pytest.approx(nom.total_mass + 0.1 * m0, rel=1e-14)
    assert np.allclose(rob.body_D[k][3:, 3:], 0.8 * nom.body_D[k][3:, 3:], rtol=1e-14, atol=0)
    R = nom.links[link].g_body_link[:3, :3]  # link frame in world at the zero configuration
    assert np.allclose(rob.body_g0[k][:3, 3] - nom.body_g0[k][:3, 3], R @ offset, atol=1e-14)
    others = [j for j in range(nom.n_bodies) if j != k]
    assert np.array_equal(rob.body_D[others], nom.body_D[others])
    assert np.array_equal(rob.xi, nom.xi)  # the base CoM (world origin) did not move


# ---- dispersion files ------------------------------------------------------------------------

def test_shipped_dispersion_files_load(scenario):
    for name in ("table3_masses", "sensors_actuators", "realistic"):
        spec = load_dispersions(name, scenario.plant_robot())
        assert spec.success and spec.name == name
    spec = load_dispersions("table3_masses", scenario.plant_robot())
    assert set(spec.links) == set(scenario.plant_robot().body_names)
    d = spec.draw(0, 0)
    assert all(0.8 <= v <= 1.2 for v in d.mass_scale.values())
    assert len(d.mass_scale) == len(d.inertia_scale) == 10


def test_draw_depends_only_on_seed_and_index(scenario):
    spec = load_dispersions("sensors_actuators", scenario.plant_robot())
    a = [spec.draw(7, i).values() for i in (3, 0, 1)]
    b = [spec.draw(7, i).values() for i in (1, 0, 3)][::-1]
    assert a == b
    assert spec.draw(7, 3).values() != spec.draw(7, 4).values()
    assert spec.draw(7, 3).values() != spec.draw(8, 3).values()
    # The same stream as SeedSequence(S).spawn(N)[i], for any N > i.
    ref = np.random.default_rng(np.random.SeedSequence(7).spawn(10)[3]).random(4)
    own = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(3,))).random(4)
    assert np.array_equal(ref, own)


BAD_FILES = [
    ("unknown_top: 1\n", "unknown_top", "1"),
    ("links:\n  no_such_link: {mass_scale: {dist: fixed, value: 1.0}}\n", "links.no_such_link",
     "mass_scale"),
    ("initial_state:\n  joint_offset: {dist: normal, sigma: -0.1}\n",
     "initial_state.joint_offset.sigma", "-0.1"),
    ("links:\n  '*': {mass_scale: {dist: gamma, low: 1}}\n", "links.*.mass_scale.dist", "gamma"),
    ("links:\n  '*': {mass_scale: {dist: uniform, low: 0.0, high: 1.2}}\n",
     "links.*.mass_scale", "0.0"),
    ("links:\n  link1: {mass_scale: {dist: uniform, low: 1.2, high: 0.8}}\n",
     "links.link1.mass_scale.high", "0.8"),
    ("sensors:\n  joint_position_sigma: {dist: normal, mean: 0.0, sigma: 1e-3}\n",
     "sensors.joint_position_sigma", "normal"),
    ("sensors:\n  delay_steps: {dist: fixed, value: 1.5}\n", "sensors.delay_steps", "1.5"),
    ("sensors:\n  joint_noise: {dist: fixed, value: 1.0}\n", "sensors.joint_noise", "1.0"),
    ("success:\n  final_position_error: -1\n", "success.final_position_error", "-1"),
    ("links:\n  '*': {mass_scale: {dist: fixed, valu: 1.0}}\n", "links.*.mass_scale.valu",
     "1.0"),
]


@pytest.mark.parametrize("text, key, value", BAD_FILES)
def test_bad_dispersion_files_name_file_key_and_value(tmp_path, scenario, text, key, value):
    path = write(tmp_path, "bad.yaml", text)
    with pytest.raises(DispersionError) as info:
        load_dispersions(path, scenario.plant_robot())
    msg = str(info.value)
    assert path in msg and key in msg and value in msg, msg


def test_bad_dispersion_file_is_refused_before_any_run(tmp_path, monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(campaign, "run_chunk", lambda *a: calls.append(a) or [])
    path = write(tmp_path, "bad.yaml", "links:\n  lnk1: {mass_scale: {dist: fixed, value: 1}}\n")
    out = os.path.join(tmp_path, "out")
    rc = campaign.main(["trapezoid", "--dispersions", path, "--runs", "3", "--output", out])
    assert rc == 2 and calls == [] and not os.path.exists(out)
    err = capsys.readouterr().err
    assert path in err and "links.lnk1" in err


# ---- the runner ------------------------------------------------------------------------------

ZERO = """
links:
  '*': {mass_scale: {dist: fixed, value: 1.0}, inertia_scale: {dist: normal, sigma: 0.0},
        com_offset: {dist: uniform, low: 0.0, high: 0.0}}
initial_state:
  joint_offset: {dist: normal, sigma: 0.0}
  base_angular_rate: {dist: fixed, value: 0.0}
sensors:
  joint_position_sigma: {dist: fixed, value: 0.0}
  delay_steps: {dist: fixed, value: 0}
  torque_scale: {dist: normal, mean: 1.0, sigma: 0.0}
  torque_bias: {dist: fixed, value: 0.0}
"""


@pytest.mark.slow
def test_zero_dispersion_equals_nominal_run_scenario_bit_for_bit(tmp_path, scenario):
    path = write(tmp_path, "zero.yaml", ZERO)
    nominal = sm.run_scenario(scenario)
    task = campaign.make_task("trapezoid", path, seed=3)
    count = 0
    for i in (0, 1):
        row, res = campaign.run_one(task, i)
        for name, val in vars(nominal).items():
            if isinstance(val, np.ndarray):
                assert np.array_equal(getattr(res, name), val), (i, name)
        for f, val in nominal.telemetry.items():
            assert np.array_equal(res.telemetry[f], val, equal_nan=True), (i, f)
        assert row["stop_reason"] == "completed" and row["success"]
        count += 1
    assert count == 2


def test_one_and_two_local_workers_give_identical_tables(scenario):
    kw = {"runs": 4, "seed": 5, "duration": SHORT, "chunk_size": 1, "figures": False}
    one = campaign.run_campaign("trapezoid", "sensors_actuators", workers=1, **kw)
    two = campaign.run_campaign("trapezoid", "sensors_actuators", workers=2, **kw)
    assert len(one.rows) == 4 and [r["run"] for r in one.rows] == [0, 1, 2, 3]
    assert tables_equal(one.rows, two.rows)
    assert len({r["d.sensors.seed"] for r in one.rows}) == 4  # the runs did differ


def test_a_local_worker_killed_mid_campaign_loses_no_result(monkeypatch):
    kw = {"runs": 8, "seed": 9, "duration": 0.5, "chunk_size": 1, "figures": False}
    reference = campaign.run_campaign("trapezoid", "table3_masses", workers=1, **kw)
    killed, pools = [], []
    real_pool = campaign.ProcessPoolExecutor

    def counting_pool(*args, **kwargs):
        pools.append(1)
        return real_pool(*args, **kwargs)

    monkeypatch.setattr(campaign, "ProcessPoolExecutor", counting_pool)

    def progress(done: int, total: int) -> None:
        children = multiprocessing.active_children()
        if not killed and done >= 2 and children:
            os.kill(children[0].pid, signal.SIGKILL)
            killed.append(done)

    result = campaign.run_campaign("trapezoid", "table3_masses", workers=2, progress=progress,
                                   **kw)
    assert killed and killed[0] < 8
    assert len(pools) >= 2  # the broken pool was replaced for the chunks not returned
    assert [r["run"] for r in result.rows] == list(range(8))
    assert tables_equal(result.rows, reference.rows)


FIGURES = ("histograms.png", "influence.png", "worst_traces.png")


def test_results_files_replay_and_summary(tmp_path, monkeypatch):
    """Tables, summary and replay of a written campaign; the figures' inputs, not drawn.

    The figures get the worst runs, re-run; matplotlib draws them in
    test_campaign_figures_are_written (slow).
    """
    drawn = []
    monkeypatch.setattr(campaign.report, "write_figures",
                        lambda cols, traces, out_dir: drawn.append((cols, traces, out_dir)))
    out = os.path.join(tmp_path, "camp")
    res = campaign.run_campaign("trapezoid", "table3_masses", 5, seed=2, output=out,
                                workers=1, duration=SHORT)
    for name in ("results.parquet", "results.csv", "summary.md", "campaign.json",
                 "dispersions.yaml"):
        assert os.path.getsize(os.path.join(out, name)) > 0, name
    table = campaign_report.read_table(os.path.join(out, "results.parquet"))
    assert table["run"] == [0, 1, 2, 3, 4]
    assert tables_equal(campaign.report_rows(table), res.rows)
    with open(os.path.join(out, "results.csv"), encoding="utf-8") as f:
        assert len(f.read().strip().splitlines()) == 6
    # The figures get every column and the re-run traces of the worst runs, which reproduce
    # their rows.
    ((cols, traces, out_dir),) = drawn
    assert out_dir == out and cols is res.columns
    assert sorted(traces) == sorted(campaign_report.worst_runs(res.columns)) == [0, 1, 2, 3, 4]
    for r, trace in traces.items():
        assert float(np.abs(trace.tau).max()) == res.rows[r]["max_torque"], r
    # Replay of run 3 from the written campaign equals its row exactly.
    row, _ = campaign.replay_offline(campaign.task_of(out), 3)
    assert tables_equal([row], [res.rows[3]])
    assert campaign.main(["--replay-run", "3", "--output", out]) == 0
    text = Path(out, "summary.md").read_text(encoding="utf-8")
    k = sum(res.columns["success"])
    lo, hi = campaign_report.wilson_interval(k, 5)
    assert f"Success: {k} / 5" in text and f"{100 * hi:.1f} %" in text
    assert "| max_torque |" in text


@pytest.mark.slow
def test_campaign_figures_are_written(tmp_path):
    """Matplotlib renders the three figures (their inputs: test_results_files_replay_and_...)."""
    out = os.path.join(tmp_path, "camp")
    campaign.run_campaign("trapezoid", "table3_masses", 5, seed=2, output=out, workers=1,
                          duration=SHORT)
    for name in FIGURES:
        with open(os.path.join(out, name), "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n", name


def test_replay_detects_a_row_that_differs(tmp_path):
    out = os.path.join(tmp_path, "camp")
    campaign.run_campaign("trapezoid", "table3_masses", 2, seed=2, output=out, workers=1,
                          duration=0.05, figures=False)

    table = pq.read_table(os.path.join(out, "results.parquet")).to_pydict()
    table["max_torque"][1] += 1e-12

    pq.write_table(pa.table(table), os.path.join(out, "results.parquet"))
    assert campaign.main(["--replay-run", "1", "--output", out]) == 1
    assert campaign.main(["--replay-run", "0", "--output", out]) == 0


# ---- metrics and statistics ------------------------------------------------------------------

def test_wilson_interval_closed_forms():
    z = campaign_report.Z95
    for n in (1, 6, 100):
        lo, hi = campaign_report.wilson_interval(0, n)
        assert lo == pytest.approx(0.0, abs=1e-15)
        assert hi == pytest.approx(z * z / (n + z * z), rel=1e-12)
    for k, n in ((3, 10), (45, 50)):
        lo, hi = campaign_report.wilson_interval(k, n)
        lo2, hi2 = campaign_report.wilson_interval(n - k, n)
        assert lo == pytest.approx(1 - hi2, abs=1e-12) and hi == pytest.approx(1 - lo2, abs=1e-12)
        p = k / n  # the interval solves |p - c| = z sqrt(c (1 - c) / n) at both ends
        for c in (lo, hi):
            assert abs(p - c) == pytest.approx(z * math.sqrt(c * (1 - c) / n), rel=1e-9)


def test_time_to_converge():
    t = np.arange(6) * 0.1
    pos = np.array([1.0, 0.5, 0.01, 0.2, 0.001, 0.0005])
    rot = np.zeros(6)
    assert campaign_report.time_to_converge(t, pos, rot, 0.05, 0.05) == pytest.approx(0.4)
    assert math.isnan(campaign_report.time_to_converge(t, pos, rot, 1e-4, 0.05))
    assert campaign_report.time_to_converge(t, pos, rot, 2.0, 0.05) == 0.0


def test_a_run_stopped_early_fails_and_has_not_converged(tmp_path, scenario):
    path = write(tmp_path, "bias.yaml", "sensors:\n  torque_bias: {dist: fixed, value: 0.5}\n")
    row, res = campaign.run_one(campaign.make_task("trapezoid", path, 0, 1.0), 0)
    assert res.stopped.startswith("joint velocity limit") and res.t.size < 100
    assert row["stop_reason"] == res.stopped and not row["success"]
    assert row["failed"].split(",")[0] == "stopped" and math.isnan(row["time_to_converge"])


def test_success_criteria_name_what_failed(tmp_path, scenario):
    path = write(tmp_path, "tight.yaml", "success: {max_torque: 1.0, max_joint_speed: 100.0}\n")
    row, res = campaign.run_one(campaign.make_task("trapezoid", path, 0, 0.05), 0)
    assert row["max_torque"] == float(np.abs(res.tau).max()) > 1.0
    assert not row["success"] and row["failed"] == "max_torque"
    assert row["max_torque.shoulder_z"] == float(np.abs(res.tau[:, 0]).max())


def test_a_run_that_raises_gives_an_error_row(monkeypatch):
    real = campaign.run_draw

    def flaky(scen, draw, **kw):
        if draw.index == 1:
            raise sm.SingularBaseError(1.5707)
        return real(scen, draw, **kw)

    monkeypatch.setattr(campaign, "run_draw", flaky)
    res = campaign.run_campaign("trapezoid", "table3_masses", 3, seed=1, workers=1,
                                duration=0.05, figures=False)
    rows = res.rows
    assert [r["run"] for r in rows] == [0, 1, 2] and list(rows[1]) == list(rows[0])
    assert rows[1]["failed"] == "error" and rows[1]["stop_reason"].startswith("error: base")
    assert math.isnan(rows[1]["max_torque"]) and rows[1]["d.mass_scale.link1"] > 0
    assert rows[0]["stop_reason"] == "completed"


class _Tty:
    def __init__(self) -> None:
        self.text = ""

    def isatty(self) -> bool:
        return True

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


def test_progress_bar_on_a_terminal_only():
    tty = _Tty()
    bar = campaign.Progress(10, tty)
    bar(10, 10)
    assert "10/10 runs" in tty.text and "runs/s" in tty.text and "ETA 0 s" in tty.text
    pipe = _Tty()
    pipe.isatty = lambda: False
    campaign.Progress(10, pipe)(10, 10)
    assert pipe.text == ""
