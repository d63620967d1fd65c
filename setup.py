"""ament_python setup of spacemanip_ros (colcon build, ros2 run) — also pip-installable."""

import glob
import os
import subprocess
import sys

from setuptools import find_packages, setup
from setuptools.command.install import install

PACKAGE = "spacemanip_ros"


def tree(folder: str) -> list:
    """data_files entries installing ``folder`` under share/<package>/, keeping sub-folders."""
    out = {}
    for path in glob.glob(os.path.join(folder, "**", "*"), recursive=True):
        if os.path.isfile(path):
            out.setdefault(os.path.join("share", PACKAGE, os.path.dirname(path)), []).append(path)
    return sorted(out.items())


def _prepend(path: str, variable: str) -> str:
    """Return the search-path variable ``variable`` with ``path`` first."""
    return os.pathsep.join([path, *filter(None, [os.environ.get(variable)])])


class InstallPrecompiled(install):
    """
    ``setup.py install`` (what ``colcon build`` runs), then the numba kernels precompiled.

    After the install, the kernels of the installed copy are compiled into its ``__pycache__``
    (``spacemanip_ros.tools.precompile``), so the first ``ros2 run`` loads them instead of
    compiling for 20-60 s. Skipped for staged installs (a wheel build: the files are not at
    their final place) and with SPACEMANIP_NO_PRECOMPILE=1. A failed precompile only warns: the
    kernels are then compiled on first use.
    """

    def run(self) -> None:
        """Install, then precompile the installed kernels (see the class docstring)."""
        super().run()
        if self.root or os.environ.get("SPACEMANIP_NO_PRECOMPILE") == "1":
            return
        env = dict(os.environ, PYTHONPATH=_prepend(self.install_lib, "PYTHONPATH"),
                   AMENT_PREFIX_PATH=_prepend(self.install_data, "AMENT_PREFIX_PATH"))
        proc = subprocess.run([sys.executable, "-m", f"{PACKAGE}.tools.precompile"], env=env,
                              cwd=self.install_lib, check=False)
        if proc.returncode != 0:
            print(f"warning: precompile failed (status {proc.returncode}): the numba kernels "
                  "will be compiled on first use", file=sys.stderr)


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
    # numba: the compiled fast path (without it core/fast.py falls back to numpy, slower).
    install_requires=["setuptools", "numpy", "scipy", "pyyaml", "numba", "mcap",
                      "mcap-ros2-support"],
    extras_require={"plots": ["matplotlib"]},
    zip_safe=True,
    maintainer="spacemanip_ros maintainers",
    maintainer_email="maintainers@spacemanip-ros.invalid",
    description="Full-pose SE(3) workspace control of free-floating space manipulators.",
    license="Apache-2.0",
    tests_require=["pytest"],
    cmdclass={"install": InstallPrecompiled},
    entry_points={
        "console_scripts": [
            "simulator = spacemanip_ros.nodes.simulator:main",
            "trajectory = spacemanip_ros.nodes.trajectory:main",
            "controller = spacemanip_ros.nodes.controller:main",
            "recorder = spacemanip_ros.bag.recorder:main",
            "run_scenario = spacemanip_ros.tools.run_scenario:main",
            "campaign = spacemanip_ros.tools.campaign:main",
            "report = spacemanip_ros.tools.report:main",
            "replay = spacemanip_ros.bag.replay:main",
            "bag_recover = spacemanip_ros.bag.recover:main",
            "resimulate = spacemanip_ros.tools.resimulate:main",
        ],
    },
)
