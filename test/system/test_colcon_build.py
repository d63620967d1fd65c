"""
ROS packaging: ``colcon build`` of a copy of the package installs what ``ros2 run`` needs.

Built in a temporary workspace, it installs every console script of setup.py as an executable
``ros2 run`` finds (``lib/<package>/<name>``), each of which starts from the install alone
(``--help`` exits 0), the package manifest, the ament resource index marker and the params
files; and it compiles the numba kernels into the install (cold start: the first ``ros2 run``
loads them instead of compiling).
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys

import pytest
from console_scripts import ROOT, console_scripts

COPY = ("setup.py", "setup.cfg", "package.xml", "resource", "spacemanip_ros", "config", "launch")


def colcon_build(ws) -> None:
    """Copy the package into ``ws/src`` (no caches) and ``colcon build`` it."""
    colcon = shutil.which("colcon", path=os.path.dirname(sys.executable))
    assert colcon, "colcon not installed (requirements.txt: colcon-core, colcon-ros, ...)"
    src = ws / "src" / "spacemanip_ros"
    src.mkdir(parents=True)
    for name in COPY:
        path = os.path.join(ROOT, name)
        if os.path.isdir(path):
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        elif os.path.exists(path):
            shutil.copy2(path, src / name)
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep
               + os.environ.get("PATH", ""))
    env.pop("SPACEMANIP_NO_PRECOMPILE", None)
    proc = subprocess.run([colcon, "build", "--event-handlers", "console_direct-"],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]


def install_env(install, domain: int) -> dict:
    """Environment of a process using only the install (what sourcing its setup.bash gives)."""
    site = next(install.glob("lib/python3*/site-packages"))
    env = dict(os.environ, PYTHONPATH=str(site), ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               AMENT_PREFIX_PATH=os.pathsep.join(
                   filter(None, [str(install), os.environ.get("AMENT_PREFIX_PATH")])))
    return env


@pytest.mark.slow
def test_colcon_build_installs_every_console_script(tmp_path, domain: int) -> None:
    ws = tmp_path / "ws"
    colcon_build(ws)
    install = ws / "install" / "spacemanip_ros"
    env = install_env(install, domain)
    for name in sorted(console_scripts()):
        path = install / "lib" / "spacemanip_ros" / name
        assert path.is_file() and os.access(path, os.X_OK), f"missing executable {path}"
        proc = subprocess.run([str(path), "--help"], cwd=tmp_path, env=env, capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 0, f"installed {name} --help: exit {proc.returncode}\n" \
            + proc.stderr[-3000:]
        assert "usage:" in proc.stdout.lower(), f"installed {name} --help:\n{proc.stdout}"
    assert (install / "share" / "spacemanip_ros" / "package.xml").is_file()
    marker = install / "share" / "ament_index" / "resource_index" / "packages" / "spacemanip_ros"
    assert marker.is_file(), f"missing ament resource index marker {marker}"
    for params in os.listdir(os.path.join(ROOT, "config", "params")):
        assert (install / "share" / "spacemanip_ros" / "config" / "params" / params).is_file()
    if importlib.util.find_spec("numba") is not None:
        cached = {p.name.split(".")[0] for p in install.rglob("__pycache__/*.nbi")}
        assert {"fast_numba", "control_numba"} <= cached, \
            f"the build did not precompile the numba kernels (cache files of {sorted(cached)})"
