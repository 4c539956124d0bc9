"""The exact matrix of one large enclosure on Dask against one process (a benchmark, not
a test).

    python python/bench_distributed.py [--walls 200] [--occluders 2000] [--workers 2]
                                       [--chunks 8] [--runs 3]

Builds a closed enclosure of ``walls`` walls (a regular polygon) with ``occluders``
opaque segments inside, then alternates, run after run, the exact matrix in this
process (``penumbra.matrix(scene, exact=True, threads=workers)``) with
``penumbra.distributed.matrix(scene, client, chunks=chunks)`` on a
``distributed.LocalCluster`` of ``workers`` processes of one thread each (started
once, before the runs). Reports the best and median wall times of both, their ratio,
and the largest difference between the two matrices. Run it in the environment
python/test.sh makes (``target/python-venv/bin/python python/bench_distributed.py``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import penumbra
import penumbra.distributed


def enclosure(walls: int, occluders: int, rng: np.random.Generator) -> penumbra.Scene:
    a = 2 * np.pi * np.arange(walls + 1) / walls
    p = 10.0 * np.column_stack([np.cos(a), np.sin(a)])
    rows = np.hstack([p[:-1], p[1:]])  # counter-clockwise: fronts face in
    r = 7.0 * np.sqrt(rng.uniform(0, 1, occluders))
    t = rng.uniform(0, 2 * np.pi, occluders)
    c = np.column_stack([r * np.cos(t), r * np.sin(t)])
    ang = rng.uniform(0, np.pi, occluders)
    d = 0.15 * np.column_stack([np.cos(ang), np.sin(ang)])
    occ = np.hstack([c - d, c + d])
    return penumbra.Scene.from_arrays(
        np.vstack([rows, occ]), names=[f"w{i}" for i in range(walls)] + [None] * occluders
    )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--walls", type=int, default=200)
    ap.add_argument("--occluders", type=int, default=2000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--chunks", type=int, default=8)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    from distributed import Client, LocalCluster

    scene = enclosure(args.walls, args.occluders, np.random.default_rng(5))
    cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    client = Client(cluster)
    client.wait_for_workers(args.workers)
    local_t, dask_t, diff = [], [], 0.0
    for _ in range(args.runs):
        t = time.perf_counter()
        local = penumbra.matrix(scene, exact=True, threads=args.workers)
        local_t.append(time.perf_counter() - t)
        t = time.perf_counter()
        remote = penumbra.distributed.matrix(scene, client, chunks=args.chunks)
        dask_t.append(time.perf_counter() - t)
        diff = max(diff, float(np.abs(remote.F - local.F).max()))
    client.close()
    cluster.close()
    print(f"scene: {args.walls} walls, {args.occluders} occluders; {args.runs} runs alternated")
    print(f"one process, {args.workers} threads: best {min(local_t):.3f} s, "
          f"median {statistics.median(local_t):.3f} s")
    print(f"Dask, {args.workers} workers x 1 thread, {args.chunks} θ-ranges: best "
          f"{min(dask_t):.3f} s, median {statistics.median(dask_t):.3f} s")
    print(f"ratio Dask / one process (best): {min(dask_t) / min(local_t):.3f}")
    print(f"max |F_dask - F_local| = {diff:.3e}")


if __name__ == "__main__":
    main()
