"""
package.xml declares what the code uses, with keys rosdep can resolve.

Every ROS package imported by the package or its launch file is an ``exec_depend``; every other
key is one of rosdistro's; every ``install_requires`` of setup.py has its rosdep key.
"""

from __future__ import annotations

import ast
import os
import re
import xml.etree.ElementTree as ET

from console_scripts import ROOT

#: Non-ROS rosdep keys checked by hand in ros/rosdistro's rosdep/python.yaml (commit 8468e88,
#: 2026-08-22): apt keys python3-*, and the pip key mcap-ros2-support (it installs mcap).
ROSDEP_KEYS = {"python3-numpy", "python3-scipy", "python3-yaml", "python3-numba",
               "python3-pytest", "mcap-ros2-support"}
#: setup.py install_requires -> the rosdep key that provides it.
PIP_TO_ROSDEP = {"numpy": "python3-numpy", "scipy": "python3-scipy", "pyyaml": "python3-yaml",
                 "numba": "python3-numba", "mcap": "mcap-ros2-support",
                 "mcap-ros2-support": "mcap-ros2-support"}
#: ROS packages that are not message packages but are imported.
ROS_PYTHON = {"rclpy", "launch", "launch_ros", "ament_index_python"}


def manifest() -> ET.Element:
    """Return the parsed package.xml."""
    return ET.parse(os.path.join(ROOT, "package.xml")).getroot()


def deps(tag: str) -> set[str]:
    """Return the names of package.xml's ``<tag>`` entries."""
    return {e.text.strip() for e in manifest().iter(tag)}


def imported_ros_packages() -> set[str]:
    """Return the ROS packages imported anywhere under spacemanip_ros/ and launch/."""
    found = set()
    for top in ("spacemanip_ros", "launch"):
        for folder, _, files in os.walk(os.path.join(ROOT, top)):
            for name in files:
                if not name.endswith(".py"):
                    continue
                with open(os.path.join(folder, name), encoding="utf-8") as f:
                    tree = ast.parse(f.read())
                for n in ast.walk(tree):
                    mods = ([a.name for a in n.names] if isinstance(n, ast.Import) else
                            [n.module] if isinstance(n, ast.ImportFrom) and n.module
                            and n.level == 0 else [])
                    for mod in mods:
                        pkg = mod.split(".")[0]
                        if pkg in ROS_PYTHON or re.search(r"_(msgs|srvs|interfaces)$", pkg):
                            found.add(pkg)
    return found


def test_every_imported_ros_package_is_an_exec_depend() -> None:
    imported = imported_ros_packages()
    assert {"rclpy", "std_msgs", "rcl_interfaces", "builtin_interfaces"} <= imported
    missing = imported - deps("exec_depend")
    assert not missing, f"package.xml lacks <exec_depend> for {sorted(missing)}"


def test_non_ros_keys_are_rosdistro_keys() -> None:
    for key in deps("exec_depend") | deps("test_depend") | deps("depend"):
        if key.startswith("python3-") or "-" in key:
            assert key in ROSDEP_KEYS, f"package.xml: '{key}' is not a rosdep key we checked"


def test_every_install_requirement_has_its_rosdep_key() -> None:
    with open(os.path.join(ROOT, "setup.py"), encoding="utf-8") as f:
        tree = ast.parse(f.read())
    reqs = next(ast.literal_eval(kw.value) for n in ast.walk(tree) if isinstance(n, ast.Call)
                for kw in n.keywords if kw.arg == "install_requires")
    assert "numba" in reqs, "the fast path needs numba: declare it"
    for req in reqs:
        if req == "setuptools":
            continue
        assert PIP_TO_ROSDEP.get(req) in deps("exec_depend"), \
            f"setup.py requires {req}: package.xml needs {PIP_TO_ROSDEP.get(req, '?')}"
