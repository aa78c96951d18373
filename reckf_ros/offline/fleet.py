"""Bags on a running Dask distributed cluster (``estimate --scheduler ADDRESS``).

Optional: ``pip install .[fleet]`` (the ``distributed`` package). Each bag
is one task (``client.map`` of :func:`reckf_ros.offline.estimate.estimate_bag` over
the jobs, ``pure=False``); a task returns the bag's summary row, so the
client gathers a few hundred bytes per bag while the outputs are written by
the worker where it ran. The workers therefore need the same paths as the
client (a shared filesystem: NFS, a mounted bucket) and ``reckf_ros``
installed. One task per bag also means one worker thread per bag: start
workers with ``--nthreads 1`` and as many processes as cores
(``dask worker ADDRESS --nworkers auto --nthreads 1``), since the
estimators are pure Python and hold the GIL.

Why Dask and not Ray: the work is a plain map of independent, coarse tasks
over files (no shared state, no actors, no GPUs), which is what
``distributed`` does with a small pure-Python install (~10 MB, wheels for
every Python the package supports) and a cluster of ``dask scheduler`` +
``dask worker`` that starts in seconds; Ray brings a ~70 MB binary wheel
with its own object store and raylet, for features this map does not use.
"""
from __future__ import annotations

from typing import Callable, Sequence


def run_on_cluster(address: str, fn: Callable, jobs: Sequence, done: Callable[[int, dict], None],
                   timeout: float = 30.0) -> None:
    """``done(i, fn(jobs[i]))`` for every job, computed on the cluster at ``address``."""
    from distributed import Client, as_completed
    with Client(address, timeout=timeout) as client:
        futures = client.map(fn, list(jobs), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            done(index[fut.key], fut.result())
