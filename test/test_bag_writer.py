"""
Bag writer, reader and recovery without DDS, read back by three independent routes.

This module also holds the helpers the DDS bag tests share (message factory, the three readers,
the plain-value conversion): test_bag_recorder.py and test_bag_replay.py import it by module
name (``import test_bag_writer``; conftest.py puts test/ on ``sys.path``).
"""

from __future__ import annotations

import dataclasses
import io
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Transform, Twist
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer
from nav_msgs.msg import Odometry
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from spacemanip_ros.bag.errors import BagError
from spacemanip_ros.bag.layout import mcap_files
from spacemanip_ros.bag.msgdef import message_definition, type_hash
from spacemanip_ros.bag.qos import make_profile, profiles_from_yaml
from spacemanip_ros.bag.reader import read_bag
from spacemanip_ros.bag.recover import is_finished, recover_bag
from spacemanip_ros.bag.topics import CONTRACT_TOPICS
from spacemanip_ros.bag.writer import BagWriter
from spacemanip_ros.core.errors import SpacemanipError

#: Contract topics the bag tests publish, with one message builder each.
TEST_TOPICS = ("/joint_states", "/base/odom", "/clock", "/ee/reference", "/ee/pose",
               "/controller/telemetry", "/effort_controller/commands")
JOINTS = [f"joint_{k}" for k in range(1, 8)]
TELEMETRY_LABELS = ["manipulability", "damping", "psi", "lyapunov"]


def contract_message(topic: str, i: int) -> Any:
    """Build message ``i`` of a contract topic as an rclpy object; every value depends on i."""
    stamp = Time(sec=1000 + i // 100, nanosec=(i % 100) * 10_000_000)
    x = float(i)
    if topic == "/joint_states":
        m = JointState(name=JOINTS, position=[x + k / 10 for k in range(7)],
                       velocity=[-x] * 7, effort=[x * 0.5] * 7)
    elif topic == "/base/odom":
        m = Odometry(child_frame_id="base_link")
        m.header.frame_id = "world"
        m.pose.pose.position.x, m.pose.pose.position.y = x, -x
        m.pose.pose.orientation.w = 1.0
        m.twist.twist.linear.z, m.twist.twist.angular.x = 0.01 * x, 0.02 * x
    elif topic == "/clock":
        return Clock(clock=stamp)
    elif topic == "/ee/reference":
        m = MultiDOFJointTrajectory(joint_names=["ee_output"])
        t = Transform()
        t.translation.x, t.rotation.w = x, 1.0
        v, a = Twist(), Twist()
        v.linear.y, a.angular.z = 2 * x, 3 * x
        m.points = [MultiDOFJointTrajectoryPoint(transforms=[t], velocities=[v],
                                                 accelerations=[a])]
    elif topic in ("/ee/pose", "/ee/desired_pose", "/ee/goal"):
        m = PoseStamped()
        m.header.frame_id = "world"
        m.pose.position.z, m.pose.orientation.w = x, 1.0
    elif topic == "/controller/telemetry":
        m = Float64MultiArray(data=[x, x + 1, x + 2, x + 3])
        m.layout.dim = [MultiArrayDimension(label=s, size=1, stride=1)
                        for s in TELEMETRY_LABELS]
        return m
    elif topic == "/effort_controller/commands":
        return Float64MultiArray(data=[x * k for k in range(7)])
    else:
        raise KeyError(topic)
    m.header.stamp = stamp
    return m


def index_of(topic: str, plain: dict) -> int:
    """Recover ``i`` from a decoded message built by :func:`contract_message` (plain form)."""
    if topic == "/clock":
        c = plain["clock"]
        return (c["sec"] - 1000) * 100 + c["nanosec"] // 10_000_000
    s = plain["header"]["stamp"] if "header" in plain else None
    if s is None:
        return int(round(plain["data"][1] if topic.endswith("commands") else plain["data"][0]))
    return (s["sec"] - 1000) * 100 + s["nanosec"] // 10_000_000


def to_plain(obj: Any) -> Any:
    """Convert an rclpy, rosbags or mcap_ros2 message to nested dicts/lists of Python values."""
    if hasattr(obj, "get_fields_and_field_types"):
        return {k: to_plain(getattr(obj, k)) for k in obj.get_fields_and_field_types()}
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if f.name != "__msgtype__"}
    if hasattr(obj, "__slots__") and not isinstance(obj, (str, bytes)):
        return {k: to_plain(getattr(obj, k)) for k in obj.__slots__}
    if isinstance(obj, (bytes, bytearray)):
        return list(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, str):
        return obj
    if hasattr(obj, "__iter__"):
        return [to_plain(v) for v in obj]
    return obj


def read_rosbags(bag_dir: Path) -> list[tuple[str, int, dict]]:
    """Route 1: rosbags' rosbag2 Reader; types registered from the bag's own definitions."""
    store = get_typestore(Stores.EMPTY)
    out = []
    with Reader(bag_dir) as reader:
        for conn in reader.connections:
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
        for conn, t, raw in reader.messages():
            out.append((conn.topic, t, to_plain(store.deserialize_cdr(raw, conn.msgtype))))
    return out


def read_mcap(bag_dir: Path) -> list[tuple[str, int, dict]]:
    """Route 2: the mcap package with mcap_ros2's decoder (dynamic, from the schemas)."""
    out = []
    for path in mcap_files(bag_dir):  # split order (run_10 after run_9)
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=True):
                out.append((channel.topic, message.log_time, to_plain(decoded)))
    return out


def read_rclpy(bag_dir: Path) -> list[tuple[str, int, dict]]:
    """Route 3: this package's reader (rclpy deserialize_message)."""
    out = []
    for topic, data in read_bag(bag_dir).items():
        out += [(topic, int(t), to_plain(m)) for t, m in zip(data.t, data.messages, strict=True)]
    return out


def by_topic(rows: list[tuple[str, int, dict]]) -> dict[str, list[tuple[int, dict]]]:
    """Group rows per topic, keeping each topic's order (ties across topics are unordered)."""
    out: dict[str, list[tuple[int, dict]]] = {}
    for topic, t, plain in rows:
        out.setdefault(topic, []).append((t, plain))
    return out


def three_routes(bag_dir: Path) -> dict[str, list[tuple[int, dict]]]:
    """Read a bag by the three routes, assert they agree, return the rows per topic."""
    a, b, c = (by_topic(f(bag_dir)) for f in (read_rosbags, read_mcap, read_rclpy))
    assert set(a) == set(b) == set(c)
    for topic in a:
        assert len(a[topic]) == len(b[topic]) == len(c[topic]), topic
        assert a[topic] == b[topic] == c[topic], topic
    return a


def anyreader_count(bag_dir: Path) -> int:
    """Rosbags AnyReader (checks the type hashes in metadata.yaml against the definitions)."""
    with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        return sum(1 for conn, _, raw in reader.messages()
                   if reader.deserialize(raw, conn.msgtype) is not None)


class _CdrEncoder:
    """
    Encode messages of one type with mcap_ros2's exact-length CDR encoder (as on the wire).

    It goes through mcap_ros2's public API: one in-memory MCAP per type, whose definition is
    parsed once; with ``chunk_size=0`` every message is flushed in a chunk of its own, read back
    as the record's bytes.
    """

    def __init__(self, type_name: str) -> None:
        self._buf = io.BytesIO()
        self._writer = Ros2Writer(self._buf, chunk_size=0, compression=CompressionType.NONE)
        self._schema = self._writer.register_msgdef(type_name, message_definition(type_name))

    def __call__(self, topic: str, plain: dict) -> bytes:
        start = self._buf.tell()
        self._writer.write_message(topic, self._schema, plain, log_time=0)
        self._buf.seek(start)
        written = io.BytesIO(self._buf.read())  # this message's chunk; the stream is at its end
        records = StreamReader(written, skip_magic=True).records
        return next(r.data for r in records if isinstance(r, Message))


_ENCODERS: dict[str, _CdrEncoder] = {}


def encode(topic: str, msg: Any) -> bytes:
    """CDR-encode an rclpy message of a contract topic (see :class:`_CdrEncoder`)."""
    type_name = CONTRACT_TOPICS[topic]
    if type_name not in _ENCODERS:
        _ENCODERS[type_name] = _CdrEncoder(type_name)
    return _ENCODERS[type_name](topic, to_plain(msg))


def write_offline_bag(bag_dir: Path, n: int, chunk_size: int = 4096,
                      close: bool = True, **options: Any) -> BagWriter:
    """Write n messages per test topic, 10 ms apart per round, through BagWriter(**options)."""
    bag = BagWriter(bag_dir, chunk_size=chunk_size, **options)
    bag.open()
    for topic in TEST_TOPICS:
        bag.add_topic(topic, CONTRACT_TOPICS[topic], [make_profile()])
    t0 = 1_700_000_000_000_000_000
    for i in range(n):
        for k, topic in enumerate(TEST_TOPICS):
            bag.write(topic, encode(topic, contract_message(topic, i)), t0 + i * 10_000_000 + k)
    if close:
        bag.close()
    return bag


def chunk_message_counts(path: Path) -> list[tuple[int, int]]:
    """(end offset, messages) of every complete chunk of a (possibly truncated) MCAP file."""
    out = []
    with open(path, "rb") as f:
        stream = StreamReader(f, emit_chunks=True)
        try:
            for record in stream.records:
                if isinstance(record, Chunk):
                    n = sum(1 for r in breakup_chunk(record) if type(r).__name__ == "Message")
                    out.append((f.tell(), n))
        except Exception:  # the truncation point
            pass
    return out


# ------------------------------------------------------------------------------------ tests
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
