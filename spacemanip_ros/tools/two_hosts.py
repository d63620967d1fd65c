"""
Run a scenario on two emulated hosts: two network namespaces joined by a veth pair.

``sudo python -m spacemanip_ros.tools.two_hosts trapezoid [--mode realtime] [--duration S]
[--partition AT:LEN] [-p NODE:NAME=VALUE ...] [--output DIR]`` (or ``scripts/two_hosts.sh``).

- Host ``a`` (10.212.0.1/24) runs the simulator and the recorder, host ``b`` (10.212.0.2/24)
  the trajectory and controller nodes; the namespaces get unique names (``sm<pid>a``/``b``)
  and are deleted at the end, also after an error or Ctrl-C.
- Inside the namespaces only: ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast discovery on
  the veth link; the namespaces have no other interface than their loopback, so no traffic
  leaves them) and ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: Fast DDS's shared-memory transport
  would otherwise carry the data between the namespaces (it goes through /dev/shm, which
  network namespaces do not separate) and the link would not be in the data path at all.
- ``--partition AT:LEN`` cuts the link ``AT`` wall seconds after the simulator starts
  stepping (logs ``...: stepping``; in realtime once the first command started its clock),
  for ``LEN`` seconds, then up again.

Needs root (``ip netns``); everything else is :func:`.run_scenario.run`.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from . import run_scenario as launcher

HOST_OF = {"simulator": "a", "recorder": "a", "controller": "b", "trajectory": "b"}
ADDRESSES = {"a": "10.212.0.1/24", "b": "10.212.0.2/24"}
#: With a relay: each host on its own subnet, the relay namespace ``r`` routing between them.
RELAYED = {"a": ("10.212.1.1/24", "10.212.1.254/24"), "b": ("10.212.2.1/24", "10.212.2.254/24")}


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


class Link:
    """
    Two network namespaces joined by a veth pair (context manager: created, then deleted).

    :param tag: Unique part of the namespace and interface names (default: the process id).
    :param relay: (delay ms, jitter ms, loss fraction): route a <-> b through a third namespace
        whose :mod:`.lossy_relay` delays and drops every datagram; discovery then goes by
        unicast to the other host (``ROS_STATIC_PEERS``), as multicast is not routed.
    """

    def __init__(self, tag: str | None = None,
                 relay: tuple[float, float, float] | None = None) -> None:
        tag = tag or str(os.getpid())
        self.relay = relay
        self.ns = {h: f"sm{tag}{h}" for h in ("a", "b", "r")[:3 if relay else 2]}
        self.dev = {h: f"sm{tag}{h}"[:15] for h in ADDRESSES}
        self.relay_proc: subprocess.Popen | None = None
        self.relay_counts = ""

    def __enter__(self) -> Link:
        try:
            for ns in self.ns.values():
                _ip("netns", "add", ns)
                _ip("-n", ns, "link", "set", "lo", "up")
            if self.relay:
                self._relayed()
            else:
                _ip("link", "add", self.dev["a"], "type", "veth", "peer", "name", self.dev["b"])
                for host in ADDRESSES:
                    self._host_end(host, ADDRESSES[host])
        except BaseException:
            self.close()
            raise
        return self

    def _host_end(self, host: str, address: str) -> None:
        ns = self.ns[host]
        _ip("link", "set", self.dev[host], "netns", ns)
        _ip("-n", ns, "addr", "add", address, "dev", self.dev[host])
        _ip("-n", ns, "link", "set", self.dev[host], "up")
        _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", self.dev[host])

    def _relayed(self) -> None:
        r, tun = self.ns["r"], self.dev["a"][:-1] + "t"
        for host, (address, gateway) in RELAYED.items():
            peer = self.dev[host][:-1] + "r" + host
            _ip("link", "add", self.dev[host], "type", "veth", "peer", "name", peer)
            self._host_end(host, address)
            _ip("-n", self.ns[host], "route", "add", "default", "via", gateway.split("/")[0])
            _ip("link", "set", peer, "netns", r)
            _ip("-n", r, "addr", "add", gateway, "dev", peer)
            _ip("-n", r, "link", "set", peer, "up")
            _ip("-n", r, "rule", "add", "iif", peer, "table", "100")  # forwarded: into the TUN
        _ip("-n", r, "tuntap", "add", "dev", tun, "mode", "tun")
        _ip("-n", r, "link", "set", tun, "up")
        _ip("-n", r, "route", "add", "default", "dev", tun, "table", "100")
        for key in ("net.ipv4.ip_forward=1", "net.ipv4.conf.all.rp_filter=0",
                    f"net.ipv4.conf.{tun}.rp_filter=0"):
            subprocess.run(["ip", "netns", "exec", r, "sysctl", "-qw", key], check=True)
        delay, jitter, loss = self.relay
        self.relay_proc = subprocess.Popen(
            ["ip", "netns", "exec", r, sys.executable, "-m", "spacemanip_ros.tools.lossy_relay",
             "--tun", tun, "--delay-ms", str(delay), "--jitter-ms", str(jitter),
             "--loss", str(loss)], stdout=subprocess.PIPE, text=True)
        if self.relay_proc.stdout.readline().strip() != "relay ready":
            raise RuntimeError("the lossy relay did not start")

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Stop the relay, delete the namespaces (the veth pairs go with them)."""
        if self.relay_proc is not None and self.relay_proc.poll() is None:
            self.relay_proc.terminate()
            self.relay_counts = self.relay_proc.communicate(timeout=10)[0].strip()
        for ns in self.ns.values():
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, check=False)

    def set_up(self, up: bool) -> None:
        """
        Cut the link (a partition) or restore it, at once, in both directions.

        Each host gets blackhole routes to the other host and to the multicast groups; the
        interfaces stay up. Taking an interface down and up again is not exact: the kernel
        reports the carrier back up to a second late, so a 1 s cut lasted 1 to 2 s.
        """
        for host, other in (("a", "b"), ("b", "a")):
            ns, peer = self.ns[host], ADDRESSES[other].split("/")[0] + "/32"
            if up:
                _ip("-n", ns, "route", "del", "blackhole", peer)
                _ip("-n", ns, "route", "replace", "224.0.0.0/4", "dev", self.dev[host])
            else:
                _ip("-n", ns, "route", "add", "blackhole", peer)
                _ip("-n", ns, "route", "replace", "blackhole", "224.0.0.0/4")

    def placement(self, name: str) -> tuple[list[str], dict[str, str]]:
        """Return the command prefix and DDS environment of process ``name`` on its host."""
        host = HOST_OF[name]
        env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}
        if self.relay:
            other = "b" if host == "a" else "a"
            env["ROS_STATIC_PEERS"] = RELAYED[other][0].split("/")[0]
        return ["ip", "netns", "exec", self.ns[host]], env


def partition_after_start(link: Link, at: float, length: float, log: list[str]):
    """Return a ``during`` hook of :func:`.run_scenario.run` that cuts the link once."""

    def during(out: str) -> None:
        path = os.path.join(out, "simulator.log")
        end = time.monotonic() + 300.0
        while time.monotonic() < end:  # wait until the simulator steps (realtime: its clock runs)
            if os.path.isfile(path) and any(
                    line.endswith(": stepping")
                    for line in Path(path).read_text(encoding="utf-8").splitlines()):
                break
            time.sleep(0.1)
        time.sleep(at)
        link.set_up(False)
        log.append(f"link down at {time.time():.3f}")
        time.sleep(length)
        link.set_up(True)
        log.append(f"link up at {time.time():.3f}")
        print(f"two_hosts: link was down for {length} s", flush=True)

    return during


def main(argv: Sequence[str] | None = None) -> int:
    """Console script: set up the link, run the scenario across it, tear down."""
    ap = argparse.ArgumentParser(prog="two_hosts", description=__doc__.split("\n\n")[0])
    ap.add_argument("--partition", default="", metavar="AT:LEN",
                    help="link down AT s after the run starts, for LEN s")
    ap.add_argument("--relay", default="", metavar="DELAY_MS:JITTER_MS:LOSS",
                    help="route through a relay that delays and drops datagrams, e.g. 20:5:0.02")
    args, rest = ap.parse_known_args(argv)
    if os.geteuid() != 0:
        print("two_hosts: needs root (ip netns)", file=sys.stderr)
        return 2
    log: list[str] = []
    relay = tuple(float(v) for v in args.relay.split(":")) if args.relay else None
    with Link(relay=relay) as link:
        during = None
        if args.partition:
            at, length = (float(v) for v in args.partition.split(":"))
            during = partition_after_start(link, at, length, log)
        try:
            out = launcher.run(rest, placement=link.placement, during=during)
        except RuntimeError as exc:
            print(f"two_hosts: {exc}", file=sys.stderr)
            return 1
    if link.relay_counts:
        print(link.relay_counts, flush=True)
    print(out, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
