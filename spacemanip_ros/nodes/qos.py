"""QoS profiles of the nodes' topics (the plant contract's, docs/plant_contract.md)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: State, reference and command topics: reliable, volatile, and a deep writer history: a
#: reliable writer drops samples a slow reader (a recorder, a logger) has not acknowledged once
#: its history is full, so 1000 samples (10 s at 100 Hz) keep recordings whole.
QOS_STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: Inputs of a consumer that uses only the newest sample (the controller with ``sync:
#: latest``, the realtime simulator's commands, the trajectory node's time source): depth 1,
#: so a slow step skips stale samples instead of working through a backlog whose latency
#: grows without bound, and best effort, so a lost sample does not hold the later ones back
#: until the writer repairs it (a reliable reader of depth 1 starved over UDP between two
#: hosts, tools/two_hosts.py). Compatible with QOS_STREAM writers.
QOS_NEWEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
#: Goals and viewers' latched topics: a late subscriber still gets the last one.
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: tf2's broadcaster profiles (tf2_ros::DynamicBroadcasterQoS / StaticBroadcasterQoS).
QOS_TF = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
QOS_TF_STATIC = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)


def incompatible_qos_hint(policy: str) -> str:
    """Return the controller's hint for an input publisher whose QoS ``policy`` mismatches."""
    if policy != "RELIABILITY":
        return ""
    return (" (sync 'exact' reads reliable: publish reliable, or set sync:=latest, which takes "
            "best-effort and reliable publishers)")
