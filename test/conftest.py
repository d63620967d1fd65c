"""
Shared fixtures and the suite's rules: tiers, the paper's robot, domain ids, compiled kernels.

The tiers are the folders ``unit/``, ``integration/`` and ``system/`` (declared once, in
``support/support_tiers.py``): each test gets its tier's marker from its folder. ``dds`` (the
test starts ROS 2 processes over DDS) and ``slow`` are markers across the tiers (``setup.cfg``):
every ``dds`` test gets the compiled kernels (compiled once per session before the first DDS
test starts node processes) and is retried :data:`DDS_RERUNS` times (default none).

``test/support/`` (the harness) and the repository root are on ``sys.path`` (set here), so tests
import their helpers by module name from the support modules (``support_*.py``; a test module is
never imported by another, ``unit/test_suite_layout.py`` checks it): ``from support_nodes import
node, Probe``. The DDS environment of the pytest process (localhost only) is set here too,
before any test module imports rclpy.
"""

from __future__ import annotations

import os
import sys

# Test modules import rclpy and message packages at top level (the pytest process never starts
# DDS itself; its child processes get their own environment from support_nodes.dds_env):
# keep DDS on this machine anyway, set before pytest imports any test module.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", "150")

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SUPPORT = os.path.join(HERE, "support")
ROOT = os.path.dirname(HERE)
for _path in (ROOT, SUPPORT):
    if _path not in sys.path:
        sys.path.insert(0, _path)

import support_domains  # noqa: E402
import support_paths  # noqa: E402
from support_domains import new_domain  # noqa: E402
from support_tiers import TIERS, tier_of  # noqa: E402

import spacemanip_ros as sm  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def scratch_under_basetemp(tmp_path_factory) -> None:
    """
    Put the tests' log and scratch folders under pytest's base temporary directory.

    ``support_paths.scratch_dir`` makes them there; pytest prunes it to the last three runs, so
    a run leaves no folders in the system's temporary folder (it left ~130 per run there).
    """
    support_paths.SCRATCH_ROOT = str(tmp_path_factory.mktemp("scratch"))


@pytest.fixture(scope="session")
def robot():
    """Return the paper's robot (Table 2 masses)."""
    return sm.load_robot()


@pytest.fixture(scope="session")
def robot_true():
    """Return the paper's plant (Table 3 true masses)."""
    return sm.load_robot(masses="table3")


@pytest.fixture
def domain() -> int:
    """Return a DDS domain id of this test's own (``support_domains``: assigned, not picked)."""
    return new_domain()


@pytest.fixture(scope="module")
def module_domain() -> int:
    """Return one DDS domain id for a module's shared rig (module-scoped fixtures)."""
    return new_domain()


@pytest.fixture(scope="session")
def compiled_kernels() -> None:
    """
    Compile (or load from numba's cache) the fast path once, before the first node process.

    Once per session: node processes then load the cached kernels instead of each compiling
    them. Only DDS tests request it (the in-process tests compile lazily, where they need it).
    """
    robot = sm.load_robot()
    ctrl = sm.WorkspaceController(robot, 60.0, 15.0, 10.0)
    phi = np.zeros(robot.n_dof)
    phi[8], phi[9] = 1.0, -1.5
    ctrl.step(phi, np.zeros(robot.n_dof), sm.Reference(sm.forward_kinematics(robot, phi),
                                                       np.zeros(6), np.zeros(6)))
    sm.Plant(robot, phi, np.zeros(robot.n_dof)).step(np.zeros(robot.n_arm), 0.01)


#: Retries of a failed DDS process test (pytest-rerunfailures; each retry is reported as RERUN).
#: None by default: every flake found was fixed at its cause, and the suite passed 10 runs in a
#: row without retries (docs/faults.md). ``SPACEMANIP_DDS_RERUNS=N`` turns N retries on, a
#: safety net for a machine whose load the tests' bounds do not foresee (an unknown CI).
DDS_RERUNS = int(os.environ.get("SPACEMANIP_DDS_RERUNS", "0"))


def pytest_configure(config) -> None:
    """Declare a marker per tier (``support_tiers.TIERS``: ``-m unit`` is ``test/unit``)."""
    for tier, description in TIERS.items():
        config.addinivalue_line("markers", f"{tier}: {description}")


def pytest_collection_modifyitems(items) -> None:
    """
    Mark every test with its tier (from its folder).

    Every DDS test uses :func:`compiled_kernels` and is retried DDS_RERUNS times (default 0).
    """
    for item in items:
        tier = tier_of(str(item.path))
        if tier is not None:
            item.add_marker(tier)
        if item.get_closest_marker("dds") is None:
            continue
        if "compiled_kernels" not in getattr(item, "fixturenames", ["compiled_kernels"]):
            item.fixturenames.append("compiled_kernels")  # resolved by name at setup
        if DDS_RERUNS:
            item.add_marker(pytest.mark.flaky(reruns=DDS_RERUNS, reruns_delay=1))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item) -> None:
    """Tell ``support_domains`` the tier of the test about to run (before its fixtures)."""
    support_domains.RUNNING_DDS_TEST = item.get_closest_marker("dds") is not None

