"""
rosbag2 bag metadata (version 9, Jazzy): ``metadata.yaml`` and the in-file ``rosbag2`` record.

Both carry the same mapping; the file wraps it in ``rosbag2_bagfile_information``, the MCAP
metadata record ``rosbag2`` holds it as YAML text under the key ``serialized_metadata``. Every
key rosbag2's strict decoder requires is always present.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .qos import QosProfile

VERSION = 9
STORAGE_IDENTIFIER = "mcap"
METADATA_FILE = "metadata.yaml"
TOP_KEY = "rosbag2_bagfile_information"
RECORD_NAME = "rosbag2"
RECORD_KEY = "serialized_metadata"
#: Starting time rosbag2 writes for a bag without messages (2^63 - 1).
NO_TIME = 2**63 - 1


@dataclass
class TopicInfo:
    """One topic of a bag: what rosbag2 calls ``topic_metadata`` plus its message count."""

    name: str
    type: str
    offered_qos_profiles: list[QosProfile] = field(default_factory=list)
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    message_count: int = 0


@dataclass
class FileInfo:
    """One storage file of a bag with its time range and message count."""

    path: str
    starting_time_ns: int = NO_TIME
    duration_ns: int = 0
    message_count: int = 0


def ros_distro() -> str:
    """
    Return the ROS distribution name written into the metadata.

    :returns: ``$ROS_DISTRO`` if set, else ``jazzy`` (the distribution of the wheels this
        package runs on).
    """
    return os.environ.get("ROS_DISTRO") or "jazzy"


def bag_metadata(topics: list[TopicInfo], files: list[FileInfo], compression_format: str = "",
                 custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """
    Build the version-9 metadata mapping (without the top-level key).

    :param topics: Topics with their counts, in channel order.
    :param files: Storage files, in order.
    :param compression_format: File-level compression (empty: chunk compression is internal to
        MCAP and not announced here, as rosbag2 does).
    :param custom_data: Free string map, or None.
    :returns: Mapping ready for YAML.
    """
    start = min((f.starting_time_ns for f in files if f.message_count), default=NO_TIME)
    end = max((f.starting_time_ns + f.duration_ns for f in files if f.message_count),
              default=NO_TIME)
    return {
        "version": VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": int(end - start) if start != NO_TIME else 0},
        "starting_time": {"nanoseconds_since_epoch": int(start)},
        "message_count": int(sum(f.message_count for f in files)),
        "topics_with_message_count": [
            {"topic_metadata": {
                "name": t.name, "type": t.type, "serialization_format": t.serialization_format,
                "offered_qos_profiles": t.offered_qos_profiles,
                "type_description_hash": t.type_description_hash,
            }, "message_count": int(t.message_count)} for t in topics
        ],
        "compression_format": compression_format,
        "compression_mode": "FILE" if compression_format else "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {"path": f.path, "starting_time": {"nanoseconds_since_epoch": int(f.starting_time_ns)},
             "duration": {"nanoseconds": int(f.duration_ns)},
             "message_count": int(f.message_count)}
            for f in files
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro(),
    }


def dump_yaml(mapping: dict[str, Any]) -> str:
    """
    Serialise a metadata mapping as YAML in block style, keys in rosbag2's order.

    :param mapping: Mapping from :func:`bag_metadata` (or wrapped in the top-level key).
    :returns: YAML text.
    """
    return yaml.safe_dump(mapping, sort_keys=False, default_flow_style=False, width=1000)


def write_metadata_file(bag_dir: str | os.PathLike, mapping: dict[str, Any]) -> Path:
    """
    Write ``<bag_dir>/metadata.yaml`` atomically (temporary file, then rename).

    :param bag_dir: Bag directory.
    :param mapping: Mapping from :func:`bag_metadata`.
    :returns: Path of the written file.
    :raises OSError: If the file cannot be written (nothing is left behind then).
    """
    path = Path(bag_dir) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    try:
        tmp.write_text(dump_yaml({TOP_KEY: mapping}), encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)  # leave no empty or partial metadata.yaml.tmp behind
        raise
    return path
