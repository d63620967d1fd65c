"""Linters as tests: ``ruff check`` with the project's rule set (ruff.toml, pinned ruff)."""

import glob
import os
import subprocess
import sys
import tomllib

from support_paths import ROOT

SCRIPTS = sorted(os.path.relpath(p, ROOT)
                 for p in glob.glob(os.path.join(ROOT, "scripts", "*.py")))
TARGETS = ["spacemanip_ros", "test", "benchmarks", "examples", "launch", "setup.py", *SCRIPTS]


def test_ruff_finds_nothing():
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--config",
                           os.path.join(ROOT, "ruff.toml"), "--no-cache", "--output-format",
                           "concise", *TARGETS],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_ruff_configuration_keeps_the_rule_set():
    # The gate is ruff.toml: it must keep selecting the rule families the project relies on.
    with open(os.path.join(ROOT, "ruff.toml"), "rb") as f:
        lint = tomllib.load(f)["lint"]
    families = {"F", "E", "W", "I", "B", "UP", "N", "D", "SIM", "C4", "PLC0415", "RUF100"}
    assert families <= set(lint["select"]), families - set(lint["select"])
    assert lint["pydocstyle"]["convention"] == "pep257"
