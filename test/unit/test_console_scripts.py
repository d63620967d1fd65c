"""
Every console script of setup.py starts: ``--help`` exits 0 and prints a usage line.

This happens without starting ROS (no DDS traffic, no rclpy context left initialized); the node
executables print their parameters. One child process runs every ``--help`` (one interpreter
start-up, not 13).
"""

from __future__ import annotations

import os

import pytest
from console_scripts import ROOT, console_scripts, help_outputs

SCRIPTS = console_scripts()
NODES = ("simulator", "trajectory", "controller")


def test_setup_declares_the_node_executables() -> None:
    for name in NODES:
        assert SCRIPTS.get(name) == f"spacemanip_ros.nodes.{name}:main", SCRIPTS


@pytest.fixture(scope="module")
def helps(module_domain: int) -> dict[str, dict]:
    """Run ``--help`` of every console script and of ``python -m`` for each node, in one child."""
    # --help starts no ROS; should a script start it anyway, its DDS stays on this machine.
    env = dict(os.environ, PYTHONPATH=ROOT, ROS_DOMAIN_ID=str(module_domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    commands = {name: (name, spec) for name, spec in SCRIPTS.items()}
    commands.update({f"-m {name}": (name, f"spacemanip_ros.nodes.{name}") for name in NODES})
    return help_outputs(commands, env)


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_console_script_help_exits_0(helps: dict, name: str) -> None:
    run = helps[name]
    assert run["code"] == 0, f"{name} --help: exit {run['code']}\n{run['stderr']}"
    assert "usage:" in run["stdout"].lower(), f"{name} --help printed no usage:\n{run['stdout']}"
    assert "Traceback" not in run["stderr"], run["stderr"]
    assert not run["ros_started"], f"{name} --help initialized rclpy"


@pytest.mark.parametrize("name", NODES)
def test_node_help_lists_its_parameters(helps: dict, name: str) -> None:
    run = helps[f"-m {name}"]
    assert run["code"] == 0, run["stderr"]
    assert run["params"], f"{name}: no PARAMS table"
    for param in run["params"]:
        assert f"\n  {param} (" in run["stdout"], f"{name} --help lacks parameter {param}"
