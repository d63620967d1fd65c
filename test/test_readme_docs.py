"""
Issue 10 item 13: the README says what is published and refers only to documents that exist.

- the ``/controller/telemetry`` label order in the README is the order the controller
  publishes (``t`` then :data:`TELEMETRY_FIELDS`);
- every referenced document (``docs/*.md``, ``UPPERCASE.md``) in the README, the package
  sources and the shipped configuration exists in the repository.
"""

from __future__ import annotations

import os
import re

from spacemanip_ros.core.control import TELEMETRY_FIELDS

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _readme() -> str:
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        return f.read()


def test_readme_telemetry_labels_in_published_order() -> None:
    text = _readme()
    item = re.search(r"- `/controller/telemetry`: `layout\.dim` labels(.*?)\(one dim", text,
                     re.S)
    assert item, "README lists the telemetry labels"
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
    assert not missing, missing
