"""
The tiers of the test suite: one folder of ``test/`` each (the one place that declares them).

``test/conftest.py`` gives every test the marker of its folder's tier (``-m unit`` selects the
same tests as ``test/unit``) and ``test/unit/test_suite_layout.py`` checks the tree against
:data:`TIERS`: every test module in exactly one tier folder, none at the top of ``test/``, and
the harness only in :data:`SUPPORT_FOLDER`. ``dds`` (starts ROS 2 processes over DDS) and
``slow`` (a long run) are markers across the tiers (``setup.cfg``); a ``unit`` test is never
``dds``.
"""

from __future__ import annotations

import os

from support_paths import TEST

#: Tier folder -> what its tests run (the marker's description).
TIERS = {
    "unit": "tier unit (test/unit/, mirrors the package) - in the pytest process: formulas, "
            "files, bags without DDS, lint; a child process only where no DDS is involved "
            "(--help, ruff, Dask workers); never dds",
    "integration": "tier integration (test/integration/) - ROS 2 child processes over real DDS "
                   "on this machine: the nodes, the recorder, replay, run_scenario",
    "system": "tier system (test/system/) - the product end to end: faults (kill, disk full), "
              "two hosts, the colcon build, the README's commands, the MuJoCo example, the "
              "paper's section 10 and the safe law's acceptance on closed loops",
}
#: The folder of the harness: support modules, child-process scripts (no test modules).
SUPPORT_FOLDER = "support"
#: Tiers whose tests may start DDS child processes (marked ``dds``).
DDS_TIERS = ("integration", "system")


def tier_of(path: str) -> str | None:
    """Return the tier of the file at ``path`` (its first folder under ``test/``), or None."""
    rel = os.path.relpath(os.path.abspath(path), TEST)
    top = rel.split(os.sep)[0]
    return top if top in TIERS and rel != top else None
