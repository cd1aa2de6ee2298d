"""The golden flights: today's engines fly the flights recorded in test/data/golden/.

``test/data/golden/flights.npz`` holds flights of the model as recorded by
``test/data/golden/record.py`` (its docstring lists them: every paper start set under three
seeds, with and without gyro and compass noise, and 200 random starts and seeds).  Both
engines, :func:`hovercraft_sim.sim.flight.fly` and
:func:`hovercraft_sim.sim.fleet.fly_fleet`, must fly them again: the same outcomes, flight
times, saccade times and sides, incidences and amplitudes within 1e-12 rad, and
trajectories within 1e-9 m (rad, m/s, rad/s).  Any change of the model changes some of them,
so these tests fail until the goldens are recorded again on purpose.

On x86-64 every log column must also be bit for bit (its SHA-256) the one of
``test/data/golden/digests.json``: the floats of today's engine, pinned by
``record.py --digests``.  flights.npz comes from the engine before the kernels (be13be1);
today's integrator takes the small angles' sines and cosines from their series and turns
the mid-step heading's by a rotation (hovercraft_sim/sim/dynamics.py), which moves the
trajectories by at most 3.6e-15 from it over the 365 flights.
"""

from __future__ import annotations

import functools
import importlib.util
import json
import math
import os
import platform
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from hovercraft_autopilot.compiled import COMPILED
from hovercraft_sim.sim.fleet import fly_fleet
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import StartPose

GOLDEN = Path(__file__).resolve().parent / "data" / "golden"
TOL = 1e-9          #: [m, rad, m/s, rad/s] largest difference of any state or log value
ANGLE_TOL = 1e-12   #: [rad] saccade incidence, amplitude, set-point
STATE = ("x", "y", "psi", "v_f", "v_s", "r")
BIT_FOR_BIT = platform.machine() in ("x86_64", "AMD64")


@functools.cache
def recorder():
    """The recording script as a module (its flight plan, parameters and digests)."""
    spec = importlib.util.spec_from_file_location("golden_record", GOLDEN / "record.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@functools.cache
def golden() -> tuple[dict, dict]:
    """(metadata, arrays) of the recorded flights."""
    with np.load(GOLDEN / "flights.npz") as data:
        arrays = {k: data[k] for k in data.files}
    return json.loads(arrays.pop("meta").tobytes()), arrays


@functools.cache
def digests() -> list[dict[str, str]]:
    """Every golden flight's column digests as today's engine flies them (digests.json)."""
    data = json.loads((GOLDEN / "digests.json").read_text())
    assert data["columns"] == list(recorder().COLUMNS)
    return data["flights"]


@functools.cache
def world(name: str):
    return recorder().golden_world(name)


def check_summary(where: str, g: dict, result) -> None:
    """Outcome, flight time and saccades as recorded; summary numbers within bounds."""
    assert result.outcome == g["outcome"], where
    assert result.duration == g["duration"], where
    got = [(e.t, e.side) for e in result.saccades]
    assert got == [(s[0], s[1]) for s in g["saccades"]], where
    for e, s in zip(result.saccades, g["saccades"], strict=True):
        assert (e.incidence, e.amplitude, e.setpoint_after) == pytest.approx(
            tuple(s[2:]), abs=ANGLE_TOL), where
    assert result.min_wall_distance == pytest.approx(g["min_wall_distance"], abs=TOL), where
    assert result.mean_speed == pytest.approx(g["mean_speed"], rel=1e-12), where


def state_difference(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference of two (ticks, 6) state tables (heading modulo 2 pi)."""
    assert a.shape == b.shape
    d = np.abs(a - b)
    d[:, 2] = np.abs((a[:, 2] - b[:, 2] + math.pi) % (2 * math.pi) - math.pi)
    return float(d.max()) if d.size else 0.0


def check_log(where: str, i: int, g: dict, arrays: dict, log) -> None:
    """The log against the golden: the state every SUBSAMPLE ticks, the whole columns of a
    fully kept flight, and (on x86-64) every column's digest."""
    rec = recorder()
    meta, _ = golden()
    state = np.column_stack([getattr(log, c) for c in STATE])[::meta["subsample"]]
    assert state_difference(state, arrays[f"state_{i}"]) <= TOL, where
    if g["full"]:
        for c in rec.COLUMNS:
            if c in rec.DIGEST_ONLY:
                continue
            ref = arrays[f"log_{i}_{c}"]
            value = np.asarray(getattr(log, c))
            assert value.shape == ref.shape, f"{where}: {c}"
            if ref.dtype.kind == "f":
                assert np.allclose(value, ref, rtol=0.0, atol=TOL, equal_nan=True), \
                    f"{where}: {c}"
            else:
                assert np.array_equal(value, ref), f"{where}: {c}"
    if BIT_FOR_BIT:
        wrong = [c for c in rec.COLUMNS if rec.digest(log, c) != digests()[i][c]]
        assert not wrong, f"{where}: not bit for bit in {wrong}"


def test_the_goldens_cover_what_they_promise() -> None:
    """Every paper start set under three seeds, with and without sensor noise, and 200
    random starts and seeds: the recorded flight plan is the script's."""
    meta, arrays = golden()
    flights = meta["flights"]
    plan = recorder().flight_plan()
    assert [(f["world"], f["start"], f["seed"], f["noisy"]) for f in flights] == \
        [(f["world"], f["start"], f["seed"], f["noisy"]) for f in plan]
    assert sum(f["group"] == "random" for f in flights) == 200
    assert {f["noisy"] for f in flights} == {True, False}
    assert {f["outcome"] for f in flights} >= {"exited", "collided"}
    assert sum(len(f["saccades"]) for f in flights) > 500
    assert all(f"state_{i}" in arrays for i in range(len(flights)))


def by_group() -> dict[tuple[str, bool], list[int]]:
    groups: dict[tuple[str, bool], list[int]] = defaultdict(list)
    for i, f in enumerate(golden()[0]["flights"]):
        groups[(f["world"], f["noisy"])].append(i)
    return dict(groups)


def test_fly_flies_the_goldens() -> None:
    """The scalar runner (the nodes' cores) on the fully kept flights: every log column."""
    meta, arrays = golden()
    rec = recorder()
    full = [i for i, f in enumerate(meta["flights"]) if f["full"]]
    assert len(full) >= 20
    for i in full:
        g = meta["flights"][i]
        where = f"{g['world']} start {g['start']} seed {g['seed']} noisy {g['noisy']}"
        res = fly(world(g["world"]), StartPose(*g["start"]), seed=g["seed"],
                  duration=meta["duration"], sim_params=rec.sim_params(g["noisy"]),
                  autopilot_params=rec.autopilot_params())
        check_summary(where, g, res)
        check_log(where, i, g, arrays, res.log)


class _Watch:
    def after_step(self, frame, out, state) -> None:
        pass


def test_the_nodes_classes_stepped_tick_by_tick_fly_the_goldens() -> None:
    """``fly()`` with an observer steps ``Simulator`` and ``Autopilot`` (the nodes'
    classes) from Python instead of the compiled flight loop: the same flights, every log
    column, noisy and quiet."""
    meta, arrays = golden()
    rec = recorder()
    full = [i for i, f in enumerate(meta["flights"]) if f["full"]]
    noisy = [i for i in full if meta["flights"][i]["noisy"]][:3]
    quiet = [i for i in full if not meta["flights"][i]["noisy"]][:3]
    for i in noisy + quiet:
        g = meta["flights"][i]
        where = f"{g['world']} start {g['start']} seed {g['seed']} noisy {g['noisy']}"
        res = fly(world(g["world"]), StartPose(*g["start"]), seed=g["seed"],
                  duration=meta["duration"], sim_params=rec.sim_params(g["noisy"]),
                  autopilot_params=rec.autopilot_params(), observers=(_Watch(),))
        check_summary(where, g, res)
        check_log(where, i, g, arrays, res.log)


@pytest.mark.parametrize("group", sorted(by_group()), ids=lambda g: f"{g[0]}-noisy{g[1]}")
def test_fly_fleet_flies_the_goldens(group: tuple[str, bool]) -> None:
    """The fleet engine on every golden flight of one world and noise setting, logs kept."""
    meta, arrays = golden()
    rec = recorder()
    idx = by_group()[group]
    flights = [meta["flights"][i] for i in idx]
    fleet = fly_fleet(world(group[0]), [StartPose(*f["start"]) for f in flights],
                      [f["seed"] for f in flights], duration=meta["duration"],
                      sim_params=rec.sim_params(group[1]),
                      autopilot_params=rec.autopilot_params(), keep_log=True, batch=200)
    for i, g, ff in zip(idx, flights, fleet, strict=True):
        where = f"{g['world']} start {g['start']} seed {g['seed']} noisy {g['noisy']}"
        check_summary(where, g, ff.result)
        check_log(where, i, g, arrays, ff.result.log)


UNCOMPILED = """
import json, sys
sys.path.insert(0, {test_dir!r})
import hovercraft_autopilot.compiled as compiled
assert not compiled.COMPILED, "HOVERCRAFT_NO_JIT did not switch the compiler off"
import test_golden as tg
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.world import StartPose
meta, _ = tg.golden()
rec = tg.recorder()
wrong = []
for i in {indices!r}:
    g = meta["flights"][i]
    res = fly(tg.world(g["world"]), StartPose(*g["start"]), seed=g["seed"],
              duration=meta["duration"], sim_params=rec.sim_params(g["noisy"]),
              autopilot_params=rec.autopilot_params())
    wrong += [(i, c) for c in rec.COLUMNS if rec.digest(res.log, c) != tg.digests()[i][c]]
    wrong += [(i, "outcome")] if res.outcome != g["outcome"] else []
print(json.dumps(wrong))
"""


@pytest.mark.skipif(not BIT_FOR_BIT, reason="bit for bit needs x86-64's C library floats")
def test_the_kernels_fly_the_goldens_uncompiled_too() -> None:
    """The kernels are plain Python: with the compiler switched off (HOVERCRAFT_NO_JIT=1)
    the same code flies the same flights, every log column bit for bit."""
    meta, _ = golden()
    noisy = [i for i, f in enumerate(meta["flights"]) if f["full"] and f["noisy"]][:1]
    quiet = [i for i, f in enumerate(meta["flights"]) if f["full"] and not f["noisy"]][:1]
    code = UNCOMPILED.format(test_dir=str(Path(__file__).parent), indices=noisy + quiet)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(os.environ, HOVERCRAFT_NO_JIT="1"), check=False)
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


@pytest.mark.skipif(not COMPILED, reason="numba is not importable or switched off")
def test_the_kernel_cache_is_named_by_every_kernels_source(tmp_path, monkeypatch) -> None:
    """numba checks a cached kernel against its own file only, so a flight loop compiled
    with an older callee would stay old: the cache directory is a digest of the source of
    every module with kernels, and a change of one of them names another directory."""
    import hovercraft_autopilot.compiled as compiled

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    first = compiled.cache_dir()
    assert first.parent == tmp_path and first == compiled.cache_dir()
    real = Path.read_bytes
    saccade = Path(compiled.__file__).with_name("saccade.py")

    def edited(path: Path) -> bytes:
        text = real(path)
        return text + b"\n# edited\n" if path.resolve() == saccade.resolve() else text

    monkeypatch.setattr(Path, "read_bytes", edited)
    assert compiled.cache_dir() != first
