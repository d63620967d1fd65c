"""
The plant contract's QoS (DDS, separate processes): a best-effort state publisher.

Sensor streams are often best effort. With ``sync: exact`` (lockstep: every state, reliable)
such a publisher cannot match the controller's subscription; before, the only sign was rclpy's
generic warning and a lockstep plant waited forever. The controller now names the topic and
the policy, and what to do.
"""

from __future__ import annotations

import textwrap

import pytest
from support_nodes import PY, Proc, log_dir, node

pytestmark = pytest.mark.dds


BEST_EFFORT_PLANT = textwrap.dedent("""
    import time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    rclpy.init()
    n = rclpy.create_node("best_effort_plant")
    pub = n.create_publisher(JointState, "/joint_states",
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    print("plant ready", flush=True)
    end = time.monotonic() + 60
    while time.monotonic() < end:
        pub.publish(JointState())
        rclpy.spin_once(n, timeout_sec=0.1)
""")


def test_best_effort_state_publisher_is_named_with_the_policy(domain: int) -> None:
    d = log_dir("qos")
    ctrl = node("controller", domain, d, scenario="trapezoid")  # sync exact: reliable
    plant = None
    try:
        assert ctrl.wait_log("configured", 60.0), ctrl.log()
        plant = Proc([PY, "-c", BEST_EFFORT_PLANT], domain)
        assert ctrl.wait_log("incompatible (RELIABILITY)", 60.0), ctrl.log()
        line = next(ln for ln in ctrl.log().splitlines() if "incompatible (RELIABILITY)" in ln)
        assert "/joint_states" in line and "sync:=latest" in line, line
    finally:
        if plant is not None:
            plant.stop()
        ctrl.stop()
