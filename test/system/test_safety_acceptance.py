"""
Acceptance of the safe law on closed loops.

10.2.2 and ``singularity_return`` with ``safety="on"`` complete safely and re-converge, 10.2.1
keeps the paper's accuracy, with the printed feedforward, the nominal plant masses and the
trajectory time-scaled by 0.5 and 1.5; ``safety="off"`` is the paper's law as before
(bit-for-bit on 10.2.1).
"""

import os

import numpy as np
import pytest
from support_paths import DATA

import spacemanip_ros as sm
from spacemanip_ros.core.control_defaults import ROBUST_TERMS_OFF
from spacemanip_ros.tools.safety_report import comparison_runs, reconverge_time, safety_section

pytestmark = pytest.mark.slow
VARIANTS = {"corrected": {}, "printed": {"feedforward": "paper"}, "nominal": "nominal"}


def _run(name, variant="corrected", time_scale=1.0, duration=None, **kw):
    scen = sm.load_scenario(name)
    scen.trajectory["time_scale"] = time_scale
    if duration is not None:
        scen.duration = duration
    if VARIANTS[variant] == "nominal":
        scen.plant_masses = scen.controller_masses  # plant = Table 2 model
    else:
        kw.update(VARIANTS[variant])
    return sm.run_scenario(scen, **kw)


def _start_error(res, scen_name):
    """Position [m] and rotation [rad] error of the last output pose to the start pose."""
    scen = sm.load_scenario(scen_name)
    g0 = sm.forward_kinematics(scen.controller_robot(), scen.phi0)
    g = res.ee_pose[-1]
    R = g0[:3, :3].T @ g[:3, :3]
    return (float(np.linalg.norm(g[:3, 3] - g0[:3, 3])),
            float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


@pytest.mark.parametrize("variant", VARIANTS)
def test_singularity_completes_within_torque_and_speed(variant):
    r = _run("singularity", variant)
    assert r.stopped == "" and len(r.t) == 300
    assert np.all(np.abs(r.tau).max(axis=0) <= 60.0), np.abs(r.tau).max(axis=0)
    assert np.abs(r.dphi[:, 6:]).max() <= 3.0
    assert r.telemetry["damping"].max() > 20.0  # it did go through the damped region
    assert r.telemetry["out_of_reach"].any()


@pytest.mark.parametrize("variant", VARIANTS)
def test_singularity_return_reconverges_to_the_start(variant):
    r = _run("singularity_return", variant)
    assert r.stopped == "" and len(r.t) == 800
    p, a = _start_error(r, "singularity_return")
    assert p < 1e-3 and a < 1e-3, (p, a)
    assert np.abs(r.tau[r.t >= 3.0]).max() <= 30.0
    assert r.telemetry["damping"][-1] == 0.0 and r.telemetry["out_of_reach"][-1] == 0.0


@pytest.mark.parametrize("variant", [*VARIANTS, "weighted allocation (R3)"])
def test_trapezoid_keeps_the_papers_accuracy(variant):
    r = (_run("trapezoid", guards={"allocation_weight": 0.25}) if "R3" in variant
         else _run("trapezoid", variant))
    err = r.ee_pose[:, :3, 3] - r.ref_pose[:, :3, 3]
    assert r.stopped == "" and np.linalg.norm(err[-1]) <= 1e-5
    assert np.abs(err[:, 0]).max() <= 0.026  # undershoot along x
    assert np.abs(r.tau).max() <= 50.0
    assert not r.telemetry["damping"].any() and not r.telemetry["error_clamped"].any()


@pytest.mark.parametrize("scale, tau_bound, return_by", [(0.5, 200.0, 16.0), (1.5, 100.0, 10.0)])
def test_time_scaled_paths_complete_without_saturation(scale, tau_bound, return_by):
    s = _run("singularity", time_scale=scale, duration=3.0 / scale)
    r = _run("singularity_return", time_scale=scale, duration=return_by)
    for res in (s, r):
        assert res.stopped == "" and not res.telemetry["saturated_count"].any()
        assert np.abs(res.tau).max() <= tau_bound
    p, a = _start_error(r, "singularity_return")
    assert p < 1e-3 and a < 1e-3, (p, a)


def test_safety_off_is_the_papers_law_as_before():
    """safety="off" is the paper's law as before: 10.2.1 as recorded, 10.2.2 stops at 1.87 s.

    10.2.1 against the torques of the law before the guards existed (recorded at the commit
    named in the file, on another machine). Bit-identity holds only within one build on one
    machine (compiled code may use other instructions, e.g. FMA, on another CPU: the last
    digits differ), so the fixture is compared with a stated tolerance: 1e-9 Nm on torques
    (peak 48.7 Nm) and 1e-12 m on the output pose, far below any change of the law (the safe
    law differs from it by 0.1 Nm, below) and far above rounding (1e-16 Nm measured).
    """
    before = np.load(os.path.join(DATA, "paper_law_10_2_1.npz"))
    r = _run("trapezoid", safety="off")
    assert r.tau.shape == before["tau"].shape and r.ee_pose.shape == before["ee_pose"].shape
    np.testing.assert_allclose(r.tau, before["tau"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.ee_pose, before["ee_pose"], rtol=0, atol=1e-12)
    s = _run("singularity", safety="off")
    assert s.stopped and np.isclose(s.stopped_at, 1.87)
    scen = sm.load_scenario("trapezoid")
    safe = _run("trapezoid", guards={**scen.guards.as_dict(), **ROBUST_TERMS_OFF})
    # the always-on null-space damping changes 10.2.1 by little (README: quantified); the
    # observer (R2) adds what the Table 3 plant needs beyond the Table 2 model: a few Nm
    assert 0.0 < np.abs(safe.tau - r.tau).max() < 0.5
    on = _run("trapezoid")
    assert 0.5 < np.abs(on.tau - r.tau).max() < 5.0


def test_report_compares_both_laws(tmp_path):
    """The report's safety table compares both laws, with the numbers of the runs.

    The paper's law stops on 10.2.2 and the return, the safe law completes both and re-converges
    on the return; numbers are those of the runs.
    """
    runs = comparison_runs()
    text = "\n".join(safety_section(str(tmp_path), runs))
    stop = runs["singularity", "off"]
    assert f"no: stops at {stop.t[-1] + 0.01:.2f} of 3 s" in text
    back = runs["singularity_return", "on"]
    t_back = reconverge_time(back)
    assert 5.75 < t_back < 8.0 and f"| {t_back:.2f} |" in text
    assert np.isnan(reconverge_time(runs["singularity_return", "off"]))
    assert text.count("| yes | yes |") == 1 and text.count("| yes |") == 3  # on: all three


def test_numpy_reference_and_compiled_safe_law_agree_on_the_whole_return():
    """Paper route + numpy safe law agree with fast route + compiled kernel on the whole return.

    Paper route + numpy safe law against fast route + allocation-free compiled kernel: two
    independent computations of the same closed loop through the singular region.
    """
    fast = _run("singularity_return")
    paper = _run("singularity_return", dynamics="paper")
    assert np.abs(fast.tau - paper.tau).max() < 1e-8
    assert np.abs(fast.ee_pose - paper.ee_pose).max() < 1e-10
