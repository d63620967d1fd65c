"""
Layout of the test suite: tier folders, helpers in support modules, DDS domain ids assigned.

The tiers are folders (``support_tiers.TIERS``): every test module (``test_*.py``) lives in
exactly one of ``unit/``, ``integration/``, ``system/`` (at any depth below it), none at the top
of ``test/``; the harness (support modules, child-process scripts) lives in ``support/`` only,
beside the one root ``conftest.py``. A test module is imported by pytest only; what two test
modules share lives in a support module (``support/``) that both import. Checked on the source
with ``ast``: an ``import``, a ``from ... import``, or an ``importlib`` load of a file
``test_*.py`` from any module of ``test/``. A DDS domain id is never a literal: it comes from
``support_domains`` (the ``domain``/``module_domain`` fixtures). A ``unit`` test starts no DDS
process: no ``dds`` marker, no call of the harness's process starters (``Proc``, ``Probe``,
``node``, ``dds_env``, the bag peers) outside a ``pytest.raises`` that expects the refusal.
"""

from __future__ import annotations

import ast
import glob
import os
import re
import subprocess
import warnings

import pytest
import support_domains
import support_nodes
from support_paths import ROOT, TEST
from support_tiers import DDS_TIERS, SUPPORT_FOLDER, TIERS, tier_of

#: Every Python file of the test tree (support modules, conftest, test modules of every tier).
MODULES = sorted(p for p in glob.glob(os.path.join(TEST, "**", "*.py"), recursive=True)
                 if "__pycache__" not in p)
TEST_MODULES = [p for p in MODULES if os.path.basename(p).startswith("test_")]
TEST_MODULE = re.compile(r"test_\w+$")
TEST_FILE = re.compile(r"(^|/)test_\w+\.py$")


def _rel(path: str) -> str:
    """Return ``path`` relative to ``test/`` (the test ids)."""
    return os.path.relpath(path, TEST)


def layout_errors(paths: list[str]) -> list[str]:
    """Return what is out of place among the files ``paths`` of the test tree."""
    errors = []
    for path in paths:
        rel, name = _rel(path), os.path.basename(path)
        parts = rel.split(os.sep)
        if name.startswith("test_"):
            if len(parts) == 1:
                errors.append(f"{rel}: a test module at the top of test/ (put it in "
                              f"{', '.join(f'{t}/' for t in TIERS)}: CONTRIBUTING.md, Tests)")
            elif tier_of(path) is None:
                errors.append(f"{rel}: a test module outside the tier folders {sorted(TIERS)}")
            elif any(p in TIERS or p == SUPPORT_FOLDER for p in parts[1:-1]):
                errors.append(f"{rel}: a tier or support folder inside the tier {parts[0]}/ "
                              "(a test module is in exactly one tier)")
        elif rel == "conftest.py":
            continue
        elif name == "conftest.py":
            errors.append(f"{rel}: one conftest.py, at the top of test/ (shared fixtures)")
        elif parts[0] != SUPPORT_FOLDER or len(parts) != 2:
            errors.append(f"{rel}: support code outside test/{SUPPORT_FOLDER}/")
    return errors


def test_the_layout_check_sees_each_misplaced_file() -> None:
    paths = [os.path.join(TEST, *p.split("/")) for p in (
        "conftest.py", "support/support_x.py", "unit/core/test_a.py", "system/test_b.py",
        "test_top.py", "misc/test_c.py", "unit/system/test_d.py", "unit/conftest.py",
        "unit/support_e.py", "support/deep/support_f.py")]
    assert [e.split(":")[0] for e in layout_errors(paths)] == [
        "test_top.py", "misc/test_c.py", "unit/system/test_d.py", "unit/conftest.py",
        "unit/support_e.py", "support/deep/support_f.py"]


def test_every_test_module_is_in_one_tier_and_support_code_in_support() -> None:
    assert TEST_MODULES, f"no test modules found under {TEST}"
    errors = layout_errors(MODULES)
    assert not errors, "test/ layout (support_tiers.py):\n" + "\n".join(errors)


def test_every_tier_has_tests() -> None:
    tiers = {tier_of(p) for p in TEST_MODULES} - {None}
    assert tiers == set(TIERS), f"tiers without test modules: {set(TIERS) - tiers}"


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


@pytest.mark.parametrize("path", MODULES, ids=_rel)
def test_no_module_imports_a_test_module(path: str) -> None:
    found = imported_test_modules(path)
    assert not found, (f"{_rel(path)} imports test modules (move what they share into a "
                       f"support module, test/{SUPPORT_FOLDER}/): {found}")


def test_support_modules_hold_no_tests() -> None:
    # pytest collects test_*.py only: a test function in a support module would never run.
    support = [p for p in MODULES if _rel(p).split(os.sep)[0] == SUPPORT_FOLDER]
    assert support, f"no support modules in test/{SUPPORT_FOLDER}/"
    for path in support:
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read(), filename=path)
        tests = [n.name for n in tree.body
                 if isinstance(n, ast.FunctionDef | ast.ClassDef)
                 and n.name.lower().startswith("test")]
        assert not tests, f"{_rel(path)} defines tests pytest never runs: {tests}"


#: Calls that take a domain id, and the position of that argument.
DOMAIN_ARG = {"Probe": 0, "node": 1, "Proc": 1, "dds_env": 0, "publisher": 0,
              "run_replay": 1}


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


@pytest.mark.parametrize("path", MODULES, ids=_rel)
def test_no_hand_picked_domain_ids(path: str) -> None:
    found = literal_domains(path)
    assert not found, (f"{_rel(path)} picks DDS domain ids by hand (use the "
                       f"domain/module_domain fixture or support_domains.new_domain): {found}")


#: The harness's calls that start a DDS child process (or give one its environment), by module.
DDS_STARTERS = {"support_nodes": {"Proc", "Probe", "node", "dds_env"},
                "support_bag_peers": {"publisher", "run_replay"}}


def _expects_refusal(node: ast.AST) -> bool:
    """Whether ``node`` is a ``with pytest.raises(...)`` block (a starter expected to refuse)."""
    return isinstance(node, ast.With) and any(
        isinstance(i.context_expr, ast.Call) and isinstance(i.context_expr.func, ast.Attribute)
        and i.context_expr.func.attr == "raises" for i in node.items)


def dds_uses(path: str) -> list[str]:
    """
    Return ``line: what`` for each way the module at ``path`` starts DDS processes.

    The ``dds`` marker (``pytest.mark.dds``, on a test or in ``pytestmark``), and each call of a
    :data:`DDS_STARTERS` name imported from its module (``from support_nodes import Proc``,
    ``support_nodes.Proc``, an alias), except inside a ``pytest.raises`` block.
    """
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), filename=path)
    names, modules = {}, {}  # local name -> starter; local module name -> support module
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module in DDS_STARTERS:
            names.update({a.asname or a.name: a.name for a in node.names
                          if a.name in DDS_STARTERS[node.module]})
        elif isinstance(node, ast.Import):
            modules.update({a.asname or a.name: a.name for a in node.names
                            if a.name in DDS_STARTERS})
    skip = {id(n) for w in ast.walk(tree) if _expects_refusal(w) for n in ast.walk(w)}
    found = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Attribute) and node.attr == "dds" and (
                isinstance(node.value, ast.Attribute) and node.value.attr == "mark"):
            found.append(f"{node.lineno}: the dds marker")
        elif isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name) and func.id in names:
                found.append(f"{node.lineno}: {names[func.id]}")
            elif isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name):
                module = modules.get(func.value.id)
                if module and func.attr in DDS_STARTERS[module]:
                    found.append(f"{node.lineno}: {module}.{func.attr}")
    return sorted(found, key=lambda s: int(s.split(":")[0]))


def test_the_dds_check_sees_each_way_to_start_dds(tmp_path) -> None:
    path = tmp_path / "sample.py"
    path.write_text("import pytest\nimport support_nodes as sn\nfrom support_nodes import "
                    "Probe as P, log_dir\nfrom support_bag_peers import publisher\n"
                    "pytestmark = pytest.mark.dds\n@pytest.mark.dds\ndef test_a(): pass\n"
                    "P(domain, [])\nsn.node('controller', domain, d)\npublisher(domain, 3, [])\n"
                    "log_dir('x')\nsn.log_dir('x')\nwith pytest.raises(AssertionError):\n"
                    "    sn.dds_env(domain)\nsn.dds_env(domain)\n")
    assert dds_uses(str(path)) == [
        "5: the dds marker", "6: the dds marker", "8: Probe", "9: support_nodes.node",
        "10: publisher", "15: support_nodes.dds_env"]


@pytest.mark.parametrize("path", [p for p in TEST_MODULES if tier_of(p) not in DDS_TIERS],
                         ids=_rel)
def test_a_unit_test_starts_no_dds_process(path: str) -> None:
    found = dds_uses(path)
    assert not found, (f"{_rel(path)} starts DDS processes: move it to "
                       f"{' or '.join(f'test/{t}/' for t in DDS_TIERS)} ({found})")


def test_assigned_domains_are_distinct_and_in_range(monkeypatch) -> None:
    for name in ("PYTEST_XDIST_TESTRUNUID", "PYTEST_XDIST_WORKER", "PYTEST_XDIST_WORKER_COUNT"):
        monkeypatch.delenv(name, raising=False)  # a serial run's block (this run may be xdist's)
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


def test_a_process_past_its_block_of_domains_is_warned_once(monkeypatch) -> None:
    monkeypatch.setattr(support_domains, "POOL", support_domains.DomainPool(0, 2))
    monkeypatch.setattr(support_domains, "ASSIGNED", [])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ids = [support_domains.new_domain() for _ in range(4)]
    assert ids == [101, 102, 101, 102]
    assert [str(w.message) for w in caught] == [
        "3 DDS domain ids assigned in this process, more than its block of 2: ids are reused "
        "from here on (support_domains.py)"]


def test_a_shell_domain_never_meets_the_tests_domains() -> None:
    # scripts/ros_env.sh gives each shell its own ROS_DOMAIN_ID (from its pid); a main job
    # beside a running suite on one of 101-199 received a test's messages (a 10.2.2 run 3.4 m
    # off). 40 shells, 40 pids: every id in 1-100, none of the tests'.
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    script = os.path.join(ROOT, "scripts", "ros_env.sh")
    loop = f'for i in $(seq 40); do bash -c \'source "{script}"; echo $ROS_DOMAIN_ID\'; done'
    ids = [int(x) for x in subprocess.run(["bash", "-c", loop], env=env, capture_output=True,
                                          text=True, check=True).stdout.split()]
    assert len(ids) == 40 and len(set(ids)) > 1, ids
    assert all(1 <= i <= 100 for i in ids), ids
    assert not [i for i in ids if support_domains.LOW <= i <= support_domains.HIGH]


def test_a_dds_child_needs_the_dds_marker() -> None:
    # This test is in the in-process tier: dds_env refuses it a DDS environment.
    assert support_domains.RUNNING_DDS_TEST is False
    with pytest.raises(AssertionError, match="marked dds"):
        support_nodes.dds_env(support_domains.LOW)
