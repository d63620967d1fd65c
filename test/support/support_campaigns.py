"""
Campaign-test helpers (a support module, not a test module).

The duration of the short test campaigns, result tables compared value by value, and a file
written from text (dispersion files, scenario files).
"""

from __future__ import annotations

import math
import os

#: Simulated seconds of the short test campaigns.
SHORT = 0.3


def tables_equal(a: list[dict], b: list[dict]) -> bool:
    """Rows equal value by value (NaN equal to NaN), same count, same columns."""
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        if list(x) != list(y):
            return False
        for k in x:
            same = x[k] == y[k] or (isinstance(x[k], float) and math.isnan(x[k])
                                    and math.isnan(y[k]))
            if not same:
                return False
    return True


def write(tmp_path, name: str, text: str) -> str:
    """Write ``text`` to the file ``name`` in the folder ``tmp_path``; return its path."""
    path = os.path.join(tmp_path, name)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path
