"""
Campaign results: metrics of one run (a table row), tables (Parquet, CSV), summary, figures.

The summary (``summary.md``) gives the success rate with its Wilson interval, percentiles and
the worst runs.

Errors over time are the controller's telemetry (its measured state, its nominal kinematics);
the final errors are the true ones (the plant's state and kinematics against the reference):
they differ only by sensor noise and by a dispersed base centre of mass.
"""

from __future__ import annotations

import math
import os

import numpy as np

from spacemanip_ros.core.closed_loop import ClosedLoopResult
from spacemanip_ros.core.dispersion import DispersionSpec, Draw
from spacemanip_ros.core.kinematics import forward_kinematics
from spacemanip_ros.core.robot import RobotModel

#: Metrics summarized with percentiles, in the table's order (per-joint torques follow them).
METRICS = ("final_position_error", "final_rotation_error", "max_position_error",
           "max_rotation_error", "max_torque", "max_joint_speed", "min_manipulability",
           "max_damping", "time_to_converge")
#: Normal quantile of a two-sided 95 % interval.
Z95 = 1.959963984540054


def pose_errors(g_ref: np.ndarray, g: np.ndarray) -> tuple[float, float]:
    """Return ``(|p_e|, angle(R_e))`` of ``g_e = g_ref^-1 g`` (eqs. 97–99), as the telemetry."""
    R_e = g_ref[:3, :3].T @ g[:3, :3]
    c = min(1.0, max(-1.0, 0.5 * (float(np.trace(R_e)) - 1.0)))
    return float(np.linalg.norm(g[:3, 3] - g_ref[:3, 3])), math.acos(c)


def time_to_converge(t: np.ndarray, pos: np.ndarray, rot: np.ndarray, pos_tol: float,
                     rot_tol: float) -> float:
    """Return the first instant from which both errors stay below their thresholds (NaN: never)."""
    bad = np.flatnonzero((pos >= pos_tol) | (rot >= rot_tol))
    if bad.size == 0:
        return float(t[0])
    if bad[-1] == t.size - 1:
        return float("nan")
    return float(t[bad[-1] + 1])


def _row(draw: Draw, joint_names: tuple[str, ...], stop_reason: str, failed: list[str],
         steps: int, metrics: dict, tau_max: np.ndarray) -> dict:
    """One table row in the table's column order."""
    row = {"run": draw.index, "success": not failed, "stop_reason": stop_reason,
           "failed": ",".join(failed), "steps": steps}
    row.update({m: metrics[m] for m in METRICS})
    row.update({f"max_torque.{n}": float(v) for n, v in zip(joint_names, tau_max, strict=True)})
    row.update({f"d.{k}": v for k, v in draw.values().items()})
    return row


def run_metrics(result: ClosedLoopResult, plant_robot: RobotModel, spec: DispersionSpec,
                draw: Draw, completed_steps: int) -> dict:
    """
    Return one table row: run index, success, stop reason, metrics, torques, drawn values.

    The torques are the per-joint maxima; the drawn values are in columns ``d.<name>``.

    :param completed_steps: The scenario's number of steps (a shorter run stopped early).
    """
    tel = result.telemetry
    final_pos, final_rot = pose_errors(result.ref_pose[-1],
                                       forward_kinematics(plant_robot, result.phi[-1]))
    tau_max = np.abs(result.tau).max(axis=0)
    metrics = {
        "final_position_error": final_pos,
        "final_rotation_error": final_rot,
        "max_position_error": float(np.max(tel["position_error"])),
        "max_rotation_error": float(np.max(tel["rotation_error"])),
        "max_torque": float(tau_max.max()),
        "max_joint_speed": float(np.abs(result.dphi[:, 6:]).max()),
        "min_manipulability": float(np.min(tel["manipulability"])),
        "max_damping": float(np.max(tel["damping"])),
        "time_to_converge": time_to_converge(result.t, tel["position_error"],
                                             tel["rotation_error"],
                                             spec.converge["position_error"],
                                             spec.converge["rotation_error"]),
    }
    failed = [] if not result.stopped and result.t.size == completed_steps else ["stopped"]
    if failed:  # a run that stopped early has not converged, however small its errors were
        metrics["time_to_converge"] = float("nan")
    failed += [k for k, bound in spec.success.items() if not metrics[k] <= bound]
    return _row(draw, plant_robot.arm_joint_names, result.stopped or "completed", failed,
                int(result.t.size), metrics, tau_max)


def error_row(draw: Draw, reason: str) -> dict:
    """Return the row of a run that raised (metrics NaN, ``failed`` = ``error``)."""
    nan = float("nan")
    return _row(draw, draw.arm_joint_names, f"error: {reason}", ["error"], 0,
                dict.fromkeys(METRICS, nan), np.full(len(draw.arm_joint_names), nan))


# ---- tables ---------------------------------------------------------------------------------

def columns(rows: list[dict]) -> dict:
    """Return the rows (sorted by run) as named columns (lists)."""
    rows = sorted(rows, key=lambda r: r["run"])
    names = list(rows[0]) if rows else []
    return {n: [r[n] for r in rows] for n in names}


def write_tables(rows: list[dict], out_dir: str) -> tuple[str, str]:
    """Write ``results.parquet`` and ``results.csv``; return their paths."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    table = pa.table(columns(rows))
    pq_path, csv_path = (os.path.join(out_dir, f"results.{ext}") for ext in ("parquet", "csv"))
    pq.write_table(table, pq_path)
    pacsv.write_csv(table, csv_path)
    return pq_path, csv_path


def read_table(path: str) -> dict:
    """Return a ``results.parquet`` as named columns (lists)."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pydict()


# ---- statistics -----------------------------------------------------------------------------

def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Return the Wilson score interval of a binomial proportion (two-sided, ``z`` quantile)."""
    if n == 0:
        return float("nan"), float("nan")
    p = successes / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _ranks(x: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind="stable")
    r = np.empty(x.size)
    r[order] = np.arange(x.size)
    return r


def influence(cols: dict, metric: str) -> list[tuple[str, float]]:
    """Return the drawn quantities sorted by |Spearman rank correlation| with ``metric``."""
    y = np.asarray(cols[metric], dtype=float)
    ok = np.isfinite(y)
    out = []
    for name, vals in cols.items():
        if not name.startswith("d."):
            continue
        x = np.asarray(vals, dtype=float)[ok]
        if x.size < 3 or np.ptp(x) == 0.0 or np.ptp(y[ok]) == 0.0:
            continue
        rho = float(np.corrcoef(_ranks(x), _ranks(y[ok]))[0, 1])
        out.append((name[2:], rho))
    return sorted(out, key=lambda kv: -abs(kv[1]))


def worst_runs(cols: dict, count: int = 5) -> list[int]:
    """Return the run indices of the worst runs: failures first, then the largest final error."""
    keys = [(bool(s), -(e if np.isfinite(e) else np.inf), r) for s, e, r in
            zip(cols["success"], cols["final_position_error"], cols["run"], strict=True)]
    return [r for _, _, r in sorted(keys)[:count]]


def summary_markdown(cols: dict, meta: dict) -> str:
    """Return ``summary.md``: success rate, Wilson interval, percentiles, worst runs."""
    n = len(cols["run"])
    k = int(sum(cols["success"]))
    lo, hi = wilson_interval(k, n)
    lines = [f"# Campaign: {meta['scenario']} with {meta['dispersions']}", "",
             f"{n} runs, seed {meta['seed']}, engine {meta['engine']}, "
             f"{meta['wall_s']:.1f} s wall ({n / max(meta['wall_s'], 1e-9):.1f} runs/s).", "",
             f"Controller law: safety {meta.get('law', '?')}"
             f" ({meta.get('law_terms', 'terms not recorded')}); link dispersions about the "
             f"scenario's {meta.get('nominal_plant', 'plant')} model.", "",
             f"**Success: {k} / {n} = {100.0 * k / max(n, 1):.1f} %** "
             f"(95 % Wilson interval {100 * lo:.1f} – {100 * hi:.1f} %).", "",
             "Criteria: " + (", ".join(f"{c} ≤ {v:g}" for c, v in meta["success"].items())
                             or "none") + ", and the run not stopped early.", "",
             "| metric | p50 | p95 | p99 | max |", "|---|---|---|---|---|"]
    for m in METRICS:
        x = np.asarray(cols[m], dtype=float)
        if np.all(np.isnan(x)):
            lines.append(f"| {m} | – | – | – | – |")
            continue
        p = np.nanpercentile(x, [50, 95, 99, 100])
        lines.append(f"| {m} | " + " | ".join(f"{v:.4g}" for v in p) + " |")
    never = int(np.sum(np.isnan(np.asarray(cols["time_to_converge"], dtype=float))))
    lines += ["", f"time_to_converge: {never} run(s) never converged (excluded above).", "",
              "## Worst runs (replay: `campaign --replay-run I --output DIR`)", "",
              "| run | success | stop | failed | final pos. error [m] | max torque [Nm] |",
              "|---|---|---|---|---|---|"]
    for r in worst_runs(cols):
        i = cols["run"].index(r)
        lines.append(f"| {r} | {cols['success'][i]} | {cols['stop_reason'][i]} | "
                     f"{cols['failed'][i] or '–'} | {cols['final_position_error'][i]:.3g} | "
                     f"{cols['max_torque'][i]:.3g} |")
    lines += ["", "## Most influential dispersions (Spearman rank correlation)", "",
              "| metric | quantity | rho |", "|---|---|---|"]
    for m in ("final_position_error", "max_position_error", "max_torque"):
        top = influence(cols, m)[:3]
        for name, rho in top:
            lines.append(f"| {m} | {name} | {rho:+.2f} |")
    return "\n".join(lines) + "\n"


# ---- figures --------------------------------------------------------------------------------

def write_figures(cols: dict, traces: dict, out_dir: str) -> list[str]:
    """
    Write ``histograms.png``, ``influence.png`` and ``worst_traces.png`` (matplotlib, Agg).

    :param traces: Run index -> :class:`ClosedLoopResult` of the worst runs (re-run).
    :returns: The files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    fig, axes = plt.subplots(3, 3, figsize=(12, 9))
    for ax, m in zip(axes.flat, METRICS, strict=True):
        x = np.asarray(cols[m], dtype=float)
        ax.hist(x[np.isfinite(x)], bins=30, color="tab:blue")
        ax.set_title(m, fontsize=9)
    fig.tight_layout()
    files.append(os.path.join(out_dir, "histograms.png"))
    fig.savefig(files[-1], dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    shown = ("final_position_error", "max_position_error", "max_torque")
    for ax, m in zip(axes, shown, strict=True):
        top = influence(cols, m)
        if not top:
            ax.set_title(f"{m}: nothing dispersed varies", fontsize=9)
            continue
        name, rho = top[0]
        ax.scatter(cols[f"d.{name}"], cols[m], s=6,
                   c=["tab:blue" if s else "tab:red" for s in cols["success"]])
        ax.set_xlabel(name)
        ax.set_ylabel(m)
        if "error" in m:
            ax.set_yscale("log")
        ax.set_title(f"{m} vs {name} (rho {rho:+.2f})", fontsize=9)
    fig.tight_layout()
    files.append(os.path.join(out_dir, "influence.png"))
    fig.savefig(files[-1], dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for r, res in traces.items():
        axes[0].semilogy(res.t, np.maximum(res.telemetry["position_error"], 1e-12),
                         label=f"run {r}")
        axes[1].plot(res.t, np.abs(res.tau).max(axis=1), label=f"run {r}")
        axes[2].plot(res.t, res.telemetry["manipulability"], label=f"run {r}")
    titles = ("position error [m]", "max |tau| [Nm]", "manipulability")
    for ax, title in zip(axes, titles, strict=True):
        ax.set_xlabel("t [s]")
        ax.set_title(title, fontsize=9)
    axes[0].legend(fontsize=7)
    fig.suptitle("the 5 worst runs", fontsize=10)
    fig.tight_layout()
    files.append(os.path.join(out_dir, "worst_traces.png"))
    fig.savefig(files[-1], dpi=90)
    plt.close(fig)
    return files
