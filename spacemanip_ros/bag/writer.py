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

**Splitting** (rosbag2's ``--max-bag-size`` / ``--max-bag-duration``): before a message is
written, the current file is finished and ``<run>_<k+1>.mcap`` started when the file already
holds ``max_bag_size`` bytes on disk, or when the message's log time lies more than
``max_bag_duration`` seconds after the file's first message. As rosbag2 does, every registered
topic is registered again in the new file, so each file is a complete MCAP on its own, and
``metadata.yaml`` lists every file (``relative_file_paths``, ``files`` with each file's start,
duration and count). A message goes into exactly one file.

**Write failures** (disk full, file-size limit, I/O error): the first ``OSError`` from the file
turns into :class:`BagWriteError` (path, errno, bytes of that file on disk) and the writer stops
for good: later writes raise the same error, :meth:`BagWriter.close` closes the file without
trying to finish it and writes no metadata.yaml (there is no room, and its counts would claim
messages that are not on disk). Files finished before are intact; the damaged one holds every
chunk completed before the failure, which ``bag_recover`` turns into a finished file once there
is space again.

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

import errno as errno_module
import os
import types
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap import __version__ as MCAP_VERSION
from mcap.writer import CompressionType, Writer

from .errors import BagError, MessageTypeError
from .layout import mcap_name
from .metadata import (
    NO_TIME,
    RECORD_KEY,
    RECORD_NAME,
    FileInfo,
    TopicInfo,
    bag_metadata,
    dump_yaml,
    write_metadata_file,
)
from .msgdef import message_definition, type_hash
from .qos import QosProfile, profiles_to_yaml

PROFILE = "ros2"
LIBRARY = f"spacemanip_ros bag writer (mcap-python {MCAP_VERSION})"
DEFAULT_CHUNK_SIZE = 256 * 1024
COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
               "none": CompressionType.NONE}


class BagWriteError(BagError):
    """
    The bag's storage refused a write (disk full, file-size limit, I/O error); recording ended.

    :ivar errno: The ``OSError`` errno (e.g. ``errno.ENOSPC``).
    :ivar bytes_written: Bytes of the failing file on disk when the write failed.
    """

    def __init__(self, path: str, err: OSError, bytes_written: int) -> None:
        self.errno = err.errno
        self.bytes_written = int(bytes_written)
        reason = err.strerror or errno_module.errorcode.get(err.errno or 0, str(err))
        super().__init__(path, "write",
                         f"{reason} after {self.bytes_written} bytes; recording stopped, "
                         "finished chunks are kept (bag_recover salvages them)")


class _DirectFile:
    """
    An unbuffered output file for ``mcap.writer.Writer``: each write goes straight to the OS.

    A raw ``FileIO`` would be wrapped by the MCAP writer in a ``BufferedWriter``; this is not a
    ``RawIOBase``, so it is used as is. The writer emits few, large writes (one per finished chunk
    with its message indexes), so the missing buffer costs nothing.
    """

    def __init__(self, path: Path) -> None:
        self._file = open(path, "xb", buffering=0)  # noqa: SIM115 - closed by close()

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            view = view[self._file.write(view):]
        return len(data)

    def tell(self) -> int:
        return self._file.tell()

    def size(self) -> int:
        """Return the bytes on disk (also after a partial write)."""
        return os.fstat(self._file.fileno()).st_size

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._file.close()


@dataclass
class _Channel:
    info: TopicInfo
    definition: tuple[str, bytes]
    channel_id: int = 0


@dataclass
class _File:
    """The storage file being written and what it holds so far."""

    path: Path
    stream: _DirectFile
    writer: Writer
    schemas: dict[str, int] = field(default_factory=dict)
    message_count: int = 0
    first_ns: int = NO_TIME
    last_ns: int = 0

    def info(self) -> FileInfo:
        if not self.message_count:
            return FileInfo(self.path.name)
        return FileInfo(self.path.name, self.first_ns, self.last_ns - self.first_ns,
                        self.message_count)


class BagWriter:
    """
    Bag directory writer, optionally split into several MCAP files.

    :param path: Bag directory to create, e.g. ``bags/run1``; it may exist but must not hold the
        MCAP file yet.
    :param chunk_size: Uncompressed chunk size in bytes before a chunk is closed.
    :param compression: ``zstd`` (default), ``lz4`` or ``none``.
    :param custom_data: String map stored as ``custom_data`` in the metadata.
    :param max_bag_size: Split when the current file holds this many bytes on disk (0: never).
    :param max_bag_duration: Split when a message is this many seconds after the current file's
        first message (0: never).
    :raises BagError: On a bad option.
    """

    def __init__(self, path: str | os.PathLike, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = "zstd", custom_data: dict[str, str] | None = None,
                 max_bag_size: int = 0, max_bag_duration: float = 0.0) -> None:
        self.bag_dir = Path(path)
        if compression not in COMPRESSION:
            raise BagError(str(path), "compression",
                           f"{compression!r} is not one of {sorted(COMPRESSION)}")
        if not int(chunk_size) >= 1:
            raise BagError(str(path), "chunk_size", f"{chunk_size} must be positive")
        for name, value in (("max_bag_size", max_bag_size),
                            ("max_bag_duration", max_bag_duration)):
            if not float(value) >= 0:
                raise BagError(str(path), name, f"{value} must be >= 0 (0: no splitting)")
        self._chunk_size = int(chunk_size)
        self._compression = compression
        self._custom_data = dict(custom_data or {})
        self._max_size = int(max_bag_size)
        self._max_duration_ns = int(round(float(max_bag_duration) * 1e9))
        self._file: _File | None = None
        self._finished: list[FileInfo] = []
        self._channels: dict[str, _Channel] = {}
        self._opened = False
        self._closed = False
        self.failure: BagWriteError | None = None
        self.message_count = 0

    # ----------------------------------------------------------------------------- lifecycle
    def __enter__(self) -> BagWriter:
        self.open()
        return self

    def __exit__(self, exc_type: type | None, exc: BaseException | None,
                 tb: types.TracebackType | None) -> None:
        self.close()

    @property
    def mcap_path(self) -> Path:
        """The storage file being written (the last one after :meth:`close`)."""
        if self._file is not None:
            return self._file.path
        return self.bag_dir / (self._finished[-1].path if self._finished
                               else mcap_name(self.bag_dir))

    @property
    def files(self) -> list[FileInfo]:
        """Every storage file so far (finished ones, then the current one), in order."""
        return self._finished + ([self._file.info()] if self._file is not None else [])

    @property
    def bytes_on_disk(self) -> int:
        """Bytes of every storage file on disk."""
        done = sum((self.bag_dir / f.path).stat().st_size for f in self._finished
                   if (self.bag_dir / f.path).exists())
        return done + (self._file.stream.size() if self._file is not None else 0)

    def open(self) -> None:
        """
        Create the directory and the first MCAP file; write its header and first rosbag2 record.

        :raises BagError: If the MCAP file already exists or cannot be created.
        :raises BagWriteError: If the storage refuses the first writes.
        """
        if self._opened:
            return
        self._opened = True
        self._start_file(0)

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`, unless a write failed."""
        return self._file is not None and not self._closed and self.failure is None

    def close(self) -> None:
        """
        Finish the current MCAP, close it and write metadata.yaml.

        Finishing writes the final rosbag2 record, the summary and the footer. After a write
        failure, only close the file (see the module docstring).

        Safe to call twice; the second call does nothing.

        :raises BagWriteError: If finishing the file or writing metadata.yaml fails.
        """
        if self._closed or self._file is None:
            return
        self._closed = True
        if self.failure is not None:
            self._file.stream.close()
            return
        self._finish_file()
        with self._guard(self.bag_dir / "metadata.yaml", 0):
            write_metadata_file(self.bag_dir, self._metadata(self._finished))

    def flush(self) -> None:
        """
        Close the open chunk (if it holds messages) so that it is on disk.

        :raises BagWriteError: If the storage refuses the write.
        """
        if self.is_open:
            with self._file_guard():
                self._current().writer.flush()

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
        :returns: MCAP channel id in the current file.
        :raises BagError: If the topic is already registered with another type, or the bag is
            not open.
        """
        current = self._require_open(topic)
        if topic in self._channels:
            known = self._channels[topic].info.type
            if known != type_name:
                raise BagError(str(current.path), f"topic {topic}",
                               f"registered as {known}, cannot add it as {type_name}")
            return self._channels[topic].channel_id
        if definition is None:
            same_type = [c.definition for c in self._channels.values() if c.info.type == type_name]
            if same_type:
                definition = same_type[0]
            else:
                try:
                    definition = ("ros2msg", message_definition(type_name).encode())
                except MessageTypeError:
                    definition = ("", b"")  # rosbag2 leaves it empty when nothing is found
        if type_description_hash is None:
            try:
                type_description_hash = type_hash(type_name)
            except MessageTypeError:
                type_description_hash = ""
        info = TopicInfo(name=topic, type=type_name, offered_qos_profiles=list(offered_qos or []),
                         type_description_hash=type_description_hash)
        channel = self._channels[topic] = _Channel(info, definition)
        with self._file_guard():
            self._register(current, channel)
        return channel.channel_id

    def has_topic(self, topic: str) -> bool:
        """Return whether ``topic`` is registered."""
        return topic in self._channels

    @property
    def topics(self) -> list[TopicInfo]:
        """Registered topics with their current message counts, in registration order."""
        return [c.info for c in self._channels.values()]

    # ----------------------------------------------------------------------------- messages
    def write(self, topic: str, data: bytes, log_time: int,
              publish_time: int | None = None) -> None:
        """
        Append one serialized message (starting the next split file first when due).

        :param topic: A registered topic.
        :param data: CDR payload exactly as received (encapsulation header included).
        :param log_time: Receive time, integer nanoseconds since the epoch.
        :param publish_time: Source (send) time in ns; ``log_time`` when unknown.
        :raises BagError: If the topic is not registered, a time is not a non-negative integer,
            or the bag is not open.
        :raises BagWriteError: If the storage refuses the write (the bag is then closed for
            writing).
        """
        current = self._require_open(topic)
        channel = self._channels.get(topic)
        if channel is None:
            raise BagError(str(current.path), f"topic {topic}", "not registered (add_topic)")
        if publish_time is None or publish_time <= 0:
            publish_time = log_time
        for name, value in (("log_time", log_time), ("publish_time", publish_time)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise BagError(str(current.path), f"topic {topic} field {name}",
                               f"{value!r} is not a non-negative integer of nanoseconds")
        if self._split_due(current, log_time):
            self._finish_file()
            current = self._start_file(len(self._finished))
        with self._file_guard():
            current.writer.add_message(channel_id=channel.channel_id, log_time=log_time,
                                       data=bytes(data), publish_time=publish_time, sequence=0)
        channel.info.message_count += 1
        current.message_count += 1
        current.first_ns = min(current.first_ns, log_time)
        current.last_ns = max(current.last_ns, log_time)
        self.message_count += 1

    # ----------------------------------------------------------------------------- internals
    def _current(self) -> _File:
        assert self._file is not None
        return self._file

    def _require_open(self, topic: str) -> _File:
        if self.failure is not None:
            raise self.failure
        if not self.is_open:
            raise BagError(str(self.mcap_path), f"topic {topic}", "bag is not open")
        return self._current()

    @contextmanager
    def _guard(self, path: Path, size: int) -> Iterator[None]:
        """Turn an ``OSError`` of the storage into the writer's one :class:`BagWriteError`."""
        try:
            yield
        except OSError as err:
            self.failure = BagWriteError(str(path), err, size)
            raise self.failure from err

    @contextmanager
    def _file_guard(self) -> Iterator[None]:
        current = self._current()
        try:
            yield
        except OSError as err:
            with self._guard(current.path, current.stream.size()):
                raise err

    def _split_due(self, current: _File, log_time: int) -> bool:
        if not current.message_count:
            return False
        return ((self._max_size > 0 and current.stream.size() >= self._max_size)
                or (self._max_duration_ns > 0
                    and log_time - current.first_ns > self._max_duration_ns))

    def _start_file(self, index: int) -> _File:
        path = self.bag_dir / mcap_name(self.bag_dir, index)
        try:
            self.bag_dir.mkdir(parents=True, exist_ok=True)
            stream = _DirectFile(path)
        except FileExistsError as err:
            raise BagError(str(path), "open", "file exists; choose a new run name") from err
        except OSError as err:
            if index == 0:
                raise BagError(str(path), "open", str(err)) from err
            with self._guard(path, 0):
                raise err
        writer = Writer(stream, chunk_size=self._chunk_size,
                        compression=COMPRESSION[self._compression])
        self._file = current = _File(path, stream, writer)
        with self._file_guard():
            writer.start(profile=PROFILE, library=LIBRARY)
            writer.add_metadata(RECORD_NAME, {RECORD_KEY: dump_yaml(
                self._metadata(self._finished + [FileInfo(path.name)]))})
            for channel in self._channels.values():  # rosbag2 re-creates every topic at a split
                self._register(current, channel)
        return current

    def _register(self, current: _File, channel: _Channel) -> None:
        """Register ``channel`` (and its type's schema, once per file) in the current file."""
        type_name = channel.info.type
        if type_name not in current.schemas:
            current.schemas[type_name] = current.writer.register_schema(
                name=type_name, encoding=channel.definition[0], data=channel.definition[1])
        channel.channel_id = current.writer.register_channel(
            topic=channel.info.name, message_encoding="cdr", schema_id=current.schemas[type_name],
            metadata={"offered_qos_profiles": profiles_to_yaml(channel.info.offered_qos_profiles),
                      "topic_type_hash": channel.info.type_description_hash})

    def _finish_file(self) -> None:
        """Write the final rosbag2 record, summary and footer of the current file; close it."""
        current = self._current()
        done = self._finished + [current.info()]
        try:
            with self._file_guard():
                current.writer.flush()  # close the open chunk so the record lands after it
                current.writer.add_metadata(RECORD_NAME, {RECORD_KEY: dump_yaml(
                    self._metadata(done))})
                current.writer.finish()
        finally:
            current.stream.close()
        self._finished = done
        self._file = None

    def _metadata(self, files: list[FileInfo]) -> dict[str, Any]:
        return bag_metadata(self.topics, files, custom_data=self._custom_data or None)
