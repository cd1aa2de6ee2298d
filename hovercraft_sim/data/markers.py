"""The corridor's walls and exits as visualization_msgs/MarkerArray (frame ``world``)."""

from __future__ import annotations

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from hovercraft_autopilot.messages import WORLD_FRAME, to_time


def walls_marker_array(world, stamp_ns: int) -> MarkerArray:
    """One LINE_STRIP per wall polyline (grey; a textureless wall, which the eye reads no
    flow from, light grey in namespace ``textureless_walls``) and per exit gate (green),
    0.02 m wide."""
    out = MarkerArray()
    textured = getattr(world, "textured", None) or [True] * len(world.wall_polylines())
    strips = [(pl, (0.2, 0.2, 0.2), "walls") if flag else
              (pl, (0.7, 0.7, 0.7), "textureless_walls")
              for pl, flag in zip(world.wall_polylines(), textured, strict=True)]
    strips += [(((g[0], g[1]), (g[2], g[3])), (0.1, 0.7, 0.2), "exits") for g in world.exits]
    for i, (points, rgb, ns) in enumerate(strips):
        m = Marker()
        m.header.stamp = to_time(stamp_ns)
        m.header.frame_id = WORLD_FRAME
        m.ns = ns
        m.id = i
        m.type = Marker.LINE_STRIP
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = 0.02
        m.color.r, m.color.g, m.color.b = rgb
        m.color.a = 1.0
        m.points = [Point(x=float(px), y=float(py), z=0.0) for px, py in points]
        out.markers.append(m)
    return out
