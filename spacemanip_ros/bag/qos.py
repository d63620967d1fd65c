"""
Offered QoS profiles as rosbag2 Jazzy stores them (metadata version 9).

A profile is a plain dict with rosbag2's field order and lower-case policy names; the same list is
serialised twice: as the YAML text of the channel metadata ``offered_qos_profiles`` and as a YAML
list in ``metadata.yaml`` (readers match connections on it, so both must agree). rclpy is imported
only by the two conversion functions, used by the recorder and the player.
"""

from __future__ import annotations

from typing import Any

import yaml

#: 2^63 - 1 ns split into seconds and nanoseconds: what rmw reports for "infinite" durations.
INFINITE = {"sec": 9223372036, "nsec": 854775807}
POLICY_FIELDS = ("history", "reliability", "durability", "liveliness")
DURATION_FIELDS = ("deadline", "lifespan", "liveliness_lease_duration")
#: Integer enum values of metadata version <= 8 (rmw order), to read older bags.
_LEGACY = {
    "history": ["system_default", "keep_last", "keep_all", "unknown"],
    "reliability": ["system_default", "reliable", "best_effort", "unknown", "best_available"],
    "durability": ["system_default", "transient_local", "volatile", "unknown", "best_available"],
    "liveliness": ["system_default", "automatic", "", "manual_by_topic", "unknown",
                   "best_available"],
}

QosProfile = dict[str, Any]


def make_profile(reliability: str = "reliable", durability: str = "volatile",
                 history: str = "unknown", depth: int = 0) -> QosProfile:
    """
    Build one offered profile in rosbag2's field order, with infinite durations.

    :param reliability: ``reliable`` or ``best_effort``.
    :param durability: ``volatile`` or ``transient_local``.
    :param history: ``unknown`` is what Fast DDS endpoint info reports.
    :param depth: History depth (0 when unknown).
    :returns: Profile dict.
    """
    return {
        "history": history, "depth": int(depth), "reliability": reliability,
        "durability": durability, "deadline": dict(INFINITE), "lifespan": dict(INFINITE),
        "liveliness": "automatic", "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


def profiles_to_yaml(profiles: list[QosProfile]) -> str:
    """
    Serialise profiles as the channel metadata text (block style, no trailing newline).

    :param profiles: Offered profiles, one per publisher.
    :returns: YAML text.
    """
    if not profiles:
        return "[]"
    return yaml.safe_dump(profiles, sort_keys=False, default_flow_style=False).rstrip("\n")


def normalize_profile(raw: dict[str, Any]) -> QosProfile:
    """
    Normalise a profile read from a bag (v9 names or v<=8 integers) to the v9 dict form.

    :param raw: Profile mapping as parsed from YAML.
    :returns: Profile dict with string policies and {sec, nsec} durations.
    """
    out = make_profile()
    for key in POLICY_FIELDS:
        value = raw.get(key, out[key])
        if isinstance(value, int):
            names = _LEGACY[key]
            value = names[value] if 0 <= value < len(names) else "unknown"
        out[key] = str(value)
    out["depth"] = int(raw.get("depth", 0))
    for key in DURATION_FIELDS:
        value = raw.get(key) or INFINITE
        out[key] = {"sec": int(value.get("sec", 0)), "nsec": int(value.get("nsec", 0))}
    out["avoid_ros_namespace_conventions"] = bool(raw.get("avoid_ros_namespace_conventions"))
    return out


def profiles_from_yaml(text: str | list | None) -> list[QosProfile]:
    """
    Parse ``offered_qos_profiles`` from channel metadata text or a metadata.yaml list.

    :param text: YAML text (v<=8 and channel metadata), an already parsed list (v9), or None.
    :returns: Normalised profiles (empty when none were recorded).
    """
    parsed = yaml.safe_load(text) if isinstance(text, str) else text
    return [normalize_profile(p) for p in (parsed or []) if isinstance(p, dict)]


def _duration_dict(duration: Any) -> dict[str, int]:
    ns = int(duration.nanoseconds)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def profile_from_rclpy(qos: Any) -> QosProfile:
    """
    Convert an rclpy ``QoSProfile`` (e.g. from ``get_publishers_info_by_topic``) to a dict.

    :param qos: ``rclpy.qos.QoSProfile``.
    :returns: Profile dict with lower-case policy names.
    """
    return {
        "history": qos.history.name.lower(), "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(), "durability": qos.durability.name.lower(),
        "deadline": _duration_dict(qos.deadline), "lifespan": _duration_dict(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def playback_qos(profiles: list[QosProfile], depth: int = 10) -> Any:
    """
    Choose the QoS a player offers, as rosbag2 does.

    Reliability and durability are the recorded ones when every offer agrees on them, else
    reliable/volatile; history is keep_last(depth) either way.

    :param profiles: Offered profiles recorded for the topic.
    :param depth: Keep-last depth of the player's publisher.
    :returns: ``rclpy.qos.QoSProfile``.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: PLC0415 - rclpy: player only

    reliability, durability = "reliable", "volatile"
    if profiles and len({(p["reliability"], p["durability"]) for p in profiles}) == 1:
        if profiles[0]["reliability"] in ("reliable", "best_effort"):
            reliability = profiles[0]["reliability"]
        if profiles[0]["durability"] in ("volatile", "transient_local"):
            durability = profiles[0]["durability"]
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy[reliability.upper()],
        durability=DurabilityPolicy[durability.upper()],
    )
