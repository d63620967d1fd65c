"""
Recover a bag after a crash: ``python -m spacemanip_ros.bag.recover BAGDIR``.

A SIGKILLed recorder leaves an MCAP with its header, the first rosbag2 record and every chunk
finished so far, but no summary or footer, and no metadata.yaml. Seeking readers (``mcap``'s
``make_reader``, rosbags) refuse such a file. Recovery streams the records up to the first
incomplete one, keeps every schema, channel (with its QoS metadata) and message of complete
chunks, writes them into a new finished MCAP (summary, statistics, chunk and message indexes,
footer), replaces the file (the original is kept as ``<file>.truncated`` unless told otherwise)
and rewrites metadata.yaml from the files' summaries. Finished files are left as they are, so
running it on a healthy bag only rewrites metadata.yaml (what ``ros2 bag reindex`` does).
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import CompressionType, Writer

from .errors import BagError
from .layout import bag_directory, mcap_files
from .metadata import FileInfo, bag_metadata, write_metadata_file
from .source import bag_topics
from .writer import DEFAULT_CHUNK_SIZE, LIBRARY, PROFILE

_READ_ERRORS = (McapError, EOFError, struct.error, CRCValidationError, ValueError, OSError)


@dataclass
class FileRecovery:
    """What recovery did to one storage file."""

    path: Path
    was_finished: bool
    messages: int
    channels: int
    error: str = ""


def is_finished(path: Path) -> bool:
    """
    Tell whether an MCAP file is finished.

    :param path: MCAP file.
    :returns: Whether a seeking reader finds its footer and summary.
    """
    try:
        with open(path, "rb") as stream:
            return make_reader(stream).get_summary() is not None
    except _READ_ERRORS:
        return False


def recover_file(path: Path, keep_original: bool = True) -> FileRecovery:
    """
    Rewrite a truncated MCAP file with every record that survived, and a summary and footer.

    :param path: MCAP file (replaced in place).
    :param keep_original: Keep the damaged file as ``<path>.truncated``.
    :returns: Counts of what was kept and the error that ended the scan.
    :raises BagError: If the file does not even start with an MCAP header.
    """
    if is_finished(path):
        return FileRecovery(path, True, 0, 0)
    tmp = path.with_name(path.name + ".recovering")
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    pending: list[Channel] = []
    messages, error, profile, started = 0, "", PROFILE, False
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        writer = Writer(dst, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.ZSTD)
        records = StreamReader(src, validate_crcs=True).records
        try:
            for record in records:
                if not started:
                    profile = getattr(record, "profile", PROFILE) or PROFILE
                    writer.start(profile=profile, library=LIBRARY)
                    started = True
                if isinstance(record, Schema) and record.id not in schema_ids:
                    schema_ids[record.id] = writer.register_schema(
                        record.name, record.encoding, record.data)
                elif isinstance(record, Channel) and record.id not in channel_ids:
                    pending.append(record)
                elif isinstance(record, Metadata):  # the rosbag2 record(s) and any other
                    writer.add_metadata(record.name, dict(record.metadata))
                elif isinstance(record, Message):
                    for channel in [c for c in pending if c.schema_id in schema_ids
                                    or c.schema_id == 0]:
                        channel_ids[channel.id] = writer.register_channel(
                            channel.topic, channel.message_encoding,
                            schema_ids.get(channel.schema_id, 0), dict(channel.metadata))
                        pending.remove(channel)
                    if record.channel_id not in channel_ids:
                        continue
                    writer.add_message(channel_ids[record.channel_id], record.log_time,
                                       record.data, record.publish_time, record.sequence)
                    messages += 1
        except _READ_ERRORS as err:  # the truncation point (or garbage after it)
            error = f"{type(err).__name__}: {err}"
        if not started:
            tmp.unlink(missing_ok=True)
            raise BagError(str(path), "header", f"not an MCAP file ({error or 'empty'})")
        for channel in pending:  # channels that never got a message
            if channel.schema_id in schema_ids or channel.schema_id == 0:
                channel_ids[channel.id] = writer.register_channel(
                    channel.topic, channel.message_encoding,
                    schema_ids.get(channel.schema_id, 0), dict(channel.metadata))
        writer.finish()
    if keep_original:
        os.replace(path, path.with_name(path.name + ".truncated"))
    os.replace(tmp, path)
    return FileRecovery(path, False, messages, len(channel_ids), error)


def rebuild_metadata(bag_dir: Path) -> dict:
    """
    Write metadata.yaml from the summaries of the bag's (finished) MCAP files.

    :param bag_dir: Bag directory.
    :returns: The metadata mapping written.
    """
    files = []
    for path in mcap_files(bag_dir):
        with open(path, "rb") as stream:
            stats = make_reader(stream).get_summary().statistics
        count = stats.message_count if stats else 0
        start = stats.message_start_time if stats and count else 2**63 - 1
        files.append(FileInfo(path.name, start, (stats.message_end_time - start) if count else 0,
                              count))
    mapping = bag_metadata(bag_topics(bag_dir), files)
    write_metadata_file(bag_dir, mapping)
    return mapping


def recover_bag(bag: str | os.PathLike, keep_original: bool = True) -> list[FileRecovery]:
    """
    Repair every unfinished MCAP file of a bag directory and rewrite its metadata.yaml.

    :param bag: Bag directory (or one of its ``.mcap`` files).
    :param keep_original: Keep damaged files as ``<file>.truncated``.
    :returns: One :class:`FileRecovery` per storage file.
    :raises BagError: If the directory has no MCAP file or a file is not MCAP at all.
    """
    bag_dir = bag_directory(bag)
    report = [recover_file(p, keep_original) for p in mcap_files(bag_dir)]
    rebuild_metadata(bag_dir)
    return report


def main(argv: Sequence[str] | None = None) -> int:
    """
    Command line: ``bag_recover BAGDIR [--no-backup]``.

    :returns: 0 on success, 1 if the bag could not be recovered.
    """
    parser = argparse.ArgumentParser(prog="bag_recover", description=__doc__.splitlines()[1])
    parser.add_argument("bag", help="bag directory (bags/<run>)")
    parser.add_argument("--no-backup", action="store_true",
                        help="do not keep damaged files as <file>.truncated")
    args = parser.parse_args(argv)
    try:
        for item in recover_bag(args.bag, keep_original=not args.no_backup):
            if item.was_finished:
                print(f"{item.path}: finished, kept as is")
            else:
                print(f"{item.path}: recovered {item.messages} messages on {item.channels} "
                      f"channels (scan stopped at: {item.error or 'end of file'})")
    except BagError as err:
        print(f"bag_recover: {err}", file=sys.stderr)
        return 1
    print(f"{Path(bag_directory(args.bag)) / 'metadata.yaml'}: rewritten")
    return 0


if __name__ == "__main__":
    sys.exit(main())
