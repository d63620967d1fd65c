"""The simulator's run (``nodes/sim_run.py``), in process: no ROS, wall times given."""

from __future__ import annotations

import numpy as np
import pytest

import spacemanip_ros as sm
from spacemanip_ros.core.measurement import SensorActuator, SensorActuatorModel
from spacemanip_ros.nodes.sim_run import (
    Output,
    SimulatorRun,
    StartGate,
    progress_line,
)
from spacemanip_ros.nodes.stepping import Stepper, Tick

DT = 0.01
JS, CMD = "/joint_states", "/effort_controller/commands"


@pytest.fixture(scope="module")
def robot():
    return sm.load_scenario("trapezoid").plant_robot()


def make_run(robot, brake: bool = False, n_steps: int | None = 3,
             mode: str = "lockstep", dphi0: np.ndarray | None = None) -> SimulatorRun:
    """Return a run of the paper's arm at rest (numpy route: nothing to compile)."""
    phi0 = np.zeros(robot.n_dof)
    phi0[6:] = np.radians([0, 0, 60, -90, 0, 0, 0])
    dphi0 = np.zeros(robot.n_dof) if dphi0 is None else dphi0
    plant = sm.Plant(robot, phi0, dphi0, DT, dynamics="numpy")
    sensor = SensorActuator(SensorActuatorModel(), robot)
    return SimulatorRun(plant, sensor, Stepper(mode, 10_000_000, robot.n_arm), DT, n_steps,
                        brake)


def test_the_start_waits_for_nodes_matches_and_a_command_publisher():
    gate = StartGate(2, JS, CMD)
    outputs = [Output(JS, 2, ("/controller", "/trajectory")), Output("/base/odom", 1, ("/c",))]
    assert gate.waiting_for(outputs, commands=1) is None
    late = [Output(JS, 2, ("/controller", "/trajectory")), Output("/base/odom", 0, ("/c",))]
    assert gate.waiting_for(late, 1) == ("waiting for 1 discovered subscriptions of "
                                         "/base/odom to match")
    one = [Output(JS, 2, ("/controller", "/controller"))]  # one node, two subscriptions
    assert gate.waiting_for(one, 1).startswith(f"waiting for 2 subscriber nodes on {JS} "
                                               "(have 1: /controller)")
    assert f"a publisher on {CMD} (have 0)" in gate.waiting_for(outputs, 0)
    assert StartGate(0, JS, CMD).waiting_for(late, 0) is None  # no wait asked for
    assert gate.log_due(10.0) and not gate.log_due(14.9) and gate.log_due(15.0)


def test_a_closed_realtime_loop_starts_its_clock_at_the_first_command():
    assert StartGate(2, JS, CMD).start("realtime") == (
        "subscribers matched: the clock starts at the first command", False)
    assert StartGate(2, JS, CMD).start("lockstep") == ("subscribers matched: stepping", False)
    assert StartGate(0, JS, CMD).start("realtime") == ("subscribers matched: stepping", True)


def test_steps_measure_and_end_at_the_duration(robot):
    run = make_run(robot)
    phi, _ = run.measure()
    assert np.array_equal(phi, run.plant.phi)
    tau = np.full(robot.n_arm, 0.01)
    step = run.advance(tau, progress_period=0.02)
    assert not step.failed and not step.stopped and step.note is None
    assert run.stepper.k == 1 and np.array_equal(run.tau_applied, tau)
    assert step.progress is None and not step.end
    assert run.advance(tau, 0.02).progress == "t = 0.02 / 0.03 s"
    assert np.array_equal(run.measure(resend=True)[0], phi)  # a re-send: step 0's measurement
    assert not np.array_equal(run.measure()[0], phi)  # the state moved
    assert run.advance(tau, 0.0).end


def test_a_joint_over_its_velocity_limit_stops_or_brakes(robot):
    fast = np.zeros(robot.n_dof)
    fast[6] = 2.0 * robot.velocity_limits[0]
    step = make_run(robot, dphi0=fast).advance(np.zeros(robot.n_arm), 0.0)
    assert step.stopped.startswith("joint velocity limit exceeded") and step.note is None
    run = make_run(robot, brake=True, dphi0=fast)
    step = run.advance(np.ones(robot.n_arm), 0.0)
    assert not step.stopped and step.note.level == "ERROR"
    assert step.note.message == f"braking: {run.plant.out_of_range()}"
    assert not run.advance(np.ones(robot.n_arm), 0.0).note  # still braking: said once
    assert not run.tau_applied.any()  # zero torque while braking
    run.reset(make_run(robot).plant.phi, np.zeros(robot.n_dof))
    step = run.advance(np.ones(robot.n_arm), 0.0)
    assert (step.note.level, step.note.message) == ("OK", "running") and not run.braking
    assert run.limit("non-finite state", finite=False) == "stop"  # braking cannot mend NaN


def test_commands_are_counted_and_a_good_one_ends_a_command_status(robot):
    run = make_run(robot)
    note = run.command("bad length", started=True, status="running")
    assert (note.level, note.message, note.log) == ("ERROR", "bad command: bad length",
                                                    "bad length: zero torque")
    assert note.log_as == "bad command" and note.values == {"bad_commands": 1}
    assert run.command("", True, "bad command: bad length").message == "running"
    assert run.command("", True, "running") is None
    assert run.command("", False, "command timeout: zero torque") is None  # not started
    run.braking = True
    assert run.command("", True, "command timeout: zero torque") is None  # braking stays
    assert (run.bad_commands, run.good_commands) == (1, 4)


def test_timeouts_resends_ticks_and_deadlines(robot):
    run = make_run(robot, mode="realtime")
    note = run.timeout(1.5, 1.0, CMD)
    assert note.log == (f"{CMD}: no command for t=0.000 s for 1.50 s (command_timeout 1.0 s): "
                        "zero torque") and note.message == "command timeout: zero torque"
    assert note.log_as == "timeout" and note.values == {"command_timeouts": 0}
    note = run.resend(True, CMD)
    assert note.message == f"waiting for a command on {CMD} (t=0.000 s)" == note.log
    assert (note.level, note.log_as) == ("WARN", "info")
    assert run.resend(False, CMD) is None  # another status is shown
    zero = np.zeros(robot.n_arm)
    assert run.tick(Tick(zero, False, True, np.inf), True, 1.0, CMD).level == "WARN"
    assert run.tick(Tick(zero, False, True, np.inf), False, 1.0, CMD) is None
    assert run.tick(Tick(zero, True, False, 2.0), False, 1.0, CMD).level == "ERROR"
    assert run.tick(Tick(zero, False, False, 0.1), True, 1.0, CMD) is None
    run.stepper.command(zero, 0, 0.0)
    assert run.resend(True, CMD) is None  # commanded once: the timeout says it
    run.stepper.miss_wall = 5.0
    assert run.deadlines(5.0, True, "running").message == "missed real-time deadlines"
    assert run.deadlines(5.5, True, "missed real-time deadlines") is None  # not a second yet
    assert run.deadlines(6.1, False, "missed real-time deadlines").message == "running"


def test_the_summary_and_a_run_on_refused_commands(robot):
    run = make_run(robot)
    run.restart(100.0)
    run.advance(np.zeros(robot.n_arm), 0.0)
    run.stepper.latencies = [0.001, 0.002, 0.003]
    end = run.summary(100.5, CMD)
    assert run.finished and end.ok
    assert end.lines[0] == "finished: 1 steps, t=0.010000 s, command timeouts 0, missed " \
        "deadlines 0"
    assert end.lines[1] == ("timing: loop_rate_hz 2.0, latency_median_ms 2.000, "
                            "latency_p99_ms 2.980")
    assert end.values["step"] == 1 and [n.message for n in end.notes] == ["finished"]
    run.command("NaN", True, "running")
    end = run.summary(101.0, CMD, stopped="over the limit")
    assert not end.ok
    assert [n.level for n in end.notes] == ["WARN", "ERROR"]
    assert end.notes[1].message.startswith("every command was refused (1 bad commands")
    assert run.values()["bad_commands"] == 1
    run.command("", True, "running")  # one good command: a result, bad ones or not
    assert run.summary(101.5, CMD).ok


def test_progress_lines():
    assert progress_line(10, 0.01, 0.1, None) == "t = 0.10 s"
    assert progress_line(11, 0.01, 0.1, None) is None
    assert progress_line(3, 0.01, 0.0, None) is None  # 0: none
    assert progress_line(3, 0.01, 0.001, 100) == "t = 0.03 / 1.00 s"  # below dt: every step
