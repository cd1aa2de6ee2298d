"""Generate the shipped worlds (``worlds/*.yaml``) from a few named geometric parameters.

Each world of section 4 of Serres & Ruffier (2015) is built by :func:`build_world` from the
parameters in :data:`DEFAULTS` (metres, degrees), which any keyword argument overrides, so that
the geometry can be varied for sensitivity studies::

    from hovercraft_sim.world import world_from_dict
    from hovercraft_sim.world.generator import build_world
    world = world_from_dict(build_world("lmaze_1.0", width=0.9))

The tables :data:`PAPER_WORLDS`, :data:`GENERALITY_WORLDS`, :data:`LIMIT_WORLDS` and
:data:`NEW_WORLDS` sort the worlds by what they test, and :func:`default_duration` gives a
flight's time limit in each from its centre line.  ``worlds/make_worlds.py`` (or ``python -m
hovercraft_sim.world.generator --out DIR``) rewrites the YAML files; ``--previews DIR`` also
draws a PNG preview of each world (matplotlib).  What was read from the paper and what was
chosen is documented in ``docs/worlds.md``.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hovercraft_sim.errors import WorldError
from hovercraft_sim.world.base import HULL_LENGTH, HULL_WIDTH
from hovercraft_sim.world.loading import load_world, shipped_worlds

ARENA = [0.0, 0.0, 6.0, 6.0]
"""The paper's environment: a 6 m x 6 m arena (section 2.1) [m]."""

DEFAULTS: dict[str, dict[str, Any]] = {
    # Fig. 3: 1 m wide corridor, 45 degree bend 2.5 m from the starting point, turning left.
    "bend45": {
        "width": 1.0,  # [m] corridor width
        "axis_x": 4.5,  # [m] centre line of the first (northbound) straight
        "start_y": 0.35,  # [m] y0 of the starting points
        # 4.1: "a bend located 2.5 m from the starting-point".  The text does not say along
        # what: ``bend_measured_to`` reads it along the corridor axis (the axis bends 2.5 m
        # from the starts); "outer_corner": to the corner of the wall the craft follows
        # from the start (the right, outer wall; axis bend 2.5 - 0.5 tan(22.5 deg) =
        # 2.293 m), "inner_corner": to the left wall's corner (axis bend 2.707 m).  With
        # the calibrated defaults the axis meets one more of the judged numbers than the
        # outer corner (docs/worlds.md, docs/model.md).
        "bend_distance": 2.5,  # [m] from the starting points to the bend (see above)
        "bend_measured_to": "axis",  # axis, outer_corner or inner_corner
        "bend_deg": 45.0,  # [deg] left turn at the bend
        "leg2_length": 3.5,  # [m] centre line after the bend, up to the exit gate
        "start_x": [4.2, 4.3, 4.4, 4.5, 4.6, 4.7, 4.8],  # [m] Fig. 3a
        "psi0_deg": 75.0,
        "psi_set_deg": 90.0,
    },
    # Fig. 4: corridors with four L-junctions, about 17 m of centre line.
    "lmaze_0.8": {
        "width": 0.8,
        "first_x": 4.5,  # [m] centre line of leg 1 (north)
        "top_y": 4.8,  # [m] centre line of leg 2 (west)
        "mid_x": 2.6,  # [m] centre line of leg 3 (south)
        "bottom_y": 0.8,  # [m] centre line of leg 4 (west)
        "last_x": 0.8,  # [m] centre line of leg 5 (north)
        "exit_y": 5.3,  # [m] exit gate across leg 5
        "start_x": [4.25, 4.35, 4.40, 4.50, 4.60, 4.70, 4.75],  # [m] Fig. 4a
        "start_y": 0.35,
        "psi0_deg": 75.0,
        "psi_set_deg": 90.0,
    },
    "lmaze_1.0": {
        "width": 1.0,
        "first_x": 4.5,
        "top_y": 4.8,
        "mid_x": 2.6,
        "bottom_y": 0.8,
        "last_x": 0.8,
        "exit_y": 5.3,
        "start_x": [4.2, 4.3, 4.4, 4.5, 4.6, 4.7, 4.8],  # [m] Fig. 4c
        "start_y": 0.35,
        "psi0_deg": 75.0,
        "psi_set_deg": 90.0,
    },
    "lmaze_1.2": {
        "width": 1.2,
        "first_x": 4.4,  # walls at x = 3.8 and 5.0 hold x0 = 4.0 ... 4.8
        "top_y": 4.8,
        "mid_x": 2.6,
        "bottom_y": 0.8,
        "last_x": 0.8,
        "exit_y": 5.3,
        "start_x": [4.0, 4.1, 4.2, 4.3, 4.4, 4.5, 4.6, 4.7, 4.8],  # [m] Fig. 4b
        "start_y": 0.35,
        "psi0_deg": 75.0,
        "psi_set_deg": 90.0,
    },
    # Fig. 5: converging (27 deg taper), straight 0.8 m section at 63 deg, diverging.
    "tapered": {
        "entrance_width": 2.6,  # [m] the widest, at x = 0
        "entrance_y": 0.0,  # [m] lower end of the entrance
        "converge_axis_deg": 15.0,  # [deg] axis of the converging section (= psi0)
        "taper_deg": 27.0,  # [deg] angle between the two walls of a tapered section
        "straight_width": 0.8,  # [m]
        "straight_heading_deg": 63.0,  # [deg]
        "straight_length": 0.6,  # [m]
        "diverge_axis_deg": 90.0,  # [deg] axis of the diverging section
        "exit_y": 5.9,  # [m] exit gate, across the diverging section
        "start_x": 0.35,
        "start_y": [0.50, 0.75, 1.00, 1.25, 1.50, 1.75, 2.00, 2.25],  # [m] Fig. 5a
        "psi0_deg": 15.0,
        "psi_set_deg": 15.0,
    },
    # Fig. 6: 0.8 m wide S-shaped passage left by two baffles in a wider tunnel.
    "s_turn": {
        "tunnel_width": 2.0,  # [m] the tunnel spans x in [0, tunnel_width]
        "tunnel_length": 5.0,  # [m] it runs north from y = 0 to the exit gate
        "passage": 0.8,  # [m] width of the S-shaped passage
        "first_baffle_y": 2.0,  # [m] baffle from the left (west) wall; the next one from the
        # right wall, ``passage`` further north
        "starts": [[0.5, 0.35, 35.0], [0.5, 0.35, 40.0], [0.5, 0.35, 45.0],
                   [0.5, 0.35, 50.0], [1.5, 0.35, 70.0], [1.5, 0.35, 80.0],
                   [1.5, 0.35, 90.0], [1.5, 0.35, 95.0]],  # [m, m, deg] Fig. 6a
        "psi_set_deg": 90.0,
    },
    # The paper's title: a U-shaped turn (two 1 m lanes, a divider and a square end).
    "u_turn": {
        "width": 1.0,  # [m] width of each lane
        "right_x": 5.0,  # [m] east wall of the northbound lane
        "divider_length": 4.0,  # [m] the divider runs from y = 0 to this y
        "start_x": [4.3, 4.5, 4.7],
        "start_y": 0.35,
        "psi0_deg": [75.0, 90.0, 105.0],
        "psi_set_deg": 90.0,
    },
    # Corridors the paper did not fly, to check that the autopilot generalises: other widths,
    # turn angles, turn orders and a junction.  A polyline corridor is given by its width,
    # the start of its centre line and (heading [deg], length [m]) legs.
    "zigzag60": {
        "width": 1.0,
        "origin": [1.5, 0.0],  # [m] start of the centre line (on the start wall)
        "legs": [[90.0, 1.8], [30.0, 1.6], [90.0, 1.0], [150.0, 1.6], [90.0, 1.2]],
        "start_offsets": [-0.3, -0.15, 0.0, 0.15, 0.3],  # [m] across the entrance
        "start_y": 0.35,  # [m] along the first leg
        "psi0_deg": [75.0, 90.0, 105.0],
        "psi_set_deg": 90.0,
    },
    "lmaze_right_0.9": {
        "width": 0.9,
        "origin": [1.5, 0.0],
        "legs": [[90.0, 4.8], [0.0, 1.9], [-90.0, 4.0], [0.0, 1.8], [90.0, 4.5]],
        "start_offsets": [-0.25, -0.12, 0.0, 0.12, 0.25],
        "start_y": 0.35,
        "psi0_deg": [75.0, 90.0, 105.0],
        "psi_set_deg": 90.0,
    },
    "bend120_1.2": {
        "width": 1.2,
        "origin": [4.5, 0.0],
        "legs": [[90.0, 3.4], [210.0, 3.4]],
        "start_offsets": [-0.35, -0.18, 0.0, 0.18, 0.35],
        "start_y": 0.35,
        "psi0_deg": [75.0, 90.0, 105.0],
        "psi_set_deg": 90.0,
    },
    "narrow_0.7": {
        "width": 0.7,
        "origin": [1.0, 0.0],
        "legs": [[90.0, 2.5], [0.0, 2.5], [90.0, 2.5], [180.0, 1.5]],
        "start_offsets": [-0.15, -0.07, 0.0, 0.07, 0.15],
        "start_y": 0.35,
        "psi0_deg": [80.0, 90.0, 100.0],
        "psi_set_deg": 90.0,
    },
    "wide_1.5": {
        "width": 1.5,
        "origin": [1.0, 0.0],
        "legs": [[90.0, 2.4], [0.0, 3.0], [90.0, 2.6]],
        "start_offsets": [-0.5, -0.25, 0.0, 0.25, 0.5],
        "start_y": 0.35,
        "psi0_deg": [75.0, 90.0, 105.0],
        "psi_set_deg": 90.0,
    },
    # A T-junction: a stem north into a cross corridor open at both ends.
    "tjunction": {
        "width": 1.0,
        "stem_x": 3.0,  # [m] centre line of the stem
        "stem_length": 3.5,  # [m] from the start wall to the cross corridor
        "arm_length": 2.5,  # [m] from the stem's centre line to each exit gate
        "start_offsets": [-0.3, -0.15, 0.0, 0.15, 0.3],
        "start_y": 0.35,
        "psi0_deg": [75.0, 90.0, 105.0],
        "psi_set_deg": 90.0,
    },
    # Harder corridors for the robust autopilot (docs/worlds.md): thin baffles with free tips,
    # and a textureless wall stretch on each side of a corridor (the eye reads no flow there).
    "baffles": {
        "tunnel_width": 1.6,  # [m] the tunnel spans x in [0, tunnel_width]
        "tunnel_length": 5.8,  # [m] north from y = 0 to the exit gate
        "passage": 0.8,  # [m] gap each zero-thickness baffle leaves
        "baffle_y": [1.6, 3.0, 4.4],  # [m] baffles, alternately from the left (west) wall
        # and the right wall
        "start_offsets": [-0.25, -0.12, 0.0, 0.12, 0.25],  # [m] about the first passage's centre
        "start_y": 0.35,
        "psi0_deg": [75.0, 90.0, 105.0],
        "psi_set_deg": 90.0,
    },
    "textureless": {
        "width": 1.0,
        "axis_x": 4.0,  # [m] centre line of the first (northbound) leg
        "turn_y": 4.0,  # [m] centre line of the second (westbound) leg
        "exit_x": 1.0,  # [m] exit gate across the second leg
        "right_blank": [0.8, 2.2],  # [m] y span of the right wall without texture
        "left_blank": [2.2, 3.2],  # [m] y span of the left wall without texture
        "start_offsets": [-0.3, -0.15, 0.0, 0.15, 0.3],
        "start_y": 0.35,
        "psi0_deg": [75.0, 90.0, 105.0],
        "psi_set_deg": 90.0,
    },
}
"""Default parameters of each shipped world (metres, degrees)."""

PAPER_WORLDS = ("bend45", "lmaze_0.8", "lmaze_1.0", "lmaze_1.2", "tapered", "s_turn", "u_turn")
"""The corridors of the paper's section 4 (and its title's U-turn)."""

POLYLINE_WORLDS = ("zigzag60", "lmaze_right_0.9", "wide_1.5", "bend120_1.2", "narrow_0.7")
"""Corridors given by a centre line of legs."""

GENERALITY_WORLDS = ("zigzag60", "lmaze_right_0.9", "wide_1.5", "tjunction")
"""Corridors the paper did not fly (other widths, turn angles, turn orders, a junction),
held out of the calibration to test how it generalises."""

LIMIT_WORLDS = ("bend120_1.2", "narrow_0.7")
"""Corridors past what the autopilot can be expected to fly, kept to show where it stops: a
120 deg hairpin (its far wall slopes towards the open side, so Eq. 15 and the side rule turn
the craft into the closed corner) and a 0.7 m corridor (Eq. 7 puts the craft 0.22 m from the
wall, within the 0.21 m half-diagonal of the 0.36 x 0.21 m hull that a turn in place sweeps)."""

HARD_WORLDS = ("baffles", "textureless")
"""Corridors built to test the robust autopilot (config/robust.yaml) where the paper's
reading is weak: thin baffles whose free tips one +-15 deg facet sees while the other looks
past them, and a stretch of each side wall with no texture, as Roubieu et al. (2014) tested
with their hovercraft (the eye reads no flow from a wall flagged ``textured: false``)."""

NEW_WORLDS = (*GENERALITY_WORLDS, *LIMIT_WORLDS, *HARD_WORLDS)
"""Every corridor the paper did not fly."""

DURATION_SPEED = 0.15
"""[m/s] the time limit of a flight is its corridor's centre-line length at this speed (half
the slowest mean speed the paper reports, 0.29 m/s in the 0.8 m maze), at least 60 s."""

OTHER_WORLD_DURATION = 120.0
"""[s] time limit of a flight in a world the generator does not build (a user's world file,
a map, a world built in code)."""


def _unit(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.cos(a), math.sin(a)])


def _left_normal(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]]) / float(np.hypot(v[0], v[1]))


def offset_walls(centre: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Left and right walls of a corridor of ``width`` [m] around the centre polyline
    (K, 2) [m], with mitred (sharp) corners: each wall vertex is where the two offset lines
    meet.  Returns (left, right), each (K, 2), in the direction of travel."""
    centre = np.asarray(centre, dtype=float)
    half = 0.5 * width
    normals = [_left_normal(b - a) for a, b in itertools.pairwise(centre)]
    offs = [normals[0]]
    for n1, n2 in itertools.pairwise(normals):
        offs.append((n1 + n2) / (1.0 + float(n1 @ n2)))
    offs.append(normals[-1])
    offs = np.array(offs)
    return centre + half * offs, centre - half * offs


def _segments_cross(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    def cross(o: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
        return float((p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0]))

    d1, d2 = cross(c, d, a), cross(c, d, b)
    d3, d4 = cross(a, b, c), cross(a, b, d)
    return (d1 * d2 < 0.0) and (d3 * d4 < 0.0)


def check_walls(walls: list[np.ndarray]) -> None:
    """Raise ValueError if two non-adjacent wall segments cross (a malformed corridor)."""
    segs = [(w[k], w[k + 1], i, k) for i, w in enumerate(walls) for k in range(len(w) - 1)]
    for m, (a, b, i, k) in enumerate(segs):
        for c, d, j, q in segs[m + 1:]:
            if i == j and abs(k - q) <= 1:
                continue
            if _segments_cross(a, b, c, d):
                raise ValueError(f"walls[{i}] segment {k} crosses walls[{j}] segment {q}")


BEND_MEASURES = ("outer_corner", "axis", "inner_corner")


def bend_axis_distance(p: dict[str, Any]) -> float:
    """bend45: the distance [m] from the starting points to the bend of the corridor axis,
    from ``bend_distance`` read as ``bend_measured_to`` says (a mitred corner of the bend
    lies 0.5 width tan(bend / 2) before or after the axis' bend, on the outer or the inner
    wall)."""
    measure = p["bend_measured_to"]
    if measure not in BEND_MEASURES:
        raise ValueError(f"bend45: bend_measured_to {measure!r} is not one of "
                         f"{', '.join(BEND_MEASURES)}")
    mitre = 0.5 * p["width"] * math.tan(math.radians(0.5 * p["bend_deg"]))
    return p["bend_distance"] + {"outer_corner": -mitre, "axis": 0.0, "inner_corner": mitre}[
        measure]


def centre_line(name: str, **overrides: Any) -> np.ndarray:
    """Centre line (K, 2) [m] of a corridor world, from its start wall to its exit gate."""
    p = _params(name, overrides)
    if name == "bend45":
        bend = np.array([p["axis_x"], p["start_y"] + bend_axis_distance(p)])
        end = bend + p["leg2_length"] * _unit(90.0 + p["bend_deg"])
        return np.array([[p["axis_x"], 0.0], bend, end])
    if name.startswith("lmaze") and name not in POLYLINE_WORLDS:
        return np.array([[p["first_x"], 0.0], [p["first_x"], p["top_y"]],
                         [p["mid_x"], p["top_y"]], [p["mid_x"], p["bottom_y"]],
                         [p["last_x"], p["bottom_y"]], [p["last_x"], p["exit_y"]]])
    if name == "u_turn":
        w = p["width"]
        east = p["right_x"] - 0.5 * w
        west = p["right_x"] - 1.5 * w
        turn_y = p["divider_length"] + 0.5 * w
        return np.array([[east, 0.0], [east, turn_y], [west, turn_y], [west, 0.0]])
    if name == "s_turn":
        t = p["tunnel_width"]
        g = p["passage"]
        b1 = p["first_baffle_y"]
        return np.array([[t - 0.5 * g, 0.0], [t - 0.5 * g, b1 + 0.5 * g],
                         [0.5 * g, b1 + 0.5 * g], [0.5 * g, p["tunnel_length"]]])
    if name in POLYLINE_WORLDS:
        points = [np.asarray(p["origin"], dtype=float)]
        for heading, length in p["legs"]:
            points.append(points[-1] + length * _unit(heading))
        return np.array(points)
    if name == "tjunction":
        top = p["stem_length"] + 0.5 * p["width"]
        return np.array([[p["stem_x"], 0.0], [p["stem_x"], top],
                         [p["stem_x"] + p["arm_length"], top]])
    if name == "baffles":
        t, g = p["tunnel_width"], p["passage"]
        xs = [t - 0.5 * g if k % 2 == 0 else 0.5 * g for k in range(len(p["baffle_y"]))]
        pts = [[xs[0], 0.0]]
        for k, y in enumerate(p["baffle_y"]):
            pts.append([xs[k], y + 0.5 * g])
            if k + 1 < len(xs):
                pts.append([xs[k + 1], y + 0.5 * g])
        pts.append([xs[-1], p["tunnel_length"]])
        return np.array(pts)
    if name == "textureless":
        return np.array([[p["axis_x"], 0.0], [p["axis_x"], p["turn_y"]],
                         [p["exit_x"], p["turn_y"]]])
    if name == "tapered":
        geo = tapered_geometry(p)
        return np.array([[0.0, p["entrance_y"] + 0.5 * p["entrance_width"]],
                         0.5 * (geo["L"] + geo["R"]), 0.5 * (geo["L2"] + geo["R2"]),
                         0.5 * (geo["exit_left"] + geo["exit_right"])])
    raise KeyError(f"unknown world {name!r} (known: {', '.join(DEFAULTS)})")


def default_duration(world_name: str) -> float:
    """Time limit [s] of a flight in world ``world_name``: for a world of :data:`DEFAULTS`,
    its centre line's length / :data:`DURATION_SPEED`, rounded up to 10 s, at least 60 s;
    :data:`OTHER_WORLD_DURATION` for any other world.  A shipped world (a YAML file in
    :func:`~hovercraft_sim.world.loading.worlds_dir`) the generator does not build has no
    time limit to derive: WorldError."""
    if world_name not in DEFAULTS:
        if world_name in shipped_worlds():
            raise WorldError(f"{world_name}: shipped world without an entry in "
                             "hovercraft_sim.world.generator.DEFAULTS: no centre line to "
                             "derive its flight duration from")
        return OTHER_WORLD_DURATION
    length = float(np.sum(np.hypot(*np.diff(centre_line(world_name), axis=0).T)))
    return max(60.0, 10.0 * math.ceil(length / DURATION_SPEED / 10.0))


def _params(name: str, overrides: dict[str, Any]) -> dict[str, Any]:
    if name not in DEFAULTS:
        raise KeyError(f"unknown world {name!r} (known: {', '.join(DEFAULTS)})")
    unknown = set(overrides) - set(DEFAULTS[name])
    if unknown:
        raise KeyError(f"{name}: unknown parameter(s) {sorted(unknown)} "
                       f"(known: {', '.join(DEFAULTS[name])})")
    return {**DEFAULTS[name], **overrides}


def tapered_geometry(p: dict[str, Any]) -> dict[str, np.ndarray]:
    """Corners (2,) [m] of the tapered corridor from its parameters ``p`` (those of
    :data:`DEFAULTS` ``["tapered"]``), by name: ``entrance_left``, ``entrance_right``, ``L``,
    ``R`` (start of the straight section), ``L2``, ``R2`` (its end), ``exit_left``,
    ``exit_right``.  The converging walls leave the entrance ends at
    converge_axis -/+ taper / 2 and stop where they are ``straight_width`` apart across the
    straight section (its two corners facing each other); the straight section runs
    ``straight_length`` at ``straight_heading_deg``; the diverging walls open at
    diverge_axis +/- taper / 2 up to the exit line y = exit_y."""
    half = 0.5 * p["taper_deg"]
    d = _unit(p["straight_heading_deg"])
    n = np.array([d[1], -d[0]])  # right normal of the straight section
    e_left = np.array([0.0, p["entrance_y"] + p["entrance_width"]])
    e_right = np.array([0.0, p["entrance_y"]])
    u_left = _unit(p["converge_axis_deg"] - half)
    u_right = _unit(p["converge_axis_deg"] + half)
    # R - L = straight_width * n with L = e_left + t1 u_left, R = e_right + t2 u_right.
    a = np.array([[-u_left @ n, u_right @ n], [-u_left @ d, u_right @ d]])
    rhs = np.array([p["straight_width"] - (e_right - e_left) @ n, -(e_right - e_left) @ d])
    t1, t2 = np.linalg.solve(a, rhs)
    left = e_left + t1 * u_left
    right = e_right + t2 * u_right
    left2 = left + p["straight_length"] * d
    right2 = right + p["straight_length"] * d
    v_left = _unit(p["diverge_axis_deg"] + half)
    v_right = _unit(p["diverge_axis_deg"] - half)
    y = p["exit_y"]
    exit_left = left2 + (y - left2[1]) / v_left[1] * v_left
    exit_right = right2 + (y - right2[1]) / v_right[1] * v_right
    return {"entrance_left": e_left, "entrance_right": e_right, "L": left, "R": right,
            "L2": left2, "R2": right2, "exit_left": exit_left, "exit_right": exit_right}


def _r(v: float) -> float:
    out = round(float(v), 6)
    return 0.0 if out == 0.0 else out


def _pts(points: Any) -> list[list[float]]:
    return [[_r(x), _r(y)] for x, y in np.asarray(points, dtype=float)]


def _entrance_set(p: dict, x_axis: float) -> dict:
    """The start set ``entrance`` of a corridor of our own: ``p``'s offsets from the axis
    ``x_axis`` [m] across the entrance at ``start_y``, each with every ``psi0_deg``."""
    poses = [_pose(x_axis + dx, p["start_y"], psi, p["psi_set_deg"])
             for dx in p["start_offsets"] for psi in p["psi0_deg"]]
    return {"entrance": {"description": f"{len(poses)} starts across the entrance, y0 = "
                                        f"{p['start_y']:g} m, psi0 = "
                                        f"{', '.join(f'{a:g}' for a in p['psi0_deg'])} deg, "
                                        f"set-point {p['psi_set_deg']:g} deg",
                         "poses": poses}}


def _pose(x: float, y: float, psi_deg: float, psi_set_deg: float) -> dict[str, float]:
    return {"x": _r(x), "y": _r(y), "psi_deg": _r(psi_deg), "psi_set_deg": _r(psi_set_deg)}


def _corridor(name: str, p: dict[str, Any]) -> tuple[list[np.ndarray], np.ndarray]:
    """One wall polyline (left wall from the exit back to the start, the start wall, the right
    wall to the exit) and the exit gate across the open end."""
    left, right = offset_walls(centre_line(name, **p), p["width"])
    wall = np.vstack([left[::-1], right])
    return [wall], np.array([left[-1], right[-1]])


def build_world(name: str, **overrides: Any) -> dict[str, Any]:
    """The world file content (a dict ready for YAML) of shipped world ``name`` with its
    :data:`DEFAULTS` parameters updated by ``overrides``."""
    p = _params(name, overrides)
    geometry = {k: v for k, v in p.items() if not k.startswith(("start", "psi"))}
    if name == "bend45":
        geometry["start_y"] = p["start_y"]  # the bend is located from the starting points
    if name == "bend45":
        walls, gate = _corridor(name, p)
        poses = [_pose(x, p["start_y"], p["psi0_deg"], p["psi_set_deg"]) for x in p["start_x"]]
        sets = {"fig3a": {"description": "Fig. 3a: 7 starts x0 = 4.20 ... 4.80 m, y0 = 0.35 m, "
                                         "psi0 = 75 deg, set-point 90 deg", "poses": poses}}
        axis = 90.0
        description = (f"{p['width']:g} m wide corridor running north with a "
                       f"{p['bend_deg']:g} deg bend to the left {p['bend_distance']:g} m from "
                       f"the starting points (to its {p['bend_measured_to'].replace('_', ' ')}"
                       "), then north-west to the exit (Serres & Ruffier "
                       "2015, section 4.1, Fig. 3).")
    elif name.startswith("lmaze") and name not in POLYLINE_WORLDS:
        walls, gate = _corridor(name, p)
        poses = [_pose(x, p["start_y"], p["psi0_deg"], p["psi_set_deg"]) for x in p["start_x"]]
        panel = {"lmaze_0.8": "4a", "lmaze_1.2": "4b", "lmaze_1.0": "4c"}.get(name, "4")
        sets = {"fig4": {"description": f"Fig. {panel}: {len(poses)} starts x0 = "
                                        f"{min(p['start_x']):.2f} ... {max(p['start_x']):.2f} "
                                        "m, y0 = 0.35 m, psi0 = 75 deg, set-point 90 deg",
                         "poses": poses}}
        axis = 90.0
        length = float(np.sum(np.hypot(*np.diff(centre_line(name, **p), axis=0).T)))
        description = (f"{p['width']:g} m wide corridor with four square L-junctions (left, "
                       f"left, right, right), {length:.1f} m of centre line: north, west, "
                       "south, west, north to the exit (section 4.2, Fig. 4).")
    elif name == "u_turn":
        w = p["width"]
        rx = p["right_x"]
        top = p["divider_length"] + w
        div = rx - w
        lx = rx - 2.0 * w
        walls = [np.array([[div, p["divider_length"]], [div, 0.0], [rx, 0.0], [rx, top],
                           [lx, top], [lx, 0.0]])]
        gate = np.array([[lx, 0.0], [div, 0.0]])
        poses = [_pose(x, p["start_y"], psi, p["psi_set_deg"])
                 for x in p["start_x"] for psi in p["psi0_deg"]]
        sets = {"default": {"description": "starts x0 = 4.3, 4.5, 4.7 m, y0 = 0.35 m, psi0 = 75, "
                                           "90, 105 deg, set-point 90 deg (as in Fig. 3)",
                            "poses": poses}}
        axis = 90.0
        description = (f"U-shaped turn: a {w:g} m lane north, a square end {w:g} m deep and "
                       f"{2 * w:g} m across around the end of a {p['divider_length']:g} m "
                       f"divider, and a {w:g} m lane back south to the exit.")
    elif name == "s_turn":
        t = p["tunnel_width"]
        g = p["passage"]
        b1 = p["first_baffle_y"]
        b2 = b1 + g
        length = p["tunnel_length"]
        walls = [np.array([[0.0, length], [0.0, 0.0], [t, 0.0], [t, length]]),
                 np.array([[0.0, b1], [t - g, b1]]),
                 np.array([[t, b2], [g, b2]])]
        gate = np.array([[0.0, length], [t, length]])
        poses = [_pose(x, y, psi, p["psi_set_deg"]) for x, y, psi in p["starts"]]
        sets = {"fig6a": {"description": "Fig. 6a: (0.5, 0.35) m with psi0 = 35, 40, 45, 50 deg "
                                         "and (1.5, 0.35) m with psi0 = 70, 80, 90, 95 deg, "
                                         "set-point 90 deg", "poses": poses}}
        axis = 90.0
        description = (f"{t:g} m wide tunnel running north in which a baffle from the left "
                       f"wall (y = {b1:g} m) and one from the right wall (y = {b2:g} m) leave a "
                       f"{g:g} m wide S-shaped passage (section 4.4, Fig. 6; after the blowfly "
                       "tunnel of Kern et al. 2012).")
    elif name == "tapered":
        geo = tapered_geometry(p)
        walls = [np.array([geo["exit_left"], geo["L2"], geo["L"], geo["entrance_left"],
                           geo["entrance_right"], geo["R"], geo["R2"], geo["exit_right"]])]
        gate = np.array([geo["exit_left"], geo["exit_right"]])
        poses = [_pose(p["start_x"], y, p["psi0_deg"], p["psi_set_deg"]) for y in p["start_y"]]
        sets = {"fig5a": {"description": "Fig. 5a: 8 starts x0 = 0.35 m, y0 = 0.50 ... 2.25 m, "
                                         "psi0 = 15 deg, set-point 15 deg", "poses": poses}}
        axis = p["converge_axis_deg"]
        exit_width = float(np.hypot(*(geo["exit_right"] - geo["exit_left"])))
        geometry["exit_width"] = _r(exit_width)
        description = (f"Tapered corridor: {p['entrance_width']:g} m wide at the entrance, "
                       f"converging ({p['taper_deg']:g} deg between the walls) to a "
                       f"{p['straight_width']:g} m wide straight section at "
                       f"{p['straight_heading_deg']:g} deg, then diverging northwards to "
                       f"{exit_width:.2f} m at the exit (section 4.3, Fig. 5).")
    elif name in HARD_WORLDS:
        textured = None
        if name == "baffles":
            t, g = p["tunnel_width"], p["passage"]
            length = p["tunnel_length"]
            walls = [np.array([[0.0, length], [0.0, 0.0], [t, 0.0], [t, length]])]
            for k, y in enumerate(p["baffle_y"]):
                walls.append(np.array([[0.0, y], [t - g, y]]) if k % 2 == 0
                             else np.array([[t, y], [g, y]]))
            gate = np.array([[0.0, length], [t, length]])
            x_axis = t - 0.5 * g
            description = (f"{t:g} m wide tunnel running north with {len(p['baffle_y'])} "
                           "zero-thickness baffles, alternately from the left and the right "
                           f"wall, each leaving a {g:g} m passage: free baffle tips in the "
                           "way (not in the paper).")
        else:
            w, ax, ty, ex = p["width"], p["axis_x"], p["turn_y"], p["exit_x"]
            lx, rx = ax - 0.5 * w, ax + 0.5 * w
            low, high = ty - 0.5 * w, ty + 0.5 * w
            (r0, r1), (l0, l1) = p["right_blank"], p["left_blank"]
            walls = [np.array([[ex, low], [lx, low], [lx, l1]]),
                     np.array([[lx, l1], [lx, l0]]),
                     np.array([[lx, l0], [lx, 0.0], [rx, 0.0], [rx, r0]]),
                     np.array([[rx, r0], [rx, r1]]),
                     np.array([[rx, r1], [rx, high], [ex, high]])]
            textured = [True, False, True, False, True]
            gate = np.array([[ex, low], [ex, high]])
            x_axis = ax
            description = (f"{w:g} m wide corridor north then west (a left L-junction) whose "
                           f"right wall has no texture for y = {r0:g} ... {r1:g} m and left "
                           f"wall for y = {l0:g} ... {l1:g} m: the eye reads no optic flow "
                           "there (Roubieu et al. 2014 tested such a stretch; not in the "
                           "paper).")
        sets = _entrance_set(p, x_axis)
        check_walls(walls)
        wall_items = [{"points": _pts(wl), "closed": False} for wl in walls]
        if textured is not None:
            for item, flag in zip(wall_items, textured, strict=True):
                if not flag:
                    item["textured"] = False
        return {
            "name": name,
            "description": description,
            "bounds": list(ARENA),
            "corridor_axis_deg": 90.0,
            "geometry": {k: (_r(v) if isinstance(v, float) else v) for k, v in geometry.items()},
            "walls": wall_items,
            "exits": [_pts(gate)],
            "start_sets": sets,
        }
    elif name in POLYLINE_WORLDS or name == "tjunction":
        if name == "tjunction":
            w, sx, arm = p["width"], p["stem_x"], p["arm_length"]
            low, high = p["stem_length"], p["stem_length"] + w
            walls = [np.array([[sx - arm, low], [sx - 0.5 * w, low], [sx - 0.5 * w, 0.0],
                               [sx + 0.5 * w, 0.0], [sx + 0.5 * w, low], [sx + arm, low]]),
                     np.array([[sx - arm, high], [sx + arm, high]])]
            gates = [np.array([[sx - arm, low], [sx - arm, high]]),
                     np.array([[sx + arm, low], [sx + arm, high]])]
            x_axis = sx
            description = (f"T-junction: a {w:g} m wide stem north for {p['stem_length']:g} m "
                           f"into a cross corridor open at both ends, {arm:g} m each way (not in "
                           "the paper).")
        else:
            walls, gate = _corridor(name, p)
            gates = [gate]
            x_axis = p["origin"][0]
            turns = np.diff([h for h, _ in p["legs"]])
            turns = (turns + 180.0) % 360.0 - 180.0
            description = (f"{p['width']:g} m wide corridor with turns of "
                           f"{', '.join(f'{t:+g}' for t in turns)} deg (+: left), not in the "
                           "paper.")
        sets = _entrance_set(p, x_axis)
        axis = 90.0
        check_walls(walls)
        return {
            "name": name,
            "description": description,
            "bounds": list(ARENA),
            "corridor_axis_deg": _r(axis),
            "geometry": {k: (_r(v) if isinstance(v, float) else v) for k, v in geometry.items()},
            "walls": [{"points": _pts(w), "closed": False} for w in walls],
            "exits": [_pts(g) for g in gates],
            "start_sets": sets,
        }
    else:  # pragma: no cover - _params rejects unknown names
        raise KeyError(name)
    check_walls(walls)
    return {
        "name": name,
        "description": description,
        "bounds": list(ARENA),
        "corridor_axis_deg": _r(axis),
        "geometry": {k: (_r(v) if isinstance(v, float) else v) for k, v in geometry.items()},
        "walls": [{"points": _pts(w), "closed": False} for w in walls],
        "exits": [_pts(gate)],
        "start_sets": sets,
    }


HEADER = ("# Generated by worlds/make_worlds.py from named parameters (see `geometry`);\n"
          "# change the parameters there and rerun it rather than editing this file.\n"
          "# Units: metres; angles in degrees (keys ending in _deg).\n")


def world_yaml(name: str, **overrides: Any) -> str:
    """The text of the world file of ``name``."""
    data = build_world(name, **overrides)
    return HEADER + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


def draw_world(ax: Any, world: Any, *, starts: bool = True, legend: bool = True) -> None:
    """Draw a loaded world on matplotlib axes: textured walls black, textureless walls (the
    eye reads no flow from them) grey and dashed, exit gates green and dashed, the start
    hulls blue with a red heading tick; a legend names the kinds of wall present."""
    import matplotlib.pyplot as plt

    xmin, ymin, xmax, ymax = world.bounds
    ax.add_patch(plt.Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False,
                               ec="0.7", lw=0.8, ls=":"))
    textured = getattr(world, "textured", None) or [True] * len(world.wall_polylines())
    shown: set[bool] = set()
    for line, flag in zip(world.wall_polylines(), textured, strict=True):
        label = None
        if flag not in shown:
            label = "wall" if flag else "textureless wall"
            shown.add(flag)
        ax.plot(line[:, 0], line[:, 1], color="k" if flag else "0.55", lw=1.6,
                ls="-" if flag else "--", label=label)
    for g, (x1, y1, x2, y2) in enumerate(world.exits):
        ax.plot([x1, x2], [y1, y2], color="tab:green", lw=2.0, ls="--",
                label="exit" if g == 0 else None)
    for start_set in world.start_sets.values() if starts else ():
        for pose in start_set.poses:
            c, s = math.cos(pose.psi), math.sin(pose.psi)
            a, b = 0.5 * HULL_LENGTH, 0.5 * HULL_WIDTH
            hull = np.array([[a, b], [-a, b], [-a, -b], [a, -b], [a, b]])
            xy = hull @ np.array([[c, s], [-s, c]]) + [pose.x, pose.y]
            ax.plot(xy[:, 0], xy[:, 1], color="tab:blue", lw=0.6)
            ax.plot([pose.x, pose.x + 0.25 * c], [pose.y, pose.y + 0.25 * s],
                    color="tab:red", lw=0.6)
    ax.set_aspect("equal")
    ax.set_xlim(xmin - 0.1, xmax + 0.1)
    ax.set_ylim(ymin - 0.1, ymax + 0.1)
    if legend and False in shown:
        ax.legend(fontsize=6, loc="best")


def draw_preview(world: Any, path: Path) -> None:
    """Draw a loaded world (walls, textureless walls apart, exit gates, start hulls) to a
    PNG with matplotlib."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.0, 4.0), dpi=90)
    draw_world(ax, world)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(world.name, fontsize=10)
    ax.grid(True, lw=0.3, color="0.85")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def draw_sheet(worlds: list[Any], path: Path, title: str = "", columns: int = 4) -> None:
    """Draw several loaded worlds side by side (``columns`` per row) to one PNG, each
    titled with its name, with one legend for the kinds of wall."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = max(1, math.ceil(len(worlds) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(2.6 * columns, 2.7 * rows), dpi=80,
                             squeeze=False)
    for ax, world in zip(axes.ravel(), worlds, strict=False):
        draw_world(ax, world, legend=False)
        ax.set_title(world.name, fontsize=8)
        ax.tick_params(labelsize=6)
    for ax in axes.ravel()[len(worlds):]:
        ax.axis("off")
    handles = {}
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="lower center",
                   ncol=len(handles), fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.04, 1, 0.97 if title else 1))
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None, default_out: Path | None = None) -> int:
    """Write every shipped world file into ``--out`` (default ``default_out``; required when
    that is None); optionally draw previews."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=default_out, required=default_out is None,
                        help="directory to write the YAML files to"
                        + (f" (default: {default_out})" if default_out is not None else ""))
    parser.add_argument("--previews", type=Path, default=None,
                        help="also draw worlds_<name>.png previews into this directory")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name in DEFAULTS:
        path = args.out / f"{name}.yaml"
        path.write_text(world_yaml(name), encoding="utf-8")
        print(f"wrote {path}")
    if args.previews is not None:
        args.previews.mkdir(parents=True, exist_ok=True)
        for name in DEFAULTS:
            png = args.previews / f"worlds_{name}.png"
            draw_preview(load_world(args.out / f"{name}.yaml"), png)
            print(f"drew {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
