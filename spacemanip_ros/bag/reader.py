"""
Load a bag into numpy arrays: ``read_bag(dir) -> {topic: TopicData}``.

Every topic gets ``t`` (log time, int64 ns, receive order) and ``stamp`` (header stamp or clock
time in seconds, NaN for types without one). Field arrays depend on the type:

========================================  =====================================================
type                                      fields (N messages)
========================================  =====================================================
sensor_msgs/msg/JointState                ``position``, ``velocity``, ``effort`` (N, n);
                                          ``names`` = joint names of the first message
nav_msgs/msg/Odometry                     ``position`` (N, 3), ``orientation`` (N, 4) xyzw,
                                          ``linear``, ``angular`` (N, 3) twist (child frame)
geometry_msgs/msg/PoseStamped             ``position`` (N, 3), ``orientation`` (N, 4) xyzw
trajectory_msgs/msg/MultiDOFJointTrajectory  first point, first joint: ``position``,
                                          ``orientation``, ``linear``, ``angular`` (velocity),
                                          ``linear_acceleration``, ``angular_acceleration``,
                                          ``time_from_start`` (N,) s
std_msgs/msg/Float64MultiArray            ``data`` (N, n); ``labels`` = ``layout.dim`` labels
rosgraph_msgs/msg/Clock                   ``clock`` (N,) s (also ``stamp``)
diagnostic_msgs/msg/DiagnosticArray       ``level`` (N, k); ``names`` = status names
other types                               numeric top-level fields (N,) or (N, n)
========================================  =====================================================

Rows of unequal length (e.g. an empty ``effort``) are padded with NaN. The deserialized
messages are kept in ``messages`` (``keep_messages=True``) for tools that need more, such as
re-simulation. Deserialization: ``rclpy.serialization.deserialize_message`` with the class
imported from the type name (:func:`.msgdef.message_class`; ``rosidl_runtime_py`` is not in the
PyPI wheels).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from rclpy.serialization import deserialize_message

from .errors import BagError
from .msgdef import message_class
from .source import bag_topics, iter_raw


@dataclass
class TopicData:
    """
    Arrays of one topic.

    :ivar t: Log (receive) times, int64 ns, shape (N,).
    :ivar publish_t: Source times, int64 ns, shape (N,).
    :ivar stamp: Header stamp (or clock) in s, float64 (N,); NaN where the type has none.
    :ivar fields: Field name -> array with N rows.
    :ivar labels: ``layout.dim`` labels of a Float64MultiArray (first message), else [].
    :ivar names: Joint or status names (first message), else [].
    """

    topic: str
    type: str
    t: np.ndarray
    publish_t: np.ndarray
    stamp: np.ndarray
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    labels: list[str] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    messages: list[Any] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def __getitem__(self, name: str) -> np.ndarray:
        """
        Return ``fields[name]``.

        :raises BagError: Naming the topic, if the field is absent.
        """
        if name not in self.fields:
            raise BagError(self.topic, f"field {name}",
                           f"not in {self.type} data; have {sorted(self.fields)}")
        return self.fields[name]

    def column(self, label: str) -> np.ndarray:
        """
        Column of ``data`` by ``layout.dim`` label (Float64MultiArray with one dim per value).

        :param label: Label, e.g. ``manipulability``.
        :returns: Shape (N,).
        :raises BagError: If the label is unknown or the labels do not index columns.
        """
        data = self["data"]
        if label not in self.labels:
            raise BagError(self.topic, f"label {label}", f"not in layout labels {self.labels}")
        if len(self.labels) != data.shape[1]:
            raise BagError(self.topic, "layout.dim",
                           f"{len(self.labels)} labels for {data.shape[1]} values per message")
        return data[:, self.labels.index(label)]

    @property
    def t_s(self) -> np.ndarray:
        """Log times in seconds relative to the first message of this topic, shape (N,)."""
        return (self.t - self.t[0]) * 1e-9 if len(self) else np.zeros(0)


def _rows(rows: list[Iterable[float]]) -> np.ndarray:
    """Stack rows into (N, n) float64, padding short rows with NaN."""
    arrays = [np.asarray(list(r), dtype=float) for r in rows]
    width = max((a.size for a in arrays), default=0)
    out = np.full((len(arrays), width), np.nan)
    for i, a in enumerate(arrays):
        out[i, :a.size] = a
    return out


def _time_s(stamp: Any) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _xyz(v: Any) -> list[float]:
    return [v.x, v.y, v.z]


def _xyzw(q: Any) -> list[float]:
    return [q.x, q.y, q.z, q.w]


def _joint_state(msgs: list[Any], out: TopicData) -> None:
    for name in ("position", "velocity", "effort"):
        out.fields[name] = _rows([getattr(m, name) for m in msgs])
    out.names = list(msgs[0].name)


def _pose_fields(poses: list[Any], out: TopicData) -> None:
    out.fields["position"] = _rows([_xyz(p.position) for p in poses])
    out.fields["orientation"] = _rows([_xyzw(p.orientation) for p in poses])


def _odometry(msgs: list[Any], out: TopicData) -> None:
    _pose_fields([m.pose.pose for m in msgs], out)
    out.fields["linear"] = _rows([_xyz(m.twist.twist.linear) for m in msgs])
    out.fields["angular"] = _rows([_xyz(m.twist.twist.angular) for m in msgs])
    out.names = [msgs[0].header.frame_id, msgs[0].child_frame_id]


def _pose_stamped(msgs: list[Any], out: TopicData) -> None:
    _pose_fields([m.pose for m in msgs], out)


def _multi_dof(msgs: list[Any], out: TopicData) -> None:
    nan3 = [np.nan] * 3
    pos, quat, lin, ang, lacc, aacc, tfs = [], [], [], [], [], [], []
    for m in msgs:
        p = m.points[0] if m.points else None
        tr = p.transforms[0] if p is not None and p.transforms else None
        pos.append(_xyz(tr.translation) if tr else nan3)
        quat.append(_xyzw(tr.rotation) if tr else [np.nan] * 4)
        vel = p.velocities[0] if p is not None and p.velocities else None
        acc = p.accelerations[0] if p is not None and p.accelerations else None
        lin.append(_xyz(vel.linear) if vel else nan3)
        ang.append(_xyz(vel.angular) if vel else nan3)
        lacc.append(_xyz(acc.linear) if acc else nan3)
        aacc.append(_xyz(acc.angular) if acc else nan3)
        tfs.append(_time_s(p.time_from_start) if p is not None else np.nan)
    out.fields.update(position=_rows(pos), orientation=_rows(quat), linear=_rows(lin),
                      angular=_rows(ang), linear_acceleration=_rows(lacc),
                      angular_acceleration=_rows(aacc), time_from_start=np.asarray(tfs))
    out.names = list(msgs[0].joint_names)


def _multi_array(msgs: list[Any], out: TopicData) -> None:
    out.fields["data"] = _rows([m.data for m in msgs])
    out.labels = [d.label for d in msgs[0].layout.dim]


def _clock(msgs: list[Any], out: TopicData) -> None:
    out.fields["clock"] = out.stamp


def _diagnostics(msgs: list[Any], out: TopicData) -> None:
    out.fields["level"] = _rows([[int.from_bytes(bytes(s.level), "little")
                                  if isinstance(s.level, (bytes, bytearray)) else int(s.level)
                                  for s in m.status] for m in msgs])
    out.names = [s.name for s in msgs[0].status]


def _generic(msgs: list[Any], out: TopicData) -> None:
    first = msgs[0]
    for name in first.get_fields_and_field_types():
        value = getattr(first, name)
        if isinstance(value, (bool, int, float)):
            out.fields[name] = np.asarray([float(getattr(m, name)) for m in msgs])
        elif isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
            out.fields[name] = _rows([getattr(m, name) for m in msgs])


EXTRACTORS: dict[str, Callable[[list[Any], TopicData], None]] = {
    "sensor_msgs/msg/JointState": _joint_state,
    "nav_msgs/msg/Odometry": _odometry,
    "geometry_msgs/msg/PoseStamped": _pose_stamped,
    "trajectory_msgs/msg/MultiDOFJointTrajectory": _multi_dof,
    "std_msgs/msg/Float64MultiArray": _multi_array,
    "rosgraph_msgs/msg/Clock": _clock,
    "diagnostic_msgs/msg/DiagnosticArray": _diagnostics,
}


def _stamp(msg: Any) -> float:
    header = getattr(msg, "header", None)
    if header is not None and hasattr(header, "stamp"):
        return _time_s(header.stamp)
    clock = getattr(msg, "clock", None)
    return _time_s(clock) if clock is not None and hasattr(clock, "nanosec") else np.nan


def read_bag(bag: str | os.PathLike, topics: Iterable[str] | None = None,
             keep_messages: bool = True) -> dict[str, TopicData]:
    """
    Load a bag (directory or ``.mcap``) into arrays per topic.

    :param bag: Bag directory (``bags/<run>``) or one of its MCAP files.
    :param topics: Topics to load (all when None).
    :param keep_messages: Keep the deserialized messages in ``TopicData.messages``.
    :returns: Topic -> :class:`TopicData`, every topic of the bag (also those with 0 messages).
    :raises BagError: If the bag is unfinished (run ``bag_recover``) or a message does not
        deserialize (names the topic and log time).
    """
    infos = {i.name: i for i in bag_topics(bag)}
    wanted = set(infos) if topics is None else set(topics)
    missing = wanted - set(infos)
    if missing:
        raise BagError(str(bag), "topics", f"{sorted(missing)} not in bag ({sorted(infos)})")
    classes = {name: message_class(infos[name].type) for name in wanted}
    times: dict[str, list[tuple[int, int]]] = {name: [] for name in wanted}
    msgs: dict[str, list[Any]] = {name: [] for name in wanted}
    for raw in iter_raw(bag, topics=sorted(wanted)):
        try:
            msgs[raw.topic].append(deserialize_message(raw.data, classes[raw.topic]))
        except Exception as err:  # rclpy raises plain exceptions on bad CDR
            raise BagError(str(bag), f"topic {raw.topic} at log time {raw.log_time}",
                           f"cannot deserialize as {infos[raw.topic].type}: {err}") from err
        times[raw.topic].append((raw.log_time, raw.publish_time))
    out = {}
    for name in sorted(wanted):
        tp = np.asarray(times[name], dtype=np.int64).reshape(-1, 2)
        data = TopicData(topic=name, type=infos[name].type, t=tp[:, 0].copy(),
                         publish_t=tp[:, 1].copy(),
                         stamp=np.asarray([_stamp(m) for m in msgs[name]], dtype=float))
        if msgs[name]:
            EXTRACTORS.get(data.type, _generic)(msgs[name], data)
        if keep_messages:
            data.messages = msgs[name]
        out[name] = data
    return out
