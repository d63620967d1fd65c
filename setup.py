"""ament_python setup of spacemanip_ros (colcon build, ros2 run) — also pip-installable."""

import glob
import os

from setuptools import find_packages, setup

PACKAGE = "spacemanip_ros"


def tree(folder: str) -> list:
    """data_files entries installing ``folder`` under share/<package>/, keeping sub-folders."""
    out = {}
    for path in glob.glob(os.path.join(folder, "**", "*"), recursive=True):
        if os.path.isfile(path):
            out.setdefault(os.path.join("share", PACKAGE, os.path.dirname(path)), []).append(path)
    return sorted(out.items())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        *tree("config"),
        *tree("launch"),
    ],
    install_requires=["setuptools", "numpy", "scipy", "pyyaml", "mcap", "mcap-ros2-support"],
    extras_require={"plots": ["matplotlib"]},
    zip_safe=True,
    maintainer="spacemanip_ros maintainers",
    maintainer_email="maintainers@spacemanip-ros.invalid",
    description="Full-pose SE(3) workspace control of free-floating space manipulators.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "simulator = spacemanip_ros.nodes.simulator:main",
            "trajectory = spacemanip_ros.nodes.trajectory:main",
            "controller = spacemanip_ros.nodes.controller:main",
            "recorder = spacemanip_ros.bag.recorder:main",
            "run_scenario = spacemanip_ros.tools.run_scenario:main",
            "offline = spacemanip_ros.tools.offline:main",
            "report = spacemanip_ros.tools.report:main",
            "replay = spacemanip_ros.bag.replay:main",
            "bag_recover = spacemanip_ros.bag.recover:main",
            "resimulate = spacemanip_ros.bag.resimulate:main",
        ],
    },
)
