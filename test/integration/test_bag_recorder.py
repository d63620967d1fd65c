"""
Recorder over real DDS: separate publisher and recorder processes, the bag read back three ways.

The publisher is a plain rclpy process (``support_bag_peers.publisher``): reliable publishers of
real contract types, it waits for a subscription on every topic, publishes N messages per
topic, waits until all are acknowledged, prints ``published N``.
"""

from __future__ import annotations

import os
import signal
import time
import warnings
from pathlib import Path

import pytest
import support_bags as sup
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from support_bag_peers import publisher
from support_nodes import PY, ROOT, Proc, log_dir, node
from support_paths import SUPPORT

from spacemanip_ros.bag.recover import is_finished, recover_bag
from spacemanip_ros.bag.source import bag_topics
from spacemanip_ros.nodes.frames import tf_message_type


def recorder(bag_dir: Path, domain_id: int, *extra: str) -> Proc:
    """Start the recorder and wait for its ready line."""
    proc = Proc([PY, "-m", "spacemanip_ros.bag.recorder", "--output", str(bag_dir), *extra],
                domain_id)
    proc.wait_line("recorder ready")
    return proc


# ------------------------------------------------------------------------------------ tests
@pytest.mark.dds
def test_sigint_bag_holds_exactly_what_was_published(tmp_path: Path, domain: int) -> None:
    n = 80
    bag_dir = tmp_path / "run1"
    rec = recorder(bag_dir, domain)  # default topics: the contract table and /clock
    pub = publisher(domain, n, list(sup.TEST_TOPICS))
    try:
        pub.wait_line(f"published {n}", timeout=40)
        assert pub.popen.wait(10) == 0
        assert rec.stop(signal.SIGINT) == 0
    finally:
        pub.kill()
        rec.kill()
    assert any(line.startswith(f"recorded {n * len(sup.TEST_TOPICS)} messages")
               for line in rec.output), rec.output
    rows = sup.three_routes(bag_dir)
    assert set(rows) == set(sup.TEST_TOPICS)
    for topic in sup.TEST_TOPICS:
        assert len(rows[topic]) == n, topic  # nothing dropped, nothing doubled
        assert [sup.index_of(topic, p) for _, p in rows[topic]] == list(range(n)), topic
        assert rows[topic][5][1] == sup.to_plain(sup.contract_message(topic, 5)), topic
    assert sup.anyreader_count(bag_dir) == n * len(sup.TEST_TOPICS)
    for info in bag_topics(bag_dir):
        assert info.type_description_hash.startswith("RIHS01_"), info.name
        assert [(p["reliability"], p["durability"]) for p in info.offered_qos_profiles] == [
            ("reliable", "volatile")], info.name


#: Topics and message count of the faulty-recorder tests.
FAULTY_TOPICS, FAULTY_N = ["/joint_states", "/ee/pose", "/controller/telemetry"], 20


def record_with_faulty_recorder(bag_dir: Path, domain_id: int, fault: list[str],
                                linger: bool) -> list[str]:
    """
    Record FAULTY_N messages per FAULTY_TOPICS with a recorder of ``test/support/faulty_nodes.py``.

    ``linger``: the publisher stays in the graph until the recording ends, and nothing may be
    lost; otherwise it ends by itself first, and each topic must hold its first messages in
    order, at least one: Fast DDS may discard a departed writer's samples that its reader has
    not taken yet (acknowledged or not; seen once in a series under three test workers: 2, 1
    and 1 of 20 kept), which no recorder can take back. Returns the recorder's output lines.
    """
    rec = Proc([PY, os.path.join(SUPPORT, "faulty_nodes.py"), *fault,
                "--output", str(bag_dir), "--topics", *FAULTY_TOPICS], domain_id)
    rec.wait_line("recorder ready")
    pub = publisher(domain_id, FAULTY_N, FAULTY_TOPICS, linger=linger)
    try:
        pub.wait_line(f"published {FAULTY_N}", timeout=40)
        assert linger or pub.popen.wait(20) == 0
        assert rec.stop(signal.SIGINT, timeout=40.0) == 0
    finally:
        pub.kill()
        rec.kill()
    rows = sup.three_routes(bag_dir)
    counts = {t: len(r) for t, r in rows.items()}
    if linger:  # nothing lost, whatever the QoS
        assert counts == dict.fromkeys(FAULTY_TOPICS, FAULTY_N)
        return rec.output
    assert set(counts) == set(FAULTY_TOPICS) and min(counts.values()) >= 1, counts
    for topic, items in rows.items():  # a prefix: nothing reordered, doubled or skipped
        assert [sup.index_of(topic, p) for _, p in items] == list(range(len(items))), topic
    if counts != dict.fromkeys(FAULTY_TOPICS, FAULTY_N):
        warnings.warn(f"the departed publisher's samples not taken before it left were "
                      f"discarded by DDS: recorded {counts} of {FAULTY_N} each", stacklevel=2)
    return rec.output


def offered_by_topic(bag_dir: Path) -> dict[str, list[tuple[str, str]]]:
    """Return each topic's recorded offered (reliability, durability) pairs."""
    return {info.name: [(p["reliability"], p["durability"]) for p in info.offered_qos_profiles]
            for info in bag_topics(bag_dir)}


@pytest.mark.dds
@pytest.mark.parametrize("lag, offered", [(0.5, [("reliable", "volatile")]), (1e9, [])],
                         ids=["graph_half_a_second_late", "graph_never_shows_them"])
def test_first_messages_wait_for_the_graph_to_show_their_publishers(
        tmp_path: Path, lag: float, offered: list, domain: int) -> None:
    # The recorder's graph hides every publisher until `lag` s after its first message
    # (faulty_nodes.py graph-lag). Within OFFER_WAIT the channels still get the offered QoS;
    # past it they are registered without, each named in a WARN line.
    output = record_with_faulty_recorder(tmp_path / "lag", domain, ["graph-lag", str(lag)],
                                         linger=True)
    assert offered_by_topic(tmp_path / "lag") == dict.fromkeys(FAULTY_TOPICS, offered), output
    warned = [line for line in output if "no publisher in the graph" in line]
    assert len(warned) == (0 if offered else len(FAULTY_TOPICS)), output
    assert all(line.startswith("[WARN]") for line in warned), warned


@pytest.mark.dds
def test_a_publisher_gone_before_its_first_message_is_taken_keeps_its_qos(
        tmp_path: Path, domain: int) -> None:
    # The recorder stalls after its first message until the publisher (done, acknowledged) has
    # left the graph (faulty_nodes.py behind-its-queue): the other topics' first messages are
    # taken with no publisher in the graph, and get the QoS seen with the first one.
    output = record_with_faulty_recorder(tmp_path / "behind", domain, ["behind-its-queue"],
                                         linger=False)
    assert offered_by_topic(tmp_path / "behind") == dict.fromkeys(
        FAULTY_TOPICS, [("reliable", "volatile")]), output
    assert not [line for line in output if "no publisher in the graph" in line], output


@pytest.mark.dds
def test_sigterm_and_topic_of_unknown_type(tmp_path: Path, domain: int) -> None:
    n = 40
    bag_dir = tmp_path / "run2"
    # /ee/goal is a contract topic (type known); /elsewhere/odom must be discovered.
    rec = recorder(bag_dir, domain, "--topics", "/ee/goal", "/elsewhere/odom")
    pub = publisher(domain, n, ["/ee/goal", "/elsewhere/odom=/base/odom"])
    try:
        pub.wait_line(f"published {n}", timeout=40)
        assert rec.stop(signal.SIGTERM) == 0
    finally:
        pub.kill()
        rec.kill()
    rows = sup.three_routes(bag_dir)
    assert sorted(rows) == ["/ee/goal", "/elsewhere/odom"]
    assert [sup.index_of("/ee/goal", p) for _, p in rows["/ee/goal"]] == list(range(n))
    assert [sup.index_of("/base/odom", p) for _, p in rows["/elsewhere/odom"]] == list(range(n))


@pytest.mark.dds
@pytest.mark.skipif(tf_message_type() is None, reason="tf2_msgs not importable: no /tf")
@pytest.mark.parametrize("extra", [(), ("--all",)], ids=["default_topics", "all_topics"])
def test_latched_topics_recorded_with_their_durability(tmp_path: Path, extra: tuple,
                                                       domain: int) -> None:
    # What RViz/Foxglove need on replay. The simulator publishes /tf_static and
    # robot_description once, at configure, before the recorder exists: only a transient-local
    # reader gets them. Read back with mcap + mcap_ros2 (not the package's reader).
    bag_dir = tmp_path / "latched"
    logs = log_dir("recorder_latched")
    sim = node("simulator", domain, logs, scenario="trapezoid")
    rec = None
    try:
        assert sim.wait_log("configured:", 120.0), sim.log()
        rec = Proc([PY, "-m", "spacemanip_ros.bag.recorder", "--output", str(bag_dir), *extra],
                   domain, str(Path(logs) / "recorder.log"))
        rec.wait_line("recorder ready")
        for topic in ("/tf_static", "/robot_description", "/tf"):
            assert rec.wait_log(f"{topic}: first message", 60.0), rec.log()
        assert rec.stop(signal.SIGINT) == 0, rec.log()
    finally:
        sim.stop()
        if rec is not None:
            rec.kill()
    with open(bag_dir / "latched_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        channels = {c.topic: c for c in reader.get_summary().channels.values()}
        decoded: dict[str, list] = {}
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/tf_static", "/robot_description", "/tf"]):
            decoded.setdefault(channel.topic, []).append(msg)
    urdf = (Path(ROOT) / "config" / "robots" / "paper_arm.urdf").read_text(encoding="utf-8")
    assert [m.data for m in decoded["/robot_description"]] == [urdf]
    assert len(decoded["/tf_static"]) == 1
    assert "ee_output" in {t.child_frame_id for t in decoded["/tf_static"][0].transforms}
    assert "base_link" in {t.child_frame_id for t in decoded["/tf"][0].transforms}
    with open(bag_dir / "metadata.yaml", encoding="utf-8") as f:
        meta = yaml.safe_load(f)["rosbag2_bagfile_information"]
    listed = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
              for t in meta["topics_with_message_count"]}
    for topic, durability in (("/tf_static", "transient_local"),
                              ("/robot_description", "transient_local"), ("/tf", "volatile")):
        offered = yaml.safe_load(channels[topic].metadata["offered_qos_profiles"])
        assert [(p["reliability"], p["durability"]) for p in offered] == [
            ("reliable", durability)], (topic, offered)
        assert listed[topic] == offered, topic  # metadata.yaml says the same


@pytest.mark.dds
def test_a_node_waiting_for_the_recorder_names_the_topics_it_lacks(domain: int) -> None:
    # The recorder records three topics; the simulator's other outputs are never subscribed,
    # so it waits (wait_for_recorder) and its log line must say for which topics.
    logs = log_dir("recorder_wait")
    rec = Proc([PY, "-m", "spacemanip_ros.bag.recorder", "--output",
                str(Path(logs) / "bag"), "--topics", "/joint_states", "/tf_static",
                "/robot_description"], domain)
    sim = None
    try:
        rec.wait_line("recorder ready")
        sim = node("simulator", domain, logs, scenario="trapezoid", wait_for_recorder="recorder")
        assert sim.wait_log("waiting for 'recorder' to subscribe to /diagnostics, /clock, "
                            "/base/odom, /robot/markers (wait_for_recorder)", 60.0), sim.log()
    finally:
        if sim is not None:
            sim.stop()
        rec.stop()


@pytest.mark.dds
def test_sigkill_then_recover_keeps_complete_chunks(tmp_path: Path, domain: int) -> None:
    n = 150
    topics = ["/joint_states", "/controller/telemetry"]
    bag_dir = tmp_path / "run3"
    rec = recorder(bag_dir, domain, "--topics", *topics, "--chunk-size", "2048",
                   "--flush-period", "0")
    pub = publisher(domain, n, topics)
    path = bag_dir / "run3_0.mcap"
    try:
        pub.wait_line(f"published {n}", timeout=40)
        # Wait until the recorder has written all it will write (chunk list stable for 0.5 s).
        last, stable_since, deadline = None, time.monotonic(), time.monotonic() + 15
        while time.monotonic() < deadline and time.monotonic() - stable_since < 0.5:
            now = sup.chunk_message_counts(path)
            if now != last:
                last, stable_since = now, time.monotonic()
            time.sleep(0.05)
        rec.popen.send_signal(signal.SIGKILL)
        assert rec.popen.wait(10) == -signal.SIGKILL
    finally:
        pub.kill()
        rec.kill()
    assert not is_finished(path) and not (bag_dir / "metadata.yaml").exists()
    chunks = sup.chunk_message_counts(path)
    on_disk = sum(c for _, c in chunks)
    per_chunk = max(c for _, c in chunks)
    # The open chunk (< 2 KiB of messages) died with the process; every finished one is there.
    assert 2 * n - per_chunk <= on_disk <= 2 * n, (on_disk, chunks)
    # Tear the last finished chunk too, as a torn write at the moment of the kill would.
    with open(path, "r+b") as f:
        f.truncate((chunks[-2][0] + chunks[-1][0]) // 2)
    survivors = on_disk - chunks[-1][1]
    report = recover_bag(bag_dir)
    assert report[0].messages == survivors
    rows = sup.three_routes(bag_dir)
    assert sum(len(v) for v in rows.values()) == survivors
    assert survivors >= 2 * n - 2 * per_chunk
    for topic, items in rows.items():  # survivors are the first messages of each topic
        assert [sup.index_of(topic, p) for _, p in items] == list(range(len(items))), topic
    assert sup.anyreader_count(bag_dir) == survivors
    print(f"SIGKILL: {2 * n} published, {on_disk} in finished chunks, {survivors} survive the "
          f"torn last chunk ({len(chunks)} chunks of <= {per_chunk} messages)")
