"""
A node process.

The executor, start-up (autostart, configure), stop signals, ordered teardown, and the
``main()`` skeleton ``run_node``.
"""

from __future__ import annotations

import _thread
import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from types import FrameType
from typing import ClassVar

import rclpy
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    NameValidationException,
)
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from spacemanip_ros.core.robot import config_path

from .outputs import OK
from .params import Param


def make_executor() -> Executor:
    """
    Return rclpy's C++ ``EventsExecutor``, else the ``SingleThreadedExecutor``.

    The ``EventsExecutor`` is in ``rclpy.experimental`` in Jazzy; the ``SingleThreadedExecutor``
    is returned where it is missing or ``SPACEMANIP_EXECUTOR=single``.

    The events executor dispatches each message without rebuilding a wait set of every entity
    (a lifecycle node has ~15 services) for each callback.
    """
    if os.environ.get("SPACEMANIP_EXECUTOR", "events") != "single":
        try:
            from rclpy.experimental import EventsExecutor  # noqa: PLC0415 - rclpy >= 7.1
        except ImportError:
            pass
        else:
            return EventsExecutor()
    return SingleThreadedExecutor()


#: Errors of a user's input at start-up (parameters, URDF, scenario, names): one log line, exit 1.
START_ERRORS = (ValueError, OSError, InvalidParameterTypeException,
                InvalidParameterValueException, NameValidationException, _rclpy.RCLError)

#: Path part of llvmlite's ctypes bindings (see :func:`_in_ctypes_callback`).
LLVMLITE_BINDING = os.path.join("llvmlite", "binding", "")

#: Seconds a stop request waits for a running callback before interrupting it.
STOP_GRACE = 2.0
#: Seconds a node at its end waits for its subscribers to acknowledge its last messages
#: (a subscriber killed without unmatching holds it that long).
ACK_TIMEOUT = 2.0
#: Seconds the middleware may take to tear a node down after its ordered shutdown
#: (:func:`teardown_deadline`).
TEARDOWN_TIMEOUT = 3.0
#: Environment variables naming a Fast DDS XML profile (Fast DDS 2 and 3 spellings).
DDS_PROFILE_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def use_dds_profile() -> None:
    """
    Give this process the package's Fast DDS profile unless the user named one.

    ``config/dds/fastdds.xml``: reliable writers heartbeat every 0.1 s, not every 3 s. Call it
    before rclpy.init.
    """
    if not any(os.environ.get(v) for v in DDS_PROFILE_VARIABLES):
        os.environ[DDS_PROFILE_VARIABLES[0]] = config_path("dds", "fastdds.xml")


def _in_ctypes_callback(frame: FrameType | None) -> bool:
    """Return True inside llvmlite's ctypes callbacks (numba compiling): they swallow errors."""
    while frame is not None:
        if LLVMLITE_BINDING in frame.f_code.co_filename:
            return True
        frame = frame.f_back
    return False


class StopSignals:
    """
    SIGINT and SIGTERM of a node process, replacing rclpy's handlers.

    rclpy's handlers shut the context down under running callbacks: their publishes then fail
    with "publisher's context is invalid" and every later log line with "Failed to publish log
    message to rosout".

    While ``phase`` is ``"starting"`` (init, node construction, configure: a first run may
    compile kernels for seconds) a signal raises :class:`KeyboardInterrupt` at once. While
    ``"running"`` (from a successful configure on: activation, then the spin loop) it sets
    :attr:`requested` so the node stops between callbacks and shuts down in order; a callback
    still running after :data:`STOP_GRACE` seconds is interrupted. While ``"closing"`` (the
    clean shutdown) further signals are ignored, and after it (:meth:`exiting`) too, so a late
    signal cannot change the exit status. A signal the process was started with ignored
    (``nohup``, a background job of a script) stays ignored.
    """

    #: The instance whose handlers are installed (signal handlers are per process).
    installed: ClassVar[StopSignals | None] = None

    def __init__(self) -> None:
        StopSignals.installed = self
        self.phase = "starting"
        self.requested = False
        self._force = False  # set when STOP_GRACE passed with the loop still in a callback
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) is not signal.SIG_IGN:  # as Python does
                signal.signal(sig, self._on_signal)

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        if self.phase == "closing":
            return
        if self.phase == "running" and not self._force:
            if not self.requested:  # a repeated signal changes nothing
                self.requested = True
                self._later(STOP_GRACE, signum, force=True)
            return
        self.requested = True
        if _in_ctypes_callback(frame):
            self._later(0.05, signum)  # an exception raised there would be printed and dropped
            return
        self.phase = "closing"
        raise KeyboardInterrupt

    def defer(self) -> None:
        """From now on a signal stops the node between callbacks (phase ``"running"``)."""
        if self.phase == "starting":
            self.phase = "running"

    def exiting(self) -> None:
        """Ignore both signals from now on: the process is exiting.

        Python's finalization would otherwise restore the default handlers, and a signal then
        kills it (status -15).
        """
        self.phase = "closing"
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)

    def _later(self, delay: float, signum: int, force: bool = False) -> None:
        """Call the handler again for ``signum`` (in the main thread) after ``delay`` s."""

        def again() -> None:
            self._force = self._force or force
            _thread.interrupt_main(signum)

        timer = threading.Timer(delay, again)
        timer.daemon = True
        timer.start()


def usage(name: str, doc: str | None, params: Sequence[Param]) -> str:
    """Return the ``--help`` text of node executable ``name``: what it does, its parameters."""
    lines = [f"usage: ros2 run spacemanip_ros {name} [--ros-args [-p NAME:=VALUE]... "
             "[--params-file FILE] [-r FROM:=TO]...]", ""]
    if doc:
        lines += [doc.strip().split("\n\n")[0], ""]
    lines.append("parameters (ros2 param describe for ranges):")
    for p in params:
        default = "unset" if p.default is None else repr(p.default)
        flags = ", read-only" if p.read_only else ""
        lines.append(f"  {p.name} ({p.ptype().name.lower()}, default {default}{flags}): "
                     f"{p.descriptor().description}")
    return "\n".join(lines)


def _user_args(argv: Sequence[str]) -> list[str]:
    """Return the arguments of ``argv[1:]`` outside ``--ros-args ... [--]`` sections."""
    user, in_ros = [], False
    for arg in argv[1:]:
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--" and in_ros:
            in_ros = False
        elif not in_ros:
            user.append(arg)
    return user


def autostart(node: Node) -> bool:
    """
    Configure and activate a lifecycle node whose ``autostart`` parameter is true.

    A node that is not a lifecycle node, or has autostart off, is left as it is. Returns False
    when a transition did not succeed: the node is then back in ``unconfigured`` (a failed
    configure) or ``inactive``, and its callback has logged why. A stop signal interrupts the
    configure (it may compile kernels for seconds); from a successful configure on
    (:func:`configured`) it is deferred: activation completes, and the node then shuts down in
    order (an active controller's last zero torque, its ``published:`` line).
    """
    if not (isinstance(node, LifecycleNode) and node.has_parameter("autostart")
            and node.get_parameter("autostart").value):
        return True
    for name, trigger in (("configure", node.trigger_configure),
                          ("activate", node.trigger_activate)):
        result = trigger()
        if result == TransitionCallbackReturn.ERROR:  # rclpy swallows the exception
            node.get_logger().error(f"{name} raised an exception (ended in error processing)")
        if result != TransitionCallbackReturn.SUCCESS:
            return False
    return True


def configured(node: Node, summary: str) -> TransitionCallbackReturn:
    """
    End a successful ``on_configure``: log ``configured: <summary>``, diagnostic OK; SUCCESS.

    From here on a stop signal stops the node in order (:meth:`StopSignals.defer`), and that
    begins before the line is logged: whoever reads the line and then signals gets an ordered
    shutdown, never an interrupted transition.
    """
    if StopSignals.installed is not None:
        StopSignals.installed.defer()
    node.get_logger().info(f"configured: {summary}")
    node.diag.set(OK, "configured")
    return TransitionCallbackReturn.SUCCESS


@contextlib.contextmanager
def teardown_deadline(logger_name: str, status: int,
                      timeout: float = TEARDOWN_TIMEOUT) -> Iterator[None]:
    """
    Bound the middleware teardown (destroy the node, shut the context down) to ``timeout`` s.

    Past it, one WARN line goes to stderr and the process exits with ``status`` at once
    (``os._exit``). Everything of the node's own is done by then: its last zero torque, its
    last messages acknowledged, its ``published:`` line. Seen once, in the tests' start/stop
    cycles at load 3 on two cores: ``Node.destroy_node`` had not returned after 20 s (in
    rcl's node fini under Fast DDS; cause not found), and the test aborted the process.
    """

    def give_up() -> None:
        sys.stderr.write(f"[WARN] [{time.time():.9f}] [{logger_name}]: middleware teardown "
                         f"did not finish within {timeout} s: exiting without it\n")
        sys.stderr.flush()
        sys.stdout.flush()
        os._exit(status)

    timer = threading.Timer(timeout, give_up)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def _close(node: Node | None, executor: Executor | None, ran: bool, status: int,
           name: str) -> None:
    """Shut a node down in order while the context is still valid, then the context."""
    if executor is not None:
        executor.shutdown()
    if node is not None:
        if isinstance(node, LifecycleNode):
            # on_shutdown: e.g. the controller's last zero torque; RCLError: interrupted
            # mid-transition (e.g. while configuring), nothing to undo.
            with contextlib.suppress(_rclpy.RCLError):
                node.trigger_shutdown()
        outputs = getattr(node, "out", None)
        if ran and outputs is not None:
            late = outputs.flush(ACK_TIMEOUT)
            if late:
                node.get_logger().warn(f"not acknowledged by every subscriber within "
                                       f"{ACK_TIMEOUT} s: {', '.join(late)}")
            node.get_logger().info(f"published: {outputs.counts()}")
        name = node.get_logger().name
    with teardown_deadline(name, status):
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def run_node(make_node: Callable[[], Node], args: list[str] | None = None,
             params: Sequence[Param] = (), name: str = "node") -> int:
    """
    Jazzy ``main()`` body of a node executable; returns the exit status.

    ``--help`` prints :func:`usage` (``params``, and the docstring of ``make_node``'s module)
    and returns 0. Otherwise: init, build the node, :func:`autostart` it, spin until SIGINT or
    SIGTERM (status 0, see :class:`StopSignals`) or ``node.done``, then shut down cleanly.
    A node with a ``done`` attribute (an :class:`rclpy.task.Future`) ends the process when it
    completes (e.g. the simulator at the end of its duration); a result of False gives status
    1. A bad parameter, URDF or scenario at start-up, or a failed autostart, gives one ERROR
    line and status 1.
    """
    argv = sys.argv if args is None else args
    if {"-h", "--help"} & set(_user_args(argv)):
        print(usage(name, sys.modules[make_node.__module__].__doc__, params))
        return 0
    stop = StopSignals()
    node: Node | None = None
    executor: Executor | None = None
    status, ran = 0, False
    try:
        try:
            use_dds_profile()
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            executor = make_executor()
            node = make_node()
        except START_ERRORS as exc:
            rclpy.logging.get_logger(name).error(f"start-up failed: {exc}")
            status = 1
            return status
        if not autostart(node):
            status = 1
            return status
        executor.add_node(node)
        done: Future | None = getattr(node, "done", None)
        ran = True
        stop.defer()
        # spin_once in a loop: the EventsExecutor's spin() of rclpy 7.1 never fires timers.
        while not stop.requested and rclpy.ok() and not (done is not None and done.done()):
            executor.spin_once(timeout_sec=0.1)
        stop.phase = "closing"
        if done is not None and done.done():
            status = 0 if done.result() is not False else 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.phase = "closing"
        _close(node, executor, ran, status, name)
        stop.exiting()
    return status
