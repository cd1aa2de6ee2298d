"""The batch engine: every command that flies many flights flies them here.

A sweep is a list of :class:`FlightJob` (a world, a start, a seed, a duration, a parameter
file; callers subclass it to carry their own keys: a map's cell, an experiment's index, a
bag directory).  :func:`fly_many` cuts the list into chunks of one world, parameter set,
duration and log choice, flies each chunk in a worker (the fleet engine,
:mod:`hovercraft_sim.sim.fleet`, or flight by flight with :func:`hovercraft_sim.sim.flight.fly`,
the reference), classifies every flight (:mod:`hovercraft_sim.sim.classify`), hands the
caller's ``reduce`` a :class:`Flown` and returns what it kept, in job order.  The reducer
runs in the worker, so only what it keeps travels back.  ``hovercraft run --scenario``,
``hovercraft robustness``, ``hovercraft reproduce`` and ``hovercraft calibrate`` are
reducers over it.

Where the chunks run is decided in one place, :func:`run_tasks`:

* ``cluster=None``: this machine; ``workers`` processes (default: one per core), with a
  progress bar on stderr (and one per fleet chunk);
* ``cluster="local"``: a ``dask.distributed.LocalCluster`` of ``workers`` single-threaded
  worker processes started for the run;
* ``cluster="tcp://host:8786"``: the scheduler of a running Dask cluster.  Every worker
  needs this package installed at the same version (``pip install
  saccadic_hovercraft[cluster]``) and must see the worlds by name (shipped worlds) or by
  the same path; parameters travel with the tasks.  Start one with ``dask scheduler`` on
  one machine and ``dask worker tcp://host:8786 --nthreads 1`` on each of the others.

A pool's workers are forked from this process, unless it has loaded rclpy
(:func:`pool_context`): then from a forkserver, a clean process that never had the
middleware's threads.

A flight does not depend on where it runs or with which others: each craft's noise comes
from its own seed, and the fleet engine equals the scalar runner bit for bit, so a sweep
gives the same results on one process, on a pool and on any cluster.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Generic, TypeVar

from hovercraft_sim.errors import ClusterError, RobustnessError
from hovercraft_sim.sim.classify import (
    FlightTail,
    classify_end,
    saccade_ages,
    tail_length,
    wall_corners,
)

T = TypeVar("T")
R = TypeVar("R")

#: most flights of one fleet chunk flown without logs (about 10 kB per flight)
CHUNK_MAX = 1000
#: most flights of one fleet chunk flown with logs (a 90 s flight's log is about 1.5 MB)
LOG_CHUNK = 100
ENGINES = ("fleet", "scalar")


# ---------------------------------------------------------------------------------------------
# Worlds and parameters, rebuilt in each worker


@dataclass(frozen=True)
class WorldSpec:
    """A world a worker process can rebuild: a shipped world's name or a world file
    (``source``), or the JSON text of a world dict (``data``, e.g. a geometry variant built by
    the world generator's ``build_world``)."""

    source: str = ""
    data: str = ""

    @property
    def label(self) -> str:
        """A short name for messages."""
        if self.data:
            return json.loads(self.data).get("name", "world")
        return self.source

    def load(self):
        """The world (cached per process)."""
        return _load_world(self.source, self.data)


@lru_cache(maxsize=64)
def _load_world(source: str, data: str):
    from hovercraft_sim.world.loading import load_world, world_from_dict

    if data:
        return world_from_dict(json.loads(data))
    return load_world(source)


@lru_cache(maxsize=8)
def load_job_params(params_file: str | None, set_params: tuple[tuple[str, Any], ...] = ()):
    """(SimParams, AutopilotParams) of a parameter file (defaults if None) with the
    overrides ``set_params`` (``("simulator.hovercraft.zeta", 0.5)``..., checked as the
    file is: :func:`hovercraft_sim.data.config.read_params`), cached per process."""
    from hovercraft_sim.data.config import load_params

    return load_params(params_file, set_params)


@lru_cache(maxsize=64)
def corners_of(spec: WorldSpec) -> tuple:
    """:func:`~hovercraft_sim.sim.classify.wall_corners` of a world spec (cached per process)."""
    return tuple(wall_corners(spec.load()))


# ---------------------------------------------------------------------------------------------
# Jobs and what a flight gives


@dataclass(frozen=True)
class FlightJob:
    """One flight of a sweep (picklable).  Callers subclass it with keyword-only fields for
    their own keys; the engine reads only these."""

    world: WorldSpec
    start: tuple[float, float, float, float]   #: x, y, psi, psi_set [m, m, rad, rad]
    seed: int
    duration: float                            #: longest flight [s]
    params_file: str | tuple[str, ...] | None = None   #: one file, or several layered
    #: parameter overrides over the file: (``node.name``, value) pairs
    set_params: tuple[tuple[str, Any], ...] = ()
    keep_log: bool = False                     #: keep the FlightLog for the reducer

    @property
    def group(self) -> tuple:
        """Jobs of one group can share a fleet chunk."""
        return (self.world, self.params_file, self.set_params, self.duration, self.keep_log)


@dataclass
class Flown:
    """What the engine gives a reducer of one flight."""

    job: Any                                   #: the FlightJob (the caller's subclass)
    result: Any                                #: FlightResult (with its log if job.keep_log)
    kind: str                                  #: classify.FAILURE_KINDS key
    end_pose: tuple[float, float, float] | None   #: last pose checked for contact
    recent_path: float                         #: [m] over the last STUCK_WINDOW
    end_speed: float                           #: [m/s] over the last control period
    world: Any                                 #: the loaded world
    sim_params: Any                            #: the SimParams it was flown with

    @property
    def saccade_ages(self) -> list[float]:
        """[s] from each saccade to the end of the flight."""
        return saccade_ages(self.result, self.sim_params.clock_origin)


def fly_classified(world, start, seed: int, duration: float, sim_params, ap_params,
                   corners: Sequence | None = None, keep_log: bool = False):
    """Fly ``start`` in ``world`` with the scalar runner, keeping its :class:`FlightTail`,
    and classify the flight.  Returns (FlightResult, kind, FlightTail)."""
    from hovercraft_sim.sim.flight import fly

    tail = FlightTail.for_rate(sim_params.control_rate)
    result = fly(world, start, seed=seed, duration=duration, sim_params=sim_params,
                 autopilot_params=ap_params, keep_log=keep_log, observers=[tail])
    hp = sim_params.hovercraft
    kind = classify_end(result.outcome, world, tail.end_pose,
                        saccade_ages(result, sim_params.clock_origin), tail.recent_path(),
                        (hp.length, hp.width), corners)
    return result, kind, tail


def fly_job(job: FlightJob) -> Flown:
    """One job with the scalar runner (the reference of the fleet chunks)."""
    from hovercraft_sim.world.base import StartPose

    world = job.world.load()
    sim, ap = load_job_params(job.params_file, job.set_params)
    result, kind, tail = fly_classified(world, StartPose(*job.start), job.seed, job.duration,
                                        sim, ap, corners_of(job.world), keep_log=job.keep_log)
    return Flown(job, result, kind, tail.end_pose, tail.recent_path(),
                 tail.end_speed(1.0 / sim.control_rate), world, sim)


def fly_group(jobs: Sequence[FlightJob], progress: str | None = None,
              position: int = 0) -> list[Flown]:
    """Jobs of one group (see :attr:`FlightJob.group`) with the fleet engine, each
    classified as :func:`fly_job` does (the same end pose, recent path and end speed)."""
    from hovercraft_sim.sim.fleet import fly_fleet
    from hovercraft_sim.world.base import StartPose

    if not jobs:
        return []
    j0 = jobs[0]
    if any(j.group != j0.group for j in jobs):
        raise RobustnessError("fly_group: the jobs of a fleet chunk must share world, "
                              "parameters, duration and log choice")
    world = j0.world.load()
    sim, ap = load_job_params(j0.params_file, j0.set_params)
    hp = sim.hovercraft
    flights = fly_fleet(world, [StartPose(*j.start) for j in jobs], [j.seed for j in jobs],
                        duration=j0.duration, sim_params=sim, autopilot_params=ap,
                        keep_tail=tail_length(sim.control_rate), keep_log=j0.keep_log,
                        progress=progress, position=position)
    corners = corners_of(j0.world)
    out = []
    for job, f in zip(jobs, flights, strict=True):
        r = f.result
        kind = classify_end(r.outcome, world, f.end_pose, saccade_ages(r, sim.clock_origin),
                            f.recent_path, (hp.length, hp.width), corners)
        out.append(Flown(job, r, kind, f.end_pose, f.recent_path, f.end_speed, world, sim))
    return out


# ---------------------------------------------------------------------------------------------
# Chunks


@dataclass(frozen=True)
class Chunk(Generic[R]):
    """Flights one worker flies as one task (picklable): with the fleet engine if they are
    of one group and ``engine == "fleet"``, else one by one; each reduced by ``reduce``."""

    jobs: tuple[FlightJob, ...]
    reduce: Callable[[Flown], R] | None = None
    engine: str = "fleet"
    desc: str | None = None     #: the fleet chunk's progress bar text (None: no bar)
    position: int = 0           #: its progress bar line


def fly_chunk(chunk: Chunk[R]) -> list[R]:
    """Fly a chunk and reduce each flight (no reducer: the :class:`Flown` itself)."""
    if chunk.engine == "fleet":
        flown = fly_group(chunk.jobs, chunk.desc, chunk.position)
    else:
        flown = [fly_job(j) for j in chunk.jobs]
    if chunk.reduce is None:
        return flown  # type: ignore[return-value]
    return [chunk.reduce(f) for f in flown]


def _chunk_indices(jobs: Sequence[FlightJob], workers: int, engine: str) -> list[list[int]]:
    """The job indices of each chunk (see :func:`plan_chunks`)."""
    if engine not in ENGINES:
        raise RobustnessError(f"engine: {engine!r} is neither 'fleet' nor 'scalar'")
    if engine == "scalar":
        return [[k] for k in range(len(jobs))]
    groups: dict[tuple, list[int]] = {}
    for k, j in enumerate(jobs):
        groups.setdefault(j.group, []).append(k)
    chunks: list[list[int]] = []
    for idx in groups.values():
        most = LOG_CHUNK if jobs[idx[0]].keep_log else CHUNK_MAX
        size = max(1, min(most, math.ceil(len(idx) / max(1, workers))))
        parts = math.ceil(len(idx) / size)
        # every parts-th job: neighbouring jobs (a map's row, a start set) fly alike, so
        # that each chunk gets its share of the long flights and the workers end together
        chunks += [idx[c::parts] for c in range(parts)]
    return chunks


def plan_chunks(jobs: Sequence[FlightJob], workers: int, *, engine: str = "fleet",
                reduce: Callable[[Flown], Any] | None = None,
                progress: bool = False) -> list[Chunk]:
    """The jobs cut into chunks, in job order within each group: with the fleet engine,
    about ``workers`` chunks per group of at most :data:`CHUNK_MAX` flights
    (:data:`LOG_CHUNK` with logs), of sizes within one of each other (chunk c of P takes
    the group's jobs c, c + P, c + 2P...: neighbouring jobs fly alike, so that the chunks
    cost about the same); with the scalar runner, one flight per chunk.  ``progress``: a
    progress bar per fleet chunk."""
    return _chunks(jobs, _chunk_indices(jobs, workers, engine), workers, engine, reduce,
                   progress)


def _chunks(jobs: Sequence[FlightJob], indices: list[list[int]], workers: int, engine: str,
            reduce: Callable[[Flown], Any] | None, progress: bool) -> list[Chunk]:
    parts_of: dict[tuple, int] = {}
    for idx in indices:
        parts_of[jobs[idx[0]].group] = parts_of.get(jobs[idx[0]].group, 0) + 1
    seen: dict[tuple, int] = {}
    chunks = []
    for idx in indices:
        j0 = jobs[idx[0]]
        desc = None
        if progress and engine == "fleet" and len(idx) > 1:
            n = seen[j0.group] = seen.get(j0.group, 0) + 1
            total = parts_of[j0.group]
            desc = f"{j0.world.label} {n}/{total}" if total > 1 else j0.world.label
        chunks.append(Chunk(tuple(jobs[k] for k in idx), reduce, engine, desc,
                            1 + len(chunks) % max(1, workers)))
    return chunks


def fly_many(jobs: Sequence[FlightJob], reduce: Callable[[Flown], R] | None = None, *,
             workers: int | None = None, cluster: str | None = None, engine: str = "fleet",
             desc: str = "flights", progress: bool = True) -> list[R]:
    """Fly every job and return ``reduce(flown)`` of each (the :class:`Flown` itself if
    ``reduce`` is None), in job order.  ``reduce`` must be picklable (a module-level
    function) when the flights run in other processes."""
    jobs = list(jobs)
    n_workers = max(1, workers or os.cpu_count() or 1)
    indices = _chunk_indices(jobs, n_workers, engine)
    chunks = _chunks(jobs, indices, n_workers, engine, reduce, progress and cluster is None)
    done = run_tasks(fly_chunk, chunks, [len(c.jobs) for c in chunks], workers=workers,
                     cluster=cluster, desc=desc, progress=progress)
    out: list[Any] = [None] * len(jobs)
    for idx, results in zip(indices, done, strict=True):
        for k, r in zip(idx, results, strict=True):
            out[k] = r
    return out


# ---------------------------------------------------------------------------------------------
# Where tasks run


def check_cluster(value: str | None) -> str | None:
    """``value`` if it names a cluster (``local`` or ``tcp://host:port``), else a
    ClusterError naming ``--cluster``; None stays None (this machine)."""
    if value is None or value == "local":
        return value
    if value.startswith(("tcp://", "tls://", "ucx://")) and len(value.split("://", 1)[1]) > 0:
        return value
    raise ClusterError(f"--cluster: {value!r} is neither 'local' nor a scheduler address "
                       "such as tcp://host:8786")


def _client(cluster: str, workers: int):
    """(Client, LocalCluster or None) for ``cluster``."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as e:
        raise ClusterError("--cluster needs dask.distributed: pip install "
                           "'saccadic_hovercraft[cluster]'") from e
    if cluster == "local":
        local = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                             dashboard_address=None)
        return Client(local), local
    try:
        return Client(cluster, timeout="10s"), None
    except (OSError, TimeoutError) as e:
        raise ClusterError(f"--cluster: no Dask scheduler answers at {cluster}: {e}") from e


class _NoBar:
    """What :func:`run_tasks` uses of a tqdm bar, doing nothing."""

    def __enter__(self) -> _NoBar:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def update(self, n: int) -> None:
        return None


#: modules a forkserver imports once, before it forks the pool's workers
_FORKSERVER_PRELOAD = ("numpy", "hovercraft_sim.runs.batch", "hovercraft_sim.sim.fleet")


def pool_context() -> Any:
    """The multiprocessing context of :func:`run_tasks`' pool: ``fork`` (Linux's default:
    the workers inherit the kernels this process compiled or loaded), unless this process
    has imported rclpy, whose middleware threads and the Python objects that hold its
    handles make a forked child unsafe (a pool worker forked from a process that had run
    nodes in-process died of SIGSEGV while collecting garbage, in the test suite), then
    ``forkserver``: its workers come from a process that imported only
    :data:`_FORKSERVER_PRELOAD`, started once per process at about 0.7 s; later pools cost
    what forked ones do (docs/benchmarks.md, "A pool's start method").  A script that
    flies from its top level needs ``if __name__ == "__main__":`` then."""
    import multiprocessing

    methods = multiprocessing.get_all_start_methods()
    if "rclpy" not in sys.modules and "fork" in methods:
        return multiprocessing.get_context("fork")
    if "forkserver" not in methods:
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(_FORKSERVER_PRELOAD))
    return ctx


def run_tasks(fn: Callable[[T], R], tasks: Sequence[T], sizes: Sequence[int], *,
              workers: int | None = None, cluster: str | None = None, desc: str = "flights",
              progress: bool = True) -> list[R]:
    """``[fn(t) for t in tasks]`` in order, in this process, on a pool of ``workers``
    processes or on the Dask ``cluster`` (see the module docstring), with one progress bar
    over the flights (``sizes``: the flights of each task).  ``fn`` and the tasks must be
    picklable for a pool or a cluster."""
    tasks = list(tasks)
    if not tasks:
        return []
    cluster = check_cluster(cluster)
    n_workers = max(1, workers or os.cpu_count() or 1)
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=sum(sizes), desc=desc if cluster is None else f"{desc} on {cluster}",
                   unit="flight", file=sys.stderr, leave=False, position=0)
    else:       # no bar, and no import of tqdm (50 ms, a few percent of a quick map)
        bar = _NoBar()
    with bar:
        if cluster is None:
            if min(n_workers, len(tasks)) <= 1:
                out = []
                for t, size in zip(tasks, sizes, strict=True):
                    out.append(fn(t))
                    bar.update(size)
                return out
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(max_workers=min(n_workers, len(tasks)),
                                     mp_context=pool_context()) as pool:
                out = []
                for r, size in zip(pool.map(fn, tasks), sizes, strict=True):
                    out.append(r)
                    bar.update(size)
                return out
        client, local = _client(cluster, n_workers)
        try:
            futures = client.map(fn, tasks, pure=False)
            index = {f.key: i for i, f in enumerate(futures)}
            from dask.distributed import as_completed

            for f in as_completed(futures):
                bar.update(sizes[index[f.key]])
            return client.gather(futures)
        finally:
            client.close()
            if local is not None:
                local.close()
