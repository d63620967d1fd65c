"""
The main job: the paper's section-10 scenarios through the three ROS 2 nodes, then the report.

The runs are recorded; the report is computed from the bags and written next to them.

``python -m spacemanip_ros.tools.main [--out DIR]`` (README command (a)):

1. runs 10.2.1 (``trapezoid``) and 10.2.2 (``singularity``) with ``run_scenario`` in lockstep —
   simulator, trajectory and controller each in its own process over DDS on this machine, the
   recorder writing ``DIR/<scenario>/bag``;
2. checks each recorded run against the offline closed loop and re-simulates the controller on
   the bag's inputs (both printed);
3. builds the comparison table and Figs. 2–6 from the bags (plus the offline runs of the printed
   law and of the plain pseudo-inverse, which have no recorded counterpart) into
   ``DIR/report.md`` and prints it.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from ..core.closed_loop import run_scenario
from ..core.scenario import load_scenario
from . import run_scenario as launcher
from .bag_run import run_from_bag
from .report import write_report
from .resimulate import resimulate
from .run_data import RunData

SCENARIOS = ("trapezoid", "singularity")


def main(argv: list[str] | None = None) -> int:
    """Run, record, check and report; return 0 when every step worked."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--out", default=None, help="output folder (default runs/main-<time>)")
    args = ap.parse_args(argv)
    out = args.out or os.path.join("runs", time.strftime("main-%Y%m%d-%H%M%S"))
    os.makedirs(out, exist_ok=True)
    runs: dict = {}
    for name in SCENARIOS:
        print(f"\n=== {name}: three nodes over DDS, lockstep, recorded ===", flush=True)
        try:
            run_dir = launcher.run([name, "--output", os.path.join(out, name)])
        except RuntimeError as err:  # e.g. a bag the disk could not hold: no report from it
            print(f"main: {name}: {err}", file=sys.stderr, flush=True)
            return 1
        bag = os.path.join(run_dir, "bag")
        scen = load_scenario(name)
        recorded = run_from_bag(bag, name, scen.controller_robot())
        offline = run_scenario(scen)
        k = min(len(recorded.t), len(offline.t))
        diff = np.abs(recorded.ee_pose[:k] - offline.ee_pose[:k]).max()
        print(f"{name}: {len(recorded.t)} recorded steps; output pose vs offline closed loop: "
              f"max difference {diff:.2e}")
        res = resimulate(bag, scen.make_controller())
        print(f"{name}: re-simulated controller vs recorded torques: max difference "
              f"{res.max_difference:.2e} Nm over {len(res.stamps_ns)} steps")
        recorded.stopped = offline.stopped if len(recorded.t) <= len(offline.t) else ""
        runs[name] = recorded
    names = runs["trapezoid"].joint_names
    runs["trapezoid_printed"] = RunData.from_result(
        run_scenario(load_scenario("trapezoid"), feedforward="paper"), names)
    runs["singularity_pinv"] = RunData.from_result(
        run_scenario(load_scenario("singularity"), lambda0=0.0), names)
    path = write_report(runs, out)
    with open(path, encoding="utf-8") as f:
        print("\n" + f.read())
    print(f"bags: {', '.join(os.path.join(out, n, 'bag') for n in SCENARIOS)}")
    print(f"report: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
