"""
Over real DDS: a filtered replay publishes the bag's recorded ``/clock``.

A replay filtered with ``--topics /joint_states`` of a bag that recorded ``/clock`` (simulation
time) publishes that ``/clock``, in the time base of the messages' stamps, not the recording's
log time.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import support_bags as sup
from support_bag_peers import run_replay

from spacemanip_ros.bag.qos import make_profile
from spacemanip_ros.bag.topics import CONTRACT_TOPICS
from spacemanip_ros.bag.writer import BagWriter

T0 = 1_797_000_000_000_000_000  # log time: the recorder's wall clock
PERIOD = 40_000_000
N = 20


@pytest.mark.dds
def test_filtered_replay_keeps_the_sim_time_clock(tmp_path: Path, domain: int) -> None:
    bag_dir = tmp_path / "simtime"
    sim_ns = []
    with BagWriter(bag_dir, chunk_size=4096) as bag:
        for topic in ("/clock", "/joint_states"):
            bag.add_topic(topic, CONTRACT_TOPICS[topic], [make_profile()])
        for i in range(N):
            clock = sup.contract_message("/clock", i)
            sim_ns.append(clock.clock.sec * 1_000_000_000 + clock.clock.nanosec)
            bag.write("/clock", sup.encode("/clock", clock), T0 + i * PERIOD)
            bag.write("/joint_states", sup.encode("/joint_states",
                                                   sup.contract_message("/joint_states", i)),
                      T0 + i * PERIOD + 1000)
    got = run_replay(bag_dir, domain, 2 * N, ["/joint_states", "/clock"],
                                 ["--topics", "/joint_states"], tmp_path / "rx.json")
    clock = [r["clock_ns"] for r in got if r["topic"] == "/clock"]
    assert clock == sim_ns, f"/clock must be the recorded sim time, got {clock[:3]}"
    assert max(clock) < 10**13 < T0  # simulation seconds, not the log time
    assert sum(r["topic"] == "/joint_states" for r in got) == N
