"""
Node executables with one fault each (child processes of the lifecycle tests).

``python faulty_nodes.py FAULT [SIGNAL] --ros-args ...`` runs a node through
:func:`spacemanip_ros.nodes.process.run_node`, as its console script does, with one change:

- ``signal-in-activate SIGNAL``: the controller; its ``on_activate`` first sends SIGNAL to its
  own process and gives the handler time to run, then activates as usual. The signal always
  arrives between a successful configure and the end of the activation.
- ``hang-in-destroy``: the trajectory node; its ``destroy_node`` sleeps 60 s first, as the
  middleware's node teardown did once.
- ``behind-its-queue``: the recorder; after its first message, once its graph has shown every
  topic's publisher, it stalls until the graph shows none of them any more (they have all sent,
  been acknowledged and left), as a recorder behind on its queue on a loaded machine.
- ``graph-lag SECONDS``: the recorder (``spacemanip_ros.bag.recorder`` and its arguments); its
  graph shows no publisher until SECONDS after its first message, as DDS discovery under load
  can (the message arrives before the graph knows its publisher).
"""

from __future__ import annotations

import os
import signal
import sys
import time
from typing import Any

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn

from spacemanip_ros.bag import recorder
from spacemanip_ros.nodes import controller, trajectory
from spacemanip_ros.nodes.process import run_node


class ControllerSignalledInActivate(controller.ControllerNode):
    """The controller node; its activation begins with a stop signal to its own process."""

    signum = signal.SIGINT

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Signal this process, let the handler run (in this, the main thread), activate."""
        os.kill(os.getpid(), self.signum)
        time.sleep(0.2)
        return super().on_activate(state)


class TrajectoryHangingInDestroy(trajectory.TrajectoryNode):
    """The trajectory node; destroying it takes 60 s."""

    def destroy_node(self) -> None:
        """Sleep 60 s, then destroy the node."""
        time.sleep(60.0)
        super().destroy_node()


class RecorderWithLaggingGraph(recorder.Recorder):
    """The recorder; its graph hides every publisher until ``lag`` s after its first message."""

    lag = 0.0

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._first_message: float | None = None
        super().__init__(*args, **kwargs)

    def _record(self, *args: Any) -> None:
        if self._first_message is None:
            self._first_message = time.monotonic()
        super()._record(*args)

    def get_publishers_info_by_topic(self, topic_name: str, no_mangle: bool = False) -> list:
        """Return no publisher until ``lag`` s after the first message, then the graph's."""
        if self._first_message is None or time.monotonic() - self._first_message < self.lag:
            return []
        return super().get_publishers_info_by_topic(topic_name, no_mangle)


class RecorderBehindItsQueue(recorder.Recorder):
    """
    The recorder; it takes its second message only once its topics' publishers have left.

    It stalls once it has seen every topic's publisher (their QoS is then known): on a loaded
    machine discovery can show one publisher of a process later than another, and a
    publisher never seen before it left has no QoS to keep (the recorder warns and records
    none: ``test_first_messages_wait_for_the_graph_to_show_their_publishers``).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self._stalled = False
        super().__init__(*args, **kwargs)

    def _record(self, *args: Any) -> None:
        super()._record(*args)
        if not self._stalled:
            self._stalled = True
            end = time.monotonic() + 20.0
            while time.monotonic() < end and not set(self._subs) <= set(self._offered):
                self._remember_offers()
                time.sleep(0.05)
            end = time.monotonic() + 20.0
            while time.monotonic() < end and any(
                    self.get_publishers_info_by_topic(t) for t in self._subs):
                time.sleep(0.05)


if __name__ == "__main__":  # pragma: no cover - runs in a child process
    fault = sys.argv[1]
    if fault == "signal-in-activate":
        ControllerSignalledInActivate.signum = signal.Signals[sys.argv[2]]
        raise SystemExit(run_node(ControllerSignalledInActivate, sys.argv[2:],
                                  controller.PARAMS, "controller"))
    if fault == "hang-in-destroy":
        raise SystemExit(run_node(TrajectoryHangingInDestroy, sys.argv[1:], trajectory.PARAMS,
                                  "trajectory"))
    if fault == "behind-its-queue":
        recorder.Recorder = RecorderBehindItsQueue  # main() builds the module's Recorder
        raise SystemExit(recorder.main(sys.argv[2:]))
    if fault == "graph-lag":
        RecorderWithLaggingGraph.lag = float(sys.argv[2])
        recorder.Recorder = RecorderWithLaggingGraph  # main() builds the module's Recorder
        raise SystemExit(recorder.main(sys.argv[3:]))
    raise SystemExit(f"faulty_nodes.py: unknown fault {fault!r}")
