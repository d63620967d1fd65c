"""The rosbag2 bag directory: its MCAP files and its ``metadata.yaml``.

A run's bag is ``<run>/<run>_0.mcap`` (then ``_1``, ... at splits) and ``<run>/metadata.yaml``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from .errors import BagError

_SPLIT = re.compile(r"_(\d+)\.mcap$")


def mcap_name(bag_dir: str | os.PathLike, index: int = 0) -> str:
    """
    Return the storage file name rosbag2 gives split ``index`` of a bag directory.

    :param bag_dir: Bag directory (its last component names the run).
    :param index: Split number.
    :returns: ``<run>_<index>.mcap``.
    """
    name = Path(bag_dir).resolve().name
    return f"{name}_{index}.mcap"


def mcap_files(bag_dir: str | os.PathLike) -> list[Path]:
    """
    List the MCAP files of a bag directory, in split order.

    The order is ``ros2 bag reindex``'s: its pattern ``<anything>_<digits>.mcap`` first, then any
    other ``.mcap``.

    :param bag_dir: Bag directory.
    :returns: Paths of the storage files.
    :raises BagError: If the directory holds no MCAP file.
    """
    root = Path(bag_dir)
    if not root.is_dir():
        raise BagError(str(root), "bag directory", "not a directory")
    files = sorted(root.glob("*.mcap"),
                   key=lambda p: (0, int(m.group(1))) if (m := _SPLIT.search(p.name))
                   else (1, p.name))
    if not files:
        raise BagError(str(root), "bag directory", "holds no .mcap file")
    return files


def bag_directory(path: str | os.PathLike) -> Path:
    """
    Accept a bag directory or one of its ``.mcap`` files and return the directory.

    :param path: Bag directory or storage file.
    :returns: Bag directory.
    """
    p = Path(path)
    return p.parent if p.suffix == ".mcap" else p
