"""Record the golden flights of test/test_golden.py (run from the repository's root):

    python test/data/golden/record.py            # writes test/data/golden/flights.npz
    python test/data/golden/record.py --digests  # writes test/data/golden/digests.json

The flights: every start of the paper worlds' start sets (``world.start_sets``) under three
seeds (the start's index, 1000 + index, and 2000 + index with gyro and compass noise), and
200 random starts and seeds near the first start set of four paper worlds (half of them
with gyro and compass noise), each flown by :func:`hovercraft_sim.sim.flight.fly` for up
to :data:`DURATION` s, ending at its outcome.  Per flight the file keeps the outcome, the
flight time, the saccades (time, side, incidence, amplitude, set-point after), the summary
numbers, the state (x, y, psi, v_f, v_s, r) every :data:`SUBSAMPLE` ticks, and the
SHA-256 of every log column (float64, int or text bytes), so that bit-for-bit identity of
the whole log can be checked; the first :data:`FULL_PER_GROUP` flight of each world,
noise setting and group keeps every log column whole (but the stamps, the time and the
arbiter's text, :data:`DIGEST_ONLY`).

They fly under their own parameter file (:data:`PARAMS`) in their own copies of the paper's
worlds (:data:`WORLDS`), so that a change of the shipped defaults or worlds leaves them as
they are.  The goldens are the engines' reference: re-record them only for a change of the
model that is meant to change the flights, and say so in the commit.

``--digests`` flies the same plan and writes only the SHA-256 of every log column to
:data:`DIGESTS`: the engine's own floats, bit for bit.  flights.npz was recorded from the
engine before the kernels (be13be1) and stays the reference of the model (trajectories
within 1e-9 m); digests.json pins the floats of today's engine, so that a change of them
(an integrator's rounding, a reordered sum) is made on purpose.  Re-record it for such a
change only, and say so in the commit.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from hovercraft_autopilot.autopilot import AutopilotParams  # noqa: E402
from hovercraft_sim.data.config import load_params  # noqa: E402
from hovercraft_sim.sim.flight import FlightLog, fly  # noqa: E402
from hovercraft_sim.sim.simulator import SimParams  # noqa: E402
from hovercraft_sim.world import StartPose, load_world  # noqa: E402
from hovercraft_sim.world.generator import PAPER_WORLDS  # noqa: E402

OUT = Path(__file__).resolve().with_name("flights.npz")
#: the log columns' digests of today's engine (``--digests``)
DIGESTS = Path(__file__).resolve().with_name("digests.json")
#: the reading the goldens fly under, whatever the shipped defaults are
PARAMS = Path(__file__).resolve().with_name("params.yaml")
#: the worlds they fly in, as they were recorded, whatever the shipped worlds become
WORLDS = Path(__file__).resolve().with_name("worlds")
DURATION = 20.0          #: [s] longest flight
SUBSAMPLE = 20           #: state kept every this many control ticks (0.2 s)
FULL_PER_GROUP = 1       #: flights per (world, noise) group with every log column kept whole
RANDOM_WORLDS = ("bend45", "lmaze_1.0", "s_turn", "u_turn")
RANDOM_PER_WORLD = 50
NOISY = {"gyro_noise": 0.02, "compass_noise": 0.01}   #: [rad/s, rad] sensor noise std
STATE = ("x", "y", "psi", "v_f", "v_s", "r")
#: log columns compared whole (FlightLog's fields, ``active`` as text)
COLUMNS = tuple(FlightLog.__dataclass_fields__)
#: columns whose digest is kept but not their values (the tick's stamps and time)
DIGEST_ONLY = ("stamp_ns", "t", "active")


def column_bytes(log: FlightLog, name: str) -> bytes:
    """The bytes of one log column that its digest covers (float64 / int64 / int8 / text)."""
    value = getattr(log, name)
    if name == "active":
        return "\n".join(value).encode()
    a = np.asarray(value)
    if a.dtype == np.bool_:
        a = a.astype(np.int8)
    elif a.dtype.kind == "f":
        a = a.astype(np.float64)
    elif a.dtype.kind in "iu" and name != "of_status":
        a = a.astype(np.int64)
    return np.ascontiguousarray(a).tobytes()


def digest(log: FlightLog, name: str) -> str:
    """SHA-256 (hex) of :func:`column_bytes`."""
    return hashlib.sha256(column_bytes(log, name)).hexdigest()


def random_starts(world, n: int, rng: np.random.Generator) -> list[StartPose]:
    """``n`` starts near the world's first start set: +-0.2 m, +-35 deg, hull clear."""
    base = next(iter(world.start_sets.values())).poses
    out: list[StartPose] = []
    while len(out) < n:
        p = base[rng.integers(len(base))]
        x, y = p.x + rng.uniform(-0.2, 0.2), p.y + rng.uniform(-0.2, 0.2)
        psi = p.psi + math.radians(rng.uniform(-35.0, 35.0))
        if world.in_bounds(x, y) and not world.hull_collides(x, y, psi):
            out.append(StartPose(x, y, psi, p.psi_set))
    return out


def flight_plan() -> list[dict]:
    """Every golden flight: world, start (x, y, psi, psi_set), seed, noisy, group."""
    plan: list[dict] = []
    for name in PAPER_WORLDS:
        world = golden_world(name)
        poses = [p for s in world.start_sets.values() for p in s.poses]
        for offset, noisy in ((0, False), (1000, False), (2000, True)):
            for i, p in enumerate(poses):
                plan.append({"world": name, "start": [p.x, p.y, p.psi, p.psi_set],
                             "seed": offset + i, "noisy": noisy, "group": "paper"})
    for name in RANDOM_WORLDS:
        world = golden_world(name)
        rng = np.random.default_rng(sum(map(ord, name)) + 16)
        starts = random_starts(world, RANDOM_PER_WORLD, rng)
        seeds = [int(s) for s in rng.integers(0, 2**31, len(starts))]
        for j, (p, seed) in enumerate(zip(starts, seeds, strict=True)):
            plan.append({"world": name, "start": [p.x, p.y, p.psi, p.psi_set], "seed": seed,
                         "noisy": j % 2 == 1, "group": "random"})
    return plan


def golden_world(name: str):
    """The world ``name`` as the goldens were recorded in (:data:`WORLDS`)."""
    return load_world(WORLDS / f"{name}.yaml")


@functools.cache
def params(noisy: bool) -> tuple[SimParams, AutopilotParams]:
    """The simulator's and the autopilot's parameters of a golden flight: :data:`PARAMS`,
    with :data:`NOISY`'s sensor noise when ``noisy`` (read once per setting; both are frozen
    dataclasses)."""
    overrides = tuple((f"simulator.{k}", v) for k, v in NOISY.items()) if noisy else ()
    return load_params(PARAMS, overrides)


def sim_params(noisy: bool) -> SimParams:
    """The simulator's parameters of a golden flight (:func:`params`)."""
    return params(noisy)[0]


def autopilot_params() -> AutopilotParams:
    """The autopilot's parameters of every golden flight (:func:`params`)."""
    return params(False)[1]


def fly_plan(plan: list[dict]):
    """Each flight of ``plan`` as recorded: (flight, its FlightResult) in order."""
    worlds = {name: golden_world(name) for name in {f["world"] for f in plan}}
    for f in plan:
        yield f, fly(worlds[f["world"]], StartPose(*f["start"]), seed=f["seed"],
                     duration=DURATION, sim_params=sim_params(f["noisy"]),
                     autopilot_params=autopilot_params())


def record_digests() -> None:
    """digests.json: every flight's column digests as today's engine flies them."""
    out = [{c: digest(res.log, c) for c in COLUMNS} for _, res in fly_plan(flight_plan())]
    DIGESTS.write_text(json.dumps({"columns": list(COLUMNS), "flights": out}, indent=0) + "\n")
    print(f"{len(out)} flights' digests -> {DIGESTS}")


def main() -> None:
    if sys.argv[1:] == ["--digests"]:
        record_digests()
        return
    if sys.argv[1:]:
        raise SystemExit(f"record.py: unknown arguments {sys.argv[1:]} (only --digests)")
    plan = flight_plan()
    full_count: dict[tuple, int] = {}
    arrays: dict[str, np.ndarray] = {}
    meta = []
    for i, (f, res) in enumerate(fly_plan(plan)):
        log = res.log
        key = (f["world"], f["noisy"], f["group"])
        full = full_count.get(key, 0) < FULL_PER_GROUP
        full_count[key] = full_count.get(key, 0) + int(full)
        meta.append({**f, "outcome": res.outcome, "duration": res.duration,
                     "mean_speed": res.mean_speed, "min_wall_distance": res.min_wall_distance,
                     "saccades": [[e.t, e.side, e.incidence, e.amplitude, e.setpoint_after]
                                  for e in res.saccades],
                     "digests": {c: digest(log, c) for c in COLUMNS}, "full": full})
        arrays[f"state_{i}"] = np.column_stack([getattr(log, c) for c in STATE])[::SUBSAMPLE]
        if full:
            for c in COLUMNS:
                if c not in DIGEST_ONLY:
                    arrays[f"log_{i}_{c}"] = np.asarray(getattr(log, c))
        if i % 50 == 0:
            print(f"{i}/{len(plan)}", file=sys.stderr)
    arrays["meta"] = np.frombuffer(json.dumps(
        {"duration": DURATION, "subsample": SUBSAMPLE, "noisy": NOISY, "flights": meta}
    ).encode(), dtype=np.uint8)
    np.savez_compressed(OUT, **arrays)
    print(f"{len(plan)} flights -> {OUT} ({OUT.stat().st_size / 1e6:.2f} MB)")


if __name__ == "__main__":
    main()
