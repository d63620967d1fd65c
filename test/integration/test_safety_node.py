"""The controller node's ``safety`` and ``guards.*`` parameters, over DDS."""

from __future__ import annotations

import pytest
from support_nodes import log_dir, node

pytestmark = pytest.mark.dds


def _configure_log(domain_id: int, **params: object) -> str:
    proc = node("controller", domain_id, log_dir("safety_node"), scenario="singularity_return",
                **params)
    try:
        proc.wait_log("configure", 60.0)
        proc.wait_log("safety=", 5.0)
        return proc.log()
    finally:
        proc.stop()


def test_safety_parameter_selects_the_law(domain: int):
    assert "safety=on" in _configure_log(domain)  # the scenario's (and the default)
    # YAML reads a bare off as a boolean: a string parameter needs the quotes on the command line
    assert "safety=off" in _configure_log(domain, safety="'off'")


def test_bad_guard_parameter_is_refused_naming_it(domain: int):
    log = _configure_log(domain, **{"guards.joint_damping_max": 0.1})
    assert "configure failed" in log and "joint_damping_max" in log
