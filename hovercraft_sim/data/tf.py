"""Transforms of the hovercraft: ``world`` -> ``base_link`` and ``base_link`` -> ``facet_*``.

Frames (REP 103): ``world`` is the simulated world's fixed frame (x east, y north, z up),
the frame of the walls and of ``ground_truth/odom``; ``base_link`` is the hull (x forward,
y left); ``facet_<name>`` is a frame at the eye (the centre of the hull, where the
simulator casts its rays) whose x axis is the facet's optical axis, at the facet's azimuth
from ``base_link``'s x axis, as the Range messages' ``frame_id`` names it.  REP 105's
``map`` -> ``odom`` -> ``base_link`` chain is for a craft that estimates its own pose; this
one is the simulator's ground truth, which Gazebo and stage call ``world`` too (a real craft
with an odometry estimator would publish ``odom`` -> ``base_link`` beside it).

``tf2_msgs`` is not among the ROS 2 wheels on PyPI, so the graph publishes
geometry_msgs/msg/TransformStamped (which Foxglove reads as transforms): one per tick on
``ground_truth/transform`` and the 8 static ones, latched, on ``facet_transforms``.  Where
tf2_msgs is importable (a full ROS 2 install) the simulator also sends them as tf2 does, on
``/tf`` and ``/tf_static`` (:class:`TfBroadcaster`), for tf2_echo and RViz.  Bags
and the live view carry the standard ``/tf`` and ``/tf_static`` topics of type
tf2_msgs/msg/TFMessage, encoded here (:func:`tf_message_cdr`) with the schema of
:data:`hovercraft_sim.bag.schema.FALLBACK_DEFINITIONS`: that is what ``ros2 bag play``, tf2 and
RViz users replay, and what Foxglove's 3D panel reads from a bag.  The CDR codec is the
bag format's (:mod:`hovercraft_sim.bag.tf_message`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from geometry_msgs.msg import TransformStamped

from hovercraft_autopilot.conventions import FACET_TRANSFORMS, TRANSFORM
from hovercraft_autopilot.facets import FACET_AZIMUTHS, FACET_NAMES
from hovercraft_autopilot.messages import BASE_FRAME, WORLD_FRAME, to_time
from hovercraft_sim.bag.tf_message import (  # noqa: F401  (the tf names, re-exported)
    TF_TYPE,
    TFMessage,
    tf_message_cdr,
    tf_message_cdr_of_transform,
    tf_message_from_cdr,
)

#: live topic (relative, TransformStamped) -> bag / live-view topic (global, TFMessage)
TF_TOPICS = {TRANSFORM: "/tf", FACET_TRANSFORMS: "/tf_static"}


def facet_frame(name: str) -> str:
    """The frame of a facet (``facet_left_30``), as its Range messages name it."""
    return f"facet_{name}"


def transform_msg(ns: int, parent: str, child: str, x: float, y: float,
                  yaw: float) -> TransformStamped:
    """A planar transform: ``child`` at (x, y) [m] in ``parent``, rotated by ``yaw`` [rad]
    about z (REP 103), stamped ``ns`` [ns]."""
    m = TransformStamped()
    m.header.stamp = to_time(ns)
    m.header.frame_id = parent
    m.child_frame_id = child
    m.transform.translation.x = float(x)
    m.transform.translation.y = float(y)
    m.transform.rotation.z = math.sin(0.5 * yaw)
    m.transform.rotation.w = math.cos(0.5 * yaw)
    return m


def base_link_msg(ns: int, x: float, y: float, psi: float) -> TransformStamped:
    """``world`` -> ``base_link`` at the craft's pose (x, y [m], heading psi [rad])."""
    return transform_msg(ns, WORLD_FRAME, BASE_FRAME, x, y, psi)


def facet_msgs(ns: int) -> list[TransformStamped]:
    """The 8 static ``base_link`` -> ``facet_*`` transforms (eye at the hull's centre)."""
    return [transform_msg(ns, BASE_FRAME, facet_frame(n), 0.0, 0.0, az)
            for n, az in zip(FACET_NAMES, FACET_AZIMUTHS, strict=True)]


class StaticTransforms:
    """What ``/tf_static`` holds: every static transform seen, one per child frame; each
    new one gives a TFMessage with all of them (``/tf_static`` is latched with depth 1, so
    the last message must carry every frame)."""

    def __init__(self) -> None:
        self._by_child: dict[str, TransformStamped] = {}

    def add(self, transforms: Iterable[TransformStamped]) -> bytes:
        """Add ``transforms``; returns the CDR of the TFMessage with all of them."""
        for m in transforms:
            self._by_child[m.child_frame_id] = m
        return tf_message_cdr(list(self._by_child.values()))


def tf2_message_class() -> type | None:
    """tf2_msgs/msg/TFMessage where tf2_msgs is importable (a full ROS 2 install), else
    None (the PyPI wheels have no tf2_msgs)."""
    try:
        from tf2_msgs.msg import TFMessage as Tf2Message
    except ImportError:
        return None
    return Tf2Message


class TfBroadcaster:
    """``/tf`` and ``/tf_static`` on the ROS graph, as tf2's broadcasters send them (``/tf``
    reliable, volatile, keep last 100; ``/tf_static`` reliable, transient local, keep last 1,
    every static transform in its one message), beside the TransformStamped topics.  Where
    tf2_msgs is not importable it publishes nothing (:attr:`available` is false)."""

    def __init__(self, node: object) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        self._cls = tf2_message_class()
        self.available = self._cls is not None
        self.pub_tf = self.pub_static = None
        if self._cls is None:
            return
        reliable = dict(history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_tf = node.create_publisher(  # type: ignore[attr-defined]
            self._cls, TF_TOPICS[TRANSFORM],
            QoSProfile(depth=100, durability=DurabilityPolicy.VOLATILE, **reliable))
        self.pub_static = node.create_publisher(  # type: ignore[attr-defined]
            self._cls, TF_TOPICS[FACET_TRANSFORMS], QoSProfile(
                depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, **reliable))

    def message(self, transforms: list[TransformStamped]) -> object:
        """A tf2_msgs TFMessage of ``transforms`` (only when :attr:`available`)."""
        assert self._cls is not None
        return self._cls(transforms=transforms)

    def publish_static(self, transforms: list[TransformStamped]) -> None:
        """Latch every static transform on ``/tf_static``, in one message."""
        if self.pub_static is not None:
            self.pub_static.publish(self.message(transforms))
