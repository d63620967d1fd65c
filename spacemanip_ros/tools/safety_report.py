"""
The safety part of the section-10 report: the paper's law beside the safe law.

The paper's law (``safety="off"``) and the safe law (``safety="on"``) on 10.2.1, 10.2.2 and
``singularity_return``, with the paper's statements, and figures of the manipulability, damping,
smallest singular value and torques.

Works on offline closed-loop results (it needs the joint speeds, which a bag's telemetry lacks).
"""

from __future__ import annotations

import os

import numpy as np

from ..core.closed_loop import ClosedLoopResult, run_scenario
from ..core.control_defaults import W_T
from ..core.scenario import load_scenario
from .plotting import pyplot, save

#: Scenarios compared and what the paper says of each (the return scenario is not in it).
SCENARIOS = {
    "trapezoid": "completes; converges (Figs. 2–4)",
    "singularity": "completes 3 s; torques within ≈ 50 Nm (Fig. 5)",
    "singularity_return": "— (not in the paper)",
}
#: Re-convergence band: position [m] and rotation [rad] error.
BAND = (1e-3, 1e-3)


def comparison_runs() -> dict:
    """Run every scenario of :data:`SCENARIOS` with both laws: ``{(name, safety): result}``."""
    return {(name, safety): run_scenario(load_scenario(name), safety=safety)
            for name in SCENARIOS for safety in ("off", "on")}


def reconverge_time(res: ClosedLoopResult) -> float:
    """Time after which the pose error stays within :data:`BAND` (NaN if it does not)."""
    tel = res.telemetry
    out = np.nonzero((tel["position_error"] > BAND[0]) | (tel["rotation_error"] > BAND[1]))[0]
    if len(out) == 0:
        return float(res.t[0])
    if out[-1] == len(res.t) - 1:
        return float("nan")
    return float(res.t[out[-1] + 1])


def summary(res: ClosedLoopResult, duration: float) -> dict:
    """Return the compared quantities of one run (strings, ready for the table)."""
    tel = res.telemetry
    done = res.stopped == ""
    t_end = res.t[-1] + (res.t[1] - res.t[0])
    t_back = reconverge_time(res)
    return {
        "completes?": "yes" if done else f"no: stops at {t_end:.2f} of {duration:g} s",
        "max |τ| per joint [Nm]": " / ".join(f"{x:.3g}" for x in np.abs(res.tau).max(axis=0)),
        "max joint speed [rad/s]": f"{np.abs(res.dphi[:, 6:]).max():.3g}",
        "final error [mm / mrad]": (f"{1e3 * tel['position_error'][-1]:.3g} / "
                                    f"{1e3 * tel['rotation_error'][-1]:.3g}"),
        "max error [mm / mrad]": (f"{1e3 * tel['position_error'].max():.4g} / "
                                  f"{1e3 * tel['rotation_error'].max():.4g}"),
        "within 1 mm / 1 mrad from [s]": "never" if not np.isfinite(t_back) else f"{t_back:.2f}",
        "guards active [steps]": f"{int(np.count_nonzero(tel['out_of_reach']))} out of reach, "
                                 f"{int(np.count_nonzero(tel['integral_frozen']))} frozen",
    }


def safety_table(runs: dict) -> str:
    """Markdown table: scenario, quantity, paper, safety=off, safety=on."""
    lines = ["| scenario | quantity | paper | `safety=\"off\"` | `safety=\"on\"` |",
             "|---|---|---|---|---|"]
    for name, paper in SCENARIOS.items():
        duration = load_scenario(name).duration
        off, on = (summary(runs[name, s], duration) for s in ("off", "on"))
        for i, key in enumerate(off):
            cells = (name if i == 0 else "", key, paper if i == 0 else "", off[key], on[key])
            lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def safety_figures(runs: dict, out_dir: str) -> list[str]:
    """One PNG per scenario: w, λ, σ_min(J*) and max |τ| over time, both laws."""
    plt = pyplot()
    if plt is None:
        return []
    os.makedirs(out_dir, exist_ok=True)
    paths: list[str] = []
    for name in SCENARIOS:
        fig, ax = plt.subplots(4, 1, figsize=(7, 9), sharex=True)
        for safety, style in (("off", "--"), ("on", "-")):
            r = runs[name, safety]
            label = f"safety={safety}" + (f" (stops {r.stopped_at:.2f} s)" if r.stopped else "")
            ax[0].plot(r.t, r.telemetry["manipulability"], style, label=label)
            ax[1].plot(r.t, r.telemetry["damping"], style)
            ax[2].plot(r.t, r.telemetry["sigma_min"], style)
            ax[3].plot(r.t, np.abs(r.tau).max(axis=1), style)
        ax[0].axhline(W_T, ls=":", color="k", label="w_t")
        ax[0].set(ylabel="w", title=f"{name}: (a) manipulability (eq. 127)")
        ax[1].set(ylabel="λ", title="(b) damping factor (eq. 128)")
        ax[2].set(ylabel="σ_min(J*)", title="(c) smallest singular value of J*")
        ax[3].set(ylabel="max |τ| [Nm]", xlabel="t [s]", title="(d) largest applied torque")
        ax[0].legend(fontsize=8)
        save(fig, out_dir, f"safety_{name}.png", paths)
    return paths


def safety_section(out_dir: str, runs: dict | None = None) -> list[str]:
    """Return the report's safety section (Markdown lines), writing its figures to out_dir."""
    runs = runs or comparison_runs()
    figs = safety_figures(runs, out_dir)
    return (["## The paper's law and the safe law", "",
             "Same scenarios, `safety=\"off\"` (eqs. 95–128 with the errata) and `safety=\"on\"` "
             "(docs/safety.md). Torques are the applied (saturated) ones.",
             "", safety_table(runs), ""]
            + [f"![{os.path.basename(p)}]({os.path.basename(p)})" for p in figs] + [""])
