"""
The parameter reference ``docs/parameters.md`` is what the nodes' parameter tables generate.

A parameter added, renamed, re-ranged or re-described in a node's table without regenerating
the reference fails here, naming the command that regenerates it; and each table's every
parameter has its row (the generator drops none).
"""

from __future__ import annotations

import difflib

from spacemanip_ros.tools import param_docs


def test_parameter_reference_is_generated_from_the_tables() -> None:
    with open(param_docs.OUTPUT, encoding="utf-8") as f:
        current = f.read()
    expected = param_docs.render()
    diff = "".join(difflib.unified_diff(current.splitlines(True), expected.splitlines(True),
                                        "docs/parameters.md", "generated", n=0))
    assert current == expected, (f"docs/parameters.md is stale: regenerate it with "
                                 f"`{param_docs.COMMAND}`\n{diff}")


def test_every_parameter_of_every_node_has_a_row() -> None:
    text = param_docs.render()
    for name, module in param_docs.NODES:
        section = text.split(f"\n## {name}\n", 1)[1].split("\n## ", 1)[0]
        rows = [line.split("|")[1].strip(" `") for line in section.splitlines()
                if line.startswith("| `")]
        assert rows == [p.name for p in param_docs.node_params(module)], name
