"""
Write a bag: MCAP in the rosbag2 Jazzy layout, CDR payloads stored unchanged.

``with BagWriter("bags/run1") as bag:`` creates ``bags/run1/run1_0.mcap`` and, however the block
ends, finishes the MCAP (summary, indexes, footer) and writes ``bags/run1/metadata.yaml``.

What rosbag2 conventions are followed (see the research notes in shared/notes):

- header profile ``ros2``; one schema per message type, encoding ``ros2msg``, data the complete
  definition built from the ``.msg`` files (:mod:`.msgdef`); one channel per topic, message
  encoding ``cdr``, metadata ``offered_qos_profiles`` (YAML) and ``topic_type_hash`` (RIHS01);
- a ``rosbag2`` metadata record (``serialized_metadata``) at open and again at close, after the
  last chunk, as rosbag2 places it;
- ``log_time`` = receive time, ``publish_time`` = source time (log_time when unknown),
  ``sequence`` 0; all times integer nanoseconds.

Chunks are **zstd**-compressed: the payloads are mostly float64 arrays and repeated strings
(joint names, frame ids, layout labels) that zstd shrinks several times better than lz4 at a CPU
cost that is small next to DDS at control rates; zstd is also the MCAP default and every reader
(rosbag2's plugin, Foxglove, ``mcap``, ``rosbags``) decodes it. ``compression="lz4"`` or
``"none"`` can be chosen. Chunks default to 256 KiB, a third of rosbag2's 768 KiB: the open chunk
lives in memory, so its size bounds what a crash loses; :meth:`BagWriter.flush` closes it early
(the recorder calls it periodically). The file is written unbuffered, so every finished chunk is
in the operating system when ``add_message`` returns and survives SIGKILL of the process.

The writer is not thread-safe; call it from one thread (the recorder's executor).
"""

from __future__ import annotations

import os
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap import __version__ as MCAP_VERSION
from mcap.writer import CompressionType, Writer

from .errors import BagError, MessageTypeError
from .layout import mcap_name
from .metadata import (NO_TIME, RECORD_KEY, RECORD_NAME, FileInfo, TopicInfo, bag_metadata,
                       dump_yaml, write_metadata_file)
from .msgdef import message_definition, type_hash
from .qos import QosProfile, profiles_to_yaml

PROFILE = "ros2"
LIBRARY = f"spacemanip_ros bag writer (mcap-python {MCAP_VERSION})"
DEFAULT_CHUNK_SIZE = 256 * 1024
COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
               "none": CompressionType.NONE}


class _DirectFile:
    """
    An unbuffered output file for ``mcap.writer.Writer``: each write goes straight to the OS.

    A raw ``FileIO`` would be wrapped by the MCAP writer in a ``BufferedWriter``; this is not a
    ``RawIOBase``, so it is used as is. The writer emits few, large writes (one per finished chunk
    with its message indexes), so the missing buffer costs nothing.
    """

    def __init__(self, path: Path) -> None:
        self._file = open(path, "xb", buffering=0)  # noqa: SIM115 (closed by close())

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            view = view[self._file.write(view):]
        return len(data)

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._file.close()


@dataclass
class _Channel:
    channel_id: int
    info: TopicInfo
    first_ns: int = NO_TIME
    last_ns: int = 0


class BagWriter:
    """
    Bag directory writer (one MCAP file, no splitting).

    :param path: Bag directory to create, e.g. ``bags/run1``; it may exist but must not hold the
        MCAP file yet.
    :param chunk_size: Uncompressed chunk size in bytes before a chunk is closed.
    :param compression: ``zstd`` (default), ``lz4`` or ``none``.
    :param custom_data: String map stored as ``custom_data`` in the metadata.
    :raises BagError: On a bad option.
    """

    def __init__(self, path: str | os.PathLike, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "zstd", custom_data: dict[str, str] | None = None) -> None:
        self.bag_dir = Path(path)
        if compression not in COMPRESSION:
            raise BagError(str(path), "compression",
                           f"{compression!r} is not one of {sorted(COMPRESSION)}")
        if int(chunk_size) < 1:
            raise BagError(str(path), "chunk_size", f"{chunk_size} must be positive")
        self.mcap_path = self.bag_dir / mcap_name(self.bag_dir)
        self._chunk_size = int(chunk_size)
        self._compression = compression
        self._custom_data = dict(custom_data or {})
        self._stream: _DirectFile | None = None
        self._writer: Writer | None = None
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel] = {}
        self._closed = False
        self.message_count = 0

    # ----------------------------------------------------------------------------- lifecycle
    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, exc_type: type | None, exc: BaseException | None,
                 tb: types.TracebackType | None) -> None:
        self.close()

    def open(self) -> None:
        """
        Create the directory and the MCAP file, write the header and the first rosbag2 record.

        :raises BagError: If the MCAP file already exists or cannot be created.
        """
        if self._writer is not None:
            return
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=True)
            self._stream = _DirectFile(self.mcap_path)
        except FileExistsError:
            raise BagError(str(self.mcap_path), "open", "file exists; choose a new run name")
        except OSError as err:
            raise BagError(str(self.mcap_path), "open", str(err))
        self._writer = Writer(self._stream, chunk_size=self._chunk_size,
                              compression=COMPRESSION[self._compression])
        self._writer.start(profile=PROFILE, library=LIBRARY)
        opening = self._metadata([FileInfo(self.mcap_path.name)])
        self._writer.add_metadata(RECORD_NAME, {RECORD_KEY: dump_yaml(opening)})

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._writer is not None and not self._closed

    def close(self) -> None:
        """
        Finish the MCAP (final rosbag2 record, summary, footer), close it, write metadata.yaml.

        Safe to call twice; the second call does nothing.
        """
        if self._closed or self._writer is None:
            return
        self._closed = True
        try:
            self._writer.flush()  # close the open chunk so the record lands after it
            self._writer.add_metadata(
                RECORD_NAME, {RECORD_KEY: dump_yaml(self._metadata(self._file_infos()))})
            self._writer.finish()
        finally:
            assert self._stream is not None
            self._stream.close()
            write_metadata_file(self.bag_dir, self._metadata(self._file_infos()))

    def flush(self) -> None:
        """Close the open chunk (if it holds messages) so that it is on disk."""
        if self.is_open:
            assert self._writer is not None
            self._writer.flush()

    # ----------------------------------------------------------------------------- topics
    def add_topic(self, topic: str, type_name: str, offered_qos: list[QosProfile] | None = None,
                  type_description_hash: str | None = None,
                  definition: tuple[str, bytes] | None = None) -> int:
        """
        Register a topic (once; repeating it with the same type returns the same channel).

        :param topic: Topic name, e.g. ``/joint_states``.
        :param type_name: ``pkg/msg/Type``.
        :param offered_qos: Publishers' offered profiles (see :mod:`.qos`); empty if unknown.
        :param type_description_hash: RIHS01 hash; looked up from the .json file when None.
        :param definition: (schema encoding, schema data) to store instead of the one built from
            the .msg files (used when copying a bag).
        :returns: MCAP channel id.
        :raises BagError: If the topic is already registered with another type, or the bag is
            not open.
        """
        writer = self._require_open(topic)
        if topic in self._channels:
            known = self._channels[topic].info.type
            if known != type_name:
                raise BagError(str(self.mcap_path), f"topic {topic}",
                               f"registered as {known}, cannot add it as {type_name}")
            return self._channels[topic].channel_id
        if type_name not in self._schemas:
            if definition is None:
                try:
                    definition = ("ros2msg", message_definition(type_name).encode())
                except MessageTypeError:
                    definition = ("", b"")  # rosbag2 leaves it empty when nothing is found
            self._schemas[type_name] = writer.register_schema(
                name=type_name, encoding=definition[0], data=definition[1])
        if type_description_hash is None:
            try:
                type_description_hash = type_hash(type_name)
            except MessageTypeError:
                type_description_hash = ""
        info = TopicInfo(name=topic, type=type_name, offered_qos_profiles=list(offered_qos or []),
                         type_description_hash=type_description_hash)
        channel_id = writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": profiles_to_yaml(info.offered_qos_profiles),
                      "topic_type_hash": info.type_description_hash})
        self._channels[topic] = _Channel(channel_id, info)
        return channel_id

    def has_topic(self, topic: str) -> bool:
        """:returns: Whether ``topic`` is registered."""
        return topic in self._channels

    @property
    def topics(self) -> list[TopicInfo]:
        """Registered topics with their current message counts, in registration order."""
        return [c.info for c in self._channels.values()]

    # ----------------------------------------------------------------------------- messages
    def write(self, topic: str, data: bytes, log_time: int,
              publish_time: int | None = None) -> None:
        """
        Append one serialized message.

        :param topic: A registered topic.
        :param data: CDR payload exactly as received (encapsulation header included).
        :param log_time: Receive time, integer nanoseconds since the epoch.
        :param publish_time: Source (send) time in ns; ``log_time`` when unknown.
        :raises BagError: If the topic is not registered, a time is not a non-negative integer,
            or the bag is not open.
        """
        writer = self._require_open(topic)
        channel = self._channels.get(topic)
        if channel is None:
            raise BagError(str(self.mcap_path), f"topic {topic}", "not registered (add_topic)")
        if publish_time is None or publish_time <= 0:
            publish_time = log_time
        for name, value in (("log_time", log_time), ("publish_time", publish_time)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise BagError(str(self.mcap_path), f"topic {topic} field {name}",
                               f"{value!r} is not a non-negative integer of nanoseconds")
        writer.add_message(channel_id=channel.channel_id, log_time=log_time, data=bytes(data),
                           publish_time=publish_time, sequence=0)
        channel.info.message_count += 1
        channel.first_ns = min(channel.first_ns, log_time)
        channel.last_ns = max(channel.last_ns, log_time)
        self.message_count += 1

    # ----------------------------------------------------------------------------- internals
    def _require_open(self, topic: str) -> Writer:
        if not self.is_open:
            raise BagError(str(self.mcap_path), f"topic {topic}", "bag is not open")
        assert self._writer is not None
        return self._writer

    def _file_infos(self) -> list[FileInfo]:
        counted = [c for c in self._channels.values() if c.info.message_count]
        start = min((c.first_ns for c in counted), default=NO_TIME)
        end = max((c.last_ns for c in counted), default=NO_TIME)
        return [FileInfo(path=self.mcap_path.name, starting_time_ns=start,
                         duration_ns=(end - start) if counted else 0,
                         message_count=self.message_count)]

    def _metadata(self, files: list[FileInfo]) -> dict[str, Any]:
        return bag_metadata(self.topics, files, custom_data=self._custom_data or None)
