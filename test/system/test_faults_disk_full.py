"""
Disk full while recording: the writer, the recorder process and ``run_scenario``.

They run on a storage that runs out (a 150 KiB tmpfs when root, else a 150 KiB file-size limit,
RLIMIT_FSIZE).

What must hold: one ERROR naming the file and the bytes written; writing stops cleanly (no empty
``metadata.yaml.tmp``, no metadata.yaml claiming messages that are not on disk); a non-zero exit
of the recorder, of ``run_scenario`` and of the main job, saying the bag is incomplete; every
message of a finished chunk readable after ``bag_recover`` (run where there is space again).
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import resource
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import support_bags as SUP
import support_nodes as support
from support_bag_peers import publisher
from support_paths import ROOT

from spacemanip_ros.bag.qos import make_profile
from spacemanip_ros.bag.reader import read_bag
from spacemanip_ros.bag.recover import recover_bag
from spacemanip_ros.bag.topics import CONTRACT_TOPICS
from spacemanip_ros.bag.writer import BagWriteError, BagWriter
from spacemanip_ros.tools import main as main_job

LIMIT = 150 * 1024
ROOT_ONLY = pytest.mark.skipif(os.geteuid() != 0, reason="mounting a tmpfs needs root")




@contextlib.contextmanager
def small_disk(path: Path, size: int = LIMIT) -> Iterator[Path]:
    """Mount a tmpfs of ``size`` bytes on ``path`` (root), unmount it at the end."""
    path.mkdir(parents=True, exist_ok=True)
    subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)], check=True)
    try:
        yield path
    finally:
        subprocess.run(["umount", "-l", str(path)], check=False)


@contextlib.contextmanager
def file_size_limit(size: int = LIMIT) -> Iterator[None]:
    """Limit the size of files this process writes (Python ignores SIGXFSZ: writes get EFBIG)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (size, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))


def salvage(copy: Path) -> tuple[int, dict]:
    """Recover a copy of a damaged bag (where there is space), read it by three routes."""
    report = recover_bag(copy)
    return sum(r.messages for r in report), SUP.three_routes(copy)


def assert_prefixes(rows: dict) -> None:
    """Assert that what survives is the first messages of every topic, none twice."""
    for topic, items in rows.items():
        assert [SUP.index_of(topic, p) for _, p in items] == list(range(len(items))), topic


def fill(bag_dir: Path) -> tuple[object, BagWriteError, int]:
    """Write rounds of the test topics until the storage refuses; return (bag, error, tried)."""
    payloads = [(t, SUP.encode(t, SUP.contract_message(t, i)))
                for i in range(400) for t in SUP.TEST_TOPICS]  # ~4x the limit; built first
    bag = BagWriter(bag_dir, chunk_size=4096, compression="none")
    bag.open()
    for topic in SUP.TEST_TOPICS:
        bag.add_topic(topic, CONTRACT_TOPICS[topic], [make_profile()])
    for k, (topic, data) in enumerate(payloads):
        try:
            bag.write(topic, data, 1_700_000_000_000_000_000 + k * 1_000_000)
        except BagWriteError as err:
            return bag, err, k
    raise AssertionError("the storage never filled up")


@pytest.mark.parametrize("storage", ["rlimit", pytest.param("tmpfs", marks=ROOT_ONLY)])
def test_writer_stops_cleanly_when_storage_is_full(tmp_path: Path, storage: str) -> None:
    bag_dir = tmp_path / "disk" / "run"
    with contextlib.ExitStack() as stack:
        stack.enter_context(small_disk(tmp_path / "disk") if storage == "tmpfs"
                            else file_size_limit())
        bag, err, tried = fill(bag_dir)
        path = bag_dir / "run_0.mcap"
        assert err.errno in (errno.ENOSPC, errno.EFBIG)
        assert err.path == str(path) and str(path) in str(err)
        assert err.bytes_written == path.stat().st_size <= LIMIT + 4096  # tmpfs: whole pages
        assert f"after {err.bytes_written} bytes" in str(err)
        with pytest.raises(BagWriteError) as again:  # stays stopped, same error
            bag.write("/clock", b"\0\1\0\0", 1)
        assert again.value is err
        bag.close()  # does not raise, writes nothing more
        bag.close()
        assert sorted(p.name for p in bag_dir.iterdir()) == ["run_0.mcap"]  # no metadata(.tmp)
        chunks = SUP.chunk_message_counts(path)
        shutil.copytree(bag_dir, tmp_path / "copy")
    in_chunks = sum(c for _, c in chunks)
    assert tried - 2 * max(c for _, c in chunks) <= in_chunks <= tried
    kept, rows = salvage(tmp_path / "copy")
    assert kept == in_chunks == sum(len(v) for v in rows.values()) > 0
    assert_prefixes(rows)
    print(f"disk full ({storage}): {tried} messages written before the error at "
          f"{err.bytes_written} bytes; {kept} salvaged from finished chunks")


# ------------------------------------------------------------------------------- processes
def limited_recorder(bag_dir: Path, domain_id: int, storage: str, *extra: str) -> support.Proc:
    """Start the recorder process, with RLIMIT_FSIZE set inside it for ``rlimit``."""
    code = ("import resource, sys; "
            + (f"resource.setrlimit(resource.RLIMIT_FSIZE, ({LIMIT}, resource.RLIM_INFINITY)); "
               if storage == "rlimit" else "")
            + "from spacemanip_ros.bag.recorder import main; sys.exit(main(sys.argv[1:]))")
    proc = support.Proc([support.PY, "-c", code, "--output", str(bag_dir), *extra], domain_id)
    proc.wait_line("recorder ready")
    return proc


@pytest.mark.dds
@pytest.mark.parametrize("storage", ["rlimit", pytest.param("tmpfs", marks=ROOT_ONLY)])
def test_recorder_disk_full_one_error_nonzero_exit(tmp_path: Path, storage: str,
                                                   domain: int) -> None:
    bag_dir = tmp_path / "disk" / "run"
    topics = ["/joint_states", "/controller/telemetry"]
    with contextlib.ExitStack() as stack:
        if storage == "tmpfs":
            stack.enter_context(small_disk(tmp_path / "disk"))
        rec = limited_recorder(bag_dir, domain, storage, "--topics", *topics,
                               "--compression", "none", "--chunk-size", "8192")
        pub = publisher(domain, 2000, topics, period=0.0005)
        try:
            rc = rec.popen.wait(120)  # it stops by itself when the storage is full
        finally:
            pub.kill()
            rec.kill()
        out = "\n".join(rec.output)
        assert rc == 1, out
        errors = [ln for ln in rec.output if "ERROR" in ln]
        path = bag_dir / "run_0.mcap"
        assert len(errors) == 1, out
        size = path.stat().st_size
        assert str(path) in errors[0] and f"after {size} bytes" in errors[0], errors
        assert "INCOMPLETE" in out
        assert sorted(p.name for p in bag_dir.iterdir()) == ["run_0.mcap"]
        chunks = SUP.chunk_message_counts(path)
        shutil.copytree(bag_dir, tmp_path / "copy")
    kept, rows = salvage(tmp_path / "copy")
    assert kept == sum(c for _, c in chunks) == sum(len(v) for v in rows.values()) > 0
    assert_prefixes(rows)
    print(f"recorder, disk full ({storage}): ERROR line: {errors[0].split(']: ')[-1]}; "
          f"{kept} messages salvaged")


@pytest.mark.dds
@pytest.mark.slow
@ROOT_ONLY
def test_run_scenario_and_main_fail_on_lost_recording(tmp_path: Path, domain: int) -> None:
    out = tmp_path / "run"
    env = support.dds_env(domain)
    with small_disk(out / "bag"):
        proc = subprocess.run([sys.executable, "-m", "spacemanip_ros.tools.run_scenario",
                               "trapezoid", "--output", str(out), "--duration", "4"],
                              cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 1, proc.stdout + proc.stderr
        assert re.search(r"recorder exited with 1: the bag \S+ is INCOMPLETE", proc.stderr)
        log = (out / "recorder.log").read_text()
        errors = [ln for ln in log.splitlines() if "ERROR" in ln]
        assert len(errors) == 1 and str(out / "bag" / "bag_0.mcap") in errors[0], log
        assert "bytes" in errors[0]
        shutil.copytree(out / "bag", tmp_path / "copy")
        chunks = SUP.chunk_message_counts(out / "bag" / "bag_0.mcap")
    kept = sum(r.messages for r in recover_bag(tmp_path / "copy"))
    data = read_bag(tmp_path / "copy", keep_messages=False)
    assert kept == sum(c for _, c in chunks) == sum(len(t) for t in data.values()) > 0
    assert len(data["/joint_states"]) > 0
    print(f"run_scenario on a 150 KiB disk: exit {proc.returncode}; {kept} messages salvaged")


def test_main_job_fails_when_a_recording_is_lost(monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture,
                                                 tmp_path: Path) -> None:
    def lost(argv: list[str]) -> str:
        raise RuntimeError("recorder exited with 1: the bag x/bag is INCOMPLETE")

    monkeypatch.setattr(main_job.launcher, "run", lost)
    assert main_job.main(["--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "trapezoid: recorder exited with 1: the bag x/bag is INCOMPLETE" in err
