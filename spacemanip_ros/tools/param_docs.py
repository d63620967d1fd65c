"""
Write ``docs/parameters.md``, the parameter reference, from the nodes' parameter tables.

``python -m spacemanip_ros.tools.param_docs`` regenerates it; ``--check`` only compares and
exits 1 when the file differs (``test/unit/tools/test_parameter_docs.py`` does the same). The
tables are the ones each node executable's ``--help`` prints
(:func:`spacemanip_ros.nodes.process.usage`): the ``PARAMS`` list its ``main()`` passes to
``run_node`` (``nodes/param_tables.py``), and its module docstring's first paragraph;
``frame_prefix``'s default is shown as a node without a namespace has it.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any

from ..core.robot import PACKAGE_DIR
from ..nodes import controller, simulator, trajectory
from ..nodes.params import Param

#: The node executables in the order of the reference: (name, module holding ``PARAMS``).
NODES = (("simulator", simulator), ("trajectory", trajectory), ("controller", controller))
#: The generated file, in the source tree.
OUTPUT = os.path.join(os.path.dirname(PACKAGE_DIR), "docs", "parameters.md")
#: The command that regenerates :data:`OUTPUT` (said by ``--check`` and the test).
COMMAND = ".venv/bin/python -m spacemanip_ros.tools.param_docs"

HEADER = f"""\
# Parameter reference

<!-- Generated from the nodes' parameter tables; do not edit by hand. Regenerate with
     {COMMAND}
     (test/unit/tools/test_parameter_docs.py fails when this file differs from the tables). -->

Every parameter of the three node executables, from the same tables that declare them (and
that `ros2 run spacemanip_ros <node> --help` prints). How the scenario and the parameters
combine, and how run-time sets are validated: [nodes.md](nodes.md#parameters).

- **default**: *unset* means declared without a value (`ros2 param get` says "not set"): a
  set value wins, else the scenario's, else the fallback the description names.
- **range**: inclusive bounds of a number, or the allowed strings; a value outside is refused
  with a message naming the parameter and the value.
- **run time**: *settable* parameters accept `ros2 param set` while the node runs (used from
  the next step; the simulator's initial state at the next `~/reset` or configure); *read-only*
  ones need a restart (or a lifecycle re-configure).
- Float parameters take integers too (`-p kp:=60`), and a float-list parameter a scalar (a
  list of one).
"""


def _markdown(rst: str) -> str:
    """Return a docstring paragraph as one markdown line (``x`` and :role:`x` as code)."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", rst.replace("``", "`"))
    return " ".join(text.split())


def _cell(text: str) -> str:
    """Return ``text`` safe inside a markdown table cell (``|`` and HTML brackets escaped)."""
    return text.replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;")


def _value(value: Any) -> str:
    """Return a parameter value as written in a ``--params-file`` (YAML)."""
    if isinstance(value, bool):
        return "`true`" if value else "`false`"
    if isinstance(value, str):
        return f"`{value}`" if value else '`""`'
    return f"`{value!r}`"


def default_text(p: Param) -> str:
    """Return the default column: the value, or *unset*."""
    return "*unset*" if p.default is None else _value(p.default)


def range_text(p: Param) -> str:
    """Return the range column: ``[low, high]``, the choices, or empty."""
    if p.choices:
        return ", ".join(f"`{c}`" for c in p.choices)
    if p.low is None and p.high is None:
        return ""
    low = "-inf" if p.low is None else f"{p.low:g}" if isinstance(p.low, float) else str(p.low)
    high = "inf" if p.high is None else f"{p.high:g}" if isinstance(p.high, float) \
        else str(p.high)
    return f"[{low}, {high}]"


def table(params: Sequence[Param]) -> list[str]:
    """Return the markdown table rows of one node's parameters."""
    rows = ["| name | type | default | range | run time | description |",
            "|---|---|---|---|---|---|"]
    for p in params:
        rows.append(f"| `{p.name}` | {p.ptype().name.lower()} | {default_text(p)} | "
                    f"{range_text(p)} | {'read-only' if p.read_only else 'settable'} | "
                    f"{_cell(p.description)} |")
    return rows


def node_params(module: ModuleType) -> list[Param]:
    """Return every parameter a node module's node declares (its ``PARAMS``)."""
    return list(module.PARAMS)


def render() -> str:
    """Return the text of ``docs/parameters.md``."""
    lines = [HEADER]
    lines.append("Nodes: " + " · ".join(f"[{name}](#{name})" for name, _ in NODES) + "\n")
    for name, module in NODES:
        summary = (module.__doc__ or "").strip().split("\n\n")[0]
        lines += [f"## {name}", "", _cell(_markdown(summary)), "", *table(node_params(module)), ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Write (or with ``--check`` compare) the parameter reference; return the exit status."""
    ap = argparse.ArgumentParser(prog="python -m spacemanip_ros.tools.param_docs",
                                 description=__doc__.strip().split("\n\n")[0])
    ap.add_argument("--output", default=OUTPUT, help="file to write (default: %(default)s)")
    ap.add_argument("--check", action="store_true",
                    help="compare only; exit 1 with a diff when the file differs")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        try:
            with open(args.output, encoding="utf-8") as f:
                current = f.read()
        except FileNotFoundError:
            current = ""
        if current != text:
            sys.stdout.writelines(difflib.unified_diff(
                current.splitlines(True), text.splitlines(True), args.output, "generated"))
            print(f"{args.output} is stale: regenerate it with `{COMMAND}`")
            return 1
        return 0
    with open(args.output, "w", encoding="utf-8") as f:
        f.write(text)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
