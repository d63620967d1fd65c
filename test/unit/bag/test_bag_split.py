"""
Split bags (rosbag2 ``--max-bag-size`` / ``--max-bag-duration``).

File layout, metadata.yaml of a split bag, no message lost or duplicated at a split, readers
(rosbags too), recovery of a split bag whose last file was cut.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import support_bags as SUP
import yaml
from mcap.reader import make_reader

from spacemanip_ros.bag.errors import BagError
from spacemanip_ros.bag.recover import is_finished, recover_bag
from spacemanip_ros.bag.source import iter_raw
from spacemanip_ros.bag.writer import BagWriter


def write_bag(bag_dir: Path, n: int, close: bool = True, **options: Any) -> BagWriter:
    """N rounds of every test topic, 10 ms apart, in 2 kB chunks, split by ``options``."""
    return SUP.write_offline_bag(bag_dir, n, chunk_size=2048, close=close, **options)


def file_stats(path: Path) -> tuple[int, int, int, list[str]]:
    """(messages, first log time, last log time, channel topics) from a file's own summary."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    s = summary.statistics
    return (s.message_count, s.message_start_time, s.message_end_time,
            sorted(c.topic for c in summary.channels.values()))


#: Rounds per test bag: its 560 messages give 3 files at max_bag_size=30000 and at
#: max_bag_duration=0.3 (the synthetic bytes and stamps make the counts deterministic).
N = 80
SIZE = 30000


@pytest.mark.parametrize("options", [
    pytest.param({"max_bag_size": SIZE}, id="size"),
    pytest.param({"max_bag_duration": 0.3}, id="duration", marks=pytest.mark.slow)])
def test_split_bag_layout_metadata_and_no_loss_at_splits(tmp_path: Path, options: dict) -> None:
    """
    A split bag: its files and metadata as rosbag2 lays them out, no message lost at a split.

    Split by duration is ``slow`` (about 1 s; its bound on each file's span runs in the full
    suite only); the quick check keeps the split by size (the same layout, metadata and no-loss
    checks).
    """
    bag_dir = tmp_path / "run"
    bag = write_bag(bag_dir, N, **options)
    names = sorted(p.name for p in bag_dir.glob("*.mcap"))
    assert len(names) >= 3, names
    assert names == sorted(f"run_{k}.mcap" for k in range(len(names)))
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [f"run_{k}.mcap" for k in range(len(names))]
    total = N * len(SUP.TEST_TOPICS)
    assert meta["message_count"] == total == bag.message_count
    assert sum(f["message_count"] for f in meta["files"]) == total
    starts = []
    for entry in meta["files"]:  # per-file figures equal each file's own statistics
        count, first, last, topics = file_stats(bag_dir / entry["path"])
        assert is_finished(bag_dir / entry["path"])
        assert entry["message_count"] == count > 0
        assert entry["starting_time"]["nanoseconds_since_epoch"] == first
        assert entry["duration"]["nanoseconds"] == last - first
        assert topics == sorted(SUP.TEST_TOPICS)  # every topic registered again in each file
        starts.append((first, last))
        if "max_bag_duration" in options:
            assert last - first <= options["max_bag_duration"] * 1e9
    # files follow each other
    assert all(a[1] < b[0] for a, b in zip(starts, starts[1:], strict=False))
    assert meta["starting_time"]["nanoseconds_since_epoch"] == starts[0][0]
    assert meta["duration"]["nanoseconds"] == starts[-1][1] - starts[0][0]
    # No message lost or duplicated at a split: each topic holds 0..N-1 exactly once, in order,
    # read by rosbags (the independent reader), mcap + mcap_ros2 and this package's reader.
    rows = SUP.three_routes(bag_dir)
    for topic in SUP.TEST_TOPICS:
        assert [SUP.index_of(topic, p) for _, p in rows[topic]] == list(range(N)), topic
    assert SUP.anyreader_count(bag_dir) == total
    times = [m.log_time for m in iter_raw(bag_dir)]
    assert times == sorted(times) and len(times) == total


def test_split_bag_reads_like_the_unsplit_one(tmp_path: Path) -> None:
    write_bag(tmp_path / "whole", 60)
    write_bag(tmp_path / "parts", 60, max_bag_duration=0.1)
    assert len(list((tmp_path / "parts").glob("*.mcap"))) >= 4

    def rows(name: str) -> list[tuple]:
        return [(m.topic, m.log_time, m.data) for m in iter_raw(tmp_path / name)]

    assert rows("parts") == rows("whole")


def test_recover_split_bag_with_cut_last_file(tmp_path: Path) -> None:
    bag_dir = tmp_path / "cut"
    bag = write_bag(bag_dir, N, close=False, max_bag_size=SIZE)  # as after SIGKILL
    files = sorted(bag_dir.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    last = files[-1]
    assert len(files) >= 3 and not is_finished(last)
    done = sum(file_stats(p)[0] for p in files[:-1])
    survivors = done + sum(c for _, c in SUP.chunk_message_counts(last))
    report = recover_bag(bag_dir)
    assert [r.was_finished for r in report] == [True] * (len(files) - 1) + [False]
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [p.name for p in files]
    assert meta["message_count"] == survivors
    rows = SUP.three_routes(bag_dir)
    assert sum(len(v) for v in rows.values()) == survivors
    for topic, items in rows.items():  # what survives is a prefix of each topic, no duplicate
        assert [SUP.index_of(topic, p) for _, p in items] == list(range(len(items))), topic
    assert survivors >= bag.message_count - 2 * max(c for _, c in SUP.chunk_message_counts(
        files[0]))


def test_bad_split_option_names_field(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="max_bag_duration"):
        BagWriter(tmp_path / "bad", max_bag_duration=-1.0)
