"""The controller's answering rule (``nodes/answers.py``), in process: no ROS, wall times given."""

from __future__ import annotations

import numpy as np
import pytest

from spacemanip_ros.core.input_assembly import InputAssembler
from spacemanip_ros.core.trajectory import Reference
from spacemanip_ros.nodes.answers import Answers, step_status

MS = 1_000_000  # ns
TOPICS = ("/joint_states", "/base/odom", "/ee/reference")
TAU = np.arange(1.0, 8.0)
REF = Reference(np.eye(4), np.zeros(6), np.zeros(6))


def answers(sync: str = "exact", hinted: bool = False) -> Answers:
    return Answers(InputAssembler(sync, 0.01, 0.02), 7, TOPICS, sync, hinted=hinted)


def test_a_re_sent_state_gets_the_cached_command():
    a = answers()
    assert a.joint_state(0, 0.0) is None  # not answered yet: compute
    a.answer(0, TAU)
    assert a.answered == 0
    assert np.array_equal(a.joint_state(0, 0.1), TAU)  # the simulator re-sent it
    assert a.joint_state(10 * MS, 0.2) is None and a.last_js_stamp == 10 * MS


def test_an_answer_for_an_older_state_caches_nothing():
    a = answers()
    a.answer(10 * MS, TAU)
    a.answer(0, a.zero)  # e.g. the zero torque of a late rejected message
    assert a.answered == 10 * MS and np.array_equal(a.cached, TAU)
    a.answer(None, a.zero)  # no stamp: published, never cached
    assert np.array_equal(a.cached, TAU)
    a.answer(10 * MS, a.zero)  # the same state answered again (stale input): cached
    assert not a.cached.any()


def test_rejections_mark_the_topic_and_log_once_a_second():
    a = answers()
    a.joint_state(20 * MS, 0.0)
    r = a.reject("/base/odom", "/base/odom: field pose is NaN", None, 5.0)
    assert r.reason == "/base/odom: field pose is NaN" and r.log
    assert r.stamp == 20 * MS  # no stamp of its own: the newest joint state's
    assert not a.reject("/base/odom", "/base/odom: field pose is NaN", 30 * MS, 5.5).log
    assert a.reject("/base/odom", "/base/odom: field pose is NaN", 30 * MS, 6.1).log
    r = a.reject("/ee/reference", "bad frame", 30 * MS, 6.2)
    assert r.reason == "/ee/reference: bad frame" and r.log and r.stamp == 30 * MS
    assert set(a.bad) == {"/base/odom", "/ee/reference"}
    assert a.accept("/base/odom") and not a.accept("/base/odom")
    assert set(a.bad) == {"/ee/reference"}


def test_the_period_is_said_once_when_it_is_not_dt():
    a = answers()
    assert a.period_warning(0.0109, 0.01) is None  # within 10 %
    warning = a.period_warning(0.02, 0.01)
    assert warning is not None and "20 ms" in warning and "dt 10 ms" in warning
    assert a.period_warning(0.03, 0.01) is None  # once


def test_stale_input_zero_torque_once_per_timeout_error_once_per_outage():
    a = answers()
    assert a.stale(10.0, 1.0) is None  # no joint state yet: nothing to answer
    a.inputs.add_joints(0, np.zeros(7), np.zeros(7))
    a.joint_state(0, 0.0)
    assert a.stale(0.9, 1.0) is None
    s = a.stale(1.1, 1.0)
    assert s.zero and s.log
    assert s.reason == ("stale input: /base/odom (none for t=0.000 s), /ee/reference (none for "
                        "t=0.000 s)")
    assert not a.stale(1.5, 1.0).zero  # zero torque sent 0.4 s ago
    s = a.stale(2.2, 1.0)
    assert s.zero and not s.log  # the same outage: the error is not logged again
    a.inputs.add_base(0, np.zeros(6), np.zeros(6))
    assert a.stale(3.3, 1.0).reason == "stale input: /ee/reference (none for t=0.000 s)"
    a.joint_state(10 * MS, 4.0)  # input returned, then stopped again
    s = a.stale(5.1, 1.0)
    assert s.zero and s.log
    a.reject("/base/odom", "NaN", None, 5.2)
    assert a.stale(9.0, 1.0) is None  # bad input is answered by the rejection


def test_stale_after_the_answer_names_the_missing_joint_state():
    a = answers()
    a.joint_state(0, 0.0)
    a.answer(0, TAU)
    assert a.stale(1.5, 1.0).reason == "stale input: /joint_states (no message for 1.50 s)"


def test_latest_sync_misses_only_empty_buffers():
    a = answers("latest")
    a.inputs.add_base(0, np.zeros(6), np.zeros(6))
    a.inputs.add_reference(0, REF)
    a.joint_state(5 * MS, 0.0)
    s = a.stale(2.0, 1.0)
    assert s.reason == "stale input: no usable inputs" and s.hint is None


def test_references_of_other_stamps_are_explained_once():
    a = answers()
    a.inputs.add_reference(123 * MS, REF)  # wall-clock stamps, not the state's
    a.joint_state(0, 0.0)
    hint = a.stale(1.1, 1.0).hint
    assert hint is not None and "t=0.123 s are ignored" in hint and "sync:=latest" in hint
    assert a.hinted and a.stale(2.2, 1.0).hint is None
    b = answers(hinted=True)  # a new configuration of the same node: said already
    b.inputs.add_reference(123 * MS, REF)
    b.joint_state(0, 0.0)
    assert b.stale(1.1, 1.0).hint is None


def test_inputs_summary_only_after_steps():
    a = answers()
    assert a.inputs_summary(0.02) is None
    a.inputs.add_joints(0, np.zeros(7), np.zeros(7))
    a.inputs.add_base(0, np.zeros(6), np.zeros(6))
    a.inputs.add_reference(0, REF)
    aligned = a.inputs.next()
    a.answer(0, TAU, aligned)
    a.steps += 1
    assert a.inputs_summary(0.02).startswith("inputs: 1 control steps, 0 with the base")
    values = a.step_values(aligned, {"manipulability": 0.5, "damping": 0.0})
    assert values["t"] == "0.000000" and values["steps"] == 1 and values["period"] == "0.01"


@pytest.mark.parametrize("info,expected", [
    ({"fault": "NaN", "saturated": ["wrist_x"]}, ("ERROR", "controller fault: NaN: zero torque")),
    ({"saturated": ["wrist_x"], "out_of_reach": 1.0}, ("WARN", "saturated: wrist_x")),
    ({"out_of_reach": 1.0, "error_clamped": 1.0, "damping": 0.1},
     ("WARN", "safety guard active: error_clamped, out_of_reach")),
    ({"damping": 0.1}, ("WARN", "near singularity: damped inverse")),
    ({}, ("OK", "running")),
])
def test_step_status_by_precedence(info, expected):
    base = {"fault": "", "saturated": [], "damping": 0.0, "out_of_reach": 0.0,
            "error_clamped": 0.0, "integral_frozen": 0.0}
    assert step_status({**base, **info}) == expected
