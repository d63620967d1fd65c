"""
The machine a benchmark ran on, for its first line (imports no part of the package).

A benchmark that measures another checkout (``bench_campaign.py --vs``) imports this, not
``bench_dynamics``: importing the package before the checkout's path is set would measure this
tree's package under the other's name.
"""

from __future__ import annotations

import os
import platform

import numpy as np
import scipy


def machine() -> str:
    """Return the CPU model, core count and library versions."""
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f
                       if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        import numba  # noqa: PLC0415 - optional: reported as "not installed"

        numba_version = numba.__version__
    except ImportError:
        numba_version = "not installed"
    return (f"cpu: {cpu}, {os.cpu_count()} logical cores\n"
            f"python {platform.python_version()}, numpy {np.__version__}, "
            f"scipy {scipy.__version__}, numba {numba_version}")
