"""
Fuzzed files (hypothesis): mutated URDF and scenario YAML into the package's loaders.

Random mutations of the paper arm's URDF go into ``load_robot`` and of the 10.2.1 scenario YAML
into ``load_scenario`` (and on into the controller and plant models it builds).

What must hold: a file is either accepted, giving models whose masses, effort and velocity
limits are finite and positive (so no torque can be unbounded) and a controller; or rejected
with the loader's own error type (``URDFError``, ``ScenarioError``) whose message names the file;
for a YAML mutation of one field the message also names that field's key path. The number of
cases run is printed. The defects the fuzzer found are pinned by explicit tests.
"""

from __future__ import annotations

import functools
import os
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support_numerics import fuzz_budget
from support_paths import scratch_dir

from spacemanip_ros.core.errors import ScenarioError, SpacemanipError, URDFError
from spacemanip_ros.core.robot import config_path, load_robot
from spacemanip_ros.core.scenario import load_scenario

URDF = config_path("robots", "paper_arm.urdf")
SCENARIO = config_path("scenarios", "trapezoid.yaml")
with open(URDF, encoding="utf-8") as _f:
    URDF_TEXT = _f.read()
with open(SCENARIO, encoding="utf-8") as _f:
    SCENARIO_DOC = yaml.safe_load(_f)
CASES = {"urdf": 0, "urdf accepted": 0, "yaml": 0, "yaml accepted": 0, "yaml rejected": 0}
FUZZ = settings(deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
TOKENS = ["nan", "inf", "-inf", "1e308", "-1", "0", "", "abc", "1 2", "1 2 3 4", "1e-300",
          "-0", "0x10", "NaN NaN NaN", "1,2,3"]


def _attributes(root: ET.Element) -> list[tuple[ET.Element, str]]:
    return [(e, k) for e in root.iter() for k in e.attrib]


@st.composite
def urdf_mutations(draw: st.DrawFn) -> tuple[str, str]:
    """(mutated URDF text, what was changed)."""
    kind = draw(st.sampled_from(["attribute", "attribute", "attribute", "remove", "truncate"]))
    if kind == "truncate":
        cut = draw(st.integers(0, len(URDF_TEXT) - 1))
        return URDF_TEXT[:cut], f"truncated at {cut}"
    root = ET.fromstring(URDF_TEXT)
    if kind == "remove":
        parents = [(p, c) for p in root.iter() for c in p]
        parent, child = draw(st.sampled_from(parents))
        parent.remove(child)
        return ET.tostring(root, encoding="unicode"), f"removed <{child.tag}>"
    elem, key = draw(st.sampled_from(_attributes(root)))
    token = draw(st.one_of(st.sampled_from(TOKENS), st.text(max_size=6)))
    elem.set(key, token)
    return ET.tostring(root, encoding="unicode"), f"<{elem.tag} {key}={token!r}>"


@functools.cache
def _work() -> str:
    """Return the module's folder for the mutated files (one per worker, made on first use)."""
    return scratch_dir("spacemanip_fuzz_")


def write(name: str, text: str) -> str:
    path = os.path.join(_work(), name)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)
    return path


@fuzz_budget(full=200, fast=50)
def test_mutated_urdf(examples: int) -> None:
    settings(FUZZ, max_examples=examples)(given(mutation=urdf_mutations())(check_urdf))()


def check_urdf(mutation: tuple[str, str]) -> None:
    """One mutated URDF: accepted with finite positive limits, or a URDFError naming the file."""
    text, what = mutation
    CASES["urdf"] += 1
    path = write("arm.urdf", text)
    try:
        robot = load_robot(path)
    except SpacemanipError as err:
        assert isinstance(err, URDFError) and path in str(err), (what, repr(err))
        return
    CASES["urdf accepted"] += 1
    for name in ("effort_limits", "velocity_limits"):
        limits = np.asarray(getattr(robot, name), dtype=float)
        assert np.isfinite(limits).all() and (limits > 0).all(), (what, name, limits)
    assert (robot.body_D[:, 0, 0] > 0).all(), what


def _leaves(doc: object, prefix: tuple = ()) -> list[tuple]:
    if isinstance(doc, dict):
        return [p for k, v in doc.items() for p in _leaves(v, (*prefix, k))] + (
            [prefix] if prefix else [])
    return [prefix]


VALUES = st.one_of(st.sampled_from([float("nan"), float("inf"), -1.0, 0.0, 1e308, "abc", "",
                                    None, [], [1.0], [1.0, 2.0], {"a": 1}, True, -1e308]),
                   st.floats(allow_nan=True), st.text(max_size=5), st.integers(-5, 5))


@st.composite
def yaml_mutations(draw: st.DrawFn) -> tuple[dict, tuple, str]:
    """(mutated scenario, the key path changed, how)."""
    doc = yaml.safe_load(yaml.safe_dump(SCENARIO_DOC))
    keys = draw(st.sampled_from([p for p in _leaves(doc) if p and p[0] not in
                                 ("name", "description")]))
    parent = doc
    for k in keys[:-1]:
        parent = parent[k]
    if draw(st.integers(0, 3)) == 0:
        del parent[keys[-1]]
        return doc, keys, "removed"
    value = draw(VALUES)
    parent[keys[-1]] = value
    return doc, keys, f"= {value!r}"


def names_key_path(message: str, keys: tuple) -> bool:
    """Return whether the message names the key path ``a.b.c``, or ``a.b`` and ``c``."""
    dotted = ".".join(map(str, keys))
    parent = ".".join(map(str, keys[:-1]))
    return dotted in message or (parent in message and str(keys[-1]) in message)


@fuzz_budget(full=200, fast=50)
def test_mutated_scenario_yaml(examples: int) -> None:
    settings(FUZZ, max_examples=examples)(given(mutation=yaml_mutations())(check_scenario))()


def check_scenario(mutation: tuple[dict, tuple, str]) -> None:
    """Check one mutated scenario: refused naming file and key path, or it runs.

    Refused: a ScenarioError naming the file and the key path. Accepted: its controller and
    plant models are built, with finite positive torque limits.
    """
    doc, keys, how = mutation
    CASES["yaml"] += 1
    path = write("fuzzed.yaml", yaml.safe_dump(doc))
    try:
        scen = load_scenario(path)
    except SpacemanipError as err:
        CASES["yaml rejected"] += 1
        assert isinstance(err, ScenarioError), (keys, how, repr(err))
        assert str(err).startswith(f"{path}: ") and names_key_path(str(err), keys), \
            (keys, how, str(err))
        return
    CASES["yaml accepted"] += 1
    assert scen.make_controller() is not None
    for robot in (scen.controller_robot(), scen.plant_robot()):
        assert np.isfinite(robot.effort_limits).all() and (robot.effort_limits > 0).all()


def test_print_case_counts() -> None:
    """Runs after the fuzzing (pytest keeps file order): how many cases each target got."""
    print("fuzzed files: " + ", ".join(f"{k} {v}" for k, v in CASES.items()))
    assert CASES["yaml"] == 0 or 0 < CASES["yaml rejected"] < CASES["yaml"]
    assert CASES["urdf"] == 0 or 0 < CASES["urdf accepted"] < CASES["urdf"]


# ---- what the fuzzer found, pinned ------------------------------------------------------

def _mutated(keys: tuple, value: object) -> str:
    """Write the 10.2.1 scenario with the value at ``keys`` set (mappings made as needed)."""
    doc = yaml.safe_load(yaml.safe_dump(SCENARIO_DOC))
    parent = doc
    for k in keys[:-1]:
        if not isinstance(parent.get(k), dict):
            parent[k] = {}
        parent = parent[k]
    parent[keys[-1]] = value
    return write("found.yaml", yaml.safe_dump(doc))


FOUND = [
    # Raw TypeError/ValueError/AttributeError escaped load_scenario for these.
    (("controller", "kp"), "abc"), (("controller", "kp"), ""), (("controller", "kp"), {"a": 1}),
    (("controller", "kd"), "VÈÿ¡톽"), (("controller", "ki"), "LPT1"),
    (("initial_state",), 1.0), (("initial_state",), 3), (("initial_state",), []),
    (("initial_state",), "abc"), (("plant",), "abc"), (("plant",), None),
    (("controller", "masses", "link1"), "abc"),
    # Refused without naming the field, or accepted (allow_unsafe_gains "abc" read as true).
    (("robot", "urdf"), None), (("robot", "urdf"), True), (("robot", "urdf"), 1),
    (("robot", "urdf"), float("nan")), (("robot", "urdf"), "robots/none.urdf"),
    (("robot", "output_frame"), "nowhere"), (("controller", "masses", "link1"), -1.0),
    (("controller", "dt"), 1e166), (("controller", "guards", "integral_leak"), 1e9),
    (("controller", "allow_unsafe_gains"), "abc"), (("controller", "dt"), True),
]


@pytest.mark.parametrize("keys, value", FOUND,
                         ids=[f"{'.'.join(k)}={v!r}" for k, v in FOUND])
def test_found_bad_values_give_a_scenario_error(keys: tuple, value: object) -> None:
    """The error names the file, the key path and the value."""
    path = _mutated(keys, value)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and names_key_path(msg, keys), msg
    assert repr(value) in msg, msg


def _without(joint: str, edit: str) -> str:
    """Write the paper arm with one joint's <limit>, or one of its attributes, removed."""
    root = ET.fromstring(URDF_TEXT)
    elem = next(j for j in root.iter("joint") if j.get("name") == joint)
    limit = elem.find("limit")
    if edit == "limit":
        elem.remove(limit)
    elif edit.startswith("type="):
        elem.set("type", edit.removeprefix("type="))
        elem.remove(limit)
    else:
        del limit.attrib[edit]
    return write("limits.urdf", ET.tostring(root, encoding="unicode"))


@pytest.mark.parametrize("edit, message", [
    ("limit", "revolute joint without <limit"), ("effort", "<limit> without effort"),
    ("velocity", "<limit> without velocity"),
    ("type=prismatic", "prismatic joint without <limit"),
    ("type=continuous", "continuous joint without <limit"),
])
def test_joint_without_effort_limit_is_refused(edit: str, message: str) -> None:
    """Found by the fuzzer: a joint without ``<limit effort>`` loaded unbounded.

    Its torque limit was inf. URDF requires ``<limit>`` on revolute and prismatic joints and
    effort and velocity in every ``<limit>``; this package needs a bound on every moving joint.
    """
    path = _without("elbow_x", edit)
    with pytest.raises(URDFError, match=re.escape(f"{path}: joint 'elbow_x': {message}")):
        load_robot(path)
