"""
The main job: the paper's section-10 scenarios through the three ROS 2 nodes, then the report.

The runs are recorded; the report is computed from the bags and written next to them.

``python -m spacemanip_ros.tools.main [--out DIR]`` (README command (a)):

1. runs 10.2.1 (``trapezoid``) and 10.2.2 (``singularity``) with ``run_scenario`` in lockstep —
   simulator, trajectory and controller each in its own process over DDS on this machine, the
   recorder writing ``DIR/<scenario>/bag``;
2. checks each recorded run against the offline closed loop and re-simulates the controller on
   the bag's inputs (both printed; beyond :data:`POSE_TOLERANCE` / :data:`TORQUE_TOLERANCE` the
   job says so and exits 1 after the report: the lockstep nodes equal the offline loop to
   ~1e-14 and the re-simulation to 0.0 Nm on one machine, so a larger difference is a fault,
   e.g. other nodes publishing on this ``ROS_DOMAIN_ID``);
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
#: Largest difference of the recorded output pose from the offline run (entries of g, m or 1).
POSE_TOLERANCE = 1e-9
#: Largest difference of the re-simulated torques from the recorded ones [Nm].
TORQUE_TOLERANCE = 1e-9


def disagreements(name: str, pose_difference: float, torque_difference: float) -> list[str]:
    """Return what of a recorded run disagrees beyond the tolerances (empty: all agree)."""
    found = []
    if not pose_difference <= POSE_TOLERANCE:
        found.append(f"{name}: the recorded output pose differs from the offline closed loop "
                     f"by {pose_difference:.2e} (at most {POSE_TOLERANCE:.0e} expected)")
    if not torque_difference <= TORQUE_TOLERANCE:
        found.append(f"{name}: the re-simulated torques differ from the recorded ones by "
                     f"{torque_difference:.2e} Nm (at most {TORQUE_TOLERANCE:.0e} expected)")
    return found


def main(argv: list[str] | None = None) -> int:
    """Run, record, check and report; return 0 when every step worked."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--out", default=None, help="output folder (default runs/main-<time>)")
    args = ap.parse_args(argv)
    out = args.out or os.path.join("runs", time.strftime("main-%Y%m%d-%H%M%S"))
    os.makedirs(out, exist_ok=True)
    runs: dict = {}
    problems: list[str] = []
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
        problems += disagreements(name, diff, res.max_difference)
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
    for problem in problems:
        print(f"main: {problem}", file=sys.stderr)
    if problems:
        print(f"main: the report above comes from these recordings. One known cause: other "
              f"nodes on ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}, whose messages "
              f"mix into the run (give the job a domain of its own)", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
