"""Bag writer, reader and recovery without DDS, read back by three independent routes."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from support_bags import (
    JOINTS,
    TELEMETRY_LABELS,
    TEST_TOPICS,
    anyreader_count,
    chunk_message_counts,
    contract_message,
    encode,
    index_of,
    three_routes,
    to_plain,
    write_offline_bag,
)

from spacemanip_ros.bag.errors import BagError
from spacemanip_ros.bag.msgdef import message_definition, type_hash
from spacemanip_ros.bag.qos import profiles_from_yaml
from spacemanip_ros.bag.reader import read_bag
from spacemanip_ros.bag.recover import is_finished, recover_bag
from spacemanip_ros.bag.topics import CONTRACT_TOPICS
from spacemanip_ros.bag.writer import BagWriter
from spacemanip_ros.core.errors import SpacemanipError

N = 60


@pytest.fixture
def offline_bag(tmp_path: Path) -> Path:
    bag_dir = tmp_path / "run1"
    write_offline_bag(bag_dir, N)
    return bag_dir


def test_layout_and_metadata(offline_bag: Path) -> None:
    assert sorted(p.name for p in offline_bag.iterdir()) == ["metadata.yaml", "run1_0.mcap"]
    info = yaml.safe_load((offline_bag / "metadata.yaml").read_text())
    meta = info["rosbag2_bagfile_information"]
    for key in ("version", "storage_identifier", "duration", "starting_time", "message_count",
                "topics_with_message_count", "compression_format", "compression_mode",
                "relative_file_paths", "files", "custom_data", "ros_distro"):
        assert key in meta, key
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == N * len(TEST_TOPICS)
    assert meta["relative_file_paths"] == ["run1_0.mcap"]
    assert meta["duration"]["nanoseconds"] == (N - 1) * 10_000_000 + len(TEST_TOPICS) - 1
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(topics) == set(TEST_TOPICS)
    with open(offline_bag / "run1_0.mcap", "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
    assert header.profile == "ros2"
    assert summary.statistics.chunk_count > 1  # chunked
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert len(records) == 2  # at open and at close
    closing = yaml.safe_load(records[-1].metadata["serialized_metadata"])
    assert closing["message_count"] == N * len(TEST_TOPICS) and closing["version"] == 9
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        entry = topics[channel.topic]
        assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
        assert schema.name == entry["topic_metadata"]["type"]
        assert schema.data.decode() == message_definition(schema.name)
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert channel.metadata["topic_type_hash"] == type_hash(schema.name)
        assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        assert not channel.metadata["offered_qos_profiles"].endswith("\n")
        # Same QoS list in the channel and in metadata.yaml (readers match on it).
        assert (profiles_from_yaml(channel.metadata["offered_qos_profiles"])
                == entry["topic_metadata"]["offered_qos_profiles"])
        assert entry["message_count"] == summary.statistics.channel_message_counts[channel.id]


def test_definition_text_follows_rosbag2() -> None:
    text = message_definition("geometry_msgs/msg/PoseStamped")
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert headers == ["MSG: geometry_msgs/Pose", "MSG: geometry_msgs/Point",
                       "MSG: geometry_msgs/Quaternion", "MSG: std_msgs/Header",
                       "MSG: builtin_interfaces/Time"]
    assert "\n\n" + "=" * 80 + "\nMSG: geometry_msgs/Pose\n" in text


def test_definition_found_beside_a_package_on_the_python_path_only(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The layout of scripts/build_interfaces.sh's tf2_msgs (on PYTHONPATH, not on
    # AMENT_PREFIX_PATH): without the lookup beside the module, /tf got an empty schema.
    site = tmp_path / "lib" / "python3.11" / "site-packages"
    (site / "spacemanip_probe_msgs").mkdir(parents=True)
    (site / "spacemanip_probe_msgs" / "__init__.py").write_text("", encoding="utf-8")
    msg_dir = tmp_path / "share" / "spacemanip_probe_msgs" / "msg"
    msg_dir.mkdir(parents=True)
    (msg_dir / "Frames.msg").write_text("geometry_msgs/TransformStamped[] transforms\n",
                                        encoding="utf-8")
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    text = message_definition("spacemanip_probe_msgs/msg/Frames")
    assert text.startswith("geometry_msgs/TransformStamped[] transforms\n")
    assert "MSG: geometry_msgs/TransformStamped\n" in text


def test_three_readers_agree_with_what_was_written(offline_bag: Path) -> None:
    rows = three_routes(offline_bag)
    assert anyreader_count(offline_bag) == N * len(TEST_TOPICS)  # RIHS01 hashes check out
    for topic in TEST_TOPICS:
        assert len(rows[topic]) == N, topic
        assert [index_of(topic, plain) for _, plain in rows[topic]] == list(range(N)), topic
        assert rows[topic][7][1] == to_plain(contract_message(topic, 7)), topic


def test_reader_arrays(offline_bag: Path) -> None:
    data = read_bag(offline_bag)
    js = data["/joint_states"]
    assert js["position"].shape == (N, 7) and js.names == JOINTS
    np.testing.assert_allclose(js["position"][:, 0], np.arange(N))
    np.testing.assert_allclose(np.diff(js.t), 10_000_000)
    np.testing.assert_allclose(js.stamp, 1000 + np.arange(N) * 0.01)
    odom = data["/base/odom"]
    np.testing.assert_allclose(odom["position"][:, 1], -np.arange(N))
    np.testing.assert_allclose(odom["angular"][:, 0], 0.02 * np.arange(N))
    assert odom["orientation"].shape == (N, 4)
    tel = data["/controller/telemetry"]
    assert tel.labels == TELEMETRY_LABELS
    np.testing.assert_allclose(tel.column("psi"), np.arange(N) + 2)
    ref = data["/ee/reference"]
    np.testing.assert_allclose(ref["linear"][:, 1], 2 * np.arange(N))
    np.testing.assert_allclose(ref["angular_acceleration"][:, 2], 3 * np.arange(N))
    np.testing.assert_allclose(data["/clock"]["clock"], js.stamp)
    with pytest.raises(BagError, match="/ee/pose.*field effort"):
        data["/ee/pose"]["effort"]


def test_with_block_finishes_on_error(tmp_path: Path) -> None:
    bag_dir = tmp_path / "crashy"
    with pytest.raises(RuntimeError), BagWriter(bag_dir) as bag:
        bag.add_topic("/ee/pose", CONTRACT_TOPICS["/ee/pose"])
        bag.write("/ee/pose", encode("/ee/pose", contract_message("/ee/pose", 0)), 5)
        raise RuntimeError("boom")
    assert is_finished(bag_dir / "crashy_0.mcap")
    assert len(read_bag(bag_dir)["/ee/pose"]) == 1


@pytest.mark.parametrize("call, match", [
    (lambda b: b.write("/nope", b"\0\1\0\0", 1), "topic /nope: not registered"),
    (lambda b: b.write("/ee/pose", b"\0\1\0\0", 1.5), "field log_time"),
    (lambda b: b.write("/ee/pose", b"\0\1\0\0", -1), "field log_time"),
    (lambda b: b.add_topic("/ee/pose", "std_msgs/msg/Float64MultiArray"), "registered as"),
])
def test_bad_input_names_file_and_topic(tmp_path: Path, call: Any, match: str) -> None:
    with BagWriter(tmp_path / "bad") as bag:
        bag.add_topic("/ee/pose", CONTRACT_TOPICS["/ee/pose"])
        with pytest.raises(SpacemanipError, match=match) as err:
            call(bag)
        assert "bad_0.mcap" in str(err.value) and isinstance(err.value, ValueError)


def test_existing_file_and_unfinished_bag_are_errors(tmp_path: Path) -> None:
    write_offline_bag(tmp_path / "twice", 2)
    with pytest.raises(BagError, match="file exists"):
        BagWriter(tmp_path / "twice").open()
    write_offline_bag(tmp_path / "open", 30, close=False)
    with pytest.raises(BagError, match="bag_recover"):
        read_bag(tmp_path / "open")


def test_recover_keeps_every_complete_chunk(tmp_path: Path) -> None:
    bag_dir = tmp_path / "cut"
    bag = write_offline_bag(bag_dir, N, chunk_size=2048, close=False)  # as after SIGKILL
    path = bag.mcap_path
    chunks = chunk_message_counts(path)
    assert len(chunks) >= 4
    # Tear the file in the middle of its last complete chunk, as a torn write would.
    cut = (chunks[-2][0] + chunks[-1][0]) // 2
    with open(path, "r+b") as f:
        f.truncate(cut)
    survivors = sum(n for _, n in chunks[:-1])
    assert survivors >= N * len(TEST_TOPICS) - 2 * max(n for _, n in chunks) - 7
    assert not is_finished(path) and not (bag_dir / "metadata.yaml").exists()
    report = recover_bag(bag_dir)
    assert report[0].messages == survivors and not report[0].was_finished
    assert (bag_dir / "cut_0.mcap.truncated").stat().st_size == cut
    rows = three_routes(bag_dir)
    assert sum(len(v) for v in rows.values()) == survivors
    for topic, items in rows.items():  # what survives is a prefix of each topic
        assert [index_of(topic, p) for _, p in items] == list(range(len(items))), topic
    assert anyreader_count(bag_dir) == survivors
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["message_count"] == survivors
    shutil.copy(bag_dir / "cut_0.mcap", tmp_path / "copy.mcap")
    assert recover_bag(bag_dir)[0].was_finished  # idempotent on a finished file
