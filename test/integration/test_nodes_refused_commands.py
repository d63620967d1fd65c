"""
A bounded run whose every command was refused is no result (DDS, separate processes).

Before, a simulator receiving only commands of the wrong length ran the whole scenario on
zero torque and exited 0. Now it says so and its process ends with status 1.
"""

from __future__ import annotations

import textwrap

import pytest
from support_nodes import PY, Proc, log_dir, node

pytestmark = pytest.mark.dds


WRONG_CONTROLLER = textwrap.dedent("""
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    rclpy.init()
    n = rclpy.create_node("wrong_controller")
    pub = n.create_publisher(Float64MultiArray, "/effort_controller/commands", 10)
    def answer(msg):
        pub.publish(Float64MultiArray(data=[0.0, 0.0, 0.0]))  # 3 torques for a 7-joint arm
    n.create_subscription(JointState, "/joint_states", answer, 10)
    print("controller ready", flush=True)
    rclpy.spin(n)
""")


def test_run_on_refused_commands_only_exits_with_status_1(domain: int) -> None:
    d = log_dir("refused_commands")
    ctrl = Proc([PY, "-c", WRONG_CONTROLLER], domain)
    sim = None
    try:
        assert ctrl.next_line(60.0).strip() == "controller ready"
        sim = node("simulator", domain, d, scenario="trapezoid", duration=0.05,
                   wait_for_subscribers=1)
        rc = sim.popen.wait(120)
        log = sim.log()
        assert "every command was refused" in log and "zero torque throughout" in log, log
        assert rc == 1, (rc, log)
    finally:
        if sim is not None:
            sim.stop()
        ctrl.stop()
