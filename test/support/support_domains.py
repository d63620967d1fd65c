"""
DDS domain ids of the tests: assigned, never hand-picked (a support module, not a test module).

Each test that starts ROS 2 processes asks for its own ``ROS_DOMAIN_ID``: the ``domain``
fixture (one id per test, a rerun gets a fresh one), the ``module_domain`` fixture (one id per
module, for a module-scoped rig) or :func:`new_domain` (a second rig alive beside the module's
first, where one fixture cannot give two ids). The rule:

- ids come from :data:`LOW`..:data:`HIGH` (101–199: ROS allows 0–232 on Linux; 0 is the default
  domain, and ``scripts/ros_env.sh`` gives a shell one of 1–100, so the nodes of a main job or
  a shell beside a running suite never meet a test's; the pytest process itself never joins
  DDS);
- within one run ids are handed out in turn, so no two tests share a domain until a process has
  used its whole block (all 99 in a serial run; with pytest-xdist each worker's share; the whole
  suite uses about 70): :func:`new_domain` warns when a process starts its block again;
- a run starts at an offset derived from its process id (with pytest-xdist: from the run's
  uid, and each worker takes its own block of the range), so two concurrent runs (two clones
  on one machine) start apart and are unlikely to meet on one id at the same time.
"""

from __future__ import annotations

import itertools
import os
import warnings
import zlib

#: The range the tests' domain ids come from (inclusive).
LOW, HIGH = 101, 199
SPAN = HIGH - LOW + 1


def _block() -> tuple[int, int]:
    """Return ``(first offset, length)`` of this process's block of the range."""
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID") or str(os.getpid())
    start = zlib.crc32(run.encode()) % SPAN
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if not worker.startswith("gw"):
        return start, SPAN
    count = max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")))
    length = max(1, SPAN // count)
    return start + int(worker[2:]) % count * length, length


class DomainPool:
    """Ids handed out in turn from one block of the range: ``length`` ids from offset ``start``."""

    def __init__(self, start: int, length: int) -> None:
        self._start, self.length = start, length
        self._counter = itertools.count()

    def next(self) -> int:
        """Return the next id of the block (after ``length`` ids it starts again)."""
        return LOW + (self._start + next(self._counter) % self.length) % SPAN


#: This process's pool (one per pytest process, a session counter).
POOL = DomainPool(*_block())
#: The ids handed out in this run so far, in order.
ASSIGNED: list[int] = []
#: Whether the test being set up or run is marked ``dds`` (conftest.py sets it per test; None
#: outside a test). ``support_nodes.dds_env`` refuses a DDS child to a test of another tier.
RUNNING_DDS_TEST: bool | None = None


def new_domain() -> int:
    """Return the next domain id of this run (the next in its block of LOW..HIGH)."""
    domain = POOL.next()
    ASSIGNED.append(domain)
    if len(ASSIGNED) == POOL.length + 1:
        warnings.warn(f"{len(ASSIGNED)} DDS domain ids assigned in this process, more than its "
                      f"block of {POOL.length}: ids are reused from here on (support_domains.py)",
                      stacklevel=2)
    return domain
