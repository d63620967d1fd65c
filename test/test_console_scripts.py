"""
Every console script of setup.py starts: ``--help`` exits 0 and prints a usage line.

This happens without starting ROS (no DDS traffic); the node executables print their
parameters.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from console_scripts import ROOT, console_scripts, entry_point_command

SCRIPTS = console_scripts()
#: --help starts no ROS; should a script start it anyway, its DDS stays on this machine.
ENV = dict(os.environ, PYTHONPATH=ROOT, ROS_DOMAIN_ID="134",
           ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def test_setup_declares_the_node_executables() -> None:
    for name in ("simulator", "trajectory", "controller"):
        assert SCRIPTS.get(name) == f"spacemanip_ros.nodes.{name}:main", SCRIPTS


@pytest.mark.parametrize("name", sorted(SCRIPTS))
def test_console_script_help_exits_0(name: str) -> None:
    proc = subprocess.run([sys.executable, *entry_point_command(SCRIPTS[name], name), "--help"],
                          cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"{name} --help: exit {proc.returncode}\n{proc.stderr}"
    assert "usage:" in proc.stdout.lower(), f"{name} --help printed no usage:\n{proc.stdout}"
    assert "Traceback" not in proc.stderr, proc.stderr


@pytest.mark.parametrize("name", ("simulator", "trajectory", "controller"))
def test_node_help_lists_its_parameters(name: str) -> None:
    listing = subprocess.run(  # the node module is imported in a child, not in the test process
        [sys.executable, "-c", f"import json; from spacemanip_ros.nodes.{name} import PARAMS; "
         "print(json.dumps([p.name for p in PARAMS]))"],
        cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120, check=True)
    proc = subprocess.run([sys.executable, "-m", f"spacemanip_ros.nodes.{name}", "--help"],
                          cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    for param in json.loads(listing.stdout):
        assert f"\n  {param} (" in proc.stdout, f"{name} --help lacks parameter {param}"
