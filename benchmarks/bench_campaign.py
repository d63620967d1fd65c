"""
Cost of dispersion campaigns (figures, not assertions).

Prints: one offline 10.2.1 run with ``table3_masses`` draws — its real-time factor and the
per-run breakdown (controller steps, plant steps, trajectory sampling, set-up of the dispersed
plant/controller, metrics, the rest of the loop = glue); then an N-run campaign with local
worker processes and the same on a Dask LocalCluster on 127.0.0.1, with runs/s and wall time
(the issue's target: 1000 runs in <= 60 s on this 2-core machine).

Run: ``.venv/bin/python benchmarks/bench_campaign.py [--runs N] [--workers K] [--no-dask]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_dynamics import machine

from spacemanip_ros.core import closed_loop, dispersion
from spacemanip_ros.core.control import WorkspaceController
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.tools import campaign, campaign_report

SCENARIO, DISPERSIONS = "trapezoid", "table3_masses"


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
    _timed(dispersion.SampledTrajectory, "sample", "trajectory (cached samples)", spent)
    _timed(closed_loop, "run_closed_loop", "loop", spent)
    _timed(campaign_report, "run_metrics", "metrics", spent)
    dispersion.run_closed_loop = closed_loop.run_closed_loop  # imported there by name
    simulated, t0 = 0.0, time.perf_counter()
    for i in range(1, count + 1):
        row, res = campaign.run_one(task, i)
        simulated += res.t.size * scen.dt
    total = time.perf_counter() - t0
    loop = spent.pop("loop")
    glue = loop - spent["controller"] - spent["plant"] - spent["trajectory (cached samples)"]
    print(f"offline single run ({count} draws of {DISPERSIONS}, {simulated / count:.2f} s "
          f"simulated each): {1e3 * total / count:.1f} ms per run, "
          f"{simulated / total:.0f}x real time")
    parts = dict(spent)
    parts["loop glue (bookkeeping in run_closed_loop)"] = glue
    parts["set-up (dispersed plant, controller, draw)"] = total - loop - spent["metrics"]
    for name, sec in parts.items():
        print(f"  {name:<45} {1e3 * sec / count:7.2f} ms/run  {100 * sec / total:5.1f} %")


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
    args = ap.parse_args()
    print(machine())
    print(f"load average: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    breakdown(args.single)
    campaign_figures(args.runs, args.workers, not args.no_dask)


if __name__ == "__main__":
    main()
