"""Corridor families: random corridors of named kinds, each drawn from its own seed, and the
seed ranges that keep the searches' corridors apart from the test's.

A family draws a corridor's geometry from documented ranges (:data:`FAMILIES`), builds its
walls, exit gate and an ``entrance`` start set, and validates it (no two wall segments
cross, every offset wall runs the way its centre-line leg does, the hull with a margin of
:data:`MARGIN` on each side can reach the exit from every start: a flood fill on a raster,
:func:`hovercraft_sim.world.check.check_passable`, and every start enclosed,
:func:`~hovercraft_sim.world.check.check_enclosed`).  A rejected draw is drawn again from
the same stream, so the corridor of (family, seed) is the same, bit for bit, however many
corridors were drawn before it: each corridor has its own stream, ``Generator(PCG64(
SeedSequence([family key, seed])))``.

The corridors are world dicts in the format of the shipped world files (``docs/worlds.md``;
textureless stretches as ``textured: false`` walls), which
:func:`hovercraft_sim.world.loading.world_from_dict` loads and ``hovercraft worlds generate``
writes as YAML.

Seed ranges (:data:`SPLITS`): a search (``hovercraft calibrate``, ``bench/tune_robust.py``)
draws its corridors from ``train`` and chooses among its candidates on ``validation``
(:func:`search_seeds`, which refuses ``test``); only ``hovercraft generalise`` flies
``test`` (:func:`test_seeds`).

Units: metres and radians inside; degrees only in the world dicts' ``*_deg`` keys.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hovercraft_sim.errors import UsageError, WorldError
from hovercraft_sim.world.base import HULL_LENGTH, HULL_WIDTH

# ---------------------------------------------------------------------------------------------
# Seed ranges

SPLITS: dict[str, range] = {
    "train": range(0, 10_000),
    "validation": range(10_000, 20_000),
    "test": range(1_000_000, 1_010_000),
}
"""Corridor seeds of each split, the same for every family: searches draw from ``train``
and choose on ``validation``; ``test`` is flown only by ``hovercraft generalise``."""

SEARCH_SPLITS = ("train", "validation")


class SplitError(UsageError):
    """A search asked for corridors of the test range, or a range too short."""


def _range_text(r: range) -> str:
    return f"{r.start:,}-{r.stop - 1:,}"


def split_seeds(split: str, count: int, first: int = 0) -> list[int]:
    """``count`` corridor seeds of ``split`` from its ``first``-th on (SplitError when the
    split has no such name or too few seeds)."""
    if split not in SPLITS:
        raise SplitError(f"split: {split!r} is not one of {', '.join(SPLITS)}")
    r = SPLITS[split]
    if count < 0 or first < 0 or first + count > len(r):
        raise SplitError(f"split {split}: {count} corridors from its {first}-th do not fit "
                         f"its {len(r):,} seeds ({_range_text(r)})")
    return list(r[first:first + count])


def check_search_seeds(seeds: Sequence[int], what: str = "search") -> None:
    """SplitError if one of ``seeds`` lies in the test range (a search may not fly it)."""
    test = SPLITS["test"]
    bad = [s for s in seeds if s in test]
    if bad:
        raise SplitError(f"{what}: corridor seed {bad[0]} lies in the test range "
                         f"{_range_text(test)}, which only hovercraft generalise flies; "
                         f"searches draw from train ({_range_text(SPLITS['train'])}) and "
                         f"choose on validation ({_range_text(SPLITS['validation'])})")


def search_seeds(split: str, count: int, first: int = 0) -> list[int]:
    """:func:`split_seeds` for a search: ``train`` or ``validation`` only (SplitError on
    ``test``)."""
    if split not in SEARCH_SPLITS:
        raise SplitError(f"split: a search draws corridors from {' or '.join(SEARCH_SPLITS)}, "
                         f"not {split!r} (the test range {_range_text(SPLITS['test'])} is "
                         "flown only by hovercraft generalise)")
    seeds = split_seeds(split, count, first)
    check_search_seeds(seeds)
    return seeds


def test_seeds(count: int, first: int = 0) -> list[int]:
    """``count`` seeds of the test range (for ``hovercraft generalise``)."""
    return split_seeds("test", count, first)


test_seeds.__test__ = False     # a helper, not a test (pytest collects test_* names)

# ---------------------------------------------------------------------------------------------
# The families' ranges

MARGIN = 0.05
"""[m] clearance beyond the hull's half width on each side that the flood fill of a
corridor's validation keeps (the narrowest passage is at least 0.21 + 2 x 0.05 m)."""
START_COUNT = 3
"""Starts per corridor (the ``entrance`` start set)."""
START_DISTANCE = 0.35
"""[m] the starts lie this far from the start wall along the first leg (the paper's
y0 = 0.35 m)."""
HEADING_SPAN_DEG = 30.0
"""[deg] start headings are uniform within +- this of the first leg's axis."""
START_CLEARANCE = 0.02
"""[m] a start hull clears both walls of the entrance by at least this."""
MAX_DRAWS = 400
"""Draws a family makes for one seed before giving up (WorldError; the property tests of
test/test_families.py draw random seeds of every family without reaching it)."""
DURATION_SPEED = 0.15
"""[m/s] a flight's time limit is its corridor's centre-line length at this speed, rounded
up to 10 s, at least 60 s (the shipped worlds' rule,
:data:`hovercraft_sim.world.generator.DURATION_SPEED`)."""
AXIS_DEG = 90.0
"""[deg] every corridor's first leg runs north from its start wall."""


@dataclass(frozen=True)
class Family:
    """A family's name, its stream key, what it draws (``ranges``: name -> (low, high),
    in metres, degrees or counts) and a sentence."""

    name: str
    key: int
    ranges: dict[str, tuple[float, float]]
    description: str


FAMILIES: dict[str, Family] = {f.name: f for f in (
    Family("polyline", 1, {"legs": (2, 6), "leg_length": (1.2, 3.5), "turn_deg": (20.0, 150.0),
                           "width": (0.6, 1.6)},
           "a polyline corridor of one width: 2-6 legs of 1.2-3.5 m, turns of 20-150 deg "
           "either way, mitred corners (bevelled beyond 90 deg)"),
    Family("maze", 2, {"junctions": (3, 6), "leg_length": (1.0, 3.0), "width": (0.7, 1.4),
                       "u_gap": (0.15, 0.6), "stub_length": (0.4, 1.5)},
           "square corridors: 3-6 junctions, each an L-junction, a U-turn (two square "
           "turns the same way around a divider 0.15-0.6 m thick) or a T-junction "
           "(a dead-end branch of 0.4-1.5 m across the turn), legs of 1.0-3.0 m, widths "
           "0.7-1.4 m"),
    Family("baffles", 3, {"baffles": (2, 5), "tunnel_width": (1.2, 2.2),
                          "passage": (0.6, 1.0), "spacing": (0.8, 1.8),
                          "first_baffle": (1.2, 2.0), "run_out": (1.0, 2.0)},
           "a straight tunnel 1.2-2.2 m wide with 2-5 thin baffles alternately from its "
           "walls (2 close ones: an S-turn), each leaving a passage of 0.6-1.0 m, 0.8-1.8 m "
           "apart and at least as far apart as their passages are wide (the paper's S-turn, "
           "0.8 m and 0.8 m, is the tightest corner of the box): overlaps (tunnel width - "
           "two passages) from negative to 1.0 m"),
    Family("tapered", 4, {"narrow_width": (0.5, 1.2), "converge_ratio": (1.0, 3.0),
                          "diverge_ratio": (1.0, 3.0), "entrance_length": (0.6, 1.5),
                          "converge_length": (1.0, 3.0), "narrow_length": (0.3, 1.5),
                          "diverge_length": (1.0, 3.0), "exit_length": (0.3, 1.0),
                          "asymmetry": (0.0, 1.0)},
           "a straight corridor that converges from its entrance to a narrow section "
           "0.5-1.2 m wide (entrance : narrow from 1:1 to 3:1) and diverges again to its "
           "exit (exit : narrow 1:1 to 3:1), each wall at most 45 deg off the axis; "
           "asymmetry: the share of each width change taken by the left wall"),
    Family("blind", 5, {"stretches": (1, 3), "stretch_length": (0.5, 3.0)},
           "a corridor of polyline, maze, baffles or tapered with 1-3 textureless stretches "
           "of 0.5-3 m on either side wall, centred on a straight (a segment's middle) or "
           "on a corner (a wall vertex)"),
)}
"""The families, by name."""

BASE_FAMILIES = ("polyline", "maze", "baffles", "tapered")
"""The families a ``blind`` corridor is drawn from."""


def family_names(text: str | Sequence[str], flag: str = "--families") -> tuple[str, ...]:
    """Family names from a comma-separated list (or a sequence); UsageError naming ``flag``
    for an unknown or empty one."""
    names = [n.strip() for n in text.split(",")] if isinstance(text, str) else list(text)
    if not names or any(not n for n in names):
        raise UsageError(f"{flag}: {text!r} is not a comma-separated list of families "
                         f"({', '.join(FAMILIES)})")
    for n in names:
        if n not in FAMILIES:
            raise UsageError(f"{flag}: {n!r} is not a family (families: {', '.join(FAMILIES)})")
    return tuple(dict.fromkeys(names))


# ---------------------------------------------------------------------------------------------
# Geometry


class _RejectedError(Exception):
    """A draw that cannot be built: drawn again."""


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def _left(d: np.ndarray) -> np.ndarray:
    return np.array([-d[1], d[0]])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def offset_side(centre: np.ndarray, half: float, sign: float,
                stubs: dict[int, float] | None = None) -> np.ndarray:
    """One side wall of a corridor of half width ``half`` [m] around the centre polyline
    ``centre`` (K, 2) [m]: ``sign`` +1 the left wall, -1 the right, from the start to the
    exit.  At an inner corner the wall's vertex is where the two offset lines meet; at an
    outer corner too (a mitre) up to 90 deg, beyond it the corner is bevelled (two vertices
    ``half`` past the centre line's vertex along each leg).  ``stubs``: vertex index ->
    length [m] of a dead-end branch that continues the turn's opposite direction (a square
    turn's T-junction); its outer wall goes round the branch."""
    c = np.asarray(centre, dtype=float)
    d = [(b - a) / float(np.hypot(*(b - a))) for a, b in itertools.pairwise(c)]
    n = [sign * _left(v) for v in d]
    pts = [c[0] + half * n[0]]
    for k in range(1, len(c) - 1):
        v, d1, d2, n1, n2 = c[k], d[k - 1], d[k], n[k - 1], n[k]
        den = _cross(d1, d2)
        if abs(den) < 1e-12:
            pts.append(v + half * n1)
            continue
        t = _cross(half * (n2 - n1), d2) / den      # along d1 from v + half n1
        if t <= 1e-12:                                # the inner side
            pts.append(v + half * n1 + t * d1)
        elif stubs and k in stubs:
            a = v + half * n1 - half * d1
            b = a - stubs[k] * d2
            pts += [a, b, b + 2.0 * half * d1]
        elif t > half * (1.0 + 1e-9):                 # beyond a square turn: bevel
            pts += [v + half * n1 + half * d1, v + half * n2 - half * d2]
        else:
            pts.append(v + half * n1 + t * d1)
    pts.append(c[-1] + half * n[-1])
    return np.array(pts)


def _check_runs(side: np.ndarray, centre: np.ndarray, stubbed: bool) -> None:
    """Reject a side wall one of whose segments runs against every centre-line leg (an
    inner corner cut back past the previous one: the wall folds over itself)."""
    if stubbed:
        return
    legs = np.diff(centre, axis=0)
    for a, b in itertools.pairwise(side):
        seg = b - a
        if float(np.hypot(*seg)) < 1e-6:
            raise _RejectedError("zero-length wall segment")
        if not np.any(legs @ seg > 0.0):
            raise _RejectedError("a side wall folds back")


@dataclass
class _Draft:
    """A corridor before its start set: side walls from the start to the exit, other walls,
    the path a flight follows (for its time limit) and the drawn values."""

    left: np.ndarray
    right: np.ndarray
    centre: np.ndarray
    geometry: dict[str, Any]
    others: list[np.ndarray] = field(default_factory=list)
    stubbed: bool = False


def _uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _integer(rng: np.random.Generator, lo: float, hi: float) -> int:
    return int(rng.integers(int(lo), int(hi) + 1))


def _polyline_centre(headings: Sequence[float], lengths: Sequence[float]) -> np.ndarray:
    pts = [np.zeros(2)]
    for h, length in zip(headings, lengths, strict=True):
        pts.append(pts[-1] + length * _unit(h))
    return np.array(pts)


def _draw_polyline(rng: np.random.Generator) -> _Draft:
    r = FAMILIES["polyline"].ranges
    n = _integer(rng, *r["legs"])
    width = _uniform(rng, *r["width"])
    lengths = [_uniform(rng, *r["leg_length"]) for _ in range(n)]
    turns = [_uniform(rng, *r["turn_deg"]) * (1.0 if rng.random() < 0.5 else -1.0)
             for _ in range(n - 1)]
    headings = [math.radians(AXIS_DEG)]
    for t in turns:
        headings.append(headings[-1] + math.radians(t))
    centre = _polyline_centre(headings, lengths)
    half = 0.5 * width
    return _Draft(offset_side(centre, half, 1.0), offset_side(centre, half, -1.0), centre,
                  {"width": width, "leg_lengths": lengths, "turns_deg": turns})


def _draw_maze(rng: np.random.Generator) -> _Draft:
    r = FAMILIES["maze"].ranges
    width = _uniform(rng, *r["width"])
    half = 0.5 * width
    n = _integer(rng, *r["junctions"])
    kinds = [str(rng.choice(["L", "U", "T"])) for _ in range(n)]
    heading = math.radians(AXIS_DEG)
    headings = [heading]
    lengths = [_uniform(rng, max(r["leg_length"][0], 1.2), r["leg_length"][1])]
    stubs_at: dict[int, float] = {}
    turns: list[float] = []
    stubs: list[float] = []
    u_gaps: list[float] = []
    for kind in kinds:
        turn = 90.0 if rng.random() < 0.5 else -90.0
        heading += math.radians(turn)
        turns.append(turn)
        if kind == "U":
            gap = _uniform(rng, *r["u_gap"])
            u_gaps.append(gap)
            headings.append(heading)
            lengths.append(width + gap)          # centre lines width + gap apart
            heading += math.radians(turn)
            turns.append(turn)
        elif kind == "T":
            stub = _uniform(rng, *r["stub_length"])
            stubs.append(stub)
            stubs_at[len(headings)] = stub       # the vertex this turn is made at
        headings.append(heading)
        lengths.append(_uniform(rng, *r["leg_length"]))
    centre = _polyline_centre(headings, lengths)
    left = offset_side(centre, half, 1.0, stubs_at)
    right = offset_side(centre, half, -1.0, stubs_at)
    return _Draft(left, right, centre,
                  {"width": width, "junctions": kinds, "turns_deg": turns,
                   "leg_lengths": lengths, "u_gaps": u_gaps, "stub_lengths": stubs},
                  stubbed=bool(stubs_at))


def _draw_baffles(rng: np.random.Generator) -> _Draft:
    r = FAMILIES["baffles"].ranges
    n = _integer(rng, *r["baffles"])
    t = _uniform(rng, *r["tunnel_width"])
    passages = [_uniform(rng, *r["passage"]) for _ in range(n)]
    ys = [_uniform(rng, *r["first_baffle"])]
    for k in range(n - 1):
        gap = _uniform(rng, *r["spacing"])
        if gap < max(passages[k], passages[k + 1]):
            raise _RejectedError("baffles closer than their passages are wide")
        ys.append(ys[-1] + gap)
    length = ys[-1] + _uniform(rng, *r["run_out"])
    first_left = bool(rng.random() < 0.5)
    x0 = -0.5 * t
    others, path = [], [[0.0, 0.0]]
    for k, (y, g) in enumerate(zip(ys, passages, strict=True)):
        from_left = (k % 2 == 0) == first_left
        if from_left:
            others.append(np.array([[x0, y], [x0 + t - g, y]]))
            gx = x0 + t - 0.5 * g
        else:
            others.append(np.array([[x0 + t, y], [x0 + g, y]]))
            gx = x0 + 0.5 * g
        path += [[gx, y - 0.3], [gx, y + 0.3]]
    path.append([path[-1][0], length])
    left = np.array([[x0, 0.0], [x0, length]])
    right = np.array([[x0 + t, 0.0], [x0 + t, length]])
    overlaps = [t - passages[k] - passages[k + 1] for k in range(n - 1)]
    return _Draft(left, right, np.array(path), {
        "tunnel_width": t, "baffle_y": ys, "passages": passages, "first_from_left": first_left,
        "overlaps": overlaps, "tunnel_length": length}, others=others)


def _draw_tapered(rng: np.random.Generator) -> _Draft:
    r = FAMILIES["tapered"].ranges
    wn = _uniform(rng, *r["narrow_width"])
    r1 = _uniform(rng, *r["converge_ratio"])
    r2 = _uniform(rng, *r["diverge_ratio"])
    lengths = [_uniform(rng, *r[k]) for k in ("entrance_length", "converge_length",
                                              "narrow_length", "diverge_length",
                                              "exit_length")]
    f1 = _uniform(rng, *r["asymmetry"])
    f2 = _uniform(rng, *r["asymmetry"])
    w0, w2 = wn * r1, wn * r2
    # each wall at most 45 deg off the axis: a section at least as long as its wall moves
    shift1 = (w0 - wn) * max(f1, 1.0 - f1)
    shift2 = (w2 - wn) * max(f2, 1.0 - f2)
    lengths[1] = max(lengths[1], shift1)
    lengths[3] = max(lengths[3], shift2)
    y = np.concatenate([[0.0], np.cumsum(lengths)])
    l0 = -0.5 * w0
    ln = l0 + (w0 - wn) * f1
    le = ln - (w2 - wn) * f2
    lx = [l0, l0, ln, ln, le, le]
    rx = [l0 + w0, l0 + w0, ln + wn, ln + wn, le + w2, le + w2]
    left = np.column_stack([lx, y])
    right = np.column_stack([rx, y])
    keep = [0] + [k for k in range(1, 6) if abs(y[k] - y[k - 1]) > 1e-9]
    left, right = left[keep], right[keep]
    centre = 0.5 * (left + right)
    return _Draft(left, right, centre, {
        "entrance_width": w0, "narrow_width": wn, "exit_width": w2, "converge_ratio": r1,
        "diverge_ratio": r2, "section_lengths": lengths, "asymmetry": [f1, f2]})


DRAWERS: dict[str, Callable[[np.random.Generator], _Draft]] = {
    "polyline": _draw_polyline, "maze": _draw_maze, "baffles": _draw_baffles,
    "tapered": _draw_tapered}


# ---------------------------------------------------------------------------------------------
# Textureless stretches (the blind family)


def _arclength(points: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])


def split_wall(points: np.ndarray, blanks: Sequence[tuple[float, float]]
               ) -> list[tuple[np.ndarray, bool]]:
    """A polyline (K, 2) [m] cut into pieces at the arc lengths of ``blanks`` ((start, end)
    [m] from its first point, disjoint after merging): (points, textured) pieces in order,
    each sharing its ends with its neighbours."""
    s = _arclength(points)
    total = float(s[-1])
    cuts: list[tuple[float, float]] = []
    for a, b in sorted((max(0.0, a), min(total, b)) for a, b in blanks):
        if b - a <= 1e-6:
            continue
        if cuts and a <= cuts[-1][1]:
            cuts[-1] = (cuts[-1][0], max(cuts[-1][1], b))
        else:
            cuts.append((a, b))
    marks = [0.0]
    flags: list[bool] = []
    for a, b in cuts:
        if a > marks[-1] + 1e-6:
            marks.append(a)
            flags.append(True)
        elif flags:
            marks[-1] = a
        marks.append(b)
        flags.append(False)
    if total > marks[-1] + 1e-6:
        marks.append(total)
        flags.append(True)
    elif flags:
        marks[-1] = total

    def at(u: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(s, u, side="right") - 1, 0, len(s) - 2))
        f = (u - s[k]) / (s[k + 1] - s[k])
        return points[k] + f * (points[k + 1] - points[k])

    pieces = []
    for (a, b), flag in zip(itertools.pairwise(marks), flags, strict=True):
        inner = [points[k] for k in range(len(points)) if a + 1e-4 < s[k] < b - 1e-4]
        pieces.append((np.array([at(a), *inner, at(b)]), flag))
    return pieces


def _draw_blanks(rng: np.random.Generator, left: np.ndarray, right: np.ndarray
                 ) -> tuple[dict[str, list[tuple[float, float]]], list[dict[str, Any]]]:
    r = FAMILIES["blind"].ranges
    blanks: dict[str, list[tuple[float, float]]] = {"left": [], "right": []}
    drawn = []
    for _ in range(_integer(rng, *r["stretches"])):
        side = "left" if rng.random() < 0.5 else "right"
        pts = left if side == "left" else right
        s = _arclength(pts)
        length = _uniform(rng, *r["stretch_length"])
        corner = len(pts) > 2 and rng.random() < 0.5
        if corner:
            centre = float(s[_integer(rng, 1, len(pts) - 2)])
        else:
            k = _integer(rng, 0, len(pts) - 2)
            centre = 0.5 * float(s[k] + s[k + 1])
        a, b = max(0.0, centre - 0.5 * length), min(float(s[-1]), centre + 0.5 * length)
        blanks[side].append((a, b))
        drawn.append({"side": side, "at": "corner" if corner else "straight",
                      "from": a, "to": b, "length": b - a})
    return blanks, drawn


# ---------------------------------------------------------------------------------------------
# Corridors


def _r(v: float) -> float:
    out = round(float(v), 6)
    return 0.0 if out == 0.0 else out


def _pts(points: Any) -> list[list[float]]:
    return [[_r(x), _r(y)] for x, y in np.asarray(points, dtype=float)]


def _plain(value: Any) -> Any:
    """The drawn values for YAML: floats rounded, tuples and arrays as lists."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _r(float(value))
    return value


def path_length(centre: np.ndarray) -> float:
    """[m] length of a polyline (K, 2)."""
    return float(np.sum(np.hypot(*np.diff(np.asarray(centre, dtype=float), axis=0).T)))


def flight_duration(data: dict[str, Any]) -> float:
    """Time limit [s] of a flight in a family corridor (its world dict): the centre line's
    length (``geometry.centre_line``) at :data:`DURATION_SPEED`, rounded up to 10 s, at
    least 60 s."""
    length = path_length(np.asarray(data["geometry"]["centre_line"], dtype=float))
    return max(60.0, 10.0 * math.ceil(length / DURATION_SPEED / 10.0))


def flight_seed(family: str, seed: int, index: int) -> int:
    """The noise seed of start ``index`` of corridor ``seed`` of ``family``: distinct for
    every flight of every family (below 2**31)."""
    return FAMILIES[family].key * 100_000_000 + seed * 10 + index


def _start_poses(rng: np.random.Generator, left: np.ndarray, right: np.ndarray
                 ) -> list[dict[str, float]]:
    """:data:`START_COUNT` starts at :data:`START_DISTANCE` from the start wall: positions
    uniform across the entrance (the hull, turned by up to :data:`HEADING_SPAN_DEG`,
    clearing both walls by :data:`START_CLEARANCE`), headings uniform within
    +-:data:`HEADING_SPAN_DEG` of the axis, set-point the axis."""
    axis = math.radians(AXIS_DEG)
    span = math.radians(HEADING_SPAN_DEG)
    reach = (0.5 * HULL_LENGTH * math.sin(span) + 0.5 * HULL_WIDTH * math.cos(span)
             + START_CLEARANCE)
    a, b = right[0], left[0]                # the start wall, right to left
    across = float(np.hypot(*(b - a)))
    if across < 2.0 * reach:
        raise _RejectedError("entrance narrower than a turned hull")
    u_dir = (b - a) / across
    fwd = _unit(axis)
    poses = []
    for _ in range(START_COUNT):
        u = _uniform(rng, reach, across - reach)
        p = a + u * u_dir + START_DISTANCE * fwd
        psi = axis + _uniform(rng, -span, span)
        poses.append({"x": _r(p[0]), "y": _r(p[1]), "psi_deg": _r(math.degrees(psi)),
                      "psi_set_deg": _r(AXIS_DEG)})
    return poses


def _bounds(walls: list[np.ndarray]) -> list[float]:
    pts = np.vstack(walls)
    lo = np.floor((pts.min(axis=0) - 0.5) * 10.0) / 10.0
    hi = np.ceil((pts.max(axis=0) + 0.5) * 10.0) / 10.0
    return [_r(lo[0]), _r(lo[1]), _r(hi[0]), _r(hi[1])]


def _assemble(family: str, seed: int, draw: int, draft: _Draft, rng: np.random.Generator,
              base: str | None) -> dict[str, Any]:
    """The world dict of a draft (the blind family's stretches drawn here), rounded as the
    YAML file will hold it."""
    left, right = draft.left, draft.right
    geometry: dict[str, Any] = {"family": family, "seed": seed, "draw": draw}
    if base is not None:
        geometry["base_family"] = base
    geometry.update(draft.geometry)
    walls: list[tuple[np.ndarray, bool]] = []
    if family == "blind":
        blanks, drawn = _draw_blanks(rng, left, right)
        geometry["textureless"] = drawn
        walls += [(p, f) for p, f in split_wall(left[::-1], [
            (path_length(left) - b, path_length(left) - a) for a, b in blanks["left"]])]
        walls.append((np.array([left[0], right[0]]), True))
        walls += split_wall(right, blanks["right"])
    else:
        walls.append((np.vstack([left[::-1], right]), True))
    walls += [(w, True) for w in draft.others]
    gate = [left[-1], right[-1]]
    starts = _start_poses(rng, left, right)
    geometry["centre_line"] = draft.centre
    items = []
    for pts, textured in walls:
        item: dict[str, Any] = {"points": _pts(pts), "closed": False}
        if not textured:
            item["textured"] = False
        items.append(item)
    turns = draft.geometry.get("turns_deg")
    description = (f"{family} corridor {seed} (widths, turns and stretches under geometry"
                   + (f"; from the {base} family" if base else "")
                   + (f"; turns {', '.join(f'{t:+.0f}' for t in turns)} deg" if turns else "")
                   + "); hovercraft_sim.world.families")
    return {
        "name": f"{family}_{seed}",
        "description": description,
        "bounds": _bounds([w for w, _ in walls]),
        "corridor_axis_deg": _r(AXIS_DEG),
        "geometry": _plain(geometry),
        "walls": items,
        "exits": [_pts(gate)],
        "start_sets": {"entrance": {
            "description": f"{START_COUNT} starts across the entrance {START_DISTANCE:g} m "
                           f"from its wall, headings uniform within +-{HEADING_SPAN_DEG:g} deg "
                           f"of the axis, set-point {AXIS_DEG:g} deg",
            "poses": starts}},
    }


def validate_corridor(data: dict[str, Any], margin: float = MARGIN):
    """The world of a corridor's world dict, validated: it loads (every field checked, the
    starts clear of the walls and enclosed), no two of its segments cross, and the hull with
    ``margin`` [m] on each side reaches the exit from every start.  WorldError (one line
    naming the world and the field) otherwise."""
    from hovercraft_sim.world.check import check_no_crossings, check_passable
    from hovercraft_sim.world.loading import world_from_dict

    label = f"world {data.get('name', '?')!r}" if isinstance(data, dict) else "<world>"
    if isinstance(data, dict) and isinstance(data.get("walls"), list):
        try:
            walls = [np.asarray(w["points"], dtype=float).reshape(-1, 2) for w in data["walls"]]
            gates = np.asarray(data.get("exits") or [], dtype=float).reshape(-1, 4)
        except (KeyError, TypeError, ValueError):
            walls = None            # world_from_dict names the bad field
        if walls is not None:
            check_no_crossings(label, walls, gates)
    world = world_from_dict(data, source=None)
    check_passable(world, margin)
    return world


def corridor(family: str, seed: int) -> dict[str, Any]:
    """The world dict of corridor ``seed`` of ``family`` (see the module docstring): the
    same dict for the same (family, seed), bit for bit."""
    if family not in FAMILIES:
        raise UsageError(f"--family: {family!r} is not a family "
                         f"(families: {', '.join(FAMILIES)})")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not (
            0 <= int(seed) < 2**32):
        raise UsageError(f"--seed: {seed!r} is not a corridor seed in 0..{2**32 - 1}")
    seed = int(seed)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(
        [FAMILIES[family].key, seed])))
    for draw in range(MAX_DRAWS):
        base = None
        name = family
        if family == "blind":
            base = BASE_FAMILIES[int(rng.integers(len(BASE_FAMILIES)))]
            name = base
        try:
            draft = DRAWERS[name](rng)
            _check_runs(draft.left, draft.centre, draft.stubbed)
            _check_runs(draft.right, draft.centre, draft.stubbed)
            data = _assemble(family, seed, draw, draft, rng, base)
            validate_corridor(data)
        except (_RejectedError, WorldError):
            continue
        return data
    raise WorldError(f"{family} corridor {seed}: no valid corridor in {MAX_DRAWS} draws")


def corridor_world(family: str, seed: int):
    """The :class:`~hovercraft_sim.world.vector.VectorWorld` of :func:`corridor`."""
    from hovercraft_sim.world.loading import world_from_dict

    return world_from_dict(corridor(family, seed))


HEADER = ("# Drawn by hovercraft_sim.world.families (hovercraft worlds generate): the same\n"
          "# family and seed give this file again.  Units: metres; angles in degrees (_deg).\n")


def corridor_yaml(data: dict[str, Any]) -> str:
    """The text of a corridor's world file."""
    import yaml

    return HEADER + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
