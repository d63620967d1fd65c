"""
The controller node, signalled during its activation (a child process of the lifecycle tests).

``python controller_stopped_in_activate.py SIGNAL --ros-args ...`` runs the controller executable
(:func:`spacemanip_ros.nodes.common.run_node`) with one change: its ``on_activate`` first sends
SIGNAL to its own process and gives the handler time to run, then activates as usual. The
signal thus always arrives between a successful configure and the end of the activation.
"""

from __future__ import annotations

import os
import signal
import sys
import time

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn

from spacemanip_ros.nodes.common import run_node
from spacemanip_ros.nodes.controller import PARAMS, ControllerNode


class ControllerSignalledInActivate(ControllerNode):
    """The controller node; its activation begins with a stop signal to its own process."""

    signum = signal.SIGINT

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Signal this process, let the handler run (in this, the main thread), activate."""
        os.kill(os.getpid(), self.signum)
        time.sleep(0.2)
        return super().on_activate(state)


if __name__ == "__main__":  # pragma: no cover - runs in a child process
    ControllerSignalledInActivate.signum = signal.Signals[sys.argv[1]]
    raise SystemExit(run_node(ControllerSignalledInActivate, sys.argv[1:], PARAMS, "controller"))
