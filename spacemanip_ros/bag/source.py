"""
Raw access to a finished bag directory: its topics and its serialized messages.

Topics come with their type, QoS and hash, messages in log-time order, straight from the MCAP
files (``mcap`` package, no rclpy).
"""

from __future__ import annotations

import heapq
import os
from collections.abc import Iterable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from .errors import BagError
from .layout import bag_directory, mcap_files
from .metadata import TopicInfo
from .qos import profiles_from_yaml


@dataclass(frozen=True)
class RawMessage:
    """One stored message: topic, type, times in integer ns, the CDR bytes."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    data: bytes


def _open(path: Path):
    stream = open(path, "rb")  # noqa: SIM115 - closed by the caller
    try:
        reader = make_reader(stream)
        if reader.get_summary() is None:
            raise BagError(str(path), "summary", "missing (run bag_recover)")
        return stream, reader
    except (McapError, EOFError, ValueError, OSError) as err:
        stream.close()
        if isinstance(err, BagError):
            raise
        raise BagError(str(path), "footer", f"unreadable MCAP ({err}); run bag_recover") from err


def bag_topics(bag: str | os.PathLike) -> list[TopicInfo]:
    """
    List the topics of a bag from its MCAP summaries (channels, schemas, statistics).

    :param bag: Bag directory or one of its ``.mcap`` files.
    :returns: Topics with types, offered QoS, hash and message counts, in channel order.
    :raises BagError: If a file is not a finished MCAP.
    """
    out: dict[str, TopicInfo] = {}
    for path in _files(bag):
        stream, reader = _open(path)
        with stream:
            summary = reader.get_summary()
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for cid, channel in summary.channels.items():
                schema = summary.schemas.get(channel.schema_id)
                info = out.setdefault(channel.topic, TopicInfo(
                    name=channel.topic, type=schema.name if schema else "",
                    offered_qos_profiles=profiles_from_yaml(
                        channel.metadata.get("offered_qos_profiles", "")),
                    type_description_hash=channel.metadata.get("topic_type_hash", ""),
                    serialization_format=channel.message_encoding))
                info.message_count += int(counts.get(cid, 0))
    return list(out.values())


def iter_raw(bag: str | os.PathLike, topics: Iterable[str] | None = None,
             start_time: int | None = None, end_time: int | None = None) -> Iterator[RawMessage]:
    """
    Iterate the stored messages of a bag (every split file) in log-time order.

    :param bag: Bag directory or one of its ``.mcap`` files.
    :param topics: Topics to keep (all when None).
    :param start_time: First log time kept, ns (inclusive).
    :param end_time: Log time bound, ns (exclusive).
    :returns: Iterator of :class:`RawMessage`.
    :raises BagError: If a file is not a finished MCAP.
    """
    wanted = list(topics) if topics is not None else None
    with ExitStack() as stack:
        streams = []
        for path in _files(bag):
            stream, reader = _open(path)
            stack.enter_context(stream)
            streams.append(RawMessage(channel.topic, schema.name if schema else "",
                                      message.log_time, message.publish_time, message.data)
                           for schema, channel, message in reader.iter_messages(
                               topics=wanted, start_time=start_time, end_time=end_time,
                               log_time_order=True))
        # Split files follow each other in time, but receive times of different topics may
        # interleave across a split: merging keeps the whole bag in log-time order.
        yield from heapq.merge(*streams, key=lambda m: m.log_time)


def _files(bag: str | os.PathLike) -> list[Path]:
    path = Path(bag)
    if path.suffix == ".mcap":
        if not path.is_file():
            raise BagError(str(path), "bag file", "does not exist")
        return [path]
    return mcap_files(bag_directory(path))
