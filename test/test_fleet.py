"""The fleet engine against the scalar runner: the same flights, flown as arrays.

Every test flies the same starts and seeds through :func:`hovercraft_sim.sim.flight.fly` (the
reference) and :func:`hovercraft_sim.sim.fleet.fly_fleet`, and compares outcomes, saccade
times and amplitudes exactly and the trajectories within 1e-9 m (they agree bit for bit on
x86-64; the bound leaves room for a platform whose sine differs by an ulp).  The reference
is ``fly()`` with an observer (:data:`STEPPED`), which steps the nodes' classes
(``Simulator``, ``Autopilot``) tick by tick from Python, so the compiled flight loop is
checked against the classes the nodes run.
"""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from test_golden import recorder

from hovercraft_autopilot.autopilot import AutopilotParams
from hovercraft_autopilot.compiled import COMPILED
from hovercraft_autopilot.intersaccadic import IntersaccadicParams
from hovercraft_sim.runs.batch import fly_classified
from hovercraft_sim.sim.classify import STUCK_WINDOW
from hovercraft_sim.sim.fleet import fly_fleet
from hovercraft_sim.sim.flight import fly
from hovercraft_sim.sim.simulator import SimParams
from hovercraft_sim.world import GridWorld, StartPose, load_world, rasterize, shipped_worlds

TRAJECTORY_TOL = 1e-9   #: [m, rad, m/s, rad/s] largest difference of any state variable
STATE = ("x", "y", "psi", "v_f", "v_s", "r")


def assert_same_flight(scalar, fleet_flight) -> None:
    """Outcome, duration, saccades exactly; summary numbers and trajectory within bounds."""
    a, b = scalar, fleet_flight.result
    where = f"start {a.start} seed {a.seed}"
    assert b.outcome == a.outcome, where
    assert b.duration == a.duration, where
    assert [(e.t, e.side) for e in b.saccades] == [(e.t, e.side) for e in a.saccades], where
    for eb, ea in zip(b.saccades, a.saccades, strict=True):
        assert (eb.incidence, eb.amplitude, eb.setpoint_after) == pytest.approx(
            (ea.incidence, ea.amplitude, ea.setpoint_after), abs=1e-12), where
    assert b.min_wall_distance == pytest.approx(a.min_wall_distance, abs=TRAJECTORY_TOL), where
    assert b.mean_speed == pytest.approx(a.mean_speed, rel=1e-12), where
    if a.log is not None:
        ref = np.column_stack([getattr(a.log, f) for f in STATE])
        tr = fleet_flight.trace
        assert tr.shape == ref.shape, where
        diff = np.abs(tr - ref)
        diff[:, 2] = np.abs((tr[:, 2] - ref[:, 2] + math.pi) % (2 * math.pi) - math.pi)
        assert diff.max() <= TRAJECTORY_TOL, f"{where}: {diff.max():.3g}"


class _Watch:
    """An observer that keeps nothing: ``fly()`` with it steps the scalar classes."""

    def after_step(self, frame, out, state) -> None:
        pass


STEPPED = (_Watch(),)


def fly_both(world, starts, seeds, duration, **kw):
    fleet = fly_fleet(world, starts, seeds, duration=duration, trace=True,
                      sim_params=kw.get("sim_params"),
                      autopilot_params=kw.get("autopilot_params"),
                      stop_at_outcome=kw.get("stop_at_outcome", True))
    for s, seed, f in zip(starts, seeds, fleet, strict=True):
        assert_same_flight(fly(world, s, seed=seed, duration=duration, observers=STEPPED, **kw),
                           f)
    return fleet


@pytest.mark.slow
@pytest.mark.parametrize("name", shipped_worlds())
def test_paper_start_sets_fly_as_the_scalar_runner(name: str) -> None:
    """Every start of the paper's start sets (and of the other shipped corridors), seed =
    its index (the reproduction's rule), 20 s each: the fleet's flight is the scalar one."""
    world = load_world(name)
    starts = [p for s in world.start_sets.values() for p in s.poses]
    fly_both(world, starts, list(range(len(starts))), 20.0)


def random_starts(world, n: int, rng: np.random.Generator) -> list[StartPose]:
    """``n`` starts near the world's first start set: +-0.2 m, +-35 deg, hull clear (the
    golden flights' rule, test/data/golden/record.py)."""
    return recorder().random_starts(world, n, rng)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bend45", "lmaze_1.0", "s_turn", "u_turn"])
def test_random_starts_and_seeds_fly_as_the_scalar_runner(name: str) -> None:
    """60 random starts and seeds per world (240 in all), 8 s each, with gyro and compass
    noise on half of them: outcomes that end at different ticks drop out of the fleet at
    different times, and the others go on unchanged."""
    world = load_world(name)
    rng = np.random.default_rng(sum(map(ord, name)))
    starts = random_starts(world, 60, rng)
    seeds = [int(s) for s in rng.integers(0, 2**31, len(starts))]
    fly_both(world, starts[:30], seeds[:30], 8.0)
    noisy = SimParams(gyro_noise=0.02, compass_noise=0.01)
    fly_both(world, starts[30:], seeds[30:], 8.0, sim_params=noisy)


@pytest.mark.slow
@pytest.mark.parametrize("inhibit", ["setpoints", "forward_setpoint"])
def test_other_inhibition_modes_fly_as_the_scalar_runner(inhibit: str) -> None:
    """The set-point readings of the saccadic lock (the arbiter's lock below the
    regulator; braking limits while inhibited)."""
    world = load_world("bend45")
    ap = AutopilotParams(intersaccadic=IntersaccadicParams(inhibit=inhibit,
                                                           u_f_min_saccade=-0.3))
    starts = list(world.start_sets["fig3a"].poses)[:4]
    fly_both(world, starts, [11, 12, 13, 14], 15.0, autopilot_params=ap)


def test_another_eye_rate_flies_as_the_scalar_runner() -> None:
    """An eye refreshing at 20 Hz: both engines take the regulators' first step and the
    arbiter's timeout from the eye's period (hovercraft_autopilot.timing)."""
    world = load_world("s_turn")
    sp = SimParams()
    sp = replace(sp, eye=replace(sp.eye, refresh_rate=20.0))
    starts = list(world.start_sets["fig6a"].poses)[:2]
    fly_both(world, starts, [3, 4], 8.0, sim_params=sp)


def test_flights_that_go_on_after_their_outcome() -> None:
    """``stop_at_outcome=False`` (the benchmarks' mode) flies the whole duration: these
    S-turn starts exit after 18-21 s and fly on."""
    world = load_world("s_turn")
    starts = list(world.start_sets["fig6a"].poses)[4:7]
    scalar = [fly(world, s, seed=i, duration=22.0, keep_log=False)
              for i, s in enumerate(starts)]
    fleet = fly_both(world, starts, [0, 1, 2], 22.0, stop_at_outcome=False)
    for a, b in zip(scalar, fleet, strict=True):
        assert b.result.outcome == a.outcome == "exited"
        assert a.duration < b.result.duration == 22.0


def test_a_grid_world_is_flown_through_its_scalar_queries() -> None:
    """A map world has no vectorised queries: the fleet asks it craft by craft, exactly."""
    vector = load_world("bend45")
    occupancy, origin = rasterize(vector, 0.01)
    grid = GridWorld(occupancy, 0.01, origin, name="bend45_map", exits=vector.exits,
                     start_sets=vector.start_sets)
    starts = list(grid.start_sets["fig3a"].poses)[:2]
    fly_both(grid, starts, [0, 1], 4.0)


def test_the_end_of_the_track_is_what_the_classification_reads() -> None:
    """End pose, recent path and end speed as classify.FlightTail records them."""
    world = load_world("lmaze_1.0")
    sim, ap = SimParams(), AutopilotParams()
    keep = math.ceil(STUCK_WINDOW * sim.control_rate) + 1
    starts = list(world.start_sets["fig4"].poses)[:3]
    fleet = fly_fleet(world, starts, [0, 1, 2], duration=20.0, keep_tail=keep)
    for s, seed, f in zip(starts, [0, 1, 2], fleet, strict=True):
        result, _, tracked = fly_classified(world, s, seed, 20.0, sim, ap)
        assert f.result.outcome == result.outcome
        assert f.end_pose == tracked.end_pose
        assert f.recent_path == pytest.approx(tracked.recent_path(), rel=1e-12)
        assert f.end_speed == pytest.approx(tracked.end_speed(1.0 / sim.control_rate),
                                            rel=1e-12)


def test_batches_do_not_change_the_flights(corridor_1m, fig3_start) -> None:
    starts = [replace(fig3_start, x=4.5 + 0.05 * i) for i in range(5)]
    one = fly_fleet(corridor_1m, starts, list(range(5)), duration=3.0, trace=True)
    split = fly_fleet(corridor_1m, starts, list(range(5)), duration=3.0, trace=True, batch=2)
    for a, b in zip(one, split, strict=True):
        np.testing.assert_array_equal(a.trace, b.trace)


def test_starts_and_seeds_must_pair_up(corridor_1m, fig3_start) -> None:
    with pytest.raises(ValueError, match="2 starts but 1 seeds"):
        fly_fleet(corridor_1m, [fig3_start, fig3_start], [0], duration=1.0)


# -- sweeps: robustness maps, locally and on a Dask cluster -----------------------------------


def small_map(name: str, n: int = 48, duration: float = 20.0):
    from hovercraft_sim.runs.batch import WorldSpec
    from hovercraft_sim.runs.robustness import plan_map

    return plan_map(WorldSpec(source=name), n=n, n_seeds=1, duration=duration)


def runs_of(maps) -> list[list[dict]]:
    return [[r.as_dict() for r in m.runs] for m in maps]


@pytest.mark.slow
def test_a_map_flown_by_the_fleet_is_the_scalar_runners_map() -> None:
    """A small map of the S-turn (25 s flights) on two processes, in two fleet chunks: the
    same kinds, outcomes, end poses and saccades as flight by flight."""
    from hovercraft_sim.runs.robustness import fly_maps, map_chunks

    fleet = fly_maps([small_map("s_turn", duration=25.0)], jobs=2, progress=False)
    scalar = fly_maps([small_map("s_turn", duration=25.0)], jobs=2, progress=False,
                      engine="scalar")
    assert runs_of(fleet) == runs_of(scalar)
    kinds = {r.kind for m in fleet for r in m.runs}
    assert "exited" in kinds and len(kinds) >= 2, kinds
    assert [len(c.jobs) >= 1 for c in map_chunks([small_map("s_turn")], 2)] == [True, True]


@pytest.mark.slow
def test_a_map_on_a_local_dask_cluster_of_two_workers_is_the_local_map() -> None:
    """A LocalCluster of two worker processes, reached by its scheduler's address as a
    remote cluster would be: the map's chunks run there, and the map is the local one."""
    distributed = pytest.importorskip("dask.distributed")
    from hovercraft_sim.runs.robustness import fly_maps, map_chunks

    local = fly_maps([small_map("s_turn", duration=8.0)], jobs=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert len(cluster.workers) == 2
        plan = small_map("s_turn", duration=8.0)
        assert len(map_chunks([plan], 2)) == 2         # one fleet task per worker
        remote = fly_maps([plan], jobs=2, progress=False, cluster=cluster.scheduler_address)
    assert runs_of(remote) == runs_of(local)
    assert len(remote[0].runs) >= 48


def test_robustness_cli_on_a_local_cluster(tmp_path, capsys) -> None:
    """``hovercraft robustness --cluster local --jobs 2``: the map of the local run."""
    pytest.importorskip("dask.distributed")
    import json

    from hovercraft_sim.commands.cli import main

    args = ["robustness", "--world", "s_turn", "--n", "4", "--seeds", "1", "--duration", "4",
            "--quiet"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert main([*args, "--out", str(tmp_path / "b"), "--cluster", "local", "--jobs", "2"]) == 0
    a = json.loads((tmp_path / "a" / "robustness_s_turn.json").read_text())
    b = json.loads((tmp_path / "b" / "robustness_s_turn.json").read_text())
    assert a["runs"] == b["runs"] and len(a["runs"]) >= 4


@pytest.mark.parametrize("value", ["remote", "tcp://", "http://host:8786"])
def test_a_bad_cluster_is_refused_before_flying(tmp_path, capsys, value: str) -> None:
    from hovercraft_sim.commands.cli import main

    out = tmp_path / "out"
    assert main(["robustness", "--world", "s_turn", "--cluster", value, "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--cluster" in err and repr(value) in err, err
    assert not out.exists()
    assert main(["reproduce", "--cluster", value, "--out", str(out)]) == 2
    assert "--cluster" in capsys.readouterr().err


def test_the_fleets_log_is_the_scalar_runners_log() -> None:
    """keep_log: every column of FlightLog, per tick and per optic-flow refresh, with
    flights that fire saccades and exit at different ticks; the reproduction reduces
    these logs."""
    from dataclasses import fields

    world = load_world("s_turn")
    starts = list(world.start_sets["fig6a"].poses)[4:8]
    duration = 22.0
    fleet = fly_fleet(world, starts, [0, 1, 2, 3], duration=duration, keep_log=True)
    for i, (s, f) in enumerate(zip(starts, fleet, strict=True)):
        a = fly(world, s, seed=i, duration=duration, observers=STEPPED).log
        b = f.result.log
        for fl in fields(a):
            va, vb = getattr(a, fl.name), getattr(b, fl.name)
            if fl.name == "active":
                assert vb == va
                continue
            assert vb.dtype == va.dtype and vb.shape == va.shape, fl.name
            np.testing.assert_allclose(vb, va, rtol=0, atol=TRAJECTORY_TOL, err_msg=fl.name)
    assert len({f.result.duration for f in fleet}) >= 3
    assert all(len(f.result.saccades) >= 2 and f.result.outcome == "exited" for f in fleet)


@pytest.mark.slow
def test_the_reproductions_flights_are_the_scalar_runners() -> None:
    """The reproduction's first 24 S-turn flights of Fig. 6 (with their series, 12 s) as one
    fleet chunk, and a small group flown flight by flight: the same Flight summaries,
    metrics and series as the scalar fly_job."""
    from hovercraft_sim.runs.reproduce import EXP, fly_job, fly_job_chunk, fly_jobs, make_jobs

    jobs = make_jobs([EXP["fig6"]], False, None, None, keep_series=True)
    jobs = [replace(j, duration=12.0) for j in jobs[:24]]
    fleet = fly_job_chunk(tuple(jobs))
    for job, f in zip(jobs, fleet, strict=True):
        ref = fly_job(job)
        assert f.as_dict() == ref.as_dict(), job.index
        assert (f.kind, f.end) == (ref.kind, ref.end)
        for key, v in ref.extras.items():
            np.testing.assert_allclose(f.extras[key], v, rtol=0, atol=TRAJECTORY_TOL)
        np.testing.assert_allclose(f.series.x, ref.series.x, rtol=0, atol=TRAJECTORY_TOL)
    few = fly_jobs(jobs[:3], jobs=2, progress=False)
    assert [f.as_dict() for f in few] == [f.as_dict() for f in fleet[:3]]


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"),
                    reason="bit-for-bit needs NumPy's sine and cosine to be the C library's")
def test_bit_for_bit_on_x86_64() -> None:
    """Where NumPy's sine and cosine are the C library's (x86-64), the fleet's flights are
    the scalar runner's exactly: Fig. 3a's starts, every state variable at every tick."""
    world = load_world("bend45")
    starts = list(world.start_sets["fig3a"].poses)
    fleet = fly_fleet(world, starts, list(range(len(starts))), duration=12.0, trace=True)
    for i, (s, f) in enumerate(zip(starts, fleet, strict=True)):
        log = fly(world, s, seed=i, duration=12.0, observers=STEPPED).log
        np.testing.assert_array_equal(f.trace, np.column_stack([getattr(log, c)
                                                                for c in STATE]))



BORROWED_CHECK = """
import json
from numba.core import types
from hovercraft_autopilot.compiled import BORROWED
from hovercraft_sim.sim.fleet import fly_fleet
from hovercraft_sim.world import load_world

def holds_array(t):
    if isinstance(t, types.BaseTuple):
        return any(holds_array(e) for e in t.types)
    return isinstance(t, types.ArrayCompatible)

world = load_world("bend45")
fly_fleet(world, list(world.start_sets["fig3a"].poses)[:2], [0, 1], duration=0.5)
print(json.dumps({k.py_func.__name__: [str(s) for s in k.nopython_signatures
                                       if holds_array(s.return_type)]
                  for k in BORROWED if k.nopython_signatures}))
"""


@pytest.mark.slow
@pytest.mark.skipif(not COMPILED, reason="the kernels run as plain Python")
def test_no_borrowed_kernel_returns_an_array(tmp_path) -> None:
    """A kernel compiled without reference counting (``kernel(borrowed=True)``) hands no
    array back: its caller would take a reference it never got.  In a process with an
    empty kernel cache and no inlining (so that the flight loop compiles every kernel it
    calls and each callee records its signatures), a short fleet flight compiles the loop;
    no signature of a borrowed kernel returns an array, and the loop's kernels are among
    those checked."""
    out = subprocess.run([sys.executable, "-c", BORROWED_CHECK], capture_output=True,
                         text=True, check=True, cwd=Path(__file__).resolve().parents[1],
                         env=dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path),
                                  HOVERCRAFT_NO_INLINE="1"))
    found = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"fly_span", "autopilot_tick", "sense", "step", "outcome", "arbitrate_held",
            "ray_distance", "hull_collides", "integrate_held"} <= set(found)
    assert {name: sigs for name, sigs in found.items() if sigs} == {}


def test_the_loop_and_the_world_measure_the_wall_distance_alike() -> None:
    """One rule for the wall distance: the flight loop's kernel and the world's method give
    the same floats inside the bucket grid, beyond it (a craft that has left the world) and
    for a position that is not finite."""
    from hovercraft_sim.sim.fleet.loop import wall_distance, world_arrays
    from hovercraft_sim.world import load_world

    world = load_world("s_turn")
    w = world_arrays(world)
    xmin, ymin, xmax, ymax = world.bounds
    rng = np.random.default_rng(3)
    points = rng.uniform([xmin - 4, ymin - 4], [xmax + 4, ymax + 4], size=(400, 2))
    outside = 0
    for x, y in points:
        got = wall_distance(float(x), float(y), w.walls, w.every, w.shape)
        assert got == world.wall_distance(float(x), float(y))
        outside += not (xmin - 0.5 <= x <= xmax + 0.5 and ymin - 0.5 <= y <= ymax + 0.5)
    assert outside > 100
    assert math.isnan(wall_distance(math.nan, 1.0, w.walls, w.every, w.shape))


def test_the_loop_logs_are_declared_once_and_match_their_readers() -> None:
    """The tick log's fields are TICK, in order; its state columns are the integrator's
    STATE; TICK's other columns are the stepped flights' log columns (TICK_COLUMNS) but the
    arbiter's, which become the active-source text; the refresh log's fields are
    FlightLog's and OF_COLUMNS' names; a saccade's fields are SaccadeEvent's."""
    from dataclasses import fields

    from hovercraft_autopilot.saccade import SaccadeEvent
    from hovercraft_sim.sim.dynamics import STATE as STATE_RECORD
    from hovercraft_sim.sim.fleet.loop import EVENT, OF_LOG, TICK, TICK_LOG, TICK_SOURCES
    from hovercraft_sim.sim.results import FlightLog
    from hovercraft_sim.sim.stepped import OF_COLUMNS, TICK_COLUMNS

    assert TICK_LOG.names == TICK
    assert TICK[:len(STATE_RECORD.names)] == STATE_RECORD.names == STATE
    logged = [c for c in TICK if c not in TICK_SOURCES]
    assert logged == [c for c in TICK_COLUMNS if c not in ("stamp_ns", "t", "active")]
    log_fields = {f.name for f in fields(FlightLog)}
    assert set(logged) <= log_fields and set(OF_LOG.names) <= log_fields
    assert set(OF_LOG.names) == set(OF_COLUMNS) - {"of_tick"}
    assert EVENT.names == tuple(f.name for f in fields(SaccadeEvent))


def test_no_hand_typed_offset_in_the_simulator_kernels() -> None:
    """The simulator's kernels read their records and tuples by name: no subscript by an
    integer literal (``dyn[2]``, ``row[6]``, ``world[11]``, ``gates[g, 2]``) in a kernel of
    the flight loop, the dynamics, the sensors or the world's geometry (a sequence's first
    and last, ``[0]`` and ``[-1]``, and an array's ``shape[k]`` are not offsets)."""
    import ast

    root = Path(__file__).resolve().parents[1]
    modules = ["hovercraft_sim/sim/fleet/loop.py", "hovercraft_sim/sim/dynamics.py",
               "hovercraft_sim/sim/simulator.py", "hovercraft_sim/sim/eye.py",
               "hovercraft_sim/world/kernels.py"]

    def is_kernel(node: ast.FunctionDef) -> bool:
        return any((d.func if isinstance(d, ast.Call) else d).id == "kernel"
                   for d in node.decorator_list)

    def offsets(sub: ast.Subscript) -> bool:
        if isinstance(sub.value, ast.Attribute) and sub.value.attr == "shape":
            return False
        parts = sub.slice.elts if isinstance(sub.slice, ast.Tuple) else [sub.slice]
        return any(isinstance(p, ast.Constant) and isinstance(p.value, int) and p.value != 0
                   for p in parts)

    found, kernels = [], 0
    for m in modules:
        for node in ast.walk(ast.parse((root / m).read_text())):
            if isinstance(node, ast.FunctionDef) and is_kernel(node):
                kernels += 1
                found += [f"{m}:{sub.lineno} in {node.name}" for sub in ast.walk(node)
                          if isinstance(sub, ast.Subscript) and offsets(sub)]
    assert kernels >= 20
    assert found == []


def test_the_deadline_text_has_one_home() -> None:
    """The simulator node's log line and ``hovercraft graph``'s summary count missed
    deadlines in the words of one function, simulator.deadline_text."""
    from hovercraft_sim.commands.graph import _deadline_line
    from hovercraft_sim.sim.simulator import deadline_text

    assert deadline_text(3, 400) == ("realtime: 3 of 400 control periods missed their "
                                     "deadline (0.75 %: stepped without their own command)")
    assert deadline_text(0, 0, detail="") == ("realtime: 0 of 0 control periods missed their "
                                              "deadline (0.00 %)")

    class Diagnostics:
        def count(self, name: str, key: str) -> int:
            return {"missed": 3, "ticks": 400}[key]

    class Monitor:
        diagnostics = Diagnostics()

        def watchdog_trips(self) -> int:
            return 2

    line = _deadline_line(Monitor(), {"simulator": "SCHED_FIFO 10"})
    assert line == (f"{deadline_text(3, 400, detail='')}; watchdog fell to idle 2 times; "
                    "nodes under SCHED_FIFO 10")


_POOL_PROBE = '''
import json
from hovercraft_sim.runs.batch import WorldSpec, pool_context
from hovercraft_sim.runs.robustness import fly_maps, plan_map


def runs():
    plan = plan_map(WorldSpec(source="s_turn"), n=8, n_seeds=1, duration=6.0)
    return [r.as_dict() for r in fly_maps([plan], jobs=2, progress=False)[0].runs]


if __name__ == "__main__":
    before = [pool_context().get_start_method(), runs()]
    import rclpy
    rclpy.init()
    after = [pool_context().get_start_method(), runs()]
    rclpy.shutdown()
    print(json.dumps([before, after]))
'''


@pytest.mark.slow
def test_a_process_that_loaded_rclpy_flies_its_pool_from_a_forkserver(tmp_path) -> None:
    """Forked pool workers inherit the middleware's threads and handles once rclpy is loaded
    (a worker forked from such a process died of SIGSEGV in garbage collection): then the
    pool comes from a forkserver, and flies the same map as the forked pool before."""
    script = tmp_path / "pool_probe.py"
    script.write_text(_POOL_PROBE)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    (method_before, before), (method_after, after) = json.loads(out.stdout.splitlines()[-1])
    assert (method_before, method_after) == ("fork", "forkserver")
    assert before == after and len(before) >= 8
