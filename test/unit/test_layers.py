"""
The package's layers import only downwards: core <- nodes <- bag <- tools.

The package root (``spacemanip_ros/__init__.py``, the Python API) is core: it imports no node,
bag or tool module, so ``import spacemanip_ros`` never loads ROS or the campaign engine.

And core never imports rclpy (it must run on a machine without ROS). Fast: parses the sources,
imports nothing of ROS.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys

import pytest
from support_paths import ROOT

PKG = os.path.join(ROOT, "spacemanip_ros")
LAYERS = ("core", "nodes", "bag", "tools")  # each may import only the ones before it
#: ROS client modules core must not need (ament_index_python, a pure file lookup, is allowed).
ROS_MODULES = ("rclpy", "rosidl_runtime_py", "launch", "launch_ros")


def _modules() -> list[tuple[str, str]]:
    """Return ``(dotted name, path)`` of every module of the package."""
    out = []
    for dirpath, _, files in os.walk(PKG):
        for f in sorted(files):
            if f.endswith(".py"):
                path = os.path.join(dirpath, f)
                rel = os.path.relpath(path, ROOT)[:-3].replace(os.sep, ".")
                out.append((rel.removesuffix(".__init__"), path))
    return out


def imports_of(module: str, path: str) -> set[str]:
    """Return every absolute module name ``module`` imports (any depth, relative resolved)."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), path)
    package = module if path.endswith("__init__.py") else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            out.add(name)
            out.update(f"{name}.{a.name}" for a in node.names)  # "from . import x"
    return out


def _layer(module: str) -> str | None:
    """Return the layer of a package module; the package root re-exports core, so it is core."""
    parts = module.split(".")
    if module == "spacemanip_ros":
        return "core"
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def test_imports_resolve_to_real_modules():
    """Guard for the checker itself: relative imports resolve to modules that exist."""
    known = {m for m, _ in _modules()}
    for module, path in _modules():
        for name in imports_of(module, path):
            if name.startswith("spacemanip_ros.") and _layer(name):
                head = ".".join(name.split(".")[:3])
                assert head in known, f"{module}: import {name} resolves to nothing"


@pytest.mark.parametrize("module,path", _modules(), ids=[m for m, _ in _modules()])
def test_layers_import_only_downwards(module, path):
    layer = _layer(module)
    if layer is None:
        return
    allowed = LAYERS[:LAYERS.index(layer) + 1]
    for name in imports_of(module, path):
        target = _layer(name) if name.startswith("spacemanip_ros.") else None
        assert target is None or target in allowed, \
            f"{module} ({layer}) imports {name} ({target}): layers are {' <- '.join(LAYERS)}"
        if layer == "core":
            assert name.split(".")[0] not in ROS_MODULES, f"{module} imports {name}"


def test_core_and_report_run_without_rclpy():
    """Importing every core module and the offline report loads no ROS module at run time."""
    core = [m for m, _ in _modules() if _layer(m) == "core"] + ["spacemanip_ros.tools.report"]
    code = ("import sys, importlib\n"
            f"for m in {core!r}: importlib.import_module(m)\n"
            f"bad = [m for m in sys.modules if m.split('.')[0] in {ROS_MODULES!r}]\n"
            "print(', '.join(bad)); sys.exit(1 if bad else 0)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr + proc.stdout


#: The nodes' runtime logic without ROS (tested in process): none of them imports rclpy or a
#: node module that does.
ROS_FREE_NODE_MODULES = ("stepping", "answers", "node_config", "setup_model", "sim_run")
#: Size limits of the node layer: a node class owns its ROS entities, converts messages and
#: calls the logic classes; the logic lives in ROS-free modules.
NODE_CLASS_MAX_LINES = 250
NODES_MODULE_MAX_LINES = 350
NODE_BASES = {"Node", "LifecycleNode"}


def _nodes_modules() -> list[tuple[str, str]]:
    return [(m, p) for m, p in _modules() if m.startswith("spacemanip_ros.nodes.")]


@pytest.mark.parametrize("name", ROS_FREE_NODE_MODULES)
def test_node_logic_modules_import_no_ros(name):
    module = f"spacemanip_ros.nodes.{name}"
    path = os.path.join(PKG, "nodes", f"{name}.py")
    for imported in imports_of(module, path):
        assert imported.split(".")[0] not in ROS_MODULES, f"{module} imports {imported}"
        if imported.startswith("spacemanip_ros.nodes."):
            assert imported.split(".")[2] in ROS_FREE_NODE_MODULES, \
                f"{module} imports {imported}, which is not ROS-free"


def test_node_classes_and_nodes_modules_stay_small():
    too_long, classes = [], 0
    for module, path in _nodes_modules():
        with open(path, encoding="utf-8") as f:
            text = f.read()
        lines = len(text.splitlines())
        if lines > NODES_MODULE_MAX_LINES:
            too_long.append(f"{module}: {lines} lines (at most {NODES_MODULE_MAX_LINES})")
        for node in ast.parse(text, path).body:
            bases = {b.id if isinstance(b, ast.Name) else getattr(b, "attr", "")
                     for b in getattr(node, "bases", [])}
            if isinstance(node, ast.ClassDef) and bases & NODE_BASES:
                classes += 1
                length = node.end_lineno - node.lineno + 1
                if length > NODE_CLASS_MAX_LINES:
                    too_long.append(f"{module}.{node.name}: {length} lines (at most "
                                    f"{NODE_CLASS_MAX_LINES}): move its logic to a ROS-free "
                                    "class (CONTRIBUTING.md, 'Adding a node feature')")
    assert classes >= 3, "the checker found no node classes"  # guard for the checker itself
    assert not too_long, "\n".join(too_long)
