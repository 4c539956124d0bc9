"""penumbra on Dask: many scenes at once, on one machine or a cluster.

Every penumbra object pickles (``Scene`` as its canonical text and hash, ``Baked`` as
its cache bytes, ``Cache`` as its path, reopened on the worker), and so do all the
results, so penumbra's functions run as Dask tasks unchanged. ``map_scenes`` runs one
function per scene and gathers the results in order; each task uses
``threads_per_task`` threads on its worker (default 1: Dask's workers already run
tasks side by side, and more threads than cores only slow every task down); it is
passed as ``threads=`` to functions that take it.

``matrix`` computes the exact view-factor matrix of one enclosure too large for one
machine: its sweep over the directions θ ∈ [0, π) is cut into ranges, one task each,
whose partial sums the client adds.

The same code runs on a laptop (``distributed.LocalCluster``) and on a Slurm cluster
through dask-jobqueue; only the cluster object changes::

    from dask_jobqueue import SLURMCluster
    from distributed import Client
    import penumbra, penumbra.distributed

    # One Slurm job per worker process: 8 cores and 16 GB each, at most 2 hours.
    cluster = SLURMCluster(cores=8, processes=8, memory="16GB", walltime="02:00:00",
                           job_extra_directives=["--partition=compute"])
    cluster.scale(jobs=10)                       # 10 jobs, 80 worker processes
    client = Client(cluster)
    results = penumbra.distributed.map_scenes(client, penumbra.solve, scenes)

The workers must import the same penumbra (install it in the environment the jobs
start, e.g. ``job_script_prologue=["source /path/to/venv/bin/activate"]``), and a
``Cache`` passed to a task must be at a path that the workers can read (a shared
file system); a ``Baked`` travels with its bytes instead.
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any, Callable, Iterable

import penumbra
from . import _penumbra as _native

__all__ = ["map_scenes", "matrix"]


def _takes_threads(fn: Callable[..., Any]) -> bool:
    try:
        return "threads" in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False


def _call(fn: Callable[..., Any], scene: Any, threads: int, kwargs: dict) -> Any:
    # Passed per call, not set module-wide: a worker runs several tasks at once.
    if "threads" not in kwargs and _takes_threads(fn):
        kwargs = {**kwargs, "threads": threads}
    return fn(scene, **kwargs)


def map_scenes(
    client: Any,
    fn: Callable[..., Any],
    scenes: Iterable[Any],
    *,
    threads_per_task: int = 1,
    **kwargs: Any,
) -> list[Any]:
    """``[fn(scene, **kwargs) for scene in scenes]``, each call a Dask task on
    ``client``'s workers; results in the order of ``scenes``.

    ``fn`` is any picklable function of a scene (``penumbra.solve``,
    ``penumbra.matrix``, ``penumbra.bake``, or your own); ``scenes`` may hold
    ``Scene``, ``Baked`` or ``Cache`` objects, or anything ``fn`` takes. An error in a
    task is raised here, as the same exception (``SolveError``, ...). Tasks are
    submitted with ``pure=False``: each scene is computed, even if two are equal.

    >>> import numpy as np, penumbra, penumbra.distributed
    >>> from distributed import Client
    >>> client = Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None)
    >>> walls = [np.array([[0, 0, 1, 0], [1, d, 0, d]], dtype=float) for d in (1.0, 2.0)]
    >>> scenes = [penumbra.Scene.from_arrays(w, names=["a", "b"]) for w in walls]
    >>> ms = penumbra.distributed.map_scenes(client, penumbra.matrix, scenes, exact=True)
    >>> [round(float(m.F[0, 1]), 6) for m in ms]                     # √2 − 1, √5 − 2
    [0.414214, 0.236068]
    >>> client.close()
    """
    if threads_per_task < 1:
        raise ValueError("threads_per_task must be at least 1")
    futures = [
        client.submit(_call, fn, s, threads_per_task, kwargs, pure=False)
        for s in scenes
    ]
    return client.gather(futures)


def matrix(scene: Any, client: Any, *, chunks: int = 16, enforce: str | None = None,
           threads_per_task: int = 1) -> Any:
    """The exact view-factor matrix of one large enclosure, its sweep split over θ.

    The exact sweep of line space runs over the directions θ ∈ [0, π); its sums over
    ranges that partition [0, π) add up to the whole. ``chunks`` equal ranges run as
    ``chunks`` Dask tasks (``penumbra.matrix_partial``, ``threads_per_task`` threads
    each); their partials come back to the client (pickled as their bytes, checked
    again there), which adds them in θ order (``penumbra.matrix_from_partials``,
    ``enforce`` as in ``penumbra.matrix``). The result is ``penumbra.matrix(scene,
    exact=True)`` up to rounding (the same bits for any number of workers and any
    order of the tasks); its ``time_s`` is the wall time of the whole, its
    ``directions`` the swaps of all the ranges.

    Use more chunks than workers (a few per worker) so that the ranges, whose costs
    differ, even out.

    >>> import numpy as np, penumbra, penumbra.distributed
    >>> from distributed import Client
    >>> client = Client(processes=False, n_workers=1, threads_per_worker=2, dashboard_address=None)
    >>> box = np.array([[0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]], dtype=float)
    >>> scene = penumbra.Scene.from_arrays(box, names=list("abcd"))
    >>> m = penumbra.distributed.matrix(scene, client, chunks=3)
    >>> bool(abs(m.F - penumbra.matrix(scene, exact=True).F).max() < 1e-12)
    True
    >>> client.close()
    """
    if chunks < 1:
        raise ValueError("chunks must be at least 1")
    if threads_per_task < 1:
        raise ValueError("threads_per_task must be at least 1")
    import time

    start = time.perf_counter()
    span = _native.THETA_SPAN
    edges = [span * i / chunks for i in range(chunks)] + [span]
    futures = [
        client.submit(penumbra.matrix_partial, scene, lo, hi, threads=threads_per_task, pure=False)
        for lo, hi in zip(edges[:-1], edges[1:])
    ]
    parts = client.gather(futures)
    m = penumbra.matrix_from_partials(scene, parts, enforce=enforce)
    return dataclasses.replace(m, time_s=time.perf_counter() - start)
