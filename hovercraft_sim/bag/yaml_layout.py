"""YAML in the layout rosbag2 (yaml-cpp) writes: block style, keys in insertion order, null as
``~``, no anchors.  Used for metadata.yaml and the ``offered_qos_profiles`` strings."""

from __future__ import annotations

from typing import Any

import yaml


class _Dumper(yaml.SafeDumper):
    def ignore_aliases(self, data: Any) -> bool:
        return True


_Dumper.add_representer(
    type(None), lambda dumper, _value: dumper.represent_scalar("tag:yaml.org,2002:null", "~")
)


def dump_yaml(data: Any) -> str:
    """``data`` as rosbag2 writes YAML, without the final newline."""
    text = yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=1000)
    return text.rstrip("\n")
