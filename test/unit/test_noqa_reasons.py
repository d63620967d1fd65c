"""
Lint exemptions in the package say what they exempt and why.

A ``noqa`` names its rule codes and gives its reason on the line (``# noqa: SIM115 - closed by
close()``). A module whose design needs a rule off (its deliberate lazy imports, the paper's
symbols) says so once in ``ruff.toml``'s ``[lint.per-file-ignores]``, with its reason there, so
the package keeps few line-level exemptions. Unused ones fail ``ruff check`` itself (RUF100).
"""

from __future__ import annotations

import os
import re

import support_paths

ROOT = support_paths.ROOT
#: Line-level exemptions allowed in the package; past this a repeated one belongs in ruff.toml.
MAX_NOQA = 15
NOQA = re.compile(r"#\s*noqa\b(.*)$", re.I)
WITH_REASON = re.compile(r"^: [A-Z]+[0-9]+(, [A-Z]+[0-9]+)* - \S")


def _noqa_lines() -> list[tuple[str, int, str]]:
    found = []
    for dirpath, _, files in os.walk(os.path.join(ROOT, "spacemanip_ros")):
        for name in sorted(files):
            if name.endswith(".py"):
                path = os.path.join(dirpath, name)
                with open(path, encoding="utf-8") as f:
                    for number, line in enumerate(f, 1):
                        match = NOQA.search(line)
                        if match:
                            found.append((os.path.relpath(path, ROOT), number, match.group(1)))
    return found


def test_every_noqa_names_its_rule_and_reason() -> None:
    bad = [f"{path}:{number}: noqa{rest}" for path, number, rest in _noqa_lines()
           if not WITH_REASON.match(rest)]
    assert not bad, "write '# noqa: RULE - reason':\n" + "\n".join(bad)


def test_few_line_level_exemptions() -> None:
    lines = _noqa_lines()
    assert len(lines) <= MAX_NOQA, (
        f"{len(lines)} noqa in spacemanip_ros (at most {MAX_NOQA}): state a module's deliberate "
        "exemption once in ruff.toml [lint.per-file-ignores] with its reason")
