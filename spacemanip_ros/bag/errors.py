"""Errors of the bag layer: each names the bag file or directory and the topic or field."""

from __future__ import annotations

from ..core.errors import SpacemanipError


class BagError(SpacemanipError):
    """A bag that cannot be written, read or repaired; names the path and what is wrong."""

    def __init__(self, path: str, what: str, message: str) -> None:
        self.path = str(path)
        self.what = what
        super().__init__(f"{self.path}: {what}: {message}")


class MessageTypeError(SpacemanipError):
    """A ROS message type name that cannot be resolved to a definition or a Python class."""

    def __init__(self, type_name: str, message: str) -> None:
        self.type_name = type_name
        super().__init__(f"{type_name}: {message}")
