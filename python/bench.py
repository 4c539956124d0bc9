"""What the Python binding costs over the Rust library (a benchmark, not a test).

    python python/bench.py [--pairs 100000] [--runs 3] [--threads 2]

Builds a scene of 1000 opaque occluders and 10^5 exact requests among them, bakes its
cache, then alternates, run after run, the batch through the binding
(`penumbra.ff_batch`, from the scene and from the cache) with the same batch through
the library alone (`cargo run --release -p penumbra-python --example rust_batch`, the
same thread count), and reports the ratios of the best times. Then the overhead of one
small `penumbra.ff` call over the same computation in Rust, and whether the returned
arrays are Rust's buffers (moved, not copied). Run it in the environment
python/test.sh makes (`target/python-venv/bin/python python/bench.py`).

    python python/bench.py --callgrind [--pairs 4000]

counts instructions instead (valgrind's callgrind, immune to the load of a shared
machine): the binding's process answering both batches (scene and cache, one thread)
and the library's, each with `pairs` and with 2 × `pairs` requests; the difference is
what the extra requests cost, so start-up (the interpreter, numpy, the bake) cancels
out, and the ratio of the two differences is the binding's cost per request over the
library's.
"""

from __future__ import annotations

import argparse
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

import penumbra

ROOT = pathlib.Path(__file__).resolve().parents[1]


def scene_and_pairs(n_occluders: int, n_pairs: int, rng: np.random.Generator):
    # Occluders of length about 1 scattered over a 60 x 60 square.
    c = rng.uniform(0, 60, (n_occluders, 2))
    ang = rng.uniform(0, np.pi, n_occluders)
    d = 0.5 * np.column_stack([np.cos(ang), np.sin(ang)])
    scene = penumbra.Scene.from_arrays(np.column_stack([c - d, c + d]))
    # S1 of length 1 facing up, S2 of length 1 facing down 1 to 4 above it.
    p = rng.uniform(2, 58, (n_pairs, 2))
    h = rng.uniform(1, 4, n_pairs)
    w = rng.uniform(-1, 1, n_pairs)
    pairs = np.column_stack([p[:, 0], p[:, 1], p[:, 0] + 1, p[:, 1],
                             p[:, 0] + w + 1, p[:, 1] + h, p[:, 0] + w, p[:, 1] + h])
    return scene, np.ascontiguousarray(pairs)


def instructions(cmd: list, env: dict | None = None) -> int:
    """Instructions executed by `cmd` and all its threads, counted by callgrind."""
    out = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", *cmd],
                         env=env, capture_output=True, text=True, check=True).stderr
    return int(out.split("Collected :")[-1].split()[0])


def child_batch(tmp: pathlib.Path, n: int) -> None:
    """The binding's side of --callgrind: both exact batches of the first `n` pairs."""
    scene = penumbra.Scene.load(tmp / "bench.scene")
    cache = penumbra.Cache.open(tmp / "bench.pbc")
    pairs = np.fromfile(tmp / f"pairs{n}.f64").reshape(-1, 8)
    penumbra.ff_batch(scene, pairs, threads=1)
    penumbra.ff_batch(cache, pairs, threads=1, exact=True)


def callgrind(a: argparse.Namespace) -> None:
    rng = np.random.default_rng(7)
    scene, pairs = scene_and_pairs(a.occluders, 2 * a.pairs, rng)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="penumbra-bench-"))
    scene.write(tmp / "bench.scene")
    penumbra.bake(penumbra.Scene.load(tmp / "bench.scene")).write(tmp / "bench.pbc")
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "penumbra-python", "--example", "rust_batch"],
                   cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "examples" / "rust_batch"
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    count = {}
    for n in (a.pairs, 2 * a.pairs):
        pairs[:n].tofile(tmp / f"pairs{n}.f64")
        count["py", n] = instructions([sys.executable, __file__, "--child-batch", str(tmp), str(n)])
        count["rs", n] = instructions([exe, tmp / "bench.scene", tmp / "bench.pbc", tmp / f"pairs{n}.f64", "1"],
                                      env)
        print(f"{n} pairs: binding {count['py', n]:,} instructions, library {count['rs', n]:,}", flush=True)
    py = count["py", 2 * a.pairs] - count["py", a.pairs]
    rs = count["rs", 2 * a.pairs] - count["rs", a.pairs]
    print(f"{a.pairs} more exact pairs (scene and cache batches, {a.occluders} occluders, one thread): "
          f"binding {py:,} instructions, library {rs:,}; ratio {py / rs:.4f}")


def main() -> None:
    if sys.argv[1:2] == ["--child-batch"]:
        return child_batch(pathlib.Path(sys.argv[2]), int(sys.argv[3]))
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=100_000)
    ap.add_argument("--occluders", type=int, default=1000)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--callgrind", action="store_true",
                    help="count instructions with valgrind instead of timing (use --pairs 4000)")
    a = ap.parse_args()
    if a.callgrind:
        return callgrind(a)
    rng = np.random.default_rng(7)
    scene, pairs = scene_and_pairs(a.occluders, a.pairs, rng)
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="penumbra-bench-"))
    scene.write(tmp / "bench.scene")
    scene = penumbra.Scene.load(tmp / "bench.scene")
    penumbra.bake(scene).write(tmp / "bench.pbc")
    cache = penumbra.Cache.open(tmp / "bench.pbc")
    pairs.tofile(tmp / "pairs.f64")
    env = dict(os.environ, RAYON_NUM_THREADS=str(a.threads))
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "penumbra-python", "--example", "rust_batch"],
                   cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "examples" / "rust_batch"
    # Wall and CPU seconds (all threads) per source, binding and library.
    got = {k: [] for k in ("py_scene", "py_cache", "rs_scene", "rs_cache",
                           "py_scene_cpu", "py_cache_cpu", "rs_scene_cpu", "rs_cache_cpu")}
    small_rust = []
    for run in range(a.runs):
        for src, name, kw in ((scene, "scene", {}), (cache, "cache", {"exact": True})):
            c, t = time.process_time(), time.perf_counter()
            f = penumbra.ff_batch(src, pairs, threads=a.threads, **kw).form_factor
            got[f"py_{name}"].append(time.perf_counter() - t)
            got[f"py_{name}_cpu"].append(time.process_time() - c)
            if name == "scene":
                f_scene = f
            else:
                f_cache = f
        out = subprocess.run([exe, tmp / "bench.scene", tmp / "bench.pbc", tmp / "pairs.f64", "1"],
                             env=env, capture_output=True, text=True, check=True).stdout.split()
        field = lambda k: float(out[out.index(k) + 1])  # noqa: E731
        for k in ("scene", "cache"):
            got[f"rs_{k}"].append(field(f"{k}_s"))
            got[f"rs_{k}_cpu"].append(field(f"{k}_cpu"))
        small_rust.append(field("small_ff_s"))
        assert abs(field("sum") - f_scene.sum()) < 1e-9 * len(pairs), "the batches disagree"
        assert abs(field("sum_cache") - f_cache.sum()) < 1e-9 * len(pairs), "the batches disagree"
        print(f"run {run}: " + ", ".join(f"{k} {v[-1]:.3f}" for k, v in got.items()), flush=True)
    print(f"{len(pairs)} exact pairs, {a.occluders} occluders, {a.threads} threads, best of {a.runs}:")
    for k in ("scene", "cache"):
        w, wr = min(got[f"py_{k}"]), min(got[f"rs_{k}"])
        c, cr = min(got[f"py_{k}_cpu"]), min(got[f"rs_{k}_cpu"])
        print(f"  from the {k}: binding {w:.3f} s wall ({c:.3f} s CPU), library {wr:.3f} s wall "
              f"({cr:.3f} s CPU); ratio {w / wr:.3f} wall, {c / cr:.3f} CPU")

    tiny = penumbra.Scene.from_arrays(np.array([[0.4, 0.5, 0.6, 0.5]]))
    s1, s2 = (0.0, 0.0, 1.0, 0.0), (1.0, 1.0, 0.0, 1.0)
    n = 20000
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            penumbra.ff(tiny, s1, s2)
        best = min(best, (time.perf_counter() - t) / n)
    rust = min(small_rust)
    print(f"one small ff: binding {best * 1e6:.2f} µs a call, library {rust * 1e6:.2f} µs, "
          f"overhead {(best - rust) * 1e6:.2f} µs")
    # A request with nothing to integrate (S2 behind S1: F = 0 at once) costs the library
    # well under a microsecond, so the call's time is the binding's overhead (an upper
    # bound: argument checks, the GIL released and taken back, the answer object).
    behind = (0.0, -1.0, 1.0, -1.0)
    best0 = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        for _ in range(n):
            penumbra.ff(tiny, s1, behind)
        best0 = min(best0, (time.perf_counter() - t) / n)
    rust0 = float(out[out.index("empty_ff_s") + 1])
    print(f"one ff with nothing to integrate: binding {best0 * 1e6:.2f} µs a call, library "
          f"{rust0 * 1e6:.2f} µs: overhead {(best0 - rust0) * 1e6:.2f} µs")
    b = penumbra.ff_batch(tiny, pairs[:10])
    print(f"returned arrays: base {type(b.form_factor.base).__name__} "
          f"(a Rust Vec handed to numpy, no copy)")


if __name__ == "__main__":
    sys.exit(main())
