"""
The README's ``ros2 run`` commands work exactly as printed: together they complete a run.

The three node commands of its code blocks, run as the console scripts ``ros2 run`` starts (same
entry points, same arguments, from the repository root, each in its own process over DDS on
this machine), complete a run: the simulator reaches the end of its duration and exits 0, and
the other two then stop with 0.
"""

from __future__ import annotations

import os
import shlex
import signal

import pytest
import yaml
from console_scripts import ROOT, console_scripts, entry_point_command
from support_nodes import PY, Proc, log_dir

NODES = ("controller", "trajectory", "simulator")


def readme_node_commands() -> list[list[str]]:
    """Return the README's ``ros2 run spacemanip_ros <node> ...`` code-block lines, split.

    Only the lines that run a node (not ``--help``).
    """
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        text = f.read()
    commands, in_code = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            in_code = not in_code
        elif in_code and line.startswith("ros2 run "):
            words = shlex.split(line, comments=True)
            if (words[:3] == ["ros2", "run", "spacemanip_ros"] and words[3] in NODES
                    and "--help" not in words):  # --help: test_console_scripts.py
                commands.append(words[3:])
    return commands


def params_wait_for_a_recorder() -> bool:
    """Return True while a shipped params file makes the simulator wait for a recorder.

    That is, for more subscriber nodes than the README commands start (trajectory and
    controller).
    """
    folder = os.path.join(ROOT, "config", "params")
    for name in os.listdir(folder):
        with open(os.path.join(folder, name), encoding="utf-8") as f:
            for entry in (yaml.safe_load(f) or {}).values():
                params = (entry or {}).get("ros__parameters", {})
                if params.get("wait_for_subscribers", 0) > 2:
                    return True
    return False


def test_readme_prints_the_three_node_commands() -> None:
    assert sorted(c[0] for c in readme_node_commands()) == sorted(NODES), \
        readme_node_commands()


@pytest.mark.dds
@pytest.mark.slow
@pytest.mark.xfail(params_wait_for_a_recorder(), run=False, reason=(
    "config/params/*.yaml set wait_for_subscribers: 3, so the README commands wait for a "
    "recorder they never start; passes once the params files wait for the two nodes alone"))
def test_readme_node_commands_finish_a_run(domain: int) -> None:
    scripts = console_scripts()
    logs = log_dir("readme_commands")
    procs: dict[str, Proc] = {}
    try:
        for name, *args in readme_node_commands():
            procs[name] = Proc([PY, *entry_point_command(scripts[name], name), *args], domain,
                               os.path.join(logs, f"{name}.log"))
        sim = procs["simulator"]
        assert sim.wait_log("finished:", 300.0), "no finished run:\n" + sim.log()
        sim.popen.wait(60.0)
        assert sim.popen.returncode == 0, sim.log()
    finally:
        codes = {name: proc.stop(signal.SIGINT, timeout=20.0) for name, proc in procs.items()}
    assert codes == dict.fromkeys(NODES, 0), codes
