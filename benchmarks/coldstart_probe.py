"""
The probe process of ``bench_coldstart.py`` (run by it, never imported by it).

It runs with the environment of the fresh install (``PYTHONPATH`` of its site-packages, local
DDS), so this module's ``spacemanip_ros`` is the installed copy being measured. It prints
``ready``, then ``<topic> <monotonic s>`` at the first message of each topic, until SIGTERM.
"""

from __future__ import annotations

import signal
import time

import rclpy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from spacemanip_ros.nodes.qos import QOS_STREAM


def main() -> None:
    """Print ``ready``, then ``<topic> <monotonic s>`` at the first message of each topic."""
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    nd = rclpy.create_node("coldstart_probe")
    seen: set[str] = set()

    def note(topic: str) -> None:
        if topic not in seen:
            seen.add(topic)
            print(topic, time.monotonic(), flush=True)

    for topic, kind in (("/joint_states", JointState), ("/ee/reference", MultiDOFJointTrajectory),
                        ("/effort_controller/commands", Float64MultiArray)):
        nd.create_subscription(kind, topic, lambda _m, t=topic: note(t), QOS_STREAM)
    print("ready", flush=True)
    while not stop:
        rclpy.spin_once(nd, timeout_sec=0.1)
    nd.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
