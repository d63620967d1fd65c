"""
Monte-Carlo dispersion campaigns on the offline closed loop, locally or on Dask distributed.

``campaign SCENARIO --dispersions FILE --runs N --seed S --output DIR [--workers K |
--scheduler tcp://HOST:PORT] [--duration S] [--safety on|off]`` (or ``python -m
spacemanip_ros.tools.campaign``)
runs N dispersed closed loops and writes ``results.parquet``, ``results.csv``, ``summary.md``,
``histograms.png``, ``influence.png``, ``worst_traces.png`` and ``campaign.json`` into DIR.
``campaign --replay-run I --output DIR [--ros]`` re-runs run I of that campaign (same draw)
offline, or through the three nodes with recording (a bag in ``DIR/replay-I/``), and compares it
with row I.

Run i draws from ``SeedSequence(S, spawn_key=(i,))`` only, so the table does not depend on the
worker count, the engine or the order of completion. Runs go to workers in chunks; a chunk lost
with its worker is recomputed (on Dask by the scheduler, which also retries a failing one;
locally by a new process pool for the chunks not returned), and the table is assembled by run
index, so it has exactly N rows.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import shutil
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass

import numpy as np

from spacemanip_ros.core.closed_loop import ClosedLoopResult
from spacemanip_ros.core.control import law_terms
from spacemanip_ros.core.control_defaults import SAFETY_CHOICES
from spacemanip_ros.core.dispersion import (
    DispersionSpec,
    dispersed_robot,
    dispersed_urdf,
    initial_state,
    nominal_plant_robot,
    run_draw,
)
from spacemanip_ros.core.dispersion_file import load_dispersions, resolve_path
from spacemanip_ros.core.errors import SpacemanipError
from spacemanip_ros.core.measurement import SensorActuatorModel
from spacemanip_ros.core.scenario import Scenario, load_scenario
from spacemanip_ros.tools import campaign_report as report

#: Progress callback: (runs done, runs in all).
ProgressFn = Callable[[int, int], None]
#: Local engine: times a pool whose worker died is started again for the chunks not returned.
MAX_POOL_RESTARTS = 3


@dataclass(frozen=True)
class CampaignTask:
    """
    What a worker needs to compute runs.

    Files by absolute path, the seed, and optional overrides of the scenario's duration and
    controller law (``safety``).
    """

    scenario: str
    dispersions: str
    seed: int
    duration: float | None = None
    safety: str | None = None


_LOADED: dict = {}


def _loaded(task: CampaignTask) -> tuple[Scenario, DispersionSpec, dict]:
    """Scenario, dispersions and sampled trajectories of a task, loaded once per process."""
    key = (task.scenario, task.dispersions, task.duration, task.safety)
    if key not in _LOADED:
        scen = load_scenario(task.scenario)
        if task.duration:
            scen.duration = float(task.duration)
        if task.safety:
            scen.safety = task.safety
        _LOADED[key] = (scen, load_dispersions(task.dispersions, scen.plant_robot()), {})
    return _LOADED[key]


def load_task(task: CampaignTask) -> tuple[Scenario, DispersionSpec]:
    """Return the task's scenario and dispersions (validated; cached per process)."""
    return _loaded(task)[:2]


def run_one(task: CampaignTask, index: int) -> tuple[dict, ClosedLoopResult | None]:
    """
    Run ``index`` of the campaign; return its table row and its closed-loop arrays.

    The arrays are None, and the row an error row, when the run raised (e.g. a noisy base pose
    on the Euler singularity).
    """
    scen, spec, trajectories = _loaded(task)
    draw = spec.draw(task.seed, index)
    try:
        result, robot = run_draw(scen, draw, trajectories=trajectories,
                                 nominal_plant=spec.nominal_plant)
    except SpacemanipError as exc:
        return report.error_row(draw, str(exc)), None
    return report.run_metrics(result, robot, spec, draw, scen.n_steps), result


def run_chunk(task: CampaignTask, indices: Sequence[int]) -> list[dict]:
    """Worker entry point: the rows of the runs ``indices``."""
    return [run_one(task, i)[0] for i in indices]


# ---- engines --------------------------------------------------------------------------------

def _local(task: CampaignTask, chunks: list[list[int]], workers: int) -> Iterator[list[dict]]:
    if workers == 1:
        for c in chunks:
            yield run_chunk(task, c)
        return
    # Fork after a warm-up so every worker inherits the loaded model and compiled kernels.
    scen, spec = load_task(task)
    run_draw(scen, spec.draw(task.seed, 0), n_steps=1, nominal_plant=spec.nominal_plant)
    pending, restarts = list(chunks), 0
    while pending:  # a worker that died breaks the pool: the chunks not returned run again
        done: set[int] = set()
        try:
            with ProcessPoolExecutor(workers,
                                     mp_context=multiprocessing.get_context("fork")) as ex:
                futures = {ex.submit(run_chunk, task, c): j for j, c in enumerate(pending)}
                for fut in as_completed(futures):
                    rows = fut.result()
                    done.add(futures[fut])
                    yield rows
        except BrokenProcessPool:
            restarts += 1
            if restarts > MAX_POOL_RESTARTS:
                raise
        pending = [c for j, c in enumerate(pending) if j not in done]


def _dask(task: CampaignTask, chunks: list[list[int]], scheduler: object
          ) -> Iterator[list[dict]]:
    from dask.distributed import Client
    from dask.distributed import as_completed as dask_completed

    own = not isinstance(scheduler, Client)
    client = Client(getattr(scheduler, "scheduler_address", scheduler), timeout=60) if own \
        else scheduler
    token = uuid.uuid4().hex[:12]
    try:
        futures = [client.submit(run_chunk, task, c, key=f"campaign-{token}-{j}", pure=False,
                                 retries=3) for j, c in enumerate(chunks)]
        for fut in dask_completed(futures):
            yield fut.result()
    finally:
        if own:
            client.close()


class Progress:
    """A one-line progress bar with runs/s and ETA, on a terminal only."""

    def __init__(self, total: int, stream: object = sys.stderr) -> None:
        self.total, self.stream = total, stream
        self.start = self.last = time.monotonic()
        self.enabled = bool(getattr(stream, "isatty", lambda: False)())

    def __call__(self, done: int, total: int) -> None:
        """Report ``done`` of ``total`` runs (at most every 0.2 s, and at the end)."""
        now = time.monotonic()
        if not self.enabled or (now - self.last < 0.2 and done < total):
            return
        self.last = now
        rate = done / max(now - self.start, 1e-9)
        eta = (total - done) / rate if rate > 0 else float("inf")
        bar = "#" * int(30 * done / max(total, 1))
        self.stream.write(f"\r[{bar:<30}] {done}/{total} runs  {rate:.1f} runs/s  "
                          f"ETA {eta:.0f} s ")
        if done >= total:
            self.stream.write("\n")
        self.stream.flush()


# ---- campaign -------------------------------------------------------------------------------

@dataclass
class CampaignResult:
    """The table (named columns, rows sorted by run) and where it was written."""

    columns: dict
    meta: dict
    output: str | None

    @property
    def rows(self) -> list[dict]:
        """The table as one dict per run."""
        return report_rows(self.columns)


def make_task(scenario: str, dispersions: str, seed: int, duration: float | None = None,
              safety: str | None = None) -> CampaignTask:
    """
    Validate scenario, dispersions and options (before any run) and return the task.

    :raises SpacemanipError: For a bad file, or a ``safety`` other than None, "on", "off".
    """
    if safety is not None and safety not in SAFETY_CHOICES:
        raise SpacemanipError(f"safety must be one of {', '.join(SAFETY_CHOICES)} (or None: "
                              f"the scenario's), got {safety!r}")
    scen_path = scenario if os.path.isfile(scenario) else load_scenario(scenario).source_path
    task = CampaignTask(os.path.abspath(scen_path), os.path.abspath(resolve_path(dispersions)),
                        int(seed), duration, safety)
    load_task(task)
    return task


def run_campaign(scenario: str, dispersions: str, runs: int, seed: int = 0,
                 output: str | None = None, workers: int | None = None,
                 scheduler: object = None, duration: float | None = None,
                 chunk_size: int | None = None, progress: ProgressFn | None = None,
                 figures: bool = True, safety: str | None = None) -> CampaignResult:
    """
    Run a dispersion campaign; write its results when ``output`` is given.

    :param scenario: Scenario name or path.
    :param dispersions: Dispersion file name (``config/campaigns/<name>.yaml``) or path.
    :param runs: Number of runs N (run indices 0 .. N-1).
    :param seed: Campaign seed S: run i depends only on (S, i).
    :param workers: Local worker processes (None: the machine's cores; 1: in this process).
    :param scheduler: Dask scheduler address ``tcp://HOST:PORT`` (or a ``Client``/cluster):
        run on Dask distributed instead of local processes.
    :param duration: Simulated seconds per run (None: the scenario's).
    :param chunk_size: Runs per task (None: about 8 tasks per worker, at most 25 runs).
    :param progress: Called with (done, total) as chunks complete (default: a terminal bar).
    :param safety: The controller law, ``"on"`` (safe) or ``"off"`` (the paper's); None: the
        scenario's.
    :raises SpacemanipError: For an invalid scenario or dispersion file, before any run.
    """
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    task = make_task(scenario, dispersions, seed, duration, safety)
    workers = workers or os.cpu_count() or 1
    size = chunk_size or max(1, min(25, -(-runs // (8 * workers))))
    chunks = [list(range(a, min(runs, a + size))) for a in range(0, runs, size)]
    progress = progress or Progress(runs)
    engine = (f"dask ({getattr(scheduler, 'scheduler_address', scheduler)})" if scheduler
              else f"local ({workers} worker{'s' if workers > 1 else ''})")
    t0 = time.monotonic()
    by_run: dict = {}
    stream = _dask(task, chunks, scheduler) if scheduler else _local(task, chunks, workers)
    for rows in stream:
        for row in rows:
            by_run[row["run"]] = row
        progress(len(by_run), runs)
    wall = time.monotonic() - t0
    if sorted(by_run) != list(range(runs)):
        raise RuntimeError(f"campaign returned {len(by_run)} distinct runs, expected "
                           f"0 .. {runs - 1}")
    cols = report.columns(list(by_run.values()))
    scen, spec = load_task(task)
    meta = {**asdict(task), "scenario_name": scen.name, "dispersions_name": spec.name,
            "runs": runs, "engine": engine, "wall_s": wall, "success": spec.success,
            "law": scen.safety, "law_terms": law_terms(scen.safety, scen.guards),
            "nominal_plant": spec.nominal_plant}
    if output:
        write_campaign(cols, meta, task, output, figures)
    return CampaignResult(cols, meta, output)


def write_campaign(cols: dict, meta: dict, task: CampaignTask, output: str,
                   figures: bool = True) -> None:
    """Write tables, ``campaign.json``, a copy of the dispersion file, summary and figures."""
    os.makedirs(output, exist_ok=True)
    report.write_tables(report_rows(cols), output)
    with open(os.path.join(output, "campaign.json"), "w", encoding="utf-8") as f:
        json.dump(meta, f, indent=2)
    shutil.copyfile(task.dispersions, os.path.join(output, "dispersions.yaml"))
    text = report.summary_markdown(cols, {**meta, "scenario": meta["scenario_name"],
                                          "dispersions": meta["dispersions_name"]})
    with open(os.path.join(output, "summary.md"), "w", encoding="utf-8") as f:
        f.write(text)
    if figures:
        traces = {r: res for r in report.worst_runs(cols)
                  if (res := run_one(task, r)[1]) is not None}
        report.write_figures(cols, traces, output)


def report_rows(cols: dict) -> list[dict]:
    """Return named columns as rows."""
    names = list(cols)
    return [dict(zip(names, vals, strict=True)) for vals in zip(*cols.values(), strict=True)]


# ---- replay ---------------------------------------------------------------------------------

def task_of(output: str) -> CampaignTask:
    """Return the task of a written campaign (its ``campaign.json``)."""
    with open(os.path.join(output, "campaign.json"), encoding="utf-8") as f:
        meta = json.load(f)
    return CampaignTask(meta["scenario"], meta["dispersions"], int(meta["seed"]),
                        meta.get("duration"), meta.get("safety"))


def replay_offline(task: CampaignTask, index: int) -> tuple[dict, ClosedLoopResult]:
    """Re-run run ``index`` (same draw) offline: its row and arrays."""
    return run_one(task, index)


def ros_overrides(task: CampaignTask, index: int, out_dir: str) -> dict:
    """
    Return the node parameters that make the three nodes run the draw of run ``index``.

    They set the dispersed plant URDF (written to ``out_dir``) and rotor inertia, the initial
    state, the sensor model and the task's controller law.
    """
    scen, spec = load_task(task)
    draw = spec.draw(task.seed, index)
    urdf = os.path.join(out_dir, "plant.urdf")
    nominal = nominal_plant_robot(scen, spec.nominal_plant)
    with open(urdf, "w", encoding="utf-8") as f:
        f.write(dispersed_urdf(nominal, draw))
    # A URDF has no rotor inertia: the plant's (scenario's, or drawn) goes as a parameter.
    plant_armature = dispersed_robot(nominal, draw).joint_armature.tolist()
    phi0, dphi0 = initial_state(scen, draw)
    state = {"base": phi0[:6].tolist(), "arm": phi0[6:].tolist(),
             "base_rate": dphi0[:6].tolist(), "arm_rate": dphi0[6:].tolist()}
    off = asdict(SensorActuatorModel())
    sim = {"urdf_path": urdf, "plant_masses": "table2", "plant_armature": plant_armature,
           **state, **{f"measurement.{k}": (list(v) if isinstance(v, tuple) else v)
                       for k, v in asdict(draw.sensor).items() if v != off[k]}}
    if task.duration:
        sim["duration"] = float(task.duration)
    out = {"simulator": sim, "trajectory": {k: list(v) for k, v in state.items()}}
    if task.safety:
        out["controller"] = {"safety": task.safety}
    return out


def replay_ros(task: CampaignTask, index: int, out_dir: str) -> dict:
    """
    Run the draw of run ``index`` through the three nodes and compare it with the offline replay.

    The nodes run in lockstep, recorded; the recorded torque commands, paired with the offline
    instants by the stamp they answer, are compared with the offline replay.

    :returns: ``{"bag": path, "steps": instants with a recorded command, "offline_steps": K,
        "max_torque_difference": Nm}`` (inf when an instant has no command).
    """
    from spacemanip_ros.bag.reader import read_bag
    from spacemanip_ros.nodes.convert import parse_command, s_to_ns
    from spacemanip_ros.tools import run_scenario

    shutil.rmtree(out_dir, ignore_errors=True)  # a fresh bag each replay
    os.makedirs(out_dir)
    _, offline = replay_offline(task, index)
    params = [f"--param={node}:{name}={json.dumps(value)}"  # JSON is YAML; floats exact
              for node, values in ros_overrides(task, index, out_dir).items()
              for name, value in values.items()]
    run_dir = run_scenario.run([task.scenario, "--output", out_dir, *params])
    topic = "/effort_controller/commands"
    bag = read_bag(os.path.join(run_dir, "bag"), topics=[topic], keep_messages=True)
    n_arm = offline.tau.shape[1]
    by_stamp: dict = {}
    for msg in bag[topic].messages:
        tau, stamp = parse_command(msg, n_arm, topic)
        if stamp is not None:
            by_stamp.setdefault(int(stamp), tau)  # a re-sent state is answered again
    dt_ns = s_to_ns(load_task(task)[0].dt)
    diffs = [float(np.abs(by_stamp[k * dt_ns] - offline.tau[k]).max()) if k * dt_ns in by_stamp
             else float("inf") for k in range(offline.tau.shape[0])]
    return {"bag": os.path.join(run_dir, "bag"),
            "steps": sum(k * dt_ns in by_stamp for k in range(len(diffs))),
            "offline_steps": len(diffs), "max_torque_difference": max(diffs)}


# ---- command line ---------------------------------------------------------------------------

def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    """Return the command-line options."""
    ap = argparse.ArgumentParser(prog="campaign", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", help="scenario name or path (not with --replay-run)")
    ap.add_argument("--dispersions", "-d", help="dispersion file name or path")
    ap.add_argument("--runs", "-n", type=int, default=100)
    ap.add_argument("--seed", "-s", type=int, default=0)
    ap.add_argument("--output", "-o", help="campaign directory (required)", required=True)
    ap.add_argument("--workers", "-j", type=int, default=None, help="local worker processes")
    ap.add_argument("--scheduler", help="Dask scheduler address tcp://HOST:PORT")
    ap.add_argument("--duration", type=float, default=None, help="simulated seconds per run")
    ap.add_argument("--safety", choices=SAFETY_CHOICES, default=None,
                    help="controller law: on (safe, the default law) or off (the paper's); "
                         "default: the scenario's")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--replay-run", type=int, default=None, metavar="I",
                    help="re-run run I of the campaign in --output")
    ap.add_argument("--ros", action="store_true", help="replay through the three nodes, recorded")
    return ap.parse_args(argv)


def _replay_main(args: argparse.Namespace) -> int:
    task = task_of(args.output)
    i = args.replay_run
    row, _ = replay_offline(task, i)
    cols = report.read_table(os.path.join(args.output, "results.parquet"))
    stored = {k: v[cols["run"].index(i)] for k, v in cols.items()}
    diffs = [k for k in row if not _same(row[k], stored.get(k))]
    print(f"replay of run {i}: {row['stop_reason']}, success {row['success']}, final position "
          f"error {row['final_position_error']:.3e} m; "
          + ("identical to the table row" if not diffs else f"DIFFERS in {diffs}"))
    if args.ros:
        res = replay_ros(task, i, os.path.join(args.output, f"replay-{i}"))
        print(f"ROS replay: {res['steps']} commands recorded in {res['bag']}; largest torque "
              f"difference to the offline replay {res['max_torque_difference']:.3e} Nm")
        if not res["max_torque_difference"] <= 1e-9:
            return 1
    return 0 if not diffs else 1


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return True
    return a == b


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``campaign``."""
    args = parse_args(argv)
    try:
        if args.replay_run is not None:
            return _replay_main(args)
        if not args.scenario or not args.dispersions:
            print("campaign: SCENARIO and --dispersions are required", file=sys.stderr)
            return 2
        res = run_campaign(args.scenario, args.dispersions, args.runs, args.seed, args.output,
                           args.workers, args.scheduler, args.duration,
                           figures=not args.no_figures, safety=args.safety)
    except SpacemanipError as exc:
        print(f"campaign: {exc}", file=sys.stderr)
        return 2
    n, k = len(res.columns["run"]), sum(res.columns["success"])
    print(f"campaign: {k}/{n} runs succeeded, {res.meta['wall_s']:.1f} s "
          f"({n / res.meta['wall_s']:.1f} runs/s, {res.meta['engine']}) -> {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
