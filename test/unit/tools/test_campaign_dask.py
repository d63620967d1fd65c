"""Campaigns on Dask distributed (localhost only).

The table is the same as a local campaign's, and a killed worker loses nothing.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys

import pytest
from support_campaigns import SHORT, tables_equal
from support_paths import ROOT

from spacemanip_ros.tools import campaign

distributed = pytest.importorskip("distributed")


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_local_cluster_gives_the_local_table():
    """Tasks and results go over TCP through a Dask scheduler to two workers.

    The workers run in this process (no spawn re-importing the package and numba's kernels per
    worker); workers in processes of their own: test_a_worker_killed_mid_campaign_loses_no_result.
    """
    kw = {"runs": 4, "seed": 5, "duration": SHORT, "chunk_size": 1, "figures": False}
    local = campaign.run_campaign("trapezoid", "sensors_actuators", workers=1, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        dask = campaign.run_campaign("trapezoid", "sensors_actuators", scheduler=cluster, **kw)
    assert dask.meta["engine"].startswith("dask (tcp://127.0.0.1:")
    assert tables_equal(local.rows, dask.rows)


@pytest.mark.slow
def test_a_worker_killed_mid_campaign_loses_no_result():
    runs = 12
    kw = {"runs": runs, "seed": 9, "duration": 1.0, "chunk_size": 1, "figures": False}
    reference = campaign.run_campaign("trapezoid", "table3_masses", workers=1, **kw)
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    py = [sys.executable, "-m"]
    procs = [subprocess.Popen([*py, "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                               "--port", str(port), "--no-dashboard"], env=_env(),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        client = distributed.Client(address, timeout=60)
        for _ in range(2):
            procs.append(subprocess.Popen(
                [*py, "distributed.cli.dask_worker", address, "--nthreads", "1", "--no-nanny",
                 "--host", "127.0.0.1", "--no-dashboard"], env=_env(),
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        client.wait_for_workers(2, timeout=120)
        victim = procs[1]
        victim_address = next(addr for addr, pid in client.run(os.getpid).items()
                              if pid == victim.pid)
        killed_at, lost = [], []

        def progress(done: int, total: int) -> None:
            if not killed_at and done >= 2:
                lost.extend(client.processing([victim_address])[victim_address])
                victim.send_signal(signal.SIGKILL)
                killed_at.append(done)

        # The address, as --scheduler gives it: the campaign connects its own client.
        result = campaign.run_campaign("trapezoid", "table3_masses", scheduler=address,
                                       progress=progress, **kw)
        client.close()
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    assert killed_at and killed_at[0] < runs, "the worker was not killed mid-campaign"
    assert lost, "the killed worker held no task"
    assert victim.returncode == -signal.SIGKILL
    runs_seen = [r["run"] for r in result.rows]
    assert runs_seen == list(range(runs))  # N rows, no duplicates
    assert tables_equal(result.rows, reference.rows)
