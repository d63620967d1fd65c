"""
ROS packaging: ``colcon build`` of a copy of the package in a temporary workspace installs the
three node executables, the package manifest and the ament resource index marker.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys


ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COPY = ("setup.py", "setup.cfg", "package.xml", "resource", "spacemanip_ros", "config", "launch")


def test_colcon_build_installs_executables(tmp_path) -> None:
    colcon = shutil.which("colcon", path=os.path.dirname(sys.executable))
    assert colcon, "colcon not installed (requirements.txt: colcon-core, colcon-ros, ...)"
    src = tmp_path / "ws" / "src" / "spacemanip_ros"
    src.mkdir(parents=True)
    for name in COPY:
        path = os.path.join(ROOT, name)
        if os.path.isdir(path):
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        elif os.path.exists(path):
            shutil.copy2(path, src / name)
    ws = tmp_path / "ws"
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep
               + os.environ.get("PATH", ""))
    proc = subprocess.run([colcon, "build", "--event-handlers", "console_direct-"],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    install = ws / "install" / "spacemanip_ros"
    for exe in ("simulator", "trajectory", "controller"):
        path = install / "lib" / "spacemanip_ros" / exe
        assert path.is_file() and os.access(path, os.X_OK), f"missing executable {path}"
    assert (install / "share" / "spacemanip_ros" / "package.xml").is_file()
    marker = install / "share" / "ament_index" / "resource_index" / "packages" / "spacemanip_ros"
    assert marker.is_file(), f"missing ament resource index marker {marker}"
    assert (install / "share" / "spacemanip_ros" / "config" / "params" / "trapezoid.yaml"
            ).is_file()
