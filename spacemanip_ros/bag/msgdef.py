"""
Message types: rosbag2's ``ros2msg`` definition text, the RIHS01 type hash, the Python class.

The definition text follows rosbag2_cpp's ``LocalMessageDefinitionSource`` (Jazzy): the raw
``share/<pkg>/msg/<Type>.msg`` text, then every dependency once, sorted byte-wise per level and
appended depth-first, each after a newline, a line of 80 ``=`` and ``MSG: <pkg>/<Type>``.
No rclpy import here: the writer and recovery work without a ROS graph.
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import json
import os
import re
import sys
from pathlib import Path

from .errors import MessageTypeError

#: Primitive .msg field types rosbag2 skips when scanning for dependencies (its exact list).
PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string",
})

#: rosbag2's MSG_FIELD_TYPE_REGEX: a leading field type, an optional array suffix, whitespace.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
DELIMITER = "=" * 80 + "\n"


def split_type(type_name: str) -> tuple[str, str, str]:
    """
    Split ``pkg/msg/Type`` (or the short ``pkg/Type``) into its three parts.

    :param type_name: ROS interface type name.
    :returns: (package, namespace, type), namespace ``msg`` for the short form.
    :raises MessageTypeError: If the name is not a ROS interface type name.
    """
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise MessageTypeError(type_name, "not a ROS type name of the form pkg/msg/Type")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def share_directories() -> list[Path]:
    """
    Return the ``share`` directories searched for interface files, in search order.

    :returns: ``$AMENT_PREFIX_PATH`` entries' ``share``, then the running interpreter's prefix
        ``share`` (where the PyPI ROS wheels install them).
    """
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes += [sys.prefix, sys.base_prefix]
    out: list[Path] = []
    for prefix in prefixes:
        share = Path(prefix) / "share"
        if share not in out:
            out.append(share)
    return out


def package_share(package: str) -> Path | None:
    """
    Return the ``share`` directory of the prefix whose Python path holds package ``package``.

    A ROS interface package installs its Python module in ``<prefix>/lib/pythonX.Y/
    site-packages/<pkg>`` and its interface files in ``<prefix>/share/<pkg>``: this finds them
    for a prefix that is on ``PYTHONPATH`` only (``scripts/build_interfaces.sh``'s tf2_msgs, a
    colcon install used without its setup script). The package is located, not imported.

    :param package: Top-level Python package name, e.g. ``tf2_msgs``.
    :returns: ``<prefix>/share``, or None when the package is not found in such a layout.
    """
    spec = importlib.util.find_spec(package)
    if spec is None or not spec.submodule_search_locations:
        return None
    site = Path(next(iter(spec.submodule_search_locations))).parent
    if site.name not in ("site-packages", "dist-packages"):
        return None
    return site.parent.parent.parent / "share"


def interface_file(type_name: str, suffix: str) -> Path:
    """
    Find ``share/<pkg>/<namespace>/<Type><suffix>`` for a type.

    :param type_name: ``pkg/msg/Type`` or ``pkg/Type``.
    :param suffix: File suffix, ``.msg`` or ``.json``.
    :returns: Path of the first match in :func:`share_directories`, then in the share directory
        beside the package's Python module (:func:`package_share`).
    :raises MessageTypeError: If no share directory holds the file.
    """
    package, namespace, name = split_type(type_name)
    searched = []
    own = package_share(package)
    for share in [*share_directories(), *([own] if own is not None else [])]:
        path = share / package / namespace / f"{name}{suffix}"
        if path.is_file():
            return path
        searched.append(str(path))
    raise MessageTypeError(type_name, f"no {suffix} file; searched {', '.join(searched)}")


def msg_dependencies(text: str, package: str) -> list[str]:
    """
    Return the non-primitive field types of a .msg text, sorted byte-wise, as rosbag2 finds them.

    :param text: Raw .msg file contents.
    :param package: Package of the message (prefix of types written without one).
    :returns: Dependency names, ``pkg/Type`` or as written when they contain ``/``.
    """
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        token = match.group(1)
        if token in PRIMITIVE_TYPES:
            continue
        deps.add(token if "/" in token else f"{package}/{token}")
    return sorted(deps, key=lambda s: s.encode())


@functools.cache
def _msg_text(type_name: str) -> str:
    return interface_file(type_name, ".msg").read_text(encoding="utf-8")


@functools.cache
def message_definition(type_name: str) -> str:
    """
    Build the complete ``ros2msg`` definition of a type, byte-identical to rosbag2 Jazzy's.

    :param type_name: Full type name, e.g. ``geometry_msgs/msg/PoseStamped``.
    :returns: The root .msg text followed by each dependency block.
    :raises MessageTypeError: If the type or one of its dependencies has no .msg file.
    """
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise MessageTypeError(type_name, "maximum recursion depth resolving its definition")
        text = _msg_text(name)
        out = [text]
        for dep in msg_dependencies(text, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                out.append("\n" + DELIMITER + f"MSG: {dep}\n" + append(dep, depth - 1))
        return "".join(out)

    return append(type_name, 50)


@functools.cache
def type_hash(type_name: str) -> str:
    """
    Return the RIHS01 type description hash of a type from its generated ``.json`` file.

    :param type_name: Full type name, e.g. ``sensor_msgs/msg/JointState``.
    :returns: ``RIHS01_`` plus 64 hex digits, or the empty string when the file is missing.
    """
    package, namespace, name = split_type(type_name)
    try:
        path = interface_file(type_name, ".json")
    except MessageTypeError:
        return ""
    full = f"{package}/{namespace}/{name}"
    for entry in json.loads(path.read_text(encoding="utf-8")).get("type_hashes", []):
        if entry.get("type_name") == full:
            return str(entry.get("hash_string", ""))
    return ""


def message_class(type_name: str) -> type:
    """
    Import the generated Python class of a message type.

    ``rosidl_runtime_py`` is not shipped in the PyPI ROS wheels, so this replaces its
    ``get_message``.

    :param type_name: ``pkg/msg/Type``.
    :returns: The rosidl-generated class, usable with rclpy (de)serialization and publishers.
    :raises MessageTypeError: If the package or the class cannot be imported.
    """
    package, namespace, name = split_type(type_name)
    try:
        module = importlib.import_module(f"{package}.{namespace}")
        return getattr(module, name)
    except (ImportError, AttributeError) as err:
        raise MessageTypeError(
            type_name, f"cannot import {package}.{namespace}.{name}: {err}") from err
