"""Reading worlds: the shipped worlds' directory, world YAML files (-> :class:`VectorWorld`)
and nav2 ``map_server`` maps (YAML + PGM/PNG image -> :class:`GridWorld`).

Degrees appear only in the YAML files (keys ending in ``_deg``) and are converted once, here.
Every error is a :class:`~hovercraft_sim.errors.WorldError` whose one-line message names the
file, the field and the bad value.  Plain Python + numpy, PyYAML, Pillow (for maps).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hovercraft_sim.errors import WorldError
from hovercraft_sim.world.base import (
    DEFAULT_CORRIDOR_AXIS_DEG,
    StartPose,
    StartSet,
    World,
    fail,
    format_value,
)
from hovercraft_sim.world.grid import GridWorld
from hovercraft_sim.world.vector import VectorWorld

PACKAGE = "saccadic_hovercraft"
"""The ROS package whose share directory holds the shipped worlds."""

# Keys of the two YAML formats.
_VECTOR_KEYS = ("name", "description", "bounds", "walls", "exits", "corridor_axis_deg",
                "start_sets", "geometry")
_VECTOR_REQUIRED = ("name", "bounds", "walls")
_MAP_KEYS = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate",
             "mode")
_MAP_EXTENSION_KEYS = ("name", "description", "exits", "corridor_axis_deg", "start_sets",
                       "geometry")
_MAP_REQUIRED = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate")
_WALL_KEYS = ("points", "closed", "polygon", "textured")
_START_SET_KEYS = ("description", "poses")
_POSE_KEYS = ("x", "y", "psi_deg", "psi_set_deg")


# ---------------------------------------------------------------------------------------------
# Field parsers


def _join(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _check_keys(obj: Any, src: str, where: str, allowed: Sequence[str],
                required: Sequence[str] = ()) -> Mapping[str, Any]:
    """``obj`` must be a mapping with string keys from ``allowed`` holding every ``required``."""
    if not isinstance(obj, Mapping):
        fail(src, where or "(top level)", f"must be a mapping, got {format_value(obj)}")
    for key in obj:
        if key not in allowed:
            fail(src, _join(where, str(key)),
                 f"unknown key {str(key)!r} (allowed keys: {', '.join(allowed)})")
    for key in required:
        if key not in obj:
            fail(src, _join(where, key), "missing required key")
    return obj


def _number(value: Any, src: str, where: str, what: str = "value") -> float:
    """A finite float from a YAML scalar (bools are rejected)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(src, where, f"{what} must be a number, got {format_value(value)}")
    number = float(value)
    if not math.isfinite(number):
        fail(src, where, f"{what} is {format_value(number)}")
    return number


def _point(value: Any, src: str, where: str) -> tuple[float, float]:
    """An (x, y) pair [m]."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        fail(src, where, f"a point must be a pair [x, y], got {format_value(value)}")
    return (_number(value[0], src, where, "x coordinate"),
            _number(value[1], src, where, "y coordinate"))


def _text(value: Any, src: str, where: str) -> str:
    if not isinstance(value, str):
        fail(src, where, f"must be a string, got {format_value(value)}")
    return value


# ---------------------------------------------------------------------------------------------
# Loading


def worlds_dir() -> Path:
    """The directory of the shipped worlds: ``<sys.prefix>/share/saccadic_hovercraft/worlds``
    if it exists, else the source tree's ``worlds/``, else the ament index's share directory
    of the package (when ament_index_python is available)."""
    candidates = [Path(sys.prefix) / "share" / PACKAGE / "worlds",
                  Path(__file__).resolve().parents[2] / "worlds"]
    for path in candidates:
        if path.is_dir():
            return path
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory(PACKAGE)) / "worlds"
        if path.is_dir():
            return path
    except (ImportError, LookupError):
        pass
    return candidates[1]


def shipped_worlds() -> list[str]:
    """Names of the shipped worlds (the YAML files in :func:`worlds_dir`), sorted."""
    directory = worlds_dir()
    return sorted(p.stem for p in directory.glob("*.yaml")) if directory.is_dir() else []


def _resolve(name_or_path: str | Path) -> Path:
    if isinstance(name_or_path, Path):
        return name_or_path
    text = str(name_or_path)
    if "/" in text or "\\" in text or text.endswith((".yaml", ".yml")):
        return Path(text)
    path = worlds_dir() / f"{text}.yaml"
    if not path.is_file():
        known = ", ".join(shipped_worlds()) or "none"
        shown = text if text and text.isprintable() and text.strip() == text else repr(text)
        raise WorldError(f"{shown}: no shipped world of that name in {worlds_dir()} "
                         f"(shipped: {known})")
    return path


def load_world(name_or_path: str | Path) -> World:
    """Load a world: a bare name like ``"s_turn"`` is the shipped ``worlds/s_turn.yaml``;
    anything else is a path to a world YAML (-> :class:`VectorWorld`) or a nav2 map YAML
    (it has an ``image`` key; -> :class:`GridWorld`)."""
    path = _resolve(name_or_path)
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise WorldError(f"{src}: no such world file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise WorldError(f"{src}: cannot read: {format_value(str(e))}") from e
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or type(e).__name__
        raise WorldError(f"{src}: not valid YAML{at}: {problem}") from e
    return world_from_dict(data, source=path)


def world_from_dict(data: Any, source: str | Path | None = None) -> World:
    """Build a world from the parsed content of a world or map YAML (``source``: the file it
    came from, used in error messages and to find a map's image)."""
    src = str(source) if source is not None else "<world>"
    if not isinstance(data, Mapping):
        fail(src, "", f"a world file must hold a mapping, got {format_value(data)}")
    if "image" in data:
        return _map_from_dict(data, src, Path(source) if source is not None else None)
    return _vector_from_dict(data, src, Path(source) if source is not None else None)


def _walls_from(value: Any, src: str) -> tuple[list[np.ndarray], list[bool], list[bool]]:
    """Parse ``walls``: (vertices, closed flags, textured flags).  ``textured: false`` marks
    a wall the eye reads no optic flow from (default true).  Rules: ``points`` + ``closed:
    false`` (the default) is a polyline of
    at least 2 points; ``points`` + ``closed: true`` a polygon closed implicitly (a last point
    equal to the first is dropped) of at least 3 distinct points; ``polygon`` an explicitly
    closed ring whose last point must equal its first (else it is an unclosed polygon), with
    at least 3 distinct points.  Consecutive repeated points are an error."""
    if not isinstance(value, list) or not value:
        fail(src, "walls", f"must be a non-empty list of walls, got {format_value(value)}")
    walls: list[np.ndarray] = []
    flags: list[bool] = []
    textured: list[bool] = []
    for i, wall in enumerate(value):
        where = f"walls[{i}]"
        _check_keys(wall, src, where, _WALL_KEYS)
        texture = wall.get("textured", True)
        if not isinstance(texture, bool):
            fail(src, f"{where}.textured", f"must be true or false, got {format_value(texture)}")
        textured.append(texture)
        if ("points" in wall) == ("polygon" in wall):
            fail(src, where, "give exactly one of 'points' or 'polygon'")
        key = "points" if "points" in wall else "polygon"
        if key == "polygon" and "closed" in wall:
            fail(src, f"{where}.closed", "'closed' goes with 'points'; a polygon is closed")
        raw = wall[key]
        if not isinstance(raw, list):
            fail(src, f"{where}.{key}", f"must be a list of [x, y] points, got {format_value(raw)}")
        pts = [_point(p, src, f"{where}.{key}[{k}]") for k, p in enumerate(raw)]
        closed = key == "polygon"
        if key == "points":
            flag = wall.get("closed", False)
            if not isinstance(flag, bool):
                fail(src, f"{where}.closed", f"must be true or false, got {format_value(flag)}")
            closed = flag
        for k in range(1, len(pts)):
            if pts[k] == pts[k - 1]:
                fail(src, f"{where}.{key}[{k}]",
                     f"point {list(pts[k])} repeats the previous one (zero-length segment)")
        if key == "polygon":
            if len(pts) < 2 or pts[0] != pts[-1]:
                first = list(pts[0]) if pts else None
                last = list(pts[-1]) if pts else None
                fail(src, f"{where}.polygon", f"unclosed polygon: last point {last} differs "
                     f"from first point {first} (use points + closed: true to close it "
                     "implicitly)")
            pts = pts[:-1]
            if len(pts) < 3:
                fail(src, f"{where}.polygon",
                     f"a polygon needs at least 3 distinct points, got {len(pts)}")
        elif closed:
            if len(pts) >= 2 and pts[0] == pts[-1]:
                pts = pts[:-1]
            if len(pts) < 3:
                fail(src, f"{where}.points", f"unclosed polygon: closed: true needs at least "
                     f"3 distinct points, got {len(pts)}")
        elif len(pts) < 2:
            fail(src, f"{where}.points",
                 f"a polyline needs at least 2 points, got {len(pts)}")
        walls.append(np.array(pts, dtype=float))
        flags.append(closed)
    return walls, flags, textured


def _bounds_from(value: Any, src: str) -> tuple[float, float, float, float]:
    if not isinstance(value, list) or len(value) != 4:
        fail(src, "bounds", f"must be [xmin, ymin, xmax, ymax], got {format_value(value)}")
    b = [_number(v, src, f"bounds[{k}]") for k, v in enumerate(value)]
    if not (b[0] < b[2] and b[1] < b[3]):
        fail(src, "bounds", f"need xmin < xmax and ymin < ymax, got {b}")
    return b[0], b[1], b[2], b[3]


def _exits_from(value: Any, src: str,
                bounds: tuple[float, float, float, float] | None) -> list[tuple[float, ...]]:
    if value is None:
        return []
    if not isinstance(value, list):
        fail(src, "exits",
             f"must be a list of gates [[x1, y1], [x2, y2]], got {format_value(value)}")
    gates = []
    for i, gate in enumerate(value):
        where = f"exits[{i}]"
        if not isinstance(gate, list) or len(gate) != 2:
            fail(src, where, f"a gate must be [[x1, y1], [x2, y2]], got {format_value(gate)}")
        (x1, y1), (x2, y2) = (_point(p, src, f"{where}[{k}]") for k, p in enumerate(gate))
        if (x1, y1) == (x2, y2):
            fail(src, where, f"gate has zero length: both ends at {[x1, y1]}")
        if bounds is not None:
            xmin, ymin, xmax, ymax = bounds
            for k, (px, py) in enumerate(((x1, y1), (x2, y2))):
                if not (xmin - 1e-9 <= px <= xmax + 1e-9 and ymin - 1e-9 <= py <= ymax + 1e-9):
                    fail(src, f"{where}[{k}]", f"gate end {[px, py]} is outside the bounds "
                         f"{list(bounds)}")
        gates.append((x1, y1, x2, y2))
    return gates


def _axis_from(data: Mapping[str, Any], src: str) -> float:
    if data.get("corridor_axis_deg") is None:
        return math.radians(DEFAULT_CORRIDOR_AXIS_DEG)
    return math.radians(_number(data["corridor_axis_deg"], src, "corridor_axis_deg"))


def _start_sets_from(value: Any, src: str, axis: float) -> dict[str, StartSet]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        fail(src, "start_sets", f"must map set names to sets, got {format_value(value)}")
    sets: dict[str, StartSet] = {}
    for name, entry in value.items():
        where = f"start_sets.{name}"
        _check_keys(entry, src, where, _START_SET_KEYS, ("poses",))
        description = _text(entry.get("description", ""), src, f"{where}.description")
        poses_raw = entry["poses"]
        if not isinstance(poses_raw, list) or not poses_raw:
            fail(src, f"{where}.poses", f"must be a non-empty list, got {format_value(poses_raw)}")
        poses = []
        for i, pose in enumerate(poses_raw):
            pw = f"{where}.poses[{i}]"
            _check_keys(pose, src, pw, _POSE_KEYS, ("x", "y", "psi_deg"))
            x = _number(pose["x"], src, f"{pw}.x")
            y = _number(pose["y"], src, f"{pw}.y")
            psi = math.radians(_number(pose["psi_deg"], src, f"{pw}.psi_deg"))
            if pose.get("psi_set_deg") is None:
                psi_set = axis
            else:
                psi_set = math.radians(_number(pose["psi_set_deg"], src, f"{pw}.psi_set_deg"))
            poses.append(StartPose(x, y, psi, psi_set))
        sets[str(name)] = StartSet(str(name), description, tuple(poses))
    return sets


def _geometry_from(value: Any, src: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        fail(src, "geometry", f"must be a mapping of named parameters, got {format_value(value)}")
    return dict(value)


def _vector_from_dict(data: Mapping[str, Any], src: str, source: Path | None) -> VectorWorld:
    _check_keys(data, src, "", _VECTOR_KEYS, _VECTOR_REQUIRED)
    name = _text(data["name"], src, "name")
    description = _text(data.get("description", "") or "", src, "description")
    bounds = _bounds_from(data["bounds"], src)
    walls, flags, textured = _walls_from(data["walls"], src)
    exits = _exits_from(data.get("exits"), src, bounds)
    axis = _axis_from(data, src)
    start_sets = _start_sets_from(data.get("start_sets"), src, axis)
    geometry = _geometry_from(data.get("geometry"), src)
    world = VectorWorld(walls, closed=flags, textured=textured, name=name,
                        description=description, bounds=bounds, exits=exits, start_sets=start_sets,
                        corridor_axis=axis, source=source, geometry=geometry, validate=False)
    _validate_with_label(world, src)
    return world


def _validate_with_label(world: World, src: str) -> None:
    """Validate the start sets, naming ``src`` in the error even for a world from a dict."""
    try:
        world.validate_start_sets()
    except WorldError as e:
        text = str(e)
        label = world.label
        if text.startswith(label + ": ") and label != src:
            text = src + text[len(label):]
        raise WorldError(text) from None


def _image_grey(path: Path, src: str) -> tuple[np.ndarray, int, np.ndarray | None]:
    """Pixel levels (H, W) integers, their divisor (the grey value in [0, 255] is level /
    divisor: colour channels are averaged, as nav2 does) and the alpha channel (or None);
    row 0 at the top of the image."""
    try:
        from PIL import Image
    except ImportError as e:  # pragma: no cover - Pillow is a dependency
        raise WorldError(f"{src}: image: Pillow is needed to read maps "
                         "(pip install pillow)") from e
    try:
        with Image.open(path) as img:
            img.load()
            mode = img.mode
            if mode == "P":
                img = img.convert("RGBA")
                mode = "RGBA"
            elif mode == "1":
                img = img.convert("L")
                mode = "L"
            arr = np.asarray(img)
    except FileNotFoundError:
        raise WorldError(f"{src}: image: file {path} not found") from None
    except OSError as e:
        raise WorldError(f"{src}: image: cannot read {path}: {format_value(str(e))}") from e
    if mode == "L":
        return arr, 1, None
    if mode == "LA":
        return arr[..., 0], 1, arr[..., 1]
    if mode in ("RGB", "RGBA"):
        levels = arr[..., :3].sum(axis=2, dtype=np.uint16)
        return levels, 3, (arr[..., 3] if mode == "RGBA" else None)
    fail(src, "image", f"unsupported image mode {mode!r} of {path} (use 8-bit grey or colour)")


def _map_from_dict(data: Mapping[str, Any], src: str, source: Path | None) -> GridWorld:
    _check_keys(data, src, "", _MAP_KEYS + _MAP_EXTENSION_KEYS, _MAP_REQUIRED)
    image = _text(data["image"], src, "image")
    resolution = _number(data["resolution"], src, "resolution")
    if resolution <= 0.0:
        fail(src, "resolution", f"must be > 0 m/cell, got {resolution!r}")
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        fail(src, "origin", f"must be [x, y, yaw], got {format_value(origin)}")
    ox, oy, oyaw = (_number(v, src, f"origin[{k}]") for k, v in enumerate(origin))
    if abs(oyaw) > 1e-12:
        fail(src, "origin[2]", f"a rotated map (yaw {oyaw!r} rad) is not supported; use 0")
    occ_t = _number(data["occupied_thresh"], src, "occupied_thresh")
    free_t = _number(data["free_thresh"], src, "free_thresh")
    for key, v in (("occupied_thresh", occ_t), ("free_thresh", free_t)):
        if not 0.0 <= v <= 1.0:
            fail(src, key, f"must be in [0, 1], got {v!r}")
    if free_t > occ_t:
        fail(src, "free_thresh", f"{free_t!r} exceeds occupied_thresh {occ_t!r}")
    negate = data["negate"]
    if isinstance(negate, bool) or negate in (0, 1):
        negate = bool(negate)
    else:
        fail(src, "negate", f"must be 0 or 1, got {format_value(negate)}")
    mode = data.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        fail(src, "mode", f"must be trinary, scale or raw, got {format_value(mode)}")
    base = source.parent if source is not None else Path.cwd()
    img_path = Path(image) if Path(image).is_absolute() else base / image
    if not img_path.is_file():
        fail(src, "image", f"file {img_path} not found")
    levels, divisor, alpha = _image_grey(img_path, src)
    grey = np.arange(256 * divisor) / divisor  # every possible grey value
    if mode == "raw":
        table = (grey <= 100.0) & (grey > 100.0 * occ_t)
    else:
        shade = grey / 255.0
        table = (shade if negate else 1.0 - shade) > occ_t
    occupied = table[levels]
    if alpha is not None:
        occupied &= alpha != 0  # transparent pixels are unknown, i.e. not walls
    occupancy = np.ascontiguousarray(occupied[::-1])
    H, W = occupancy.shape
    bounds = (ox, oy, ox + W * resolution, oy + H * resolution)
    name = _text(data.get("name", source.stem if source is not None else "map"), src, "name")
    description = _text(data.get("description", "") or "", src, "description")
    exits = _exits_from(data.get("exits"), src, bounds)
    axis = _axis_from(data, src)
    start_sets = _start_sets_from(data.get("start_sets"), src, axis)
    geometry = _geometry_from(data.get("geometry"), src)
    world = GridWorld(occupancy, resolution, (ox, oy), name=name, description=description,
                      exits=exits, start_sets=start_sets, corridor_axis=axis, source=source,
                      geometry=geometry, validate=False)
    _validate_with_label(world, src)
    return world

