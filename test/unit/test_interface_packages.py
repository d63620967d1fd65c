"""
The interface packages no PyPI wheel provides, built by ``scripts/build_interfaces.sh``.

``tf2_msgs`` (``/tf``) and ``composition_interfaces`` (``launch_ros`` imports it when it loads a
Python launch file: without it ``ros2 launch`` fails on the wheels even where the launch
packages are installed). Their definitions must be upstream's, field for field, so the type
names and hashes match real consumers (a component container, tf2).
"""

from __future__ import annotations

import importlib

import pytest

UPSTREAM = {  # ros2/rcl_interfaces (jazzy) composition_interfaces/srv, ros2/geometry2 tf2_msgs
    ("composition_interfaces.srv", "LoadNode"): (
        {"package_name": "string", "plugin_name": "string", "node_name": "string",
         "node_namespace": "string", "log_level": "uint8", "remap_rules": "sequence<string>",
         "parameters": "sequence<rcl_interfaces/Parameter>",
         "extra_arguments": "sequence<rcl_interfaces/Parameter>"},
        {"success": "boolean", "error_message": "string", "full_node_name": "string",
         "unique_id": "uint64"}),
    ("composition_interfaces.srv", "UnloadNode"): (
        {"unique_id": "uint64"}, {"success": "boolean", "error_message": "string"}),
    ("composition_interfaces.srv", "ListNodes"): (
        {}, {"full_node_names": "sequence<string>", "unique_ids": "sequence<uint64>"}),
}


@pytest.mark.parametrize("module, name", list(UPSTREAM))
def test_service_definitions_are_upstreams(module: str, name: str) -> None:
    srv = getattr(importlib.import_module(module), name)
    request, response = UPSTREAM[(module, name)]
    assert srv.Request.get_fields_and_field_types() == request
    assert srv.Response.get_fields_and_field_types() == response


def test_tf_message_is_upstreams() -> None:
    msg = importlib.import_module("tf2_msgs.msg").TFMessage
    assert msg.get_fields_and_field_types() == {
        "transforms": "sequence<geometry_msgs/TransformStamped>"}
