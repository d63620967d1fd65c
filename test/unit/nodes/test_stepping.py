"""The simulator's stepping rule (``nodes/stepping.py``), in process: no ROS, wall times given."""

from __future__ import annotations

import numpy as np
import pytest

from spacemanip_ros.nodes.stepping import Stepper

DT = 10_000_000  # ns
TAU = np.arange(1.0, 8.0)


def test_lockstep_steps_on_the_answer_to_the_awaited_state():
    s = Stepper("lockstep", DT, 7)
    s.published(0.0)
    assert s.awaiting and s.stamp_ns == 0
    assert s.command(TAU, DT, 0.001) == "hold"  # answers another state
    assert s.command(TAU, 0, 0.004) == "step"
    assert s.latencies == [pytest.approx(0.004)]
    s.stepped()
    assert s.k == 1 and not s.awaiting
    s.published(0.01)
    assert s.command(TAU, None, 0.011) == "step"  # an unlabelled command answers too


def test_lockstep_resends_and_times_out_only_after_a_first_command():
    s = Stepper("lockstep", DT, 7)
    s.published(0.0)
    # No command ever (a controller starting): re-send, never time out.
    assert s.watch(0.1, command_timeout=1.0, resend_period=0.25) == "none"
    assert s.watch(0.3, 1.0, 0.25) == "resend"
    s.published(0.3, resend=True)
    assert s.watch(5.0, 1.0, 0.25) == "resend" and s.command_timeouts == 0
    assert s.state_wall == 0.0  # a re-send keeps the state's own time
    s.command(TAU, 0, 5.0)
    s.stepped()
    s.published(5.01)
    assert s.watch(5.5, 1.0, 0.25) == "resend"
    assert s.watch(6.02, 1.0, 0.25) == "timeout" and s.command_timeouts == 1


def test_realtime_counts_missed_deadlines_and_ages_commands_by_stamp():
    s = Stepper("realtime", DT, 7)
    s.published(0.0)
    assert s.awaiting  # before the clock starts, the first state awaits its answer
    tick = s.tick(0.0, command_timeout=1.0)
    assert tick.no_command_yet and not tick.timed_out and not tick.tau.any()
    assert s.command(TAU, 0, 0.5) == "start"
    s.start_clock()
    s.published(0.5)
    assert not s.awaiting  # the clock runs: nothing awaits
    assert np.array_equal(s.tick(0.50, 1.0).tau, TAU)
    s.stepped()
    s.tick(0.53, 1.0)  # 3 periods after the previous tick: 2 deadlines missed
    assert s.missed_deadlines == 2 and s.miss_wall == 0.53
    for _ in range(200):
        s.stepped()  # the state is now 2.01 s past the one the command answers
    tick = s.tick(0.6, 1.0)  # arrived 0.1 s ago, but answers a state 2 s old
    assert tick.timed_out and not tick.tau.any() and tick.age > 2.0
    assert s.command_timeouts == 1


def test_restart_keeps_a_running_clock_and_stop_clears_the_wait():
    s = Stepper("realtime", DT, 7)
    s.start_clock()
    s.command(TAU, 0, 0.1)
    s.stepped()
    s.restart()
    assert s.k == 0 and not s.commanded and s.clock_running
    s.published(1.0)
    assert not s.awaiting  # the clock still ticks: no second start
    s.stop_clock()
    s.published(2.0)
    assert s.awaiting  # a stopped clock: the next state awaits (e.g. after ~/reset)
    s.stop_clock()
    assert not s.awaiting
    with pytest.raises(ValueError, match="mode"):
        Stepper("fast", DT, 7)
