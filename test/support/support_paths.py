"""
Where things are: the repository, the test tree, the harness and the test data.

Every path a test or a support module needs is built from these (never from a test module's own
``__file__``, whose depth depends on its tier folder).
"""

from __future__ import annotations

import os
import tempfile

#: ``test/support/``: the harness (this folder; on ``sys.path``, set by ``test/conftest.py``).
SUPPORT = os.path.dirname(os.path.abspath(__file__))
#: ``test/``: the root of the test tree (the tier folders, ``conftest.py``, ``data/``).
TEST = os.path.dirname(SUPPORT)
#: The repository root (``setup.py``, ``config/``, ``bags/``, ``README.md``).
ROOT = os.path.dirname(TEST)
#: ``test/data/``: fixed inputs of the tests (the paper's excerpt, recorded arrays).
DATA = os.path.join(TEST, "data")
#: Where :func:`scratch_dir` makes its folders: set by ``test/conftest.py`` to a folder under
#: pytest's base temporary directory (pytest keeps the last three runs' and removes older ones);
#: None (outside pytest, e.g. a benchmark using the harness): the system's temporary folder.
SCRATCH_ROOT: str | None = None


def scratch_dir(prefix: str) -> str:
    """Return a fresh folder for one test's files and its processes' logs (kept after it)."""
    return tempfile.mkdtemp(prefix=prefix, dir=SCRATCH_ROOT)
