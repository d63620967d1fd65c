"""
The console scripts declared in setup.py, and a runner of their ``--help`` (no tests here).

They are read from its ``entry_points`` with ``ast``, so the tests check exactly what
``colcon build`` and ``pip`` install; :func:`help_outputs` runs several ``--help`` in one child
process.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys

from support_paths import ROOT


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


#: Child program of :func:`help_outputs`: runs ``--help`` of every requested command in this
#: one interpreter and prints one JSON object. A command is ``[argv0, "module:function"]`` (a
#: console script) or ``[argv0, "module"]`` (``python -m module``).
_HELP_CHILD = r"""
import contextlib, importlib, io, json, runpy, sys, traceback, warnings

# runpy warns that a module imported by an earlier command is executed again as __main__.
warnings.filterwarnings("ignore", "'.*' found in sys.modules", RuntimeWarning)
results = {}
for key, (argv0, target) in json.loads(sys.argv[1]).items():
    out, err = io.StringIO(), io.StringIO()
    sys.argv = [argv0, "--help"]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            if ":" in target:
                module, func = target.split(":")
                raise SystemExit(getattr(importlib.import_module(module), func)())
            runpy.run_module(target, run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as exc:
            code = 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 1
        except BaseException:
            traceback.print_exc()
            code = 1
    rclpy = sys.modules.get("rclpy")
    params = getattr(importlib.import_module(target.split(":")[0]), "PARAMS", None)
    results[key] = {"code": code, "stdout": out.getvalue(), "stderr": err.getvalue(),
                    "ros_started": bool(rclpy is not None and rclpy.ok()),
                    "params": None if params is None else [p.name for p in params]}
print(json.dumps(results))
"""


def help_outputs(commands: dict[str, tuple[str, str]], env: dict[str, str]) -> dict[str, dict]:
    """
    Run ``--help`` of several commands in one child Python, from the repository root.

    One interpreter start-up and one import of the package instead of one per command.

    :param commands: ``{key: (argv0, "module:function" or "module")}``; a module with a
        ``PARAMS`` table also reports its parameter names (read in the child: the test
        process never imports rclpy).
    :returns: ``{key: {"code", "stdout", "stderr", "ros_started", "params"}}``; ``ros_started``
        is true when the command left an initialized rclpy context behind.
    """
    proc = subprocess.run([sys.executable, "-c", _HELP_CHILD, json.dumps(commands)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"help child: exit {proc.returncode}\n{proc.stderr}"
    return json.loads(proc.stdout.splitlines()[-1])
