"""
Child processes over real DDS for the DDS tests (a support module, not a test module).

Nodes, the probe and any other child process start through :class:`Proc`.

Every child process gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the test's own
``ROS_DOMAIN_ID`` in its environment, so rclpy sees them at import. The test process imports
rclpy (this module does, for the probe) but never initializes it; test/conftest.py keeps its DDS
environment local all the same.

Run as ``python support_nodes.py`` this file is the probe: it prints every message of the
contract topics as one JSON line on stdout and publishes what JSON lines on stdin ask for.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import rclpy
import support_domains
import support_paths
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from lifecycle_msgs.srv import ChangeState
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from support_domains import HIGH, LOW
from support_paths import ROOT, SUPPORT
from trajectory_msgs.msg import MultiDOFJointTrajectory

from spacemanip_ros.core.lie import rot_from_quat
from spacemanip_ros.core.trajectory import Reference
from spacemanip_ros.nodes.convert import (
    joint_state_msg,
    odom_msg,
    parse_command,
    reference_msg,
    time_to_ns,
)
from spacemanip_ros.nodes.frames import tf_message_type
from spacemanip_ros.nodes.qos import QOS_LATCHED, QOS_STREAM

PY = sys.executable


def log_dir(name: str) -> str:
    """Return a fresh folder for the logs of one test's processes (kept after the test)."""
    return support_paths.scratch_dir(f"spacemanip_nodes_{name}_")


def dds_env(domain_id: int) -> dict:
    """
    Return the environment of a child process on DDS domain ``domain_id`` (localhost).

    ``domain_id`` is an assigned one (the ``domain``/``module_domain`` fixtures or
    :func:`support_domains.new_domain`), never a literal.
    """
    assert LOW <= domain_id <= HIGH, (
        f"ROS_DOMAIN_ID {domain_id}: tests use assigned ids {LOW}-{HIGH} (support_domains.py)")
    assert support_domains.RUNNING_DDS_TEST is not False, (
        "a test that starts DDS child processes is marked dds (CONTRIBUTING.md, Tests)")
    env = dict(os.environ)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain_id),
               RMW_IMPLEMENTATION=env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp"),
               PYTHONPATH=os.pathsep.join([ROOT, SUPPORT, env.get("PYTHONPATH", "")]),
               PYTHONUNBUFFERED="1")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


#: The signals the tests send to stop a node (a launch's Ctrl-C, a service manager's stop).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _default_stop_signals() -> None:  # pragma: no cover - runs in the child before exec
    for sig in STOP_SIGNALS:
        signal.signal(sig, signal.SIG_DFL)


class Proc:
    """
    The one child-process helper of the tests: a process on a localhost DDS domain.

    The process is in its own process group, its stdout lines collected by a thread:
    :attr:`lines` is the queue of lines not yet consumed (``""`` at EOF), :attr:`output` keeps
    them all.

    :param args: Command line (``[PY, ...]``).
    :param log_path: File for its stderr (the ROS log); None → stderr merged into stdout.
    """

    def __init__(self, args: list[str], domain_id: int, log_path: str | None = None) -> None:
        self.log_path = log_path
        self._log = (open(log_path, "w", encoding="utf-8")  # noqa: SIM115 - closed in stop()
                     if log_path else None)
        # A test process started ignoring SIGINT (a background job of a script, nohup) would
        # pass that on, and a node rightly keeps an inherited SIG_IGN: its children start with
        # the default dispositions, so the stop signals the tests send reach them.
        inherited_ign = any(signal.getsignal(s) is signal.SIG_IGN for s in STOP_SIGNALS)
        self.popen = subprocess.Popen(args, cwd=ROOT, env=dds_env(domain_id),
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                      stderr=self._log or subprocess.STDOUT, text=True,
                                      start_new_session=True,
                                      preexec_fn=_default_stop_signals if inherited_ign else None)
        self.output: list[str] = []
        self.lines: queue.Queue[str] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            self.output.append(line.rstrip("\n"))
            self.lines.put(line)
        self.lines.put("")

    def next_line(self, timeout: float) -> str | None:
        """Return the next stdout line (with its newline) within ``timeout``, "" at EOF."""
        try:
            return self.lines.get(timeout=timeout)
        except queue.Empty:
            return None

    def wait_line(self, prefix: str, timeout: float = 30.0) -> str:
        """Wait for a stdout line starting with ``prefix``; fail with the output so far."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            line = self.next_line(0.05)
            if line == "":
                break
            if line is not None and line.startswith(prefix):
                return line.rstrip("\n")
        raise AssertionError(f"no line {prefix!r} within {timeout} s; output:\n"
                             + "\n".join(self.output) + "\n" + self.log())

    def log(self) -> str:
        """Return what the process wrote on stderr so far (its ROS log), "" if merged."""
        if self.log_path is None:
            return ""
        if self._log is not None and not self._log.closed:
            self._log.flush()
        with open(self.log_path, encoding="utf-8") as f:
            return f.read()

    def wait_log(self, text: str, timeout: float) -> bool:
        """Poll the stderr log for ``text``; return whether it appeared within ``timeout``."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if text in self.log():
                return True
            time.sleep(0.05)
        return False

    def send(self, obj: dict) -> None:
        """Write one JSON line on the process's stdin (probe commands)."""
        self.popen.stdin.write(json.dumps(obj) + "\n")
        self.popen.stdin.flush()

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Signal the process group, kill it after ``timeout``; return the exit code."""
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, sig)
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait(timeout)
            except ProcessLookupError:
                pass
        self._reader.join(timeout)  # all of its stdout is in :attr:`output` after stop()
        if self._log is not None:
            self._log.close()
        return self.popen.returncode

    def kill(self) -> None:
        """SIGKILL the process group if it still runs (cleanup in ``finally``)."""
        self.stop(signal.SIGKILL)


def node(name: str, domain_id: int, log_dir: str, ns: str = "", params_file: str = "",
         **params: object) -> Proc:
    """
    Start ``python -m spacemanip_ros.nodes.<name>`` with ``-p`` parameters.

    The node runs in namespace ``ns`` (``-r __ns:=``) and with ``--params-file params_file``
    when given.
    """
    args = [PY, "-m", f"spacemanip_ros.nodes.{name}", "--ros-args"]
    if ns:
        args += ["-r", f"__ns:={ns}"]
    if params_file:
        args += ["--params-file", params_file]
    for key, val in params.items():
        text = json.dumps(val) if isinstance(val, (list, bool)) else str(val)
        args += ["-p", f"{key}:={text}"]
    return Proc(args, domain_id, os.path.join(log_dir, f"{name}-{time.monotonic_ns()}.log"))


class Probe(Proc):
    """
    The probe process: :meth:`events` yields the JSON messages it reports.

    ``topics`` may carry a namespace (``/robot1/ee/pose``); with ``ns`` the probe's publishers
    (js, odom, ref, goal) are in that namespace.
    """

    def __init__(self, domain_id: int, log_dir: str, topics: list[str], ns: str = "") -> None:
        super().__init__([PY, os.path.abspath(__file__), *topics, *([f"--ns={ns}"] if ns else [])],
                         domain_id,
                         os.path.join(log_dir, f"probe-{time.monotonic_ns()}.log"))
        self.seen: list[dict] = []

    def next(self, timeout: float) -> dict | None:
        """Return the next event within ``timeout`` seconds, or None."""
        line = self.next_line(timeout)
        if line is None:
            return None
        if not line:
            raise RuntimeError("probe exited:\n" + self.log())
        ev = json.loads(line)
        self.seen.append(ev)
        return ev

    def mark(self) -> int:
        """Return a position in the events seen so far, for :meth:`wait_for`'s ``since``."""
        return len(self.seen)

    def summary(self) -> str:
        """Return what the probe heard so far: per topic the count, the first and last stamps."""
        heard: dict[str, list] = {}
        for ev in self.seen:
            key = ev.get("topic") or f"event {ev.get('event')}"
            count, first, last = heard.get(key, (0, None, None))
            stamp = ev.get("stamp")
            heard[key] = [count + 1, first if first is not None else stamp,
                          stamp if stamp is not None else last]
        return "; ".join(f"{k}: {n} (stamps {a} .. {b})" for k, (n, a, b) in heard.items()) \
            or "nothing"

    def wait_for(self, pred, timeout: float, what: str, since: int | None = None) -> dict:
        """
        Return the first event satisfying ``pred`` within ``timeout``; fail naming ``what``.

        :param since: Also search the events already seen from this mark on.
        """
        if since is not None:
            for ev in self.seen[since:]:
                if pred(ev):
                    return ev
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}; "
                                     f"heard: {self.summary()}")
            ev = self.next(min(left, 0.5))
            if ev is not None and pred(ev):
                return ev


# ---- the probe process (rclpy initialized only here, in a child with dds_env) ---------------

def _probe_main(topics: list[str]) -> None:  # pragma: no cover - runs in a child process
    out = sys.stdout
    ns = next((a[len("--ns="):] for a in topics if a.startswith("--ns=")), "")
    topics = [t for t in topics if not t.startswith("--ns=")]

    def emit(obj: dict) -> None:
        out.write(json.dumps(obj) + "\n")
        out.flush()

    def pose(p, q) -> np.ndarray:
        g = np.eye(4)
        g[:3, :3] = rot_from_quat(np.asarray(q, dtype=float))
        g[:3, 3] = p
        return g

    def xyzq(ps):
        return ([ps.position.x, ps.position.y, ps.position.z],
                [ps.orientation.x, ps.orientation.y, ps.orientation.z, ps.orientation.w])

    rclpy.init()
    nd = rclpy.create_node("probe")
    handlers = {
        "/joint_states": (JointState, lambda m: {
            "stamp": time_to_ns(m.header.stamp), "name": list(m.name),
            "position": list(m.position), "velocity": list(m.velocity),
            "effort": list(m.effort)}),
        "/base/odom": (Odometry, lambda m: {
            "stamp": time_to_ns(m.header.stamp), "pose": xyzq(m.pose.pose),
            "twist": [m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z,
                   m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z],
            "frame": m.header.frame_id, "child": m.child_frame_id}),
        "/effort_controller/commands": (Float64MultiArray, lambda m: {
            "stamp": parse_command(m, len(m.data), "cmd")[1] if all(
                np.isfinite(m.data)) else None, "data": list(m.data)}),
        "/ee/pose": (PoseStamped, lambda m: {"stamp": time_to_ns(m.header.stamp),
                                                 "pose": xyzq(m.pose)}),
        "/ee/desired_pose": (PoseStamped, lambda m: {"stamp": time_to_ns(m.header.stamp),
                                                         "pose": xyzq(m.pose)}),
        "/controller/telemetry": (Float64MultiArray, lambda m: {
            "labels": [d.label for d in m.layout.dim], "data": list(m.data)}),
        "/diagnostics": (DiagnosticArray, lambda m: {"status": [
            {"name": s.name, "level": int.from_bytes(s.level, "little"), "message": s.message,
                 "values": {kv.key: kv.value for kv in s.values}} for s in m.status]}),
        "/rosout": (Log, lambda m: {"name": m.name, "level": int(m.level), "msg": m.msg}),
        "/robot_description": (String, lambda m: {"data": m.data}),
    }
    TF = tf_message_type()
    if TF is not None:
        def tf_conv(m):
            return {"transforms": [{
                "stamp": time_to_ns(t.header.stamp), "parent": t.header.frame_id,
                "child": t.child_frame_id,
                "p": [getattr(t.transform.translation, a) for a in "xyz"],
                "q": [t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                   t.transform.rotation.w]} for t in m.transforms]}
        handlers["/tf"] = (TF, tf_conv)
        handlers["/tf_static"] = (TF, tf_conv)
    latched = ("/robot_description", "/tf_static")
    pubs = {}
    subs = {}
    for topic in topics:
        # A namespaced topic (/robot1/ee/pose) has the handler of its relative name.
        key = next(h for h in sorted(handlers, key=len, reverse=True)
                   if topic == h or topic.endswith(h))
        mtype, conv = handlers[key]
        qos = QoSProfile(depth=1000, reliability=QOS_STREAM.reliability)
        if key in latched:
            # Depth 100 as tf2_ros::StaticListenerQoS: with depth 1 the latched messages of two
            # publishers (two robots' /tf_static) arriving together leave only the last one.
            qos = QoSProfile(depth=100, reliability=QOS_LATCHED.reliability,
                             durability=QOS_LATCHED.durability)
        subs[topic] = nd.create_subscription(mtype, topic, lambda m, t=topic, c=conv: emit(
            dict(topic=t, **c(m))), qos)
    pubs["js"] = nd.create_publisher(JointState, ns + "/joint_states", QOS_STREAM)
    pubs["odom"] = nd.create_publisher(Odometry, ns + "/base/odom", QOS_STREAM)
    pubs["ref"] = nd.create_publisher(MultiDOFJointTrajectory, ns + "/ee/reference", QOS_STREAM)
    pubs["goal"] = nd.create_publisher(PoseStamped, ns + "/ee/goal", QOS_STREAM)
    pending: dict = {}  # op -> (future, reply builder)

    def param_value(v) -> ParameterValue:
        if isinstance(v, bool):
            return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
        if isinstance(v, int):
            return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
        if isinstance(v, float):
            return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
        if isinstance(v, str):
            return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)
        if all(isinstance(x, int) for x in v):
            return ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY,
                                  integer_array_value=v)
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                              double_array_value=[float(x) for x in v])

    def plain(pv: ParameterValue):
        return {ParameterType.PARAMETER_NOT_SET: None,
                ParameterType.PARAMETER_BOOL: pv.bool_value,
                ParameterType.PARAMETER_INTEGER: pv.integer_value,
                ParameterType.PARAMETER_DOUBLE: pv.double_value,
                ParameterType.PARAMETER_STRING: pv.string_value,
                ParameterType.PARAMETER_DOUBLE_ARRAY: list(pv.double_array_value),
                ParameterType.PARAMETER_INTEGER_ARRAY: list(pv.integer_array_value),
                }.get(pv.type, "?")
    cmds: queue.Queue = queue.Queue()
    clients: dict = {}

    def read_stdin() -> None:
        for line in sys.stdin:
            cmds.put(json.loads(line))

    threading.Thread(target=read_stdin, daemon=True).start()

    def do(c: dict) -> None:
        op = c["op"]
        if op == "wait_matched":
            for key in c["pubs"]:
                if pubs[key].get_subscription_count() < 1:
                    cmds.put(c)  # not yet: retry at the next tick
                    return
            emit({"event": "matched"})
        elif op == "wait_subscribed":  # each listed subscription matched with a publisher
            if any(subs[t].get_publisher_count() < 1 for t in c["topics"]):
                cmds.put(c)
                return
            emit({"event": "subscribed"})
        elif op == "transition":  # lifecycle transition of node c["node"] (id c["id"])
            cli = clients.setdefault(c["node"], nd.create_client(
                ChangeState, f"/{c['node']}/change_state"))
            if not cli.service_is_ready():
                cmds.put(c)
                return
            req = ChangeState.Request()
            req.transition.id = int(c["id"])
            cli.call_async(req).add_done_callback(lambda f, i=c["id"]: emit({
                "event": "transition", "id": i,
                "success": bool(f.result() and f.result().success)}))
        elif op == "js":
            m = joint_state_msg(c["name"], c["position"], c["velocity"], [], c["stamp"])
            m.position, m.velocity = list(c["position"]), list(c["velocity"])
            pubs["js"].publish(m)
        elif op == "odom":
            m = odom_msg(np.eye(4), np.zeros(6), c["stamp"], c.get("frame", "world"),
                         c.get("child", "base_link"))
            m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z = c["p"]
            o = m.pose.pose.orientation
            o.x, o.y, o.z, o.w = c["q"]
            tw = m.twist.twist
            tw.linear.x, tw.linear.y, tw.linear.z = c["v"][:3]
            tw.angular.x, tw.angular.y, tw.angular.z = c["v"][3:]
            pubs["odom"].publish(m)
        elif op == "ref":
            ref = Reference(pose(c["p"], c["q"]), np.asarray(c["v"]), np.asarray(c["a"]))
            m = reference_msg(ref, c.get("joint", "ee_output"), c["stamp"],
                              c.get("frame", "world"))
            pubs["ref"].publish(m)
        elif op == "set_param":  # ros2 param set <node> <name> <value>
            cli = nd.create_client(SetParameters, c["node"] + "/set_parameters")
            if not cli.wait_for_service(timeout_sec=0.0):
                cmds.put(c)
                return
            fut = cli.call_async(SetParameters.Request(parameters=[
                Parameter(name=c["name"], value=param_value(c["value"]))]))
            fut.add_done_callback(lambda f: emit({
                "event": "set_param", "name": c["name"],
                "successful": f.result().results[0].successful,
                "reason": f.result().results[0].reason}))
            pending[id(fut)] = (fut, cli)
            return
        elif op == "get_param":  # ros2 param get <node> <name>
            cli = nd.create_client(GetParameters, c["node"] + "/get_parameters")
            if not cli.wait_for_service(timeout_sec=0.0):
                cmds.put(c)
                return
            fut = cli.call_async(GetParameters.Request(names=[c["name"]]))
            fut.add_done_callback(lambda f: emit({
                "event": "get_param", "name": c["name"], "value": plain(f.result().values[0])}))
            pending[id(fut)] = (fut, cli)
            return
        elif op == "graph":  # ros2 topic list -t, once the "expect"ed names are discovered
            topics = nd.get_topic_names_and_types()
            until = c.setdefault("until", time.monotonic() + c.get("timeout", 30.0))
            if not set(c.get("expect", ())) <= {n for n, _ in topics} and time.monotonic() < until:
                cmds.put(c)  # discovery of another process's endpoints takes a while
                return
            emit({"event": "graph", "topics": [[n, t] for n, t in topics]})
            return
        elif op == "goal":
            m = PoseStamped()
            m.header.frame_id = c.get("frame", "world")
            m.pose.position.x, m.pose.position.y, m.pose.position.z = c["p"]
            o = m.pose.orientation
            o.x, o.y, o.z, o.w = c["q"]
            pubs["goal"].publish(m)
        emit({"event": "done", "op": op})

    def tick() -> None:
        for _ in range(cmds.qsize()):
            do(cmds.get())

    nd.create_timer(0.01, tick)
    emit({"event": "ready"})
    try:
        rclpy.spin(nd)
    except KeyboardInterrupt:
        pass
    finally:
        nd.destroy_node()
        rclpy.try_shutdown()


def wait_line_ready(probe: Probe, timeout: float = 30.0) -> None:
    """Wait for the probe's ``ready`` event."""
    probe.wait_for(lambda e: e.get("event") == "ready", timeout, "probe ready")


if __name__ == "__main__":
    _probe_main(sys.argv[1:])
