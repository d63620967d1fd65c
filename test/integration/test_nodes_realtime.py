"""
The simulator alone in realtime mode (no controller): zero torque, markers and ``~/reset``.

It runs at its wall-clock rate with zero torque (reported: WARN "no command yet"), publishes the
robot as markers (one CUBE per URDF box, the output-frame triad), and ``~/reset`` returns it to
t = 0.
"""

from __future__ import annotations

import json
import os
import textwrap

import pytest
from support_nodes import PY, Proc, log_dir, node

pytestmark = pytest.mark.dds

CLIENT = textwrap.dedent("""
    import json, time
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from std_srvs.srv import Trigger
    from visualization_msgs.msg import MarkerArray
    rclpy.init()
    n = rclpy.create_node("realtime_client")
    seen = {"clock": [], "cubes": 0, "arrows": 0, "errors": []}
    def on_clock(m):
        seen["clock"].append((time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9))
    def on_markers(m):
        seen["cubes"] = max(seen["cubes"], sum(k.type == k.CUBE for k in m.markers))
        seen["arrows"] = max(seen["arrows"], sum(k.type == k.ARROW for k in m.markers))
    def on_diag(m):
        seen["errors"] += [s.message for s in m.status if s.level != s.OK]
    n.create_subscription(Clock, "/clock", on_clock, 10)
    n.create_subscription(MarkerArray, "/robot/markers", on_markers, 10)
    n.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    cli = n.create_client(Trigger, "/simulator/reset")
    print("client ready", flush=True)  # subscribed: the test starts the simulator now
    end = time.monotonic() + 60
    while time.monotonic() < end and (len(seen["clock"]) < 50 or seen["clock"][-1][1] < 1.0
                                      or not seen["errors"]):  # until the first WARN arrives
        rclpy.spin_once(n, timeout_sec=0.05)
    before = seen["clock"][-1][1] if seen["clock"] else None
    run = list(seen["clock"])
    assert cli.wait_for_service(timeout_sec=10)
    fut = cli.call_async(Trigger.Request())
    rclpy.spin_until_future_complete(n, fut, timeout_sec=60)
    mark = len(seen["clock"])
    end = time.monotonic() + 60  # until the clock is heard back before the reset's time
    while (before is not None and time.monotonic() < end
           and not any(t < before for _, t in seen["clock"][mark:])):
        rclpy.spin_once(n, timeout_sec=0.05)
    after = [t for _, t in seen["clock"][mark:]]
    wall = [w for w, _ in run]
    sim = [t for _, t in run]
    print(json.dumps(dict(before=before, after_min=min(after) if after else None,
                          reset_ok=bool(fut.result() and fut.result().success),
                          cubes=seen["cubes"], arrows=seen["arrows"],
                          errors=sorted(set(seen["errors"])), samples=len(run),
                          rate=(sim[-1] - sim[0]) / (wall[-1] - wall[0])
                          if len(run) > 1 and wall[-1] > wall[0] else None)))
    rclpy.shutdown()
""")


def test_realtime_zero_torque_markers_and_reset(domain: int):
    """
    Zero torque, markers and reset as seen by a client that subscribed before the start.

    The client subscribes first and the simulator starts only then (no start-up race: the
    client sees the clock from its first samples). The realtime rate is wall time: printed
    (run with ``-s``), not asserted.
    """
    logs = log_dir("realtime")
    client = Proc([PY, "-c", CLIENT], domain, os.path.join(logs, "client.log"))
    sim = None
    try:
        client.wait_line("client ready", timeout=60)
        sim = node("simulator", domain, logs, scenario="trapezoid", mode="realtime",
                   duration=1000.0, command_timeout=0.2, wait_for_subscribers=0,
                   marker_period=0.1)
        assert client.popen.wait(120) == 0, "\n".join(client.output) + client.log() + sim.log()
        res = json.loads(client.output[-1])
    finally:
        client.kill()
        if sim is not None:
            sim.stop()
    print(f"realtime rate {res['rate']} simulated s per wall s over {res['samples']} samples")
    assert res["before"] >= 1.0 and res["reset_ok"]
    assert res["after_min"] is not None and res["after_min"] < 0.2  # back to t = 0
    assert res["cubes"] == 10 and res["arrows"] == 3  # Table 2 bodies; the actual triad
    assert any("zero torque" in e and "command" in e for e in res["errors"]), res["errors"]
    assert res["samples"] >= 2  # the clock advanced while the client listened
