"""Linters as tests: pyflakes rules (unused or undefined names), syntax errors, 99-column lines."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_ruff_finds_nothing():
    proc = subprocess.run([sys.executable, "-m", "ruff", "check", "--select", "F,E9,E501",
                           "--line-length", "99", "--output-format", "concise",
                           "spacemanip_ros", "test", "benchmarks", "launch", "setup.py"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
