"""Where the fleet's chunks of flights run: in this process, on a local process pool, or
on a Dask cluster (``dask.distributed``).

A sweep (a robustness map, the reproduction's flights) is cut into chunks of flights that
share a world and a parameter set; :func:`run_chunks` flies each chunk with the fleet
engine as one task and returns the results in order, whatever ran them:

* ``cluster=None``: this machine; ``jobs`` worker processes (default: one per core), each
  chunk with its own progress bar on stderr;
* ``cluster="local"``: a ``dask.distributed.LocalCluster`` of ``jobs`` single-threaded
  worker processes started for the run;
* ``cluster="tcp://host:8786"``: the scheduler of a running Dask cluster.  Every worker
  needs this package installed at the same version (``pip install
  saccadic_hovercraft[cluster]``) and must see the worlds by name (shipped worlds) or by
  the same path; parameters travel with the tasks.  Start one with ``dask scheduler`` on
  one machine and ``dask worker tcp://host:8786 --nthreads 1`` on each of the others.

A chunk's flights do not depend on where it runs: each craft's noise comes from its own
seed, so a sweep gives the same results locally and on any cluster.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from typing import TypeVar

from hovercraft_autopilot.errors import HovercraftError

T = TypeVar("T")
R = TypeVar("R")


class ClusterError(HovercraftError, ValueError):
    """A bad ``--cluster`` value, or a cluster that cannot be reached."""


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


def run_chunks(fn: Callable[[T], R], chunks: Sequence[T], sizes: Sequence[int], *,
               jobs: int | None = None, cluster: str | None = None, desc: str = "flights",
               progress: bool = True) -> list[R]:
    """``[fn(c) for c in chunks]`` in order, run as described in the module docstring.
    ``sizes``: the flights of each chunk (for the progress bar over a cluster).  ``fn`` and
    the chunks must be picklable for a pool or a cluster."""
    chunks = list(chunks)
    if not chunks:
        return []
    cluster = check_cluster(cluster)
    workers = max(1, jobs or os.cpu_count() or 1)
    if cluster is None:
        if min(workers, len(chunks)) <= 1:
            return [fn(c) for c in chunks]
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=min(workers, len(chunks))) as pool:
            return list(pool.map(fn, chunks))
    from tqdm import tqdm

    client, local = _client(cluster, workers)
    try:
        futures = client.map(fn, chunks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        from dask.distributed import as_completed

        with tqdm(total=sum(sizes), desc=f"{desc} on {cluster}", unit="flight",
                  disable=not progress, file=sys.stderr, leave=False) as bar:
            for f in as_completed(futures):
                bar.update(sizes[index[f.key]])
        return client.gather(futures)
    finally:
        client.close()
        if local is not None:
            local.close()
