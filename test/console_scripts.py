"""
The console scripts declared in setup.py (no tests here).

They are read from its ``entry_points`` with ``ast``, so the tests check exactly what
``colcon build`` and ``pip`` install.
"""

from __future__ import annotations

import ast
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def console_scripts() -> dict[str, str]:
    """Return ``{name: "module:function"}`` of setup.py's ``console_scripts``."""
    with open(os.path.join(ROOT, "setup.py"), encoding="utf-8") as f:
        tree = ast.parse(f.read())
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, "id", "") == "setup":
            for kw in call.keywords:
                if kw.arg == "entry_points":
                    specs = ast.literal_eval(kw.value)["console_scripts"]
                    return dict((s.strip() for s in spec.split("=", 1)) for spec in specs)
    raise AssertionError("setup.py: no setup(entry_points={'console_scripts': [...]})")


def entry_point_command(spec: str, name: str) -> list[str]:
    """Return the argv prefix running ``module:function`` as console script ``name`` would."""
    module, func = spec.split(":")
    code = (f"import sys; sys.argv[0] = {name!r}; from {module} import {func}; "
            f"sys.exit({func}())")
    return ["-c", code]
