"""
The section-10 report: the paper's stated numbers beside ours, and figures like Figs. 2–6.

Usable on an offline run (:class:`~spacemanip_ros.core.closed_loop.ClosedLoopResult`) or on a
recorded bag (:func:`run_from_bag`): both become a :class:`RunData`.

``python -m spacemanip_ros.tools.report [--out DIR] [--bag-trapezoid DIR --bag-singularity DIR]``
runs both scenarios offline (or reads the bags), writes ``report.md`` and the PNG figures.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

import numpy as np

from ..core.closed_loop import run_scenario
from ..core.control import TELEMETRY_FIELDS
from ..core.control_defaults import W_T
from ..core.scenario import load_scenario
from .plotting import pyplot
from .plotting import save as save_figure
from .run_data import RunData
from .safety_report import safety_section


def settle_time(t: np.ndarray, x: np.ndarray, band: float) -> float:
    """Return the time after which ``|x|`` stays within ``band`` (NaN if it never does)."""
    outside = np.nonzero(np.abs(x) > band)[0]
    if len(outside) == 0:
        return float(t[0])
    if outside[-1] == len(t) - 1:
        return float("nan")
    return float(t[outside[-1] + 1])


@dataclass
class Row:
    """One line of the comparison table."""

    quantity: str
    paper: str
    ours: str
    note: str = ""


def _fmt(x: float, unit: str = "", digits: int = 3) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.{digits}g}{(' ' + unit) if unit else ''}"


def _joint_label(run: RunData, j: int) -> str:
    """Joint ``j``'s URDF name, or the paper's torque index T7... when names are unknown."""
    return run.joint_names[j] if run.joint_names else f"T{j + 7}"


def trapezoid_rows(run: RunData) -> list[Row]:
    """Section 10.2.1's stated numbers beside this run's (Figs. 2–4)."""
    t, ve, pe, re = run.t, run.velocity_error, run.position_error, run.rotation_error
    peak_opposite = float(ve[:, 0].max()) if ve[0, 0] < 0 else float(-ve[:, 0].min())
    return [
        Row("initial linear velocity error along x (from the base spin)", "—",
            _fmt(ve[0, 0], "m/s"), "0.2 rad/s × 3.25 m lever arm"),
        Row("max linear velocity error along x", "0.54 m/s (overshoot)",
            f"{_fmt(np.abs(ve[:, 0]).max(), 'm/s')} (initial); "
            f"{_fmt(peak_opposite, 'm/s')} (overshoot past zero)"),
        Row("x velocity error within 2 cm/s after", "≈ 0.56 s",
            _fmt(settle_time(t, ve[:, 0], 0.02), "s")),
        Row("max x position error", "1.66 cm (undershoot)",
            _fmt(100 * np.abs(pe[:, 0]).max(), "cm")),
        Row("x position error within 0.5 cm after", "≈ 0.24 s",
            _fmt(settle_time(t, pe[:, 0], 0.005), "s")),
        Row("initial angular velocity error about y, z", "−0.1, 0.17 rad/s",
            f"{ve[0, 4]:.3g}, {ve[0, 5]:.3g} rad/s"),
        Row("extreme angular velocity error about y", "−0.35 rad/s",
            _fmt(ve[np.abs(ve[:, 4]).argmax(), 4], "rad/s")),
        Row("extreme angular velocity error about z", "−0.092 rad/s",
            _fmt(ve[1:, 5].min(), "rad/s"), "min after t = 0 (t = 0: the initial 0.17)"),
        Row("angular velocity error about z within 0.02 rad/s after", "≈ 0.63 s",
            _fmt(settle_time(t, ve[:, 5], 0.02), "s")),
        Row("angular velocity error about y within 0.02 rad/s after", "≈ 1.11 s",
            _fmt(settle_time(t, ve[:, 4], 0.02), "s")),
        Row("max angular tracking error about z", "0.0038 rad",
            _fmt(np.abs(re[:, 2]).max(), "rad")),
        Row("angular error about z within 0.0005 rad after", "≈ 0.9 s",
            _fmt(settle_time(t, re[:, 2], 0.0005), "s")),
        Row("largest torque: joint", "T7 (shoulder z), initially",
            f"{_joint_label(run, int(np.abs(run.tau).max(axis=0).argmax()))}"
            f" ({_fmt(np.abs(run.tau).max(), 'Nm')})"),
        Row("max elbow torque |T10|", "< 1.5 Nm", _fmt(np.abs(run.tau[:, 3]).max(), "Nm")),
        Row("final position / rotation error", "converged",
            f"{_fmt(np.linalg.norm(pe[-1]) * 1000, 'mm')} / "
            f"{_fmt(run.telemetry['rotation_error'][-1] * 1000, 'mrad')}"),
    ]


def singularity_rows(run: RunData, pinv: RunData | None = None) -> list[Row]:
    """Section 10.2.2's stated numbers beside this run's (Figs. 5–6)."""
    t, w, lam = run.t, run.telemetry["manipulability"], run.telemetry["damping"]
    below = np.nonzero(w < W_T)[0]
    k_min = int(np.nanargmin(w))
    tau = run.tau_demand if run.tau_demand is not None else run.tau
    pe = np.linalg.norm(run.position_error, axis=1)
    over2 = np.nonzero(pe > 0.002)[0]
    window = slice(k_min, int(below[below >= k_min].max()) + 1 if len(below) else k_min + 1)
    rows = [
        Row("manipulability falls below √10 at", "≈ 1.2 s",
            _fmt(t[below[0]] if len(below) else np.nan, "s")),
        Row("lowest manipulability (time)", "0.5 (1.7 s)", f"{w[k_min]:.3g} ({t[k_min]:.2f} s)"),
        Row("max damping factor (λ0 = 200)", "142", _fmt(np.nanmax(lam))),
        Row("max |torque| shoulder / elbow at the lowest manipulability", "within 10 Nm",
            f"{np.abs(tau[k_min, :3]).max():.3g} / {abs(tau[k_min, 3]):.3g} Nm"),
        Row("tracking within 2 mm until", "≈ 1.4 s", _fmt(t[over2[0]] if len(over2) else np.nan,
                                                          "s")),
        Row("position error at the lowest manipulability", "≈ 1 cm, then ×10",
            _fmt(100 * pe[k_min], "cm")),
        Row("max |torque| shoulder / elbow while leaving the damped region", "≈ 50 / 10 Nm",
            f"{np.abs(tau[window, :3]).max():.3g} / {np.abs(tau[window, 3]).max():.3g} Nm"),
        Row("run", "completes, damping rises again",
            run.stopped or "completed", "the paper's law stops here; the safe law completes "
            "(docs/safety.md)" if run.stopped else ""),
    ]
    if pinv is not None:
        tau_p = pinv.tau_demand if pinv.tau_demand is not None else pinv.tau
        rows.append(Row("plain pseudo-inverse (λ = 0): max demanded |torque|",
                        "impractical (not given)", _fmt(np.abs(tau_p).max(), "Nm"),
                        pinv.stopped or "completed"))
        rows.append(Row("SR-inverse: max demanded |torque| up to the lowest manipulability",
                        "bounded", _fmt(np.abs(tau[:k_min + 1]).max(), "Nm")))
    return rows


def feedforward_rows(corrected: RunData, literal: RunData) -> list[Row]:
    """Return rows comparing the corrected law (default) and eqs. (107)/(110) as printed."""
    rows = []
    for label, run in (("corrected (default)", corrected), ("as printed", literal)):
        V = run.telemetry["lyapunov"]
        rows.append(Row(f"10.2.1, law {label}: final position error / max V_L rise per step",
                        "—", f"{_fmt(np.linalg.norm(run.position_error[-1]) * 1000, 'mm')} / "
                        f"{_fmt(np.diff(V).max())}"))
    diff = np.abs(corrected.tau - literal.tau).max()
    rows.append(Row("max torque difference corrected vs printed", "agree to ~3 digits",
                    _fmt(diff, "Nm"), f"relative {diff / np.abs(corrected.tau).max():.2g}"))
    return rows


def markdown_table(rows: list[Row]) -> str:
    """Return the rows as a Markdown table."""
    lines = ["| quantity | paper | ours | note |", "|---|---|---|---|"]
    cell = lambda text: str(text).replace("|", "\\|")  # noqa: E731 - a one-line escaper
    lines += [f"| {cell(r.quantity)} | {cell(r.paper)} | {cell(r.ours)} | {cell(r.note)} |"
              for r in rows]
    return "\n".join(lines)


def figures(tr: RunData, sg: RunData, sg_pinv: RunData | None, out_dir: str) -> list[str]:
    """Write PNGs like the paper's Figs. 2–6; return their paths (none without matplotlib)."""
    plt = pyplot()
    if plt is None:
        return []
    os.makedirs(out_dir, exist_ok=True)
    paths: list[str] = []
    axes = ("x", "y", "z")

    def save(fig, name):
        save_figure(fig, out_dir, name, paths)

    fig, ax = plt.subplots(figsize=(7, 4))
    for j in range(tr.tau.shape[1]):
        ax.plot(tr.t, tr.tau[:, j], label=f"T{j + 7}")
    ax.set(xlabel="t [s]", ylabel="torque [Nm]", title="Fig. 2: control torques (10.2.1)")
    ax.legend(ncol=4, fontsize=8)
    save(fig, "fig2_torques.png")

    for fig_no, part, unit, unit_p in ((3, slice(0, 3), "m/s", "m"), (4, slice(3, 6), "rad/s",
                                                                       "rad")):
        fig, ax = plt.subplots(2, 2, figsize=(10, 6))
        V, Vr, Ve = tr.ee_twist[:, part], tr.ref_twist[:, part], tr.velocity_error[:, part]
        if fig_no == 3:
            P, Pr, Pe = tr.ee_pose[:, :3, 3], tr.ref_pose[:, :3, 3], tr.position_error
        else:
            P, Pr, Pe = tr.rotation, tr.ref_rotation, tr.rotation_error
        for i in range(3):
            ax[0, 0].plot(tr.t, V[:, i], label=f"{axes[i]}")
            ax[0, 0].plot(tr.t, Vr[:, i], "--", color=f"C{i}")
            ax[0, 1].plot(tr.t, Ve[:, i], label=axes[i])
            ax[1, 0].plot(tr.t, P[:, i], label=axes[i])
            ax[1, 0].plot(tr.t, Pr[:, i], "--", color=f"C{i}")
            ax[1, 1].plot(tr.t, Pe[:, i], label=axes[i])
        kind = "linear" if fig_no == 3 else "angular"
        ax[0, 0].set(title=f"(a) desired (--) and actual {kind} velocity (body)", ylabel=unit)
        ax[0, 1].set(title="(b) velocity error", ylabel=unit)
        ax[1, 0].set(title=f"(c) desired (--) and actual {kind} position", ylabel=unit_p)
        ax[1, 1].set(title="(d) tracking error", ylabel=unit_p)
        for a in ax.flat:
            a.set_xlabel("t [s]")
            a.legend(fontsize=8)
        fig.suptitle(f"Fig. {fig_no}: end-effector {kind} response (10.2.1)")
        save(fig, f"fig{fig_no}_{kind}.png")

    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ax[0].plot(sg.t, sg.telemetry["manipulability"], label="SR-inverse")
    ax[0].axhline(W_T, ls=":", color="k", label="w_t")
    ax[1].plot(sg.t, sg.telemetry["damping"])
    tau = sg.tau_demand if sg.tau_demand is not None else sg.tau
    for j in range(4):
        ax[2].plot(sg.t, tau[:, j], label=f"T{j + 7}")
    if sg_pinv is not None:
        ax[0].plot(sg_pinv.t, sg_pinv.telemetry["manipulability"], "--", label="λ = 0")
        tp = sg_pinv.tau_demand if sg_pinv.tau_demand is not None else sg_pinv.tau
        ax[2].plot(sg_pinv.t, np.abs(tp).max(axis=1), "k--", lw=0.8, label="max |T|, λ = 0")
    ax[0].set(ylabel="w", title="Fig. 5: (a) manipulability")
    ax[1].set(ylabel="λ", title="(b) damping factor")
    ax[2].set(ylabel="torque [Nm]", xlabel="t [s]", title="(c) demanded torque",
              ylim=(-80, 80))
    for a in (ax[0], ax[2]):
        a.legend(fontsize=8)
    save(fig, "fig5_damping.png")

    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i in range(3):
        ax[0].plot(sg.t, sg.ee_pose[:, i, 3], label=axes[i])
        ax[0].plot(sg.t, sg.ref_pose[:, i, 3], "--", color=f"C{i}")
        ax[1].plot(sg.t, sg.position_error[:, i], label=axes[i])
    ax[0].set(ylabel="m", title="Fig. 6: (a) desired (--) and actual position")
    ax[1].set(ylabel="m", xlabel="t [s]", title="(b) position error")
    ax[1].legend(fontsize=8)
    save(fig, "fig6_singularity_tracking.png")
    return paths


def offline_runs() -> dict:
    """
    Run the section-10 scenarios offline with the paper's law (``safety="off"``).

    10.2.1 runs with both feedforward laws, 10.2.2 with λ0 = 200 and 0. The safe law is compared
    separately (:mod:`~spacemanip_ros.tools.safety_report`).
    """
    tr = load_scenario("trapezoid")
    sg = load_scenario("singularity")
    names = tr.controller_robot().arm_joint_names
    return {
        "trapezoid": RunData.from_result(run_scenario(tr, safety="off"), names),
        "trapezoid_printed": RunData.from_result(
            run_scenario(tr, feedforward="paper", safety="off"), names),
        "singularity": RunData.from_result(run_scenario(sg, safety="off"), names),
        "singularity_pinv": RunData.from_result(
            run_scenario(sg, lambda0=0.0, safety="off"), names),
    }


def write_report(runs: dict, out_dir: str, safety: list[str] | None = None) -> str:
    """
    Write ``report.md`` (tables) and the figures into ``out_dir``; return the report path.

    :param safety: Lines of the safety comparison section
        (:func:`~spacemanip_ros.tools.safety_report.safety_section`), or None to leave it out.
    """
    os.makedirs(out_dir, exist_ok=True)
    tr, sg = runs["trapezoid"], runs["singularity"]
    parts = [f"# Section 10 reproduction ({tr.source})", "",
             "## 10.2.1 trapezoidal trajectory, non-zero momentum, uncertain masses", "",
             markdown_table(trapezoid_rows(tr)), ""]
    if "trapezoid_printed" in runs:
        parts += ["### Corrected law vs eqs. (107)/(110) as printed", "",
                  markdown_table(feedforward_rows(tr, runs["trapezoid_printed"])), ""]
    parts += ["## 10.2.2 singularity accommodation", "",
              markdown_table(singularity_rows(sg, runs.get("singularity_pinv"))), ""]
    parts += safety or []
    figs = figures(tr, sg, runs.get("singularity_pinv"), out_dir)
    parts += ["## Figures", ""] + [f"![{os.path.basename(p)}]({os.path.basename(p)})"
                                   for p in figs]
    if not figs:
        parts.append("(matplotlib not installed: `pip install .[plots]` for the figures)")
    path = os.path.join(out_dir, "report.md")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(parts) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    """Command line: offline runs (default) or bags; prints the tables, writes report.md."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--out", default="out/report", help="output folder (report.md + PNGs)")
    ap.add_argument("--bag-trapezoid", help="bag of a 10.2.1 run (instead of the offline run)")
    ap.add_argument("--bag-singularity", help="bag of a 10.2.2 run")
    args = ap.parse_args(argv)
    if args.bag_trapezoid or args.bag_singularity:
        if not (args.bag_trapezoid and args.bag_singularity):
            ap.error("give both --bag-trapezoid and --bag-singularity")
        from .bag_run import run_from_bag

        runs = {"trapezoid": run_from_bag(args.bag_trapezoid, "trapezoid"),
                "singularity": run_from_bag(args.bag_singularity, "singularity")}
    else:
        runs = offline_runs()
    path = write_report(runs, args.out, safety_section(args.out))
    with open(path, encoding="utf-8") as f:
        print(f.read())
    print(f"report written to {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["RunData", "TELEMETRY_FIELDS", "main", "offline_runs", "settle_time", "write_report"]
