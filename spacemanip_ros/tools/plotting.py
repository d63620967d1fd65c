"""Optional matplotlib for the report figures (the ``plots`` extra): import and saving."""

from __future__ import annotations

import os
from types import ModuleType


def pyplot() -> ModuleType | None:
    """Return ``matplotlib.pyplot`` on the non-interactive Agg backend, or None if missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def save(fig: object, out_dir: str, name: str, paths: list[str]) -> None:
    """Write ``fig`` as ``out_dir/name`` (tight layout, 90 dpi), close it, append the path."""
    import matplotlib.pyplot as plt

    path = os.path.join(out_dir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    paths.append(path)
