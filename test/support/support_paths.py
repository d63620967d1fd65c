"""
Where things are: the repository, the test tree, the harness and the test data.

Every path a test or a support module needs is built from these (never from a test module's own
``__file__``, whose depth depends on its tier folder).
"""

from __future__ import annotations

import os

#: ``test/support/``: the harness (this folder; on ``sys.path``, set by ``test/conftest.py``).
SUPPORT = os.path.dirname(os.path.abspath(__file__))
#: ``test/``: the root of the test tree (the tier folders, ``conftest.py``, ``data/``).
TEST = os.path.dirname(SUPPORT)
#: The repository root (``setup.py``, ``config/``, ``bags/``, ``README.md``).
ROOT = os.path.dirname(TEST)
#: ``test/data/``: fixed inputs of the tests (the paper's excerpt, recorded arrays).
DATA = os.path.join(TEST, "data")
