"""
Cost of dispersion campaigns (figures, not assertions).

Prints: one offline 10.2.1 run with ``table3_masses`` draws — its real-time factor and the
per-run breakdown (the compiled steps, controller and plant steps taken in Python, set-up of
the dispersed plant/controller, metrics, the rest of the loop = glue, trajectory sampling
included); the offline loop's cost per
step against its parts (controller step + plant sub-steps, timed interleaved without the loop's
bookkeeping), with cached trajectory samples (campaigns) and with a trajectory sampled afresh
(``run_scenario``); then the campaign throughput in runs/s per worker for 1 and 2 local workers
(``--vs PATH``: the same for another checkout, e.g. ``git worktree add /tmp/main-ref main``,
alternated with this tree in child processes, so before/after is one run); then an N-run
campaign with local worker processes and the same on a Dask LocalCluster on 127.0.0.1.

Run: ``.venv/bin/python benchmarks/bench_campaign.py [--runs N] [--workers K] [--no-dask]
[--vs PATH]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections import defaultdict

# The package measured: this tree's, or (--vs, in a child process) SPACEMANIP_BENCH_TREE's.
sys.path.insert(0, os.environ.get("SPACEMANIP_BENCH_TREE",
                                  os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
sys.path.insert(1, os.path.dirname(os.path.abspath(__file__)))

from bench_machine import machine

import spacemanip_ros
from spacemanip_ros.core import closed_loop, dispersion
from spacemanip_ros.core.control import WorkspaceController
from spacemanip_ros.core.kinematics import forward_kinematics
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.scenario import load_scenario
from spacemanip_ros.tools import campaign, campaign_report

SCENARIO, DISPERSIONS = "trapezoid", "table3_masses"
#: The checkout whose package this process measures.
TREE = os.path.dirname(os.path.dirname(os.path.abspath(spacemanip_ros.__file__)))


def _timed(owner: object, name: str, bucket: str, spent: dict) -> None:
    """Wrap ``owner.name`` so that its wall time accumulates in ``spent[bucket]``."""
    inner = getattr(owner, name)

    def wrapper(*args: object, **kwargs: object) -> object:
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            spent[bucket] += time.perf_counter() - t0

    setattr(owner, name, wrapper)


def breakdown(count: int) -> None:
    """Time ``count`` single runs in this process, split by where the time goes."""
    task = campaign.make_task(SCENARIO, DISPERSIONS, seed=0)
    scen, _ = campaign.load_task(task)
    campaign.run_one(task, 0)  # warm-up: kernels loaded, trajectory sampled
    spent: dict = defaultdict(float)
    _timed(WorkspaceController, "step", "controller", spent)
    _timed(Plant, "step", "plant", spent)
    if hasattr(closed_loop, "_compiled_steps"):  # the compiled loop (absent in older trees)
        _timed(closed_loop, "_compiled_steps", "compiled steps (controller + plant, one call)",
               spent)
    _timed(closed_loop, "run_closed_loop", "loop", spent)
    _timed(campaign_report, "run_metrics", "metrics", spent)
    dispersion.run_closed_loop = closed_loop.run_closed_loop  # imported there by name
    simulated, t0 = 0.0, time.perf_counter()
    for i in range(1, count + 1):
        row, res = campaign.run_one(task, i)
        simulated += res.t.size * scen.dt
    total = time.perf_counter() - t0
    loop = spent.pop("loop")
    glue = loop - sum(sec for name, sec in spent.items() if name != "metrics")
    print(f"offline single run ({count} draws of {DISPERSIONS}, {simulated / count:.2f} s "
          f"simulated each): {1e3 * total / count:.1f} ms per run, "
          f"{simulated / total:.0f}x real time")
    parts = dict(spent)
    parts["loop glue (bookkeeping in run_closed_loop, cached samples)"] = glue
    parts["set-up (dispersed plant, controller, draw)"] = total - loop - spent["metrics"]
    for name, sec in parts.items():
        print(f"  {name:<45} {1e3 * sec / count:7.2f} ms/run  {100 * sec / total:5.1f} %")


def loop_ratio(repeats: int) -> None:
    """Print the offline loop's cost per step against its parts' (controller + plant steps)."""
    scen = load_scenario(SCENARIO)
    g0 = forward_kinematics(scen.controller_robot(), scen.phi0)
    cached = closed_loop.sample_run(scen.make_trajectory(g0), scen.dt, scen.n_steps)
    refs = [cached[k] for k in range(scen.n_steps)]
    for label, traj in (("cached samples (campaigns)", cached),
                        ("sampled afresh (run_scenario)", scen.make_trajectory(g0))):
        loop, parts = [], []
        for _ in range(repeats):  # interleaved: a load change hits both alike
            loop.append(_timed_loop(scen, lambda p, c, tr=traj: closed_loop.run_closed_loop(
                p, c, tr, scen.dt, scen.n_steps)))
            parts.append(_timed_loop(scen, lambda p, c: _parts_only(p, c, refs, scen.dt)))
        a, b = statistics.median(loop), statistics.median(parts)
        us = 1e6 / scen.n_steps
        print(f"offline loop, {label}: {a * us:.1f} µs/step, controller + plant {b * us:.1f} "
              f"µs/step, ratio {a / b:.3f}")


def _timed_loop(scen: object, run: object) -> float:
    """Return the wall time of ``run(plant, controller)`` on a fresh plant and controller."""
    plant = Plant(scen.plant_robot(), scen.phi0, scen.dphi0, scen.substep,
                  dynamics=scen.plant_dynamics)
    ctrl = scen.make_controller()
    t0 = time.perf_counter()
    run(plant, ctrl)
    return time.perf_counter() - t0


def _parts_only(plant: Plant, ctrl: WorkspaceController, refs: list, dt: float) -> None:
    """Run the closed loop's parts alone: controller and plant steps, no bookkeeping."""
    for ref in refs:
        tau, _ = ctrl.step(plant.phi, plant.dphi, ref)
        plant.step(tau, dt)


def throughput(runs: int, workers: int) -> float:
    """Return the runs/s of a ``runs``-run campaign on ``workers`` local workers."""
    res = campaign.run_campaign(SCENARIO, DISPERSIONS, runs, seed=0, workers=workers,
                                figures=False, progress=lambda done, total: None)
    return runs / res.meta["wall_s"]


def throughput_table(runs: int, other: str | None, rounds: int) -> None:
    """
    Print runs/s per worker for 1 and 2 workers, for this tree and ``other``.

    Each figure is measured in a child process on its tree (``SPACEMANIP_BENCH_TREE``), the
    trees alternated ``rounds`` times; the medians are printed.
    """
    trees = {"this tree": TREE} | ({f"--vs {other}": os.path.abspath(other)} if other else {})
    for workers in (1, 2):
        rates: dict[str, list[float]] = {name: [] for name in trees}
        for _ in range(rounds):
            for name, tree in trees.items():
                out = subprocess.run(
                    [sys.executable, os.path.abspath(__file__), "--child-throughput",
                     str(workers), "--runs", str(runs)], check=True, capture_output=True,
                    text=True, env={**os.environ, "SPACEMANIP_BENCH_TREE": tree}).stdout
                child = json.loads(out.splitlines()[-1])
                if os.path.realpath(child["tree"]) != os.path.realpath(tree):
                    raise RuntimeError(f"the child for {tree} measured {child['tree']}")
                rates[name].append(child["runs_per_s"])
        med = {name: statistics.median(r) for name, r in rates.items()}
        line = ", ".join(f"{name}: {m:.2f} runs/s ({m / workers:.2f} per worker)"
                         for name, m in med.items())
        ratio = f"; ratio {med['this tree'] / med[f'--vs {other}']:.2f}" if other else ""
        print(f"campaign {runs} runs of {DISPERSIONS}, {workers} worker(s): {line}{ratio}")


def campaign_figures(runs: int, workers: int, dask: bool) -> None:
    """Run the campaign with local workers and on a Dask LocalCluster; print runs/s."""
    res = campaign.run_campaign(SCENARIO, DISPERSIONS, runs, seed=0, workers=workers,
                                figures=False)
    wall = res.meta["wall_s"]
    print(f"campaign {runs} runs, {res.meta['engine']}: {wall:.1f} s wall, "
          f"{runs / wall:.1f} runs/s (1000 runs: ~{1000 * wall / runs:.0f} s)")
    if not dask:
        return
    from dask.distributed import LocalCluster  # noqa: PLC0415 - optional (--no-dask runs without)

    t0 = time.monotonic()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      host="127.0.0.1", dashboard_address=None) as cluster:
        up = time.monotonic() - t0
        res2 = campaign.run_campaign(SCENARIO, DISPERSIONS, runs, seed=0, scheduler=cluster,
                                     figures=False)
    wall = res2.meta["wall_s"]
    same = repr(res.rows) == repr(res2.rows)  # repr: NaN equals NaN
    print(f"campaign {runs} runs, dask LocalCluster ({workers} worker processes, started in "
          f"{up:.1f} s): {wall:.1f} s wall, {runs / wall:.1f} runs/s (1000 runs: "
          f"~{1000 * wall / runs:.0f} s); table identical to local: {same}")


def main() -> None:
    """Print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--single", type=int, default=20, help="runs timed one by one")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--vs", metavar="PATH", help="another checkout to measure alongside")
    ap.add_argument("--rounds", type=int, default=1, help="alternations of the trees")
    ap.add_argument("--repeats", type=int, default=7, help="interleaved loop timings")
    ap.add_argument("--throughput-runs", type=int, default=200,
                    help="runs of each throughput figure (each worker's start-up is in it)")
    ap.add_argument("--throughput-only", action="store_true",
                    help="only the runs/s table (1 and 2 workers)")
    ap.add_argument("--child-throughput", type=int, metavar="WORKERS", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child_throughput:  # one figure for throughput_table, on SPACEMANIP_BENCH_TREE
        print(json.dumps({"runs_per_s": throughput(args.runs, args.child_throughput),
                          "tree": TREE}))
        return
    print(machine())
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    throughput_table(args.throughput_runs, args.vs, args.rounds)
    if args.throughput_only:
        return
    breakdown(args.single)
    loop_ratio(args.repeats)
    campaign_figures(args.runs, args.workers, not args.no_dask)


if __name__ == "__main__":
    main()
