"""
A slow, lossy link in user space, relaying the datagrams routed into a TUN device.

``python -m spacemanip_ros.tools.lossy_relay --tun DEV --delay-ms 20 --jitter-ms 5 --loss 0.02
[--seed 1]``.

This kernel has no ``netem`` qdisc and no iptables, so :mod:`.two_hosts` routes the traffic
between its two hosts through a middle namespace whose policy routing sends every forwarded
packet into a TUN device. This process reads each datagram from the TUN device, drops it with
probability ``loss``, otherwise writes it back into the TUN device after ``delay`` ± ``jitter``
(uniform) milliseconds; the kernel then routes it on to its destination. Every DDS datagram
(discovery and data, all UDP) crosses it. On SIGINT/SIGTERM it prints
``relay: forwarded N dropped M`` and exits.
"""

from __future__ import annotations

import argparse
import fcntl
import heapq
import itertools
import os
import random
import select
import signal
import struct
import sys
import time
from collections.abc import Sequence

TUNSETIFF = 0x400454CA
IFF_TUN = 0x0001
IFF_NO_PI = 0x1000


def open_tun(name: str) -> int:
    """Attach to the (persistent) TUN device ``name``; return its file descriptor."""
    fd = os.open("/dev/net/tun", os.O_RDWR)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TUN | IFF_NO_PI))
    return fd


def main(argv: Sequence[str] | None = None) -> int:
    """Relay until signalled; print the counts."""
    ap = argparse.ArgumentParser(prog="lossy_relay", description=__doc__.split("\n\n")[0])
    ap.add_argument("--tun", required=True)
    ap.add_argument("--delay-ms", type=float, default=20.0)
    ap.add_argument("--jitter-ms", type=float, default=5.0)
    ap.add_argument("--loss", type=float, default=0.02)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = random.Random(args.seed)
    fd = open_tun(args.tun)
    stop: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda s, _f: stop.append(s))
    queue: list[tuple[float, int, bytes]] = []
    forwarded = dropped = 0
    order = itertools.count()
    print("relay ready", flush=True)
    while not stop:
        now = time.monotonic()
        while queue and queue[0][0] <= now:
            os.write(fd, heapq.heappop(queue)[2])
            forwarded += 1
        timeout = max(0.0, queue[0][0] - now) if queue else 0.1
        try:
            ready, _, _ = select.select([fd], [], [], timeout)
        except InterruptedError:
            continue
        if ready:
            packet = os.read(fd, 65535)
            if rng.random() < args.loss:
                dropped += 1
                continue
            delay = (args.delay_ms + rng.uniform(-args.jitter_ms, args.jitter_ms)) * 1e-3
            heapq.heappush(queue, (time.monotonic() + delay, next(order), packet))
    print(f"relay: forwarded {forwarded} dropped {dropped}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
