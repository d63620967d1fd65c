"""
Layout of the test suite: helpers in support modules, DDS domain ids assigned.

A test module (``test_*.py``) is imported by pytest only; what two test modules share lives in a
support module (``support_*.py``, ``conftest.py``, ``console_scripts.py``, ``faulty_nodes.py``)
that both import. Checked on the source with ``ast``: an ``import``, a ``from ... import``, or an
``importlib`` load of a file ``test_*.py`` from any module of ``test/``. A DDS domain id is
never a literal: it comes from ``support_domains`` (the ``domain``/``module_domain`` fixtures).
"""

from __future__ import annotations

import ast
import glob
import os
import re

import pytest
import support_domains
import support_nodes

HERE = os.path.dirname(os.path.abspath(__file__))
MODULES = sorted(glob.glob(os.path.join(HERE, "*.py")))
TEST_MODULE = re.compile(r"test_\w+$")
TEST_FILE = re.compile(r"(^|/)test_\w+\.py$")


def imported_test_modules(path: str) -> list[str]:
    """Return ``line: what`` for each import of a test module in the file at ``path``."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), filename=path)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""] if node.level == 0 else []
        elif isinstance(node, ast.Call):  # importlib.import_module / spec_from_file_location
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name not in ("import_module", "spec_from_file_location", "run_path"):
                continue
            names = [a.value for a in node.args if isinstance(a, ast.Constant)
                     and isinstance(a.value, str)
                     and (TEST_MODULE.match(a.value) or TEST_FILE.search(a.value))]
        else:
            continue
        found += [f"{node.lineno}: {n}" for n in names
                  if TEST_MODULE.match(n.split(".")[0]) or TEST_FILE.search(n)]
    return sorted(found, key=lambda s: int(s.split(":")[0]))


def test_the_check_sees_each_kind_of_import(tmp_path) -> None:
    path = tmp_path / "sample.py"
    path.write_text("import test_a as sup\nfrom test_b import x\nimport support_c\n"
                    "from support_d import test_e\nimport importlib\n"
                    "importlib.import_module('test_f')\n"
                    "importlib.util.spec_from_file_location('m', 'test/test_g.py')\n")
    assert imported_test_modules(str(path)) == [
        "1: test_a", "2: test_b", "6: test_f", "7: test/test_g.py"]


@pytest.mark.parametrize("path", MODULES, ids=os.path.basename)
def test_no_module_imports_a_test_module(path: str) -> None:
    found = imported_test_modules(path)
    assert not found, (f"{os.path.basename(path)} imports test modules (move what they share "
                       f"into a support_*.py module): {found}")


def test_support_modules_hold_no_tests() -> None:
    # pytest collects test_*.py only: a test function in a support module would never run.
    for path in MODULES:
        if not os.path.basename(path).startswith("support_"):
            continue
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read(), filename=path)
        tests = [n.name for n in tree.body
                 if isinstance(n, ast.FunctionDef | ast.ClassDef)
                 and n.name.lower().startswith("test")]
        assert not tests, f"{os.path.basename(path)} defines tests pytest never runs: {tests}"


#: Calls that take a domain id, and the position of that argument.
DOMAIN_ARG = {"Probe": 0, "node": 1, "Proc": 1, "dds_env": 0}


def literal_domains(path: str) -> list[str]:
    """Return ``line: call`` for each domain id given as a literal in the file at ``path``."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), filename=path)
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
        args = list(node.args)
        if name in DOMAIN_ARG and len(args) > DOMAIN_ARG[name]:
            args = [args[DOMAIN_ARG[name]]]
        else:
            args = []
        args += [k.value for k in node.keywords if k.arg in ("domain_id", "ROS_DOMAIN_ID")]
        if any(isinstance(a, ast.Constant) for a in args):
            found.append(f"{node.lineno}: {name}")
    return found


def test_the_domain_check_sees_literals(tmp_path) -> None:
    path = tmp_path / "sample.py"
    path.write_text("Probe(104, d, [])\nnode('controller', domain, d)\n"
                    "node('controller', 128, d)\ndict(os.environ, ROS_DOMAIN_ID='134')\n"
                    "dds_env(domain_id=107)\n")
    assert literal_domains(str(path)) == ["1: Probe", "3: node", "4: dict", "5: dds_env"]


@pytest.mark.parametrize("path", MODULES, ids=os.path.basename)
def test_no_hand_picked_domain_ids(path: str) -> None:
    found = literal_domains(path)
    assert not found, (f"{os.path.basename(path)} picks DDS domain ids by hand (use the "
                       f"domain/module_domain fixture or support_domains.new_domain): {found}")


def test_assigned_domains_are_distinct_and_in_range(monkeypatch) -> None:
    pool = support_domains.DomainPool(*support_domains._block())  # as the session's, not it
    ids = [pool.next() for _ in range(support_domains.SPAN)]
    assert len(set(ids)) == support_domains.SPAN  # a whole round before any id repeats
    assert min(ids) == support_domains.LOW == 101 and max(ids) == support_domains.HIGH == 199
    # pytest-xdist: each worker of a run takes its own block, the blocks do not overlap.
    blocks = []
    for k in range(3):
        monkeypatch.setenv("PYTEST_XDIST_TESTRUNUID", "run-1")
        monkeypatch.setenv("PYTEST_XDIST_WORKER", f"gw{k}")
        monkeypatch.setenv("PYTEST_XDIST_WORKER_COUNT", "3")
        start, length = support_domains._block()
        blocks.append({(start + i) % support_domains.SPAN for i in range(length)})
    assert all(len(b) == support_domains.SPAN // 3 for b in blocks)
    assert not (blocks[0] & blocks[1] or blocks[1] & blocks[2] or blocks[0] & blocks[2])


def test_a_dds_child_needs_the_dds_marker() -> None:
    # This test is in the in-process tier: dds_env refuses it a DDS environment.
    assert support_domains.RUNNING_DDS_TEST is False
    with pytest.raises(AssertionError, match="marked dds"):
        support_nodes.dds_env(support_domains.LOW)
