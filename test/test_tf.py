"""Transforms: world -> base_link per tick, base_link -> facet_* static; what a viewer gets.

The live graph publishes geometry_msgs/TransformStamped; bags carry tf2_msgs/msg/TFMessage on
/tf and /tf_static, encoded without tf2_msgs (not among the ROS wheels).  The oracle is
rosbags, which builds its decoder from the schema stored in the bag, as Foxglove does, and
carries its own CDR serializer and type hashing.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from geometry_msgs.msg import TransformStamped
from ros_harness import ros_harness
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Range

from hovercraft_autopilot.facets import FACET_AZIMUTHS, FACET_NAMES
from hovercraft_sim.bag import FALLBACK_DEFINITIONS, BagReader
from hovercraft_sim.data.recording import write_flight_bag
from hovercraft_sim.data.tf import (
    TF_TYPE,
    base_link_msg,
    facet_msgs,
    tf_message_cdr,
    tf_message_cdr_of_transform,
    tf_message_from_cdr,
)
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import StartPose

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def test_tf_message_cdr_is_the_standard_serialization() -> None:
    transforms = [base_link_msg(1_230_000_000, 4.6, 0.35, math.radians(75.0)),
                  *facet_msgs(1_000_000_000)]
    ours = tf_message_cdr(transforms)
    tf_cls = TYPESTORE.types["tf2_msgs/msg/TFMessage"]
    ts_cls = TYPESTORE.types["geometry_msgs/msg/TransformStamped"]
    header = TYPESTORE.types["std_msgs/msg/Header"]
    time = TYPESTORE.types["builtin_interfaces/msg/Time"]
    tr = TYPESTORE.types["geometry_msgs/msg/Transform"]
    vec = TYPESTORE.types["geometry_msgs/msg/Vector3"]
    quat = TYPESTORE.types["geometry_msgs/msg/Quaternion"]
    theirs = TYPESTORE.serialize_cdr(tf_cls(transforms=[ts_cls(
        header=header(stamp=time(sec=m.header.stamp.sec, nanosec=m.header.stamp.nanosec),
                      frame_id=m.header.frame_id),
        child_frame_id=m.child_frame_id,
        transform=tr(translation=vec(x=m.transform.translation.x, y=m.transform.translation.y,
                                     z=m.transform.translation.z),
                     rotation=quat(x=m.transform.rotation.x, y=m.transform.rotation.y,
                                   z=m.transform.rotation.z, w=m.transform.rotation.w)))
        for m in transforms]), "tf2_msgs/msg/TFMessage")
    assert ours == bytes(theirs)
    back = tf_message_from_cdr(ours)
    assert back.transforms == transforms


@pytest.mark.parametrize(("frame", "child"), [("world", "base_link"), ("w", "b"),
                                              ("map", "facet_left_105"), ("", "")])
def test_a_transforms_cdr_reencoded_as_a_tf_message_is_its_serialization(
        frame: str, child: str) -> None:
    """The recorder's and the live view's per-tick /tf: the transform's CDR re-encoded
    equals the TFMessage of the transform, whatever padding the frame names leave."""
    from rclpy.serialization import serialize_message

    m = base_link_msg(1_234_567_890, 4.6, -0.35, 1.3)
    m.header.frame_id, m.child_frame_id = frame, child
    assert tf_message_cdr_of_transform(serialize_message(m)) == tf_message_cdr([m])
    with pytest.raises(ValueError):
        tf_message_cdr_of_transform(serialize_message(m)[:-8])


def test_tf_message_schema_and_hash_are_jazzys() -> None:
    text, rihs = FALLBACK_DEFINITIONS[TF_TYPE]
    assert rihs == TYPESTORE.hash_rihs01(TF_TYPE)
    assert text.split() == ["geometry_msgs/TransformStamped[]", "transforms"]


def test_facet_frames_are_those_the_range_messages_name() -> None:
    from hovercraft_autopilot.messages import range_msg

    frames = [m.child_frame_id for m in facet_msgs(1)]
    assert frames == [range_msg(1, i, 0.0, 0.01, 0.0, 1.0, 0.0).header.frame_id
                      for i in range(len(FACET_NAMES))]
    for m, az in zip(facet_msgs(1), FACET_AZIMUTHS, strict=True):
        assert m.header.frame_id == "base_link"
        assert 2 * math.atan2(m.transform.rotation.z, m.transform.rotation.w) == \
            pytest.approx(az, abs=1e-12)


@pytest.mark.slow
def test_a_bag_places_the_craft_and_the_facets_for_a_viewer(corridor_1m, fig3_start: StartPose,
                                                            tmp_path: Path) -> None:
    result = fly(corridor_1m, fig3_start, duration=2.0)
    bag = write_flight_bag(result, corridor_1m, tmp_path / "bag")
    tf: list = []
    static: list = []
    odom: list = []
    with AnyReader([bag]) as reader:               # decoders from the bag's own schemas
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types["/tf"] == types["/tf_static"] == TF_TYPE
        for connection, _t, raw in reader.messages():
            if connection.topic in ("/tf", "/tf_static", "/hovercraft/ground_truth/odom"):
                msg = reader.deserialize(raw, connection.msgtype)
                {"/tf": tf, "/tf_static": static,
                 "/hovercraft/ground_truth/odom": odom}[connection.topic].append(msg)
    assert len(tf) == len(odom) > 100
    for t, o in zip(tf, odom, strict=True):
        (x,) = t.transforms
        assert (x.header.frame_id, x.child_frame_id) == ("world", "base_link")
        assert (x.header.stamp.sec, x.header.stamp.nanosec) == \
            (o.header.stamp.sec, o.header.stamp.nanosec)
        assert (x.transform.translation.x, x.transform.translation.y) == \
            (o.pose.pose.position.x, o.pose.pose.position.y)
        assert (x.transform.rotation.z, x.transform.rotation.w) == \
            (o.pose.pose.orientation.z, o.pose.pose.orientation.w)
    frames = {x.child_frame_id for x in static[-1].transforms}
    assert frames == {f"facet_{n}" for n in FACET_NAMES}
    # the package's own reader gives the same transforms
    ours = [m for _, _, m in BagReader(bag).messages(["/tf"])]
    assert [m.transforms[0].transform.translation.x for m in ours] == \
        [t.transforms[0].transform.translation.x for t in tf]


@pytest.mark.ros
def test_the_simulator_publishes_the_transforms(corridor_1m) -> None:
    from hovercraft_sim.nodes.simulator_node import QOS_FACETS, SimulatorNode

    with ros_harness() as h:
        eye = h.collect(Range, "eye/left_30")
        poses = h.collect(TransformStamped, "ground_truth/transform")
        h.add(SimulatorNode(corridor_1m, context=h.context))
        assert h.spin_until(lambda: len(poses) >= 5 and len(eye) >= 1, timeout=60.0)
        facets = h.collect(TransformStamped, "facet_transforms", QOS_FACETS)  # late joiner
        assert h.spin_until(lambda: len(facets) == 8)
        assert {m.child_frame_id for m in facets} >= {eye[0].header.frame_id}
        assert poses[0].header.frame_id == "world" and poses[0].child_frame_id == "base_link"
