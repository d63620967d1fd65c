"""
Bag-test helpers without DDS: the contract messages, their CDR encoding, three readers.

A support module, not a test module: ``test_bag_writer.py``, the DDS bag tests and the fault
tests import it by module name (``import support_bags as sup``; conftest.py puts test/ on
``sys.path``). :func:`contract_message` builds message ``i`` of a contract topic, every value
depending on ``i`` (:func:`index_of` recovers it); :func:`three_routes` reads a bag by three
independent routes (rosbags, mcap + mcap_ros2, this package's reader) and asserts they agree.
"""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path
from typing import Any

import numpy as np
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

from spacemanip_ros.bag.layout import mcap_files
from spacemanip_ros.bag.msgdef import message_definition
from spacemanip_ros.bag.qos import make_profile
from spacemanip_ros.bag.reader import read_bag
from spacemanip_ros.bag.topics import CONTRACT_TOPICS
from spacemanip_ros.bag.writer import BagWriter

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


# ---- a bag to replay (the replay test and benchmarks/bench_replay.py) ----

T0 = 1_700_000_000_000_000_000
JS_PERIOD = 40_000_000   # ns between /joint_states messages in the bag
N_JS, N_POSE = 30, 15    # /ee/pose every 80 ms


def make_bag(bag_dir: Path) -> list[tuple[str, int, bytes]]:
    """Write the bag to replay; return its (topic, log_time, payload) in log-time order."""
    rows = []
    with BagWriter(bag_dir, chunk_size=4096) as bag:
        for topic in ("/joint_states", "/ee/pose"):
            bag.add_topic(topic, CONTRACT_TOPICS[topic], [make_profile()])
        for i in range(N_JS):
            items = [("/joint_states", i, T0 + i * JS_PERIOD)]
            if i % 2 == 0:
                items.append(("/ee/pose", i // 2, T0 + i * JS_PERIOD + 1_000_000))
            for topic, k, t in items:
                data = encode(topic, contract_message(topic, k))
                bag.write(topic, data, t)
                rows.append((topic, t, data))
    return rows


def intervals_ms(received: list[dict], topic: str) -> np.ndarray:
    """Return the inter-arrival times [ms] of ``topic`` in a replay receiver's records."""
    t = np.array([r["t"] for r in received if r["topic"] == topic], dtype=np.int64)
    return np.diff(t) * 1e-6
