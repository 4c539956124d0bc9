"""penumbra on Dask: many scenes at once, on one machine or a cluster.

Every penumbra object pickles (``Scene`` as its canonical text and hash, ``Baked`` as
its cache bytes, ``Cache`` as its path, reopened on the worker), and so do all the
results, so penumbra's functions run as Dask tasks unchanged. ``map_scenes`` runs one
function per scene and gathers the results in order; each task uses
``threads_per_task`` threads on its worker (default 1: Dask's workers already run
tasks side by side, and more threads than cores only slow every task down); it is
passed as ``threads=`` to functions that take it.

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


def matrix(scene: Any, client: Any, *, chunks: int = 16, **kwargs: Any) -> Any:
    """The exact view-factor matrix of one large enclosure, split over θ.

    The exact sweep of line space runs over the directions θ ∈ [0, π); the matrix
    of a θ-range is additive, so ``chunks`` ranges run as ``chunks`` Dask tasks and
    their partial matrices are summed in range order (the same sum for any number of
    workers).

    This needs the library's partial matrix over a θ-range, which this build of
    penumbra does not have yet: until then it raises ``NotImplementedError``, and
    ``penumbra.matrix(scene, exact=True)`` computes the same matrix on one machine.
    """
    partial = getattr(_native, "_matrix_partial", None)
    if partial is None:
        raise NotImplementedError(
            "penumbra.distributed.matrix needs the library's partial matrix over a "
            "θ-range, which this build does not have; use penumbra.matrix(scene, "
            "exact=True) on one machine"
        )
    if chunks < 1:
        raise ValueError("chunks must be at least 1")
    import math

    import numpy as np

    edges = [math.pi * i / chunks for i in range(chunks + 1)]
    futures = [
        client.submit(partial, scene, lo, hi, pure=False, **kwargs)
        for lo, hi in zip(edges[:-1], edges[1:])
    ]
    parts = client.gather(futures)
    total = np.zeros_like(parts[0]["F"])
    for p in parts:
        total += p["F"]
    first = parts[0]
    return penumbra.ViewFactors(
        F=total,
        names=first["names"],
        areas=first["areas"],
        error_estimate=sum(p["error_estimate"] for p in parts),
        exact=True,
        directions=sum(p["directions"] for p in parts),
        time_s=sum(p["time_s"] for p in parts),
    )
