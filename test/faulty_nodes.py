"""
Node executables with one fault each (child processes of the lifecycle tests).

``python faulty_nodes.py FAULT [SIGNAL] --ros-args ...`` runs a node through
:func:`spacemanip_ros.nodes.common.run_node`, as its console script does, with one change:

- ``signal-in-activate SIGNAL``: the controller; its ``on_activate`` first sends SIGNAL to its
  own process and gives the handler time to run, then activates as usual. The signal always
  arrives between a successful configure and the end of the activation.
- ``hang-in-destroy``: the trajectory node; its ``destroy_node`` sleeps 60 s first, as the
  middleware's node teardown did once.
"""

from __future__ import annotations

import os
import signal
import sys
import time

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn

from spacemanip_ros.nodes import controller, trajectory
from spacemanip_ros.nodes.common import run_node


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


if __name__ == "__main__":  # pragma: no cover - runs in a child process
    fault = sys.argv[1]
    if fault == "signal-in-activate":
        ControllerSignalledInActivate.signum = signal.Signals[sys.argv[2]]
        raise SystemExit(run_node(ControllerSignalledInActivate, sys.argv[2:],
                                  controller.PARAMS, "controller"))
    if fault == "hang-in-destroy":
        raise SystemExit(run_node(TrajectoryHangingInDestroy, sys.argv[1:], trajectory.PARAMS,
                                  "trajectory"))
    raise SystemExit(f"faulty_nodes.py: unknown fault {fault!r}")
