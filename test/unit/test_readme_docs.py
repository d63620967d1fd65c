"""
The README and docs/ say what is published and refer only to documents that exist.

- the ``/controller/telemetry`` label order in ``docs/nodes.md`` is the order the controller
  publishes (``t`` then :data:`TELEMETRY_FIELDS`);
- every referenced document (``docs/*.md``, ``UPPERCASE.md``) in the README, ``docs/*.md``,
  ``CHANGELOG.md``, the package sources and the shipped configuration exists in the repository;
- every test file named (``test/<tier>/.../test_*.py``, ``test/support/...``) in the README,
  CONTRIBUTING.md, ``setup.cfg``, ``docs/*.md``, the package sources, ``benchmarks/`` and
  ``scripts/`` exists (CHANGELOG.md keeps the paths of its time).
"""

from __future__ import annotations

import glob
import os
import re

from support_paths import ROOT

from spacemanip_ros.core.control import TELEMETRY_FIELDS


def _read(relpath: str) -> str:
    with open(os.path.join(ROOT, relpath), encoding="utf-8") as f:
        return f.read()


def _readme() -> str:
    return _read("README.md")


def test_readme_telemetry_labels_in_published_order() -> None:
    text = _read(os.path.join("docs", "nodes.md"))
    item = re.search(r"- `/controller/telemetry`: `layout\.dim` labels(.*?)\(one dim", text,
                     re.S)
    assert item, "docs/nodes.md lists the telemetry labels"
    labels = re.findall(r"`([a-z_]+)`", item.group(1))
    assert labels == ["t", *TELEMETRY_FIELDS], labels


def test_referenced_documents_exist() -> None:
    pattern = re.compile(r"\b(docs/[\w./-]+\.md|[A-Z][A-Z_]+\.md)\b")
    missing = []
    for folder in ("spacemanip_ros", "config", "launch", "scripts", "benchmarks"):
        for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
            for name in files:
                if name.endswith((".py", ".yaml", ".sh", ".urdf")):
                    path = os.path.join(dirpath, name)
                    with open(path, encoding="utf-8") as f:
                        missing += [(path, ref) for ref in pattern.findall(f.read())
                                    if not os.path.exists(os.path.join(ROOT, ref))]
    missing += [("README.md", ref) for ref in pattern.findall(_readme())
                if not os.path.exists(os.path.join(ROOT, ref))]
    docs = sorted(glob.glob(os.path.join(ROOT, "docs", "*.md")))
    for path in [*docs, os.path.join(ROOT, "CHANGELOG.md")]:
        with open(path, encoding="utf-8") as f:
            missing += [(path, ref) for ref in pattern.findall(f.read())
                        if not os.path.exists(os.path.join(ROOT, ref))]
    assert not missing, missing


def test_layout_map_lists_every_module() -> None:
    """The layout map (docs/layout.md, linked from the README) names every module."""
    with open(os.path.join(ROOT, "docs", "layout.md"), encoding="utf-8") as f:
        text = f.read()
    missing = []
    for layer in ("core", "nodes", "bag", "tools"):
        folder = os.path.join(ROOT, "spacemanip_ros", layer)
        missing += [f"{layer}/{f}" for f in sorted(os.listdir(folder))
                    if f.endswith(".py") and f != "__init__.py"
                    and not re.search(rf"^\s+{re.escape(f)}\s", text, re.M)]
    assert not missing, f"docs/layout.md lacks {missing}"


def test_referenced_test_files_exist() -> None:
    """A test or support file named in the docs or the sources exists (the tiers moved them)."""
    pattern = re.compile(r"\btest/[\w/*]+\.py\b")
    paths = [os.path.join(ROOT, p) for p in ("README.md", "CONTRIBUTING.md", "setup.cfg")]
    paths += glob.glob(os.path.join(ROOT, "docs", "*.md"))
    for folder in ("spacemanip_ros", "benchmarks", "scripts"):
        paths += glob.glob(os.path.join(ROOT, folder, "**", "*.py"), recursive=True)
        paths += glob.glob(os.path.join(ROOT, folder, "**", "*.md"), recursive=True)
    missing = []
    for path in sorted(paths):
        with open(path, encoding="utf-8") as f:
            missing += [(os.path.relpath(path, ROOT), ref) for ref in pattern.findall(f.read())
                        if not glob.glob(os.path.join(ROOT, ref))]
    assert not missing, missing
