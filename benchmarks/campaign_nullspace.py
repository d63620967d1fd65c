"""
The robust law's terms on dispersion campaigns (figures, not assertions).

Why the safe law fails under model and actuator errors (docs/robustness.md): the self-motion of
the redundant arm is not fed back by the paper's law, and every null-space term acts through the
model, so it is weak on the light wrists; the posture task (R1) and the torque-error observer
(R2) of the default law are the remedy. This script measures, for variants of the controller,
the campaign's success rate and what the variant costs on the paper's scenarios:

* ``paper``: ``safety="off"``; ``safe``: the safe law (S1–S5, posture and observer off);
  ``robust``: the default law (safe + R1 + R2 with their default gains);
* ``key=value,...``: the default law with guard values changed, keys ``kq`` (joint_damping
  k_q0, 1/s), ``kc`` (posture_gain, 1/s^2), ``dc`` (posture_damping, 1/s), ``To``
  (observer_time_constant, s; 0 = off), ``p`` (allocation_weight of R3) and ``m``
  (latency_steps of R4), e.g. ``To=0`` (posture only) or ``kc=0,dc=0`` (observer only);
* ``oracle`` / ``oracle-safe`` / ``oracle-paper``: the robust / safe / paper's law given the
  draw's true plant model (no model error, the draw's sensors and actuators kept).

Per variant: the campaign (a dispersion file, N runs, seed S, success as the file defines it),
then 10.2.1 (final error, x undershoot, max |tau|), 10.2.2 (completes, max |tau|, max |dq|) and
``singularity_return`` (error to the start at 8 s, max |tau| after 3 s), and which bounds of
``test/system/test_safety_acceptance.py`` it breaks: its 11 runs (the three scenarios with the
corrected and printed feedforward and the nominal plant, and the 0.5x / 1.5x time-scaled
10.2.2 and return).

Run: ``.venv/bin/python benchmarks/campaign_nullspace.py [--runs 200] [--seed 1]
[--workers 2] [--dispersions table3_masses] [--variants safe robust To=0 ...] [--no-costs]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_machine import machine

import spacemanip_ros as sm
from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.core.closed_loop import ClosedLoopResult, run_closed_loop
from spacemanip_ros.core.control import WorkspaceController
from spacemanip_ros.core.dispersion import dispersed_robot, nominal_plant_robot, run_draw
from spacemanip_ros.core.dispersion_file import load_dispersions
from spacemanip_ros.core.kinematics import forward_kinematics
from spacemanip_ros.core.model import dynamics_model
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.robot import RobotModel
from spacemanip_ros.core.scenario import Scenario
from spacemanip_ros.tools import campaign_report

DEFAULT_VARIANTS = ("paper", "safe", "robust", "To=0", "kc=0,dc=0", "oracle", "oracle-safe")
#: Short keys of the variant names and the guard they set.
KEYS = {"kq": "joint_damping", "kc": "posture_gain", "dc": "posture_damping",
        "To": "observer_time_constant", "p": "allocation_weight", "m": "latency_steps"}


def parse_variant(name: str) -> dict:
    """Return ``{"safety", "guards"}`` of a variant name (module docstring)."""
    base = name.removeprefix("oracle-") if name.startswith("oracle-") else (
        "robust" if name == "oracle" else name)
    if base == "paper":
        return {"safety": "off", "guards": {}}
    if base == "safe":
        return {"safety": "on", "guards": dict(D.ROBUST_TERMS_OFF)}
    if base == "robust":
        return {"safety": "on", "guards": {}}
    parts = dict(p.split("=") for p in base.split(","))
    return {"safety": "on", "guards": {KEYS[k]: float(v) for k, v in parts.items()}}


def make_controller(scen: Scenario, variant: str,
                    plant_robot: RobotModel | None = None) -> WorkspaceController:
    """Return the variant's controller (``oracle``: on ``plant_robot``'s model)."""
    v = parse_variant(variant)
    guards = {**scen.guards.as_dict(), **v["guards"]}
    ctrl = scen.make_controller(safety=v["safety"], guards=guards)
    if variant.startswith("oracle") and plant_robot is not None:
        ctrl.robot, ctrl.model = plant_robot, dynamics_model(plant_robot, ctrl.dynamics)
    return ctrl


_CACHE: dict = {}


def campaign_rows(job: tuple[str, str, int, list[int]]) -> list[dict]:
    """Worker: the table rows of draws ``indices`` of a dispersion file with a variant."""
    variant, dispersions, seed, indices = job
    if _CACHE.get("file") != dispersions:
        scen = sm.load_scenario("trapezoid")
        _CACHE.update(file=dispersions, scen=scen, traj={},
                      spec=load_dispersions(dispersions, scen.plant_robot()))
    scen, spec = _CACHE["scen"], _CACHE["spec"]
    rows = []
    for i in indices:
        draw = spec.draw(seed, i)
        plant_robot = None
        if variant.startswith("oracle"):
            plant_robot = dispersed_robot(nominal_plant_robot(scen, spec.nominal_plant), draw)
        ctrl = make_controller(scen, variant, plant_robot)
        res, robot = run_draw(scen, draw, trajectories=_CACHE["traj"],
                              nominal_plant=spec.nominal_plant, controller=ctrl)
        row = campaign_report.run_metrics(res, robot, spec, draw, scen.n_steps)
        row["v30"] = float(res.telemetry["self_motion_speed"][min(30, len(res.t) - 1)])
        rows.append(row)
    return rows


def run_campaign(variant: str, dispersions: str, runs: int, seed: int,
                 workers: int) -> list[dict]:
    """Return the rows of the variant's campaign, by run index."""
    chunks = [list(range(a, min(runs, a + 10))) for a in range(0, runs, 10)]
    jobs = [(variant, dispersions, seed, c) for c in chunks]
    if workers == 1:
        out = [campaign_rows(j) for j in jobs]
    else:
        with ProcessPoolExecutor(workers) as ex:
            out = list(ex.map(campaign_rows, jobs))
    return [r for rows in out for r in rows]


def scenario_run(name: str, variant: str, acceptance: str = "corrected",
                 time_scale: float = 1.0, duration: float | None = None) -> ClosedLoopResult:
    """
    Run a paper scenario offline with the variant's controller (as ``run_scenario``).

    :param acceptance: ``"corrected"``, ``"printed"`` (the printed feedforward) or ``"nominal"``
        (plant = the controller's Table 2 model): the variants of test_safety_acceptance.py.
    """
    scen = sm.load_scenario(name)
    scen.trajectory["time_scale"] = time_scale
    if duration is not None:
        scen.duration = duration
    if acceptance == "nominal":
        scen.plant_masses = scen.controller_masses
    if acceptance == "printed":
        scen.feedforward = "paper"
    plant = Plant(scen.plant_robot(), scen.phi0, scen.dphi0, scen.substep,
                  dynamics=scen.plant_dynamics)
    traj = scen.make_trajectory(forward_kinematics(scen.controller_robot(), scen.phi0))
    return run_closed_loop(plant, make_controller(scen, variant), traj, scen.dt, scen.n_steps,
                           name)


def start_error(res: ClosedLoopResult, scen: Scenario) -> tuple[float, float]:
    """Position [m] and rotation [rad] of the last output pose to the start pose."""
    g0 = forward_kinematics(scen.controller_robot(), scen.phi0)
    g = res.ee_pose[-1]
    R = g0[:3, :3].T @ g[:3, :3]
    return (float(np.linalg.norm(g[:3, 3] - g0[:3, 3])),
            float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


def late_torque(res: ClosedLoopResult) -> float:
    """Return the largest |tau| after 3 s (inf for a run that stopped before)."""
    return float(np.abs(res.tau[res.t >= 3.0]).max()) if res.t[-1] >= 3.0 else np.inf


def acceptance_failures(variant: str) -> list[str]:
    """Return the bounds of test/system/test_safety_acceptance.py it breaks (empty: none)."""
    back = sm.load_scenario("singularity_return")
    failed = []
    for acc in ("corrected", "printed", "nominal"):
        t = scenario_run("trapezoid", variant, acc)
        err = t.ee_pose[:, :3, 3] - t.ref_pose[:, :3, 3]
        if not (t.stopped == "" and np.linalg.norm(err[-1]) <= 1e-5
                and np.abs(err[:, 0]).max() <= 0.026 and np.abs(t.tau).max() <= 50.0
                and not t.telemetry["damping"].any()
                and not t.telemetry["error_clamped"].any()):
            failed.append(f"10.2.1 {acc}")
        s = scenario_run("singularity", variant, acc)
        if not (s.stopped == "" and np.all(np.abs(s.tau).max(axis=0) <= 60.0)
                and np.abs(s.dphi[:, 6:]).max() <= 3.0):
            failed.append(f"10.2.2 {acc}")
        r = scenario_run("singularity_return", variant, acc)
        p, a = start_error(r, back)
        if not (r.stopped == "" and p < 1e-3 and a < 1e-3 and late_torque(r) <= 30.0):
            failed.append(f"return {acc}")
    for scale, bound, until in ((0.5, 200.0, 16.0), (1.5, 100.0, 10.0)):
        s = scenario_run("singularity", variant, time_scale=scale, duration=3.0 / scale)
        r = scenario_run("singularity_return", variant, time_scale=scale, duration=until)
        p, a = start_error(r, back)
        if not all(x.stopped == "" and not x.telemetry["saturated_count"].any()
                   and np.abs(x.tau).max() <= bound for x in (s, r)) or not (p < 1e-3
                                                                              and a < 1e-3):
            failed.append(f"time scale {scale}")
    return failed


def costs(variant: str) -> dict:
    """Return the variant's figures on 10.2.1, 10.2.2 and the return, and the bounds it breaks."""
    t = scenario_run("trapezoid", variant)
    err = t.ee_pose[:, :3, 3] - t.ref_pose[:, :3, 3]
    s = scenario_run("singularity", variant)
    r = scenario_run("singularity_return", variant)
    p_back, a_back = start_error(r, sm.load_scenario("singularity_return"))
    return {
        "trap_final_mm": 1e3 * float(np.linalg.norm(err[-1])),
        "trap_undershoot_cm": 1e2 * float(np.abs(err[:, 0]).max()),
        "trap_tau": float(np.abs(t.tau).max()),
        "sing_done": s.stopped == "",
        "sing_tau": float(np.abs(s.tau).max()),
        "sing_dq": float(np.abs(s.dphi[:, 6:]).max()),
        "ret_um": 1e6 * p_back, "ret_urad": 1e6 * a_back, "ret_tau_late": late_torque(r),
        "failed": acceptance_failures(variant),
    }


def summary(rows: list[dict]) -> dict:
    """Return success rate, Wilson interval, stops and final-error percentiles of a table."""
    n, k = len(rows), sum(bool(r["success"]) for r in rows)
    lo, hi = campaign_report.wilson_interval(k, n)
    fe = np.array([r["final_position_error"] for r in rows], dtype=float)
    return {"n": n, "k": k, "lo": lo, "hi": hi,
            "stopped": sum(r["stop_reason"] != "completed" for r in rows),
            "p50": float(np.nanpercentile(fe, 50)), "p95": float(np.nanpercentile(fe, 95)),
            "tau95": float(np.nanpercentile([r["max_torque"] for r in rows], 95)),
            "v30": float(np.median([r["v30"] for r in rows]))}


def main(argv: list[str] | None = None) -> int:
    """Print the table of variants."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dispersions", default="table3_masses")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", nargs="+", default=list(DEFAULT_VARIANTS),
                    help="variant names (module docstring), e.g. safe robust To=0 kc=0,dc=0")
    ap.add_argument("--no-costs", action="store_true", help="skip 10.2.1/10.2.2/return")
    args = ap.parse_args(argv)
    variants = args.variants
    print(machine())
    print(f"campaign: trapezoid with {args.dispersions}, {args.runs} runs, seed {args.seed}, "
          f"{args.workers} worker(s)")
    header = ("| variant | success | Wilson 95 % | stopped | final err p50 / p95 [m] | "
              "max tau p95 [Nm] | self-motion at 0.3 s, median [rad/s] |")
    lines = [header, "|---|---|---|---|---|---|---|"]
    cost_lines = ["| variant | 10.2.1 final [mm] / undershoot [cm] / max tau [Nm] | "
                  "10.2.2 done / max tau [Nm] / max dq [rad/s] | return [µm / µrad] / "
                  "tau after 3 s [Nm] | acceptance bounds broken (of 11 runs) |",
                  "|---|---|---|---|---|"]
    for v in variants:
        t0 = time.monotonic()
        s = summary(run_campaign(v, args.dispersions, args.runs, args.seed, args.workers))
        lines.append(f"| {v} | {s['k']}/{s['n']} = {100 * s['k'] / s['n']:.1f} % | "
                     f"{100 * s['lo']:.1f} – {100 * s['hi']:.1f} % | {s['stopped']} | "
                     f"{s['p50']:.3g} / {s['p95']:.3g} | {s['tau95']:.1f} | {s['v30']:.3f} |")
        print(lines[-1], f"({time.monotonic() - t0:.0f} s)", flush=True)
        if not args.no_costs and not v.startswith("oracle"):
            c = costs(v)
            cost_lines.append(
                f"| {v} | {c['trap_final_mm']:.4f} / {c['trap_undershoot_cm']:.2f} / "
                f"{c['trap_tau']:.1f} | {'yes' if c['sing_done'] else 'no'} / "
                f"{c['sing_tau']:.1f} / {c['sing_dq']:.2f} | {c['ret_um']:.3g} / "
                f"{c['ret_urad']:.3g} / {c['ret_tau_late']:.1f} | "
                f"{', '.join(c['failed']) or 'none'} |")
            print(cost_lines[-1], flush=True)
    print("\n" + "\n".join(lines))
    if len(cost_lines) > 2:
        print("\n" + "\n".join(cost_lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
