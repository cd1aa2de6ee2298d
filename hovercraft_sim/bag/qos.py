"""QoS of recorded topics: :class:`QosSpec` and the ``offered_qos_profiles`` YAML strings.

rosbag2 stores each topic's offered QoS as a YAML list of profiles, in the MCAP channel
metadata (always a string) and in metadata.yaml.  Metadata version 9 writes the policies by
name; versions <= 8 wrote rmw enum integers, which are read too.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml

from hovercraft_sim.bag.yaml_layout import dump_yaml
from hovercraft_sim.errors import BagError

# rmw's RMW_DURATION_INFINITE as rosbag2 writes it: {sec: INT64_MAX // 1e9, nsec: ...}.
_INFINITE_SEC = 9223372036
_INFINITE_NSEC = 854775807

# Metadata version <= 8 stored the QoS policies as rmw enum integers.
_HISTORY_FROM_INT = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY_FROM_INT = {
    0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available",
}
_DURABILITY_FROM_INT = {
    0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available",
}
_LIVELINESS_FROM_INT = {
    0: "system_default", 1: "automatic", 2: "manual_by_node", 3: "manual_by_topic", 4: "unknown",
    5: "best_available",
}

def _infinite() -> dict[str, int]:
    return {"sec": _INFINITE_SEC, "nsec": _INFINITE_NSEC}

@dataclass(frozen=True)
class QosSpec:
    """The offered QoS of a recorded topic, as far as playback needs it.

    Attributes:
        reliability: ``"reliable"`` or ``"best_effort"``.
        durability: ``"volatile"`` or ``"transient_local"`` (latched topics, e.g. map markers).
        history: ``"keep_last"`` or ``"keep_all"``.
        depth: queue depth [messages], >= 0 (0: unknown, as rosbag2 records graph offers).

    Deadline, lifespan and liveliness lease are infinite and liveliness is automatic, which is
    what rclpy publishers offer by default.
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort"):
            raise BagError(
                f"QoS reliability must be 'reliable' or 'best_effort', got {self.reliability!r}"
            )
        if self.durability not in ("volatile", "transient_local"):
            raise BagError(
                f"QoS durability must be 'volatile' or 'transient_local', got {self.durability!r}"
            )
        if self.history not in ("keep_last", "keep_all"):
            raise BagError(f"QoS history must be 'keep_last' or 'keep_all', got {self.history!r}")
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 0:
            raise BagError(f"QoS depth must be an integer >= 0, got {self.depth!r}")

    def to_profile(self) -> dict[str, Any]:
        """One profile as rosbag2 Jazzy encodes it (metadata version 9, keys in its order)."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _infinite(),
            "lifespan": _infinite(),
            "liveliness": "automatic",
            "liveliness_lease_duration": _infinite(),
            "avoid_ros_namespace_conventions": False,
        }

    def to_yaml(self) -> str:
        """The ``offered_qos_profiles`` string: a YAML list holding this one profile."""
        return dump_yaml([self.to_profile()])

    @classmethod
    def from_yaml(cls, text: str) -> QosSpec:
        """Parse an ``offered_qos_profiles`` string (first profile of the list).

        Accepts metadata version 9 (policy names) and <= 8 (rmw enum integers).  An empty
        string or list gives the default.  Policies this class cannot express are mapped to the
        rmw defaults: ``system_default``/``unknown``/``best_available`` reliability to
        ``reliable``, durability to ``volatile``, history to ``keep_last``.
        """
        if not isinstance(text, str):
            raise BagError(f"offered_qos_profiles must be a YAML string, got {type(text).__name__}")
        data = _qos_yaml_list(text)
        if not data:
            return cls()
        profile = data[0]
        if not isinstance(profile, dict):
            raise BagError(f"offered_qos_profiles[0] is not a mapping: {text[:80]!r}")
        history = _policy_name(profile.get("history", "keep_last"), _HISTORY_FROM_INT)
        reliability = _policy_name(profile.get("reliability", "reliable"), _RELIABILITY_FROM_INT)
        durability = _policy_name(profile.get("durability", "volatile"), _DURABILITY_FROM_INT)
        depth = profile.get("depth", 10)
        if isinstance(depth, bool) or not isinstance(depth, int) or depth < 0:
            raise BagError(f"offered_qos_profiles depth must be an integer >= 0, got {depth!r}")
        return cls(
            reliability=reliability if reliability == "best_effort" else "reliable",
            durability=durability if durability == "transient_local" else "volatile",
            history=history if history == "keep_all" else "keep_last",
            depth=depth,
        )

def _policy_name(value: Any, from_int: dict[int, str]) -> str:
    if isinstance(value, bool):
        raise BagError(f"QoS policy value must be a name or an rmw enum integer, got {value!r}")
    if isinstance(value, int):
        if value not in from_int:
            raise BagError(f"unknown rmw QoS policy enum value {value}")
        return from_int[value]
    if isinstance(value, str):
        return value.lower()
    raise BagError(f"QoS policy value must be a name or an rmw enum integer, got {value!r}")

def _qos_yaml_list(text: str) -> list[Any]:
    """An ``offered_qos_profiles`` string parsed as a YAML list (a lone mapping is a list of
    one; an empty string, the empty list)."""
    if not text.strip():
        return []
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise BagError(f"offered_qos_profiles is not valid YAML: {text[:80]!r}") from e
    if isinstance(data, dict):
        data = [data]
    if not isinstance(data, list):
        raise BagError(f"offered_qos_profiles is not a YAML list: {text[:80]!r}")
    return data

def qos_profiles_v9(text: str) -> list[dict[str, Any]]:
    """The channel's ``offered_qos_profiles`` string as the YAML list metadata.yaml v9 holds
    (rmw enum integers of older recordings turned into policy names).

    Raises:
        BagError: not a YAML list of mappings, or an unknown policy value.
    """
    data = _qos_yaml_list(text)
    tables = {
        "history": _HISTORY_FROM_INT,
        "reliability": _RELIABILITY_FROM_INT,
        "durability": _DURABILITY_FROM_INT,
        "liveliness": _LIVELINESS_FROM_INT,
    }
    profiles = []
    for item in data:
        if not isinstance(item, dict):
            raise BagError(f"offered_qos_profiles entry is not a mapping: {item!r}")
        profile = dict(item)
        for key, table in tables.items():
            if key in profile:
                profile[key] = _policy_name(profile[key], table)
        profiles.append(profile)
    return profiles
