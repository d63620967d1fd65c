"""
Every relative link of the README and the documentation reaches a file, and its anchor a heading.

Markdown links ``[text](path#anchor)`` in ``README.md``, ``CONTRIBUTING.md``, ``CHANGELOG.md``
and every page under ``docs/`` (``docs/studies/`` included) are resolved from the page's own
folder; an anchor must be the GitHub slug of a heading of the target page. A page moved or a
heading renamed without following its links fails here, naming page, link and what is missing.
"""

from __future__ import annotations

import glob
import os
import re

import support_paths

ROOT = support_paths.ROOT
LINK = re.compile(r"\]\(([^)\s]+)\)")
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$")
FENCE = re.compile(r"^\s*(```|~~~)")


def _pages() -> list[str]:
    pages = [os.path.join(ROOT, name) for name in ("README.md", "CONTRIBUTING.md", "CHANGELOG.md")]
    return pages + sorted(glob.glob(os.path.join(ROOT, "docs", "**", "*.md"), recursive=True))


def _lines_outside_code(path: str) -> list[str]:
    with open(path, encoding="utf-8") as f:
        lines, fenced = [], False
        for line in f:
            if FENCE.match(line):
                fenced = not fenced
            elif not fenced:
                lines.append(line.rstrip("\n"))
    return lines


def slug(heading: str) -> str:
    """Return GitHub's anchor of a heading: lower case, punctuation dropped, spaces as ``-``."""
    text = re.sub(r"`|\*\*|\[([^\]]*)\]\([^)]*\)", r"\1", heading).lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: str) -> set[str]:
    """Return the anchors of a markdown page's headings (repeats numbered as GitHub does)."""
    seen: dict[str, int] = {}
    found = set()
    for line in _lines_outside_code(path):
        match = HEADING.match(line)
        if match:
            base = slug(match.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            found.add(base if n == 0 else f"{base}-{n}")
    return found


def test_relative_links_reach_files_and_headings() -> None:
    broken = []
    for page in _pages():
        for line in _lines_outside_code(page):
            for target in LINK.findall(line):
                if re.match(r"[a-z]+:", target):  # http:, https:, mailto:
                    continue
                path, _, anchor = target.partition("#")
                full = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path \
                    else page
                where = f"{os.path.relpath(page, ROOT)}: ({target})"
                if not os.path.exists(full):
                    broken.append(f"{where}: no file {os.path.relpath(full, ROOT)}")
                elif anchor and full.endswith(".md") and anchor not in anchors(full):
                    broken.append(f"{where}: no heading with anchor #{anchor}")
    assert not broken, "\n".join(broken)


def test_slug_is_githubs() -> None:
    assert slug("Measured (`benchmarks/campaign_nullspace.py`, offline, this machine)") == \
        "measured-benchmarkscampaign_nullspacepy-offline-this-machine"
    assert slug("Cold start: kernels compiled at build and set-up") == \
        "cold-start-kernels-compiled-at-build-and-set-up"
