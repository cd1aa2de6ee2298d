"""``player`` node: publish a recorded bag on its topics, with its timing and QoS.

The counterpart of ``ros2 bag play`` (rosbag2 is not on PyPI): one publisher per played
topic, typed from the bag's schema names and offered with the QoS recorded in the channel
metadata (:func:`hovercraft_sim.data.player.playback_qos`; latched topics stay latched), CDR
bytes published as they were recorded, paced by log time
(:class:`hovercraft_sim.data.player.Player`;
the publishers are :class:`hovercraft_sim.data.player.BagPublishers`, which ``hovercraft bag
play`` uses too).  With ``clock`` > 0 it publishes the playback time on ``/clock`` at that
rate [Hz], so that nodes started with ``use_sim_time:=true`` follow the bag.

Parameters (all read-only): ``bag`` (directory or .mcap), ``rate``, ``start_offset`` [s],
``loop``, ``topics`` (full names; none: all), ``remap`` (``/from:=/to`` items), ``clock``
[Hz], ``delay`` [s], ``wait_for_subscribers`` [s].  SIGINT/SIGTERM stop the playback
between two messages.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node

from hovercraft_autopilot.nodes.parameters import declare_read_only
from hovercraft_autopilot.nodes.process import run_node
from hovercraft_sim.bag.reader import BagReader
from hovercraft_sim.data.player import BagPublishers, PlayOptions, PlayStats, parse_remaps
from hovercraft_sim.errors import BagError
from hovercraft_sim.sim.schemas import player as player_schema


class PlayerNode(Node):
    """A bag's topics published from the node's parameters; :meth:`play` runs the playback
    (:class:`hovercraft_sim.data.player.BagPublishers`)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("player", **kwargs)
        declare_read_only(self, player_schema())
        path = self.get_parameter("bag").value
        if not path:
            raise BagError("parameter bag: give the bag directory to play (-p bag:=DIR)")
        self.options = self._options()
        self.playback = BagPublishers(self, BagReader(path), self.options)

    def _array(self, name: str) -> list[str]:
        try:
            return list(self.get_parameter(name).value or [])
        except ParameterUninitializedException:
            return []

    def _options(self) -> PlayOptions:
        topics = self._array("topics")
        return PlayOptions(rate=float(self.get_parameter("rate").value),
                           start=float(self.get_parameter("start_offset").value),
                           loop=bool(self.get_parameter("loop").value),
                           topics=tuple(topics) if topics else None,
                           remap=parse_remaps(self._array("remap")),
                           clock_hz=float(self.get_parameter("clock").value),
                           delay=float(self.get_parameter("delay").value),
                           wait_for_subscribers=float(
                               self.get_parameter("wait_for_subscribers").value))

    def play(self, stop: Any = None) -> PlayStats:
        """Play until the end (or, looping, until ``stop()`` is true or rclpy shuts down)."""
        return self.playback.play(stop)


def _play(node: PlayerNode, _executor: Any, stopped: Callable[[], bool]) -> None:
    stats = node.play(stopped)
    median, worst = stats.lateness_summary()
    print(f"player: published {sum(stats.published.values())} messages on "
          f"{len(stats.published)} topics (lateness median {median * 1e3:.2f} ms, worst "
          f"{worst * 1e3:.2f} ms)", file=sys.stderr)


def main(args: list[str] | None = None) -> int:
    """Console script ``player``: play the bag (until SIGINT, SIGTERM or SIGHUP when
    looping).  Exit code 0, or 1 on a bad bag or parameter."""
    return run_node(PlayerNode, args, name="player", body=_play)


if __name__ == "__main__":
    raise SystemExit(main())
