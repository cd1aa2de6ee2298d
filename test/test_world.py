"""Tests of the world model (hovercraft_sim.world) and of the shipped worlds.

Expected values come from closed forms and hand geometry, or from independent oracles
(brute force over all segments, a flood fill of the rasterised world), never from the code
under test.  No ROS needed.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from hovercraft_sim.errors import HovercraftError, WorldError
from hovercraft_sim.world import (
    HULL_LENGTH,
    HULL_WIDTH,
    GridWorld,
    StartPose,
    StartSet,
    VectorWorld,
    World,
    load_world,
    rasterize,
    save_map,
    shipped_worlds,
    world_from_dict,
    worlds_dir,
)
from hovercraft_sim.world import generator as make_worlds

REPO = Path(__file__).resolve().parents[1]
SQRT2 = math.sqrt(2.0)


PAPER = ["bend45", "lmaze_0.8", "lmaze_1.0", "lmaze_1.2", "s_turn", "tapered", "u_turn"]
NEW = ["baffles", "bend120_1.2", "lmaze_right_0.9", "narrow_0.7", "textureless", "tjunction",
       "wide_1.5", "zigzag60"]
SHIPPED = PAPER + NEW
EXPECTED_SETS = {  # world: (start set, number of poses) from the figure captions
    "bend45": ("fig3a", 7),
    "lmaze_0.8": ("fig4", 7),
    "lmaze_1.0": ("fig4", 7),
    "lmaze_1.2": ("fig4", 9),
    "tapered": ("fig5a", 8),
    "s_turn": ("fig6a", 8),
    "u_turn": ("default", 9),
    **{name: ("entrance", 15) for name in NEW},
}


def corridor(width: float = 1.0, length: float = 10.0, end_wall: bool = False) -> VectorWorld:
    """Straight corridor along +x: walls y = 0 and y = width for x in [0, length]."""
    walls = [np.array([[0.0, 0.0], [length, 0.0]]), np.array([[0.0, width], [length, width]])]
    if end_wall:
        walls.append(np.array([[length, 0.0], [length, width]]))
    return VectorWorld(walls, bounds=(0.0, 0.0, length, width), name="corridor")


def brute_distance(segments: np.ndarray, x: float, y: float) -> float:
    """Independent point-to-segments distance: closest point by clamped projection, one
    segment at a time."""
    best = math.inf
    for x1, y1, x2, y2 in segments:
        vx, vy = x2 - x1, y2 - y1
        t = max(0.0, min(1.0, ((x - x1) * vx + (y - y1) * vy) / (vx * vx + vy * vy)))
        best = min(best, math.hypot(x - (x1 + t * vx), y - (y1 + t * vy)))
    return best


# ---------------------------------------------------------------------------------------------
# Ray casting in a vector world


@pytest.mark.parametrize("angle_deg", [15, 30, 45, 60, 90, 120, 150, 179, -10, -30, -90, -135],
                         ids=lambda a: f"{a}deg")
def test_raycast_straight_corridor_closed_form(angle_deg):
    """From height y0 in a corridor of width d: D = (d - y0) / sin(a) upwards, y0 / |sin(a)|
    downwards (the paper's D = d / sin(phi) geometry)."""
    world = corridor(width=1.0, length=1000.0)
    x0, y0 = 500.0, 0.3
    a = math.radians(angle_deg)
    expected = (1.0 - y0) / math.sin(a) if math.sin(a) > 0 else y0 / -math.sin(a)
    got = world.raycast(x0, y0, np.array([a]), max_range=1e4)
    assert got[0] == pytest.approx(expected, rel=1e-12)


def test_raycast_all_eight_facets_at_once():
    world = corridor(width=1.0, length=1000.0)
    phis = np.radians([15, -15, 30, -30, 45, -45, 90, -90])
    got = world.raycast(500.0, 0.31, phis)
    expected = [0.69 / math.sin(p) if p > 0 else 0.31 / -math.sin(p) for p in phis]
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_ray_parallel_to_a_wall_never_hits_it():
    world = corridor(width=1.0, length=10.0)
    assert np.isinf(world.raycast(5.0, 0.5, np.array([0.0, math.pi]))).all()


def test_ray_parallel_to_walls_hits_the_end_wall():
    world = corridor(width=1.0, length=10.0, end_wall=True)
    assert world.raycast(4.0, 0.5, np.array([0.0]))[0] == pytest.approx(6.0, abs=1e-12)


@pytest.mark.parametrize("angle_deg", [0, 45, 90, 180, -90, -45],
                         ids=lambda a: f"{a}deg")
def test_ray_from_a_point_on_a_wall_is_zero(angle_deg):
    """The wall contains the ray's origin, whatever the direction (also along the wall)."""
    world = corridor(width=1.0, length=10.0)
    assert world.raycast(5.0, 0.0, np.array([math.radians(angle_deg)]))[0] == 0.0


def test_ray_along_a_wall_from_before_it_hits_its_end():
    """A ray on the line of a wall, starting short of it, meets its near end."""
    world = VectorWorld([np.array([[2.0, 0.0], [5.0, 0.0]])], bounds=(0, -1, 6, 1))
    assert world.raycast(0.5, 0.0, np.array([0.0]))[0] == pytest.approx(1.5, abs=1e-12)
    assert np.isinf(world.raycast(0.5, 0.0, np.array([math.pi])))[0]


@pytest.mark.parametrize("wall", ["L-corner", "polyline-joint"])
def test_ray_through_a_corner_does_not_leak(wall):
    """A ray aimed exactly at the vertex shared by two segments hits it."""
    if wall == "L-corner":
        walls = [np.array([[0.0, 1.0], [1.0, 1.0], [1.0, 0.0]])]
        x0, y0, a, expected = 0.0, 0.0, math.pi / 4, SQRT2
    else:
        walls = [np.array([[0.0, 2.0], [1.0 / 3.0, 2.0], [2.0, 2.0]])]
        x0, y0, a, expected = 1.0 / 3.0, 0.0, math.pi / 2, 2.0
    world = VectorWorld(walls, bounds=(-1, -1, 3, 3))
    assert world.raycast(x0, y0, np.array([a]))[0] == pytest.approx(expected, rel=1e-12)


def test_ray_hitting_a_convex_corner_of_a_polygon():
    box = np.array([[2.0, 2.0], [3.0, 2.0], [3.0, 3.0], [2.0, 3.0]])
    world = VectorWorld([box], closed=[True], bounds=(0, 0, 5, 5))
    assert world.raycast(0.0, 0.0, np.array([math.pi / 4]))[0] == pytest.approx(2 * SQRT2)
    # grazing the corner (3, 2) from below-right: it is hit, at its exact distance
    assert world.raycast(4.0, 1.0, np.array([3 * math.pi / 4]))[0] == pytest.approx(SQRT2)


def test_raycast_max_range_and_shapes():
    world = corridor(width=1.0, length=10.0, end_wall=True)
    assert np.isinf(world.raycast(5.0, 0.5, np.array([0.0]), max_range=4.9))[0]
    assert world.raycast(5.0, 0.5, np.array([0.0]), max_range=5.1)[0] == pytest.approx(5.0)
    grid = np.zeros((2, 3))
    assert world.raycast(5.0, 0.5, grid).shape == (2, 3)
    assert world.raycast(5.0, 0.5, np.float64(0.3)).shape == ()


# ---------------------------------------------------------------------------------------------
# Wall distance and hull collisions in a vector world


@pytest.mark.parametrize(("x", "y", "expected"), [
    (5.0, 0.3, 0.3),  # perpendicular foot inside the lower wall
    (5.0, 0.9, 0.1),
    (5.0, 0.0, 0.0),  # on a wall
    (-3.0, -4.0, 5.0),  # beyond the end (0, 0): distance to the end point, 3-4-5
    (13.0, 5.0, 5.0),  # beyond (10, 1): hypot(3, 4)
    (40.0, 0.5, math.hypot(30.0, 0.5)),  # outside the bucket grid
], ids=["inside-low", "inside-high", "on-wall", "past-start", "past-end", "far-away"])
def test_wall_distance_closed_form(x, y, expected):
    assert corridor().wall_distance(x, y) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("name", SHIPPED)
def test_wall_distance_matches_brute_force(name):
    world = load_world(name)
    rng = np.random.default_rng(7)
    xmin, ymin, xmax, ymax = world.bounds
    for x, y in rng.uniform([xmin - 1, ymin - 1], [xmax + 1, ymax + 1], size=(300, 2)):
        assert world.wall_distance(x, y) == pytest.approx(
            brute_distance(world.segments, x, y), abs=1e-12)


@pytest.mark.parametrize(("y", "psi_deg", "expected"), [
    (0.5, 0.0, False),  # centred in a 1 m corridor
    (0.106, 0.0, False),  # 1 mm clear of the lower wall
    (0.105, 0.0, True),  # long side touching the wall: contact counts
    (0.1, 0.0, True),
    (0.181, 90.0, False),  # across the corridor the half length 0.18 m counts
    (0.179, 90.0, True),
    (0.5, 30.0, False),
], ids=["centred", "1mm-clear", "touching", "overlap", "across-clear", "across-overlap",
        "yawed-centred"])
def test_hull_against_a_straight_wall(y, psi_deg, expected):
    assert corridor().hull_collides(5.0, y, math.radians(psi_deg)) is expected


def test_hull_yawed_closed_form():
    """A hull yawed by psi reaches (L/2) |sin psi| + (W/2) cos psi below its centre."""
    psi = math.radians(25.0)
    reach = 0.5 * HULL_LENGTH * math.sin(psi) + 0.5 * HULL_WIDTH * math.cos(psi)
    world = corridor()
    assert not world.hull_collides(5.0, reach + 1e-6, psi)
    assert world.hull_collides(5.0, reach - 1e-6, psi)


@pytest.mark.parametrize(("gap", "expected"), [(1e-6, False), (0.0, True), (-1e-4, True)],
                         ids=["1um-clear", "touching", "overlap"])
def test_rotated_hull_touching_a_wall_corner(gap, expected):
    """A hull yawed 45 deg whose rear-right corner sits ``gap`` from the corner of an L wall
    (walls running -x and -y from the origin), along the hull's diagonal."""
    psi = math.radians(45.0)
    c, s = math.cos(psi), math.sin(psi)
    a, b = 0.5 * HULL_LENGTH, 0.5 * HULL_WIDTH
    ox, oy = c * -a - s * -b, s * -a + c * -b  # rear-right corner relative to the centre
    norm = math.hypot(ox, oy)
    scale = 1.0 + gap / norm
    x, y = -ox * scale, -oy * scale  # the corner lands at -o (scale - 1): |.| = gap
    world = VectorWorld([np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, -1.0]])],
                        bounds=(-2, -2, 2, 2))
    assert world.hull_collides(x, y, psi) is expected


def test_wall_entirely_under_the_hull_collides():
    world = VectorWorld([np.array([[1.0, 1.0], [1.05, 1.02]])], bounds=(0, 0, 2, 2))
    assert world.hull_collides(1.02, 1.01, 0.3)
    assert not world.hull_collides(1.5, 1.5, 0.3)


def test_large_hull_is_checked_exactly():
    """A hull bigger than the bucket's near radius takes the exact path over all walls."""
    world = corridor(width=4.0, length=20.0)
    assert not world.hull_collides(10.0, 2.0, 0.0, length=3.0, width=3.9)
    assert world.hull_collides(10.0, 2.0, 0.0, length=3.0, width=4.01)
    assert world.hull_collides(10.0, 2.0, math.pi / 2, length=4.2, width=1.0)


def test_non_finite_pose_fails_safe():
    world = corridor()
    assert world.hull_collides(math.nan, 0.5, 0.0)
    assert math.isnan(world.wall_distance(math.nan, 0.5))


# ---------------------------------------------------------------------------------------------
# Exit gates and bounds


@pytest.mark.parametrize(("motion", "expected"), [
    ((1.0, 0.5, 3.0, 0.5), True),  # straight through
    ((3.0, 0.5, 1.0, 0.5), True),  # backwards counts too
    ((1.0, 0.5, 1.9, 0.5), False),  # short of it
    ((1.0, 0.5, 2.0, 0.5), True),  # ends on the gate
    ((2.0, 0.5, 3.0, 0.5), False),  # starts on it (already counted)
    ((1.0, 1.5, 3.0, 1.5), False),  # passes beside the gate's end
    ((2.0, -1.0, 2.0, 3.0), False),  # along the gate's own line
    ((1.0, 0.0, 3.0, 0.0), True),  # through the gate's end point
    ((1.0, 0.5, 1.0, 0.5), False),  # no motion
], ids=["through", "backwards", "short", "end-on-gate", "start-on-gate", "beside",
        "along-gate", "through-end-point", "no-motion"])
def test_crossed_exit(motion, expected):
    world = VectorWorld([np.array([[0.0, 0.0], [4.0, 0.0]])], bounds=(0, -2, 4, 2),
                        exits=[(2.0, 0.0, 2.0, 1.0)])
    assert world.crossed_exit(*motion) is expected


def test_in_bounds_is_closed():
    world = corridor()
    assert world.in_bounds(0.0, 0.0) and world.in_bounds(10.0, 1.0)
    assert not world.in_bounds(-1e-9, 0.5) and not world.in_bounds(5.0, 1.0 + 1e-9)


def test_vector_wall_polylines_close_polygons():
    box = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    world = VectorWorld([box, np.array([[3.0, 0.0], [3.0, 1.0]])], closed=[True, False])
    lines = world.wall_polylines()
    np.testing.assert_array_equal(lines[0], np.vstack([box, box[:1]]))
    assert lines[1].shape == (2, 2)
    assert len(world.segments) == 4


# ---------------------------------------------------------------------------------------------
# Shipped worlds


def test_shipped_worlds_are_listed_and_found():
    assert shipped_worlds() == sorted(SHIPPED)
    assert (worlds_dir() / "s_turn.yaml").is_file()


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_world_loads_with_its_start_set(name):
    world = load_world(name)
    assert isinstance(world, VectorWorld) and isinstance(world, World)
    assert world.name == name and world.description
    assert world.bounds == (0.0, 0.0, 6.0, 6.0)
    set_name, count = EXPECTED_SETS[name]
    poses = world.start_sets[set_name].poses
    assert len(poses) == count
    for pose in poses:
        assert world.in_bounds(pose.x, pose.y)
        assert not world.hull_collides(pose.x, pose.y, pose.psi)
    assert world.exits.shape == (2 if name == "tjunction" else 1, 4)
    assert load_world(worlds_dir() / f"{name}.yaml").segments.tolist() == world.segments.tolist()


def _free_components(world: VectorWorld, with_gates: bool, resolution: float = 0.01):
    """Label the free cells of the rasterised world (gates drawn as walls if asked)."""
    from scipy import ndimage

    walls = [p for p in world.wall_polylines()]
    if with_gates:
        walls += [g.reshape(2, 2) for g in world.exits]
    closed = VectorWorld(walls, bounds=world.bounds, validate=False)
    occ, origin = rasterize(closed, resolution, margin=0.1)
    labels, _ = ndimage.label(~occ)  # 4-connected free regions
    return labels, origin


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_corridor_is_closed_except_at_its_exit(name):
    """Flood fill from the start: with the exit gate drawn as a wall the region is bounded
    (the craft cannot leave but through the exit); with the gate open it is not."""
    world = load_world(name)
    r = 0.01
    for with_gates, bounded in ((True, True), (False, False)):
        labels, (ox, oy) = _free_components(world, with_gates, r)
        border = set(np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0],
                                               labels[:, -1]]))) - {0}
        for start_set in world.start_sets.values():
            for pose in start_set.poses:
                label = labels[int((pose.y - oy) / r), int((pose.x - ox) / r)]
                assert label != 0
                assert (label not in border) is bounded, (name, with_gates, pose)


@pytest.mark.parametrize("name", ["lmaze_0.8", "lmaze_1.0", "lmaze_1.2"])
def test_lmaze_has_four_square_junctions_and_about_17m(name):
    p = make_worlds.DEFAULTS[name]
    # Centre-line length from the parameters (north, west, south, west, north legs).
    length = (p["top_y"] + (p["first_x"] - p["mid_x"]) + (p["top_y"] - p["bottom_y"])
              + (p["mid_x"] - p["last_x"]) + (p["exit_y"] - p["bottom_y"]))
    assert abs(length - 17.0) <= 0.15 * 17.0
    centre = make_worlds.centre_line(name)
    headings = np.degrees(np.arctan2(*np.diff(centre, axis=0).T[::-1]))
    turns = (np.diff(headings) + 180.0) % 360.0 - 180.0
    np.testing.assert_allclose(np.abs(turns), 90.0)
    assert len(turns) == 4 and (turns > 0).any() and (turns < 0).any()  # left and right
    assert np.sum(np.hypot(*np.diff(centre, axis=0).T)) == pytest.approx(length)
    # Both walls have a square corner at each junction, w / sqrt 2 from the centre corner.
    world = load_world(name)
    wall = world.wall_polylines()[0]
    w = p["width"]
    for corner in centre[1:-1]:
        near = np.flatnonzero(np.isclose(np.hypot(*(wall - corner).T), w / SQRT2, atol=1e-6))
        assert len(near) == 2
        for k in near:
            u, v = wall[k] - wall[k - 1], wall[k + 1] - wall[k]
            assert abs(u @ v) <= 1e-9 * np.hypot(*u) * np.hypot(*v)  # 90 deg


@pytest.mark.parametrize("name", ["lmaze_0.8", "lmaze_1.0", "lmaze_1.2", "bend45", "u_turn"])
def test_corridor_width_at_the_start(name):
    """Rays east and west from each start pose add up to the corridor width."""
    world = load_world(name)
    width = make_worlds.DEFAULTS[name]["width"]
    for start_set in world.start_sets.values():
        for pose in start_set.poses:
            d = world.raycast(pose.x, pose.y, np.array([0.0, math.pi]))
            assert d.sum() == pytest.approx(width, abs=1e-9)


def test_bend45_geometry():
    world = load_world("bend45")
    p = make_worlds.DEFAULTS["bend45"]
    # 90 deg initial set-point, the corridor axis; 1 m between x = 4 and x = 5
    assert all(pose.psi_set == pytest.approx(math.pi / 2) for pose in
               world.start_sets["fig3a"].poses)
    assert world.raycast(4.5, 1.0, np.array([0.0, math.pi])).tolist() == pytest.approx([0.5, 0.5])
    # The axis bends at y = y0 + 2.5 (4.1: "a bend located 2.5 m from the starting-point",
    # read along the axis); the outer (right, x = 5) wall, the one followed from the start,
    # turns 0.5 tan(22.5 deg) after it (the file keeps 1 um).
    assert p["bend_measured_to"] == "axis"
    axis_bend = p["start_y"] + p["bend_distance"]
    assert make_worlds.centre_line("bend45")[1][1] == pytest.approx(axis_bend)
    outer = axis_bend + 0.5 * math.tan(math.radians(22.5))
    assert world.raycast(4.99, 0.35, np.array([math.pi / 2]))[0] == pytest.approx(
        outer + 0.01 - 0.35, abs=2e-6)
    # After the bend the walls run at 135 deg, 1 m apart.
    seg = world.segments
    angles = np.degrees(np.arctan2(seg[:, 3] - seg[:, 1], seg[:, 2] - seg[:, 0])) % 180.0
    assert np.isclose(angles, 135.0).sum() == 2
    centre = make_worlds.centre_line("bend45")
    mid = 0.5 * (centre[1] + centre[2])
    d = world.raycast(*mid, np.array([math.radians(45), math.radians(225)]))
    assert d.sum() == pytest.approx(1.0, abs=2e-6)
    axis = np.array([math.cos(math.radians(135)), math.sin(math.radians(135))])
    assert world.crossed_exit(*(centre[2] - 0.1 * axis), *(centre[2] + 0.1 * axis))
    assert not world.crossed_exit(*(centre[2] - 0.2 * axis), *(centre[2] - 0.1 * axis))


def test_tapered_geometry():
    world = load_world("tapered")
    p = make_worlds.DEFAULTS["tapered"]
    seg = world.segments
    headings = np.degrees(np.arctan2(seg[:, 3] - seg[:, 1], seg[:, 2] - seg[:, 0]))
    # entrance 2.6 m wide at x = 0
    assert world.raycast(0.001, 1.3, np.array([math.pi / 2, -math.pi / 2])).sum() == \
        pytest.approx(p["entrance_width"], abs=0.001)
    # converging walls at 15 -/+ 13.5 deg: 27 deg apart
    conv = [h % 180 for h in headings]
    assert any(np.isclose(conv, 1.5)) and any(np.isclose(conv, 28.5))
    # straight section: two walls at 63 deg, 0.8 m apart
    geo = make_worlds.tapered_geometry(p)
    mid = 0.25 * (geo["L"] + geo["R"] + geo["L2"] + geo["R2"])
    n = np.array([math.cos(math.radians(63 - 90)), math.sin(math.radians(63 - 90))])
    d = world.raycast(*mid, np.array([math.radians(-27), math.radians(153)]))
    assert d.sum() == pytest.approx(0.8, abs=2e-6)  # the file keeps 1 um
    assert np.hypot(*(geo["R"] - geo["L"])) == pytest.approx(0.8)
    assert abs((geo["R"] - geo["L"]) @ n) == pytest.approx(0.8)
    pose = world.start_sets["fig5a"].poses[0]
    assert math.degrees(pose.psi) == pytest.approx(15.0)
    assert math.degrees(world.corridor_axis) == pytest.approx(15.0)


def test_s_turn_geometry():
    world = load_world("s_turn")
    # tunnel 2 m wide; gaps of 0.8 m beside each baffle and between them
    assert world.raycast(1.0, 1.0, np.array([0.0, math.pi])).sum() == pytest.approx(2.0)
    north = np.array([math.pi / 2])
    assert world.raycast(1.6, 1.0, north)[0] == pytest.approx(1.8)  # through gap 1 to baffle 2
    assert world.raycast(0.5, 1.0, north)[0] == pytest.approx(1.0)  # baffle 1 at y = 2
    assert world.raycast(1.0, 2.4, np.array([math.pi / 2, -math.pi / 2])).sum() == \
        pytest.approx(0.8)  # between the baffles
    assert world.raycast(1.7, 2.2, north)[0] == pytest.approx(0.6)  # baffle 2 at y = 2.8
    assert np.isinf(world.raycast(0.5, 2.2, north)[0])  # through gap 2 to the open exit
    assert world.raycast(0.3, 3.0, np.array([0.0]))[0] == pytest.approx(1.7)  # right wall
    xs = {pose.x for pose in world.start_sets["fig6a"].poses}
    assert xs == {0.5, 1.5}


def test_generated_yaml_files_are_up_to_date(tmp_path):
    make_worlds.main(["--out", str(tmp_path)])
    for name in make_worlds.DEFAULTS:
        assert (tmp_path / f"{name}.yaml").read_text() == \
            (REPO / "worlds" / f"{name}.yaml").read_text(), name


def test_generator_overrides_change_the_geometry():
    world = world_from_dict(make_worlds.build_world("lmaze_1.0", width=0.9))
    pose = world.start_sets["fig4"].poses[3]
    assert world.raycast(pose.x, pose.y, np.array([0.0, math.pi])).sum() == pytest.approx(0.9)
    with pytest.raises(KeyError, match="widht"):
        make_worlds.build_world("lmaze_1.0", widht=0.9)
    with pytest.raises(WorldError, match=r"start_sets\.fig4\.poses\[0\]: hull"):
        world_from_dict(make_worlds.build_world("lmaze_1.0", width=0.7))


# ---------------------------------------------------------------------------------------------
# Grid worlds


def single_cell_grid() -> GridWorld:
    """10 x 10 cells of 0.1 m from the origin; cell (row 5, column 7) occupied:
    x in [0.7, 0.8], y in [0.5, 0.6]."""
    occ = np.zeros((10, 10), dtype=bool)
    occ[5, 7] = True
    return GridWorld(occ, 0.1, (0.0, 0.0))


@pytest.mark.parametrize(("x", "y", "angle_deg", "expected"), [
    (0.25, 0.55, 0.0, 0.45),  # straight at its west face
    (0.75, 0.05, 90.0, 0.45),  # from below
    (0.75, 0.95, -90.0, 0.35),  # from above
    (0.75, 0.55, 33.0, 0.0),  # from inside the cell
    (0.5, 0.3, 45.0, 0.2 * SQRT2),  # exactly at its lower-left corner
    (0.25, 0.55, 180.0, math.inf),  # away from it
    (0.25, 0.45, 0.0, math.inf),  # just below it, parallel to its face
], ids=["west-face", "from-below", "from-above", "inside", "corner", "away", "parallel"])
def test_grid_raycast_exact(x, y, angle_deg, expected):
    got = single_cell_grid().raycast(x, y, np.array([math.radians(angle_deg)]))[0]
    assert got == pytest.approx(expected, abs=1e-12)


def test_grid_raycast_slanted_closed_form():
    """A ray entering the cell's west face at height h: D = dx / cos(a)."""
    grid = single_cell_grid()
    a = math.atan2(0.03, 0.45)  # from (0.25, 0.52) to (0.7, 0.55)
    assert grid.raycast(0.25, 0.52, np.array([a]))[0] == pytest.approx(math.hypot(0.45, 0.03))


def test_grid_raycast_from_outside_the_grid():
    grid = single_cell_grid()
    assert grid.raycast(-1.0, 0.55, np.array([0.0]))[0] == pytest.approx(1.7)
    assert np.isinf(grid.raycast(-1.0, 0.55, np.array([math.pi]))[0])


@pytest.mark.parametrize(("x", "y", "expected"), [
    (0.25, 0.55, 0.45), (0.75, 0.55, 0.0), (0.4, 0.1, 0.5), (1.5, 1.5, math.hypot(0.7, 0.9)),
], ids=["west", "inside", "diagonal-3-4-5", "outside-grid"])
def test_grid_wall_distance_exact(x, y, expected):
    assert single_cell_grid().wall_distance(x, y) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(("x", "psi_deg", "expected"), [
    (0.7 - 0.18 - 1e-6, 0.0, False), (0.7 - 0.18 + 1e-6, 0.0, True),
    (0.7 - 0.105 - 1e-6, 90.0, False), (0.7 - 0.105 + 1e-6, 90.0, True),
], ids=["nose-clear", "nose-touch", "side-clear", "side-touch"])
def test_grid_hull_collides_exact(x, psi_deg, expected):
    assert single_cell_grid().hull_collides(x, 0.55, math.radians(psi_deg)) is expected


def test_grid_hull_touching_a_cell_corner_rotated():
    """Hull yawed 45 deg with a corner 1 um from / on the occupied cell's corner (0.7, 0.5)."""
    psi = math.radians(45.0)
    c, s = math.cos(psi), math.sin(psi)
    a, b = 0.5 * HULL_LENGTH, 0.5 * HULL_WIDTH
    ox, oy = c * a - s * b, s * a + c * b  # front-left corner, the highest point of the hull
    grid = single_cell_grid()
    for gap, expected in ((1e-6, False), (0.0, True)):
        scale = 1.0 + gap / math.hypot(ox, oy)
        assert grid.hull_collides(0.7 - ox * scale, 0.5 - oy * scale, psi) is expected


def test_grid_wall_polylines_outline_a_cell():
    lines = single_cell_grid().wall_polylines()
    assert len(lines) == 4
    pts = np.round(np.vstack(lines), 12)
    assert {tuple(p) for p in pts} == {(0.7, 0.5), (0.8, 0.5), (0.7, 0.6), (0.8, 0.6)}


@pytest.mark.parametrize("name", SHIPPED)
def test_rasterised_world_agrees_with_vector_world(name):
    """At resolution r every wall is covered by the cells it passes through (supercover) and
    every point of those cells lies within r sqrt 2 of the wall.  So a grid ray stops no later
    than the true wall, at a point within r sqrt 2 of a true wall; the grid wall distance is
    at most the true one and at least the true one minus r sqrt 2; a hull touching a true wall
    touches the grid, and a hull touching the grid is within r sqrt 2 of a true wall."""
    world = load_world(name)
    r = 0.01
    occ, origin = rasterize(world, r, margin=0.05)
    grid = GridWorld(occ, r, origin)
    tol = r * SQRT2 + 1e-9
    rng = np.random.default_rng(3)
    xmin, ymin, xmax, ymax = world.bounds
    checked = 0
    while checked < 150:
        x, y = rng.uniform([xmin, ymin], [xmax, ymax])
        d_true = world.wall_distance(x, y)
        if d_true <= 2 * tol:
            continue
        checked += 1
        angles = rng.uniform(-math.pi, math.pi, 8)
        dv = world.raycast(x, y, angles)
        dg = grid.raycast(x, y, angles)
        finite = np.isfinite(dv)
        assert np.all(dg[finite] <= dv[finite] + 1e-9)
        for a, d in zip(angles[np.isfinite(dg)], dg[np.isfinite(dg)], strict=True):
            assert world.wall_distance(x + d * math.cos(a), y + d * math.sin(a)) <= tol
        d_grid = grid.wall_distance(x, y)
        assert d_true - tol <= d_grid <= d_true + 1e-9
        psi = rng.uniform(-math.pi, math.pi)
        if world.hull_collides(x, y, psi):
            assert grid.hull_collides(x, y, psi)
        if grid.hull_collides(x, y, psi):
            assert world.hull_collides(x, y, psi, HULL_LENGTH + 2 * tol, HULL_WIDTH + 2 * tol)


def test_map_round_trip_keeps_start_sets(tmp_path):
    world = load_world("bend45")
    path = save_map(world, tmp_path / "bend45_map.yaml", resolution=0.01)
    assert (tmp_path / "bend45_map.pgm").is_file()
    grid = load_world(path)
    assert isinstance(grid, GridWorld)
    assert grid.name == "bend45" and grid.source == path
    occ, origin = rasterize(world, 0.01)
    np.testing.assert_array_equal(grid.occupancy, occ)
    assert grid.origin == pytest.approx(origin)
    assert grid.bounds == pytest.approx(world.bounds)
    np.testing.assert_allclose(grid.exits, world.exits)
    assert grid.corridor_axis == pytest.approx(world.corridor_axis)
    for a, b in zip(grid.start_sets["fig3a"].poses, world.start_sets["fig3a"].poses,
                    strict=True):
        assert (a.x, a.y, a.psi, a.psi_set) == pytest.approx((b.x, b.y, b.psi, b.psi_set))


def test_map_png_image(tmp_path):
    path = save_map(load_world("s_turn"), tmp_path / "s.yaml", resolution=0.02,
                    image_suffix=".png")
    assert isinstance(load_world(path), GridWorld)


def _write_map(tmp_path: Path, pixels: np.ndarray, **keys) -> Path:
    from PIL import Image

    Image.fromarray(pixels.astype(np.uint8), mode="L").save(tmp_path / "m.pgm")
    doc = {"image": "m.pgm", "resolution": 0.1, "origin": [0.0, 0.0, 0.0],
           "occupied_thresh": 0.65, "free_thresh": 0.25, "negate": 0, **keys}
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.parametrize(("negate", "expected"), [(0, [True, False, False, False]),
                                                   (1, [False, False, True, True])],
                         ids=["dark-is-wall", "negate"])
def test_map_trinary_threshold(tmp_path, negate, expected):
    """nav2 map_server: p = (255 - v) / 255 (v / 255 when negate); occupied if p > 0.65."""
    pixels = np.array([[0, 100, 200, 254]])  # p = 1.0, 0.61, 0.22, 0.004 (negated: 0, .39, ...)
    grid = load_world(_write_map(tmp_path, pixels, negate=negate))
    assert grid.occupancy[0].tolist() == expected


def test_map_colour_image_is_averaged_and_transparent_is_free(tmp_path):
    """nav2 averages the colour channels; a fully transparent pixel is unknown (not a wall)."""
    from PIL import Image

    rgba = np.array([[[0, 0, 255, 255], [0, 255, 255, 255], [0, 0, 0, 0], [0, 0, 0, 255]]],
                    dtype=np.uint8)  # means 85 (p = 0.667), 170 (p = 0.333), 0, 0
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "c.png")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(
        {"image": "c.png", "resolution": 0.5, "origin": [0, 0, 0], "occupied_thresh": 0.65,
         "free_thresh": 0.25, "negate": 0}))
    assert load_world(tmp_path / "c.yaml").occupancy[0].tolist() == [True, False, False, True]


def test_map_image_row_zero_is_the_top(tmp_path):
    pixels = np.full((3, 2), 254)
    pixels[0, 1] = 0  # top-right pixel
    grid = load_world(_write_map(tmp_path, pixels, origin=[1.0, 2.0, 0.0]))
    assert grid.bounds == pytest.approx((1.0, 2.0, 1.2, 2.3))
    assert grid.wall_distance(1.15, 2.25) == 0.0
    assert grid.wall_distance(1.05, 2.05) > 0.0


def test_paper_matrix_6000_by_6000_at_1mm(tmp_path):
    """The paper's environment: 6 m x 6 m at 1 mm.  It loads from a PGM, its start set is
    valid, and ray casting is exact within the resolution (its speed: bench/bench_world.py)."""
    world = load_world("lmaze_1.0")
    path = save_map(world, tmp_path / "paper.yaml", resolution=0.001)
    grid = load_world(path)
    assert grid.occupancy.shape == (6000, 6000)
    assert grid.bounds == pytest.approx((0.0, 0.0, 6.0, 6.0))
    assert len(grid.start_sets["fig4"].poses) == 7
    phis = np.radians([15, -15, 30, -30, 45, -45, 90, -90])
    x, y, psi = 4.6, 1.5, math.radians(88)
    dv = world.raycast(x, y, psi + phis)
    dg = grid.raycast(x, y, psi + phis)
    assert np.all(dg <= dv + 1e-9) and np.all(dg >= dv - 0.0015 / np.abs(np.cos(psi + phis)))
    assert grid.wall_distance(x, y) == pytest.approx(world.wall_distance(x, y), abs=0.0015)


# ---------------------------------------------------------------------------------------------
# Bad input


GOOD = {
    "name": "box",
    "bounds": [0, 0, 4, 4],
    "walls": [{"points": [[0, 0], [4, 0], [4, 4], [0, 4]], "closed": True}],
    "exits": [[[1, 1], [2, 1]]],
    "start_sets": {"s": {"poses": [{"x": 2, "y": 2, "psi_deg": 90}]}},
}


def _write(tmp_path: Path, data) -> Path:
    path = tmp_path / "bad.yaml"
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def _with(**changes):
    data = yaml.safe_load(yaml.safe_dump(GOOD))
    for dotted, value in changes.items():
        node = data
        keys = dotted.split("__")
        for k in keys[:-1]:
            node = node[int(k)] if isinstance(node, list) else node[k]
        last = keys[-1]
        if isinstance(node, list):
            node[int(last)] = value
        elif value is ...:
            del node[last]
        else:
            node[last] = value
    return data


def test_good_world_loads(tmp_path):
    world = load_world(_write(tmp_path, GOOD))
    assert world.start_sets["s"].poses == (StartPose(2.0, 2.0, math.pi / 2, math.pi / 2),)
    assert isinstance(world.start_sets["s"], StartSet)


BAD_CASES = {
    "unclosed-polygon": (
        _with(walls=[{"polygon": [[0, 0], [4, 0], [4, 4], [0, 4]]}]),
        r"walls\[0\]\.polygon: unclosed polygon: last point \[0\.0, 4\.0\] differs"),
    "closed-degenerate": (
        _with(walls=[{"points": [[0, 0], [4, 0], [0, 0]], "closed": True}]),
        r"walls\[0\]\.points: unclosed polygon: closed: true needs at least 3 distinct"),
    "nan-coordinate": (
        _with(walls=[{"points": [[0, 0], [4, float("nan")]]}]),
        r"walls\[0\]\.points\[1\]: y coordinate is NaN"),
    "inf-bound": (_with(bounds=[0, 0, float("inf"), 4]), r"bounds\[2\]: value is inf"),
    "unknown-top-key": (_with(colour="red"), r"colour: unknown key 'colour'"),
    "unknown-wall-key": (
        _with(walls=[{"points": [[0, 0], [4, 0]], "closd": True}]),
        r"walls\[0\]\.closd: unknown key 'closd' \(allowed keys: points, closed, polygon, "
        r"textured\)"),
    "textured-not-bool": (
        _with(walls=[{"points": [[0, 0], [4, 0]], "textured": "no"}]),
        r"walls\[0\]\.textured: must be true or false, got 'no'"),
    "unknown-pose-key": (
        _with(start_sets={"s": {"poses": [{"x": 2, "y": 2, "psi_deg": 90, "z": 1}]}}),
        r"start_sets\.s\.poses\[0\]\.z: unknown key 'z'"),
    "missing-bounds": (_with(bounds=...), r"bounds: missing required key"),
    "missing-psi": (
        _with(start_sets={"s": {"poses": [{"x": 2, "y": 2}]}}),
        r"start_sets\.s\.poses\[0\]\.psi_deg: missing required key"),
    "one-point-polyline": (
        _with(walls=[{"points": [[0, 0]]}]), r"walls\[0\]\.points: a polyline needs at least 2"),
    "repeated-point": (
        _with(walls=[{"points": [[0, 0], [0, 0], [1, 1]]}]),
        r"walls\[0\]\.points\[1\]: point \[0\.0, 0\.0\] repeats"),
    "string-number": (
        _with(start_sets={"s": {"poses": [{"x": 2, "y": 2, "psi_deg": "ninety"}]}}),
        r"start_sets\.s\.poses\[0\]\.psi_deg: value must be a number, got 'ninety'"),
    "inverted-bounds": (_with(bounds=[4, 0, 0, 4]), r"bounds: need xmin < xmax"),
    "start-outside-bounds": (
        _with(start_sets={"s": {"poses": [{"x": 5, "y": 2, "psi_deg": 0}]}}),
        r"start_sets\.s\.poses\[0\]: start \(x, y\) = \(5, 2\) m is outside the bounds"),
    "start-in-wall": (
        _with(start_sets={"s": {"poses": [{"x": 2, "y": 2, "psi_deg": 0},
                                          {"x": 0.1, "y": 2, "psi_deg": 0}]}}),
        r"start_sets\.s\.poses\[1\]: hull at \(x, y, psi\) = \(0\.1 m, 2 m, 0 deg\) intersects"),
    "gate-zero-length": (_with(exits=[[[1, 1], [1, 1]]]), r"exits\[0\]: gate has zero length"),
    "gate-outside": (_with(exits=[[[1, 1], [9, 1]]]), r"exits\[0\]\[1\]: gate end \[9\.0, 1\.0\]"),
    "gate-shape": (_with(exits=[[1, 1, 2, 1]]), r"exits\[0\]: a gate must be \[\[x1, y1\]"),
    "points-and-polygon": (
        _with(walls=[{"points": [[0, 0], [1, 0]], "polygon": [[0, 0], [1, 0], [0, 1], [0, 0]]}]),
        r"walls\[0\]: give exactly one of 'points' or 'polygon'"),
    "not-a-mapping": ("- 1\n- 2\n", r"a world file must hold a mapping"),
    "yaml-syntax": ("name: [unclosed\n", r"not valid YAML at line"),
}


@pytest.mark.parametrize("case", list(BAD_CASES), ids=list(BAD_CASES))
def test_bad_world_file(tmp_path, case):
    data, pattern = BAD_CASES[case]
    path = _write(tmp_path, data)
    with pytest.raises(WorldError, match=re.escape(str(path)) + ": " + pattern) as info:
        load_world(path)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, HovercraftError) and isinstance(info.value, ValueError)


def test_polygon_key_closed_explicitly_loads(tmp_path):
    world = load_world(_write(tmp_path, _with(
        walls=[{"polygon": [[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]]}])))
    assert len(world.segments) == 4


def test_missing_world_file_and_name(tmp_path):
    with pytest.raises(WorldError, match=r"nothere\.yaml: no such world file"):
        load_world(tmp_path / "nothere.yaml")
    with pytest.raises(WorldError, match=r"^s_trun: no shipped world of that name .*s_turn"):
        load_world("s_trun")


MAP_CASES = {
    "missing-image": ({"image": "missing.pgm"}, r"image: file .*missing\.pgm not found"),
    "rotated": ({"origin": [0, 0, 0.5]}, r"origin\[2\]: a rotated map"),
    "thresholds": ({"free_thresh": 0.9}, r"free_thresh: 0\.9 exceeds occupied_thresh 0\.65"),
    "negate": ({"negate": 2}, r"negate: must be 0 or 1, got 2"),
    "mode": ({"mode": "fancy"}, r"mode: must be trinary, scale or raw, got 'fancy'"),
    "resolution": ({"resolution": 0}, r"resolution: must be > 0 m/cell, got 0\.0"),
    "unknown-key": ({"colour": 1}, r"colour: unknown key 'colour'"),
    "missing-key": ({"negate": ...}, r"negate: missing required key"),
    "start-in-wall": ({"start_sets": {"s": {"poses": [{"x": 0.05, "y": 0.05, "psi_deg": 0}]}}},
                      r"start_sets\.s\.poses\[0\]: hull"),
}


@pytest.mark.parametrize("case", list(MAP_CASES), ids=list(MAP_CASES))
def test_bad_map_file(tmp_path, case):
    keys, pattern = MAP_CASES[case]
    pixels = np.full((20, 20), 254)
    pixels[19, 0] = 0  # bottom-left cell occupied
    path = _write_map(tmp_path, pixels)
    doc = yaml.safe_load(path.read_text())
    for k, v in keys.items():
        if v is ...:
            del doc[k]
        else:
            doc[k] = v
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(WorldError, match=re.escape(str(path)) + ": " + pattern) as info:
        load_world(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("corner", [(0.0, 1.0), (0.0, 0.97)], ids=["on_corners", "shifted"])
def test_a_diagonal_wall_on_the_lattice_leaves_no_gap(corner):
    """A 45 deg wall through the grid's cell corners (here x + y = 1 at 1 cm) is drawn
    4-connected: the free cells on its two sides are not joined through a corner, and every
    cell drawn touches the wall (within r sqrt 2 of it)."""
    from scipy import ndimage

    x0, y0 = corner
    world = VectorWorld([np.array([[x0, y0], [x0 + y0, 0.0]])], bounds=(0.0, 0.0, 1.0, 1.0))
    r = 0.01
    occ, (ox, oy) = rasterize(world, r)
    labels, _ = ndimage.label(~occ)
    below = labels[int((0.1 - oy) / r), int((0.1 - ox) / r)]
    above = labels[int((0.9 - oy) / r), int((0.9 - ox) / r)]
    assert below != 0 and above != 0 and below != above
    rows, cols = np.nonzero(occ)
    centres = np.column_stack([ox + (cols + 0.5) * r, oy + (rows + 0.5) * r])
    far = [world.wall_distance(x, y) for x, y in centres]
    assert max(far) <= r * math.sqrt(2.0) / 2.0 + 1e-9
