"""Pickling, threads, Ctrl-C, and the documentation's examples."""

import doctest
import os
import pickle
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import penumbra
import penumbra.distributed


def some_scene(rng, n=200, names=False):
    c = rng.uniform(0.1, 0.9, (n, 2)) * [1, 0.6] + [0, 0.2]
    d = rng.uniform(-0.03, 0.03, (n, 2))
    rows = np.column_stack([c - d, c + d])
    t = rng.uniform(0, 1, n)
    if not names:
        return penumbra.Scene.from_arrays(rows, t)
    box = np.array([[0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]], dtype=np.float64)
    return penumbra.Scene.from_arrays(
        np.vstack([box, rows]),
        np.r_[np.zeros(4), t],
        names=["floor", "right", "ceiling", "left"] + [None] * n,
        emission=np.r_[[1.0, 0, 0, 0], np.zeros(n)],
        reflectance=np.r_[[0.2, 0.5, 0.5, 0.5], np.zeros(n)],
        combine=[None, None, None, "right"] + [None] * n,
    )


# ---------------------------------------------------------------- pickling

def test_scenes_round_trip_through_arrays_text_and_pickle(rng, tmp_path):
    scene = some_scene(rng, names=True)
    d = scene.to_arrays()
    again = penumbra.Scene.from_arrays(**d)
    assert again.hash == scene.hash and again.to_text() == scene.to_text()
    back = pickle.loads(pickle.dumps(scene))
    assert (back.hash, back.to_text(), back.surfaces, back.source) == (
        scene.hash, scene.to_text(), scene.surfaces, scene.source)
    assert len(back) == len(scene) == 204 and "204 segments" in repr(scene)
    path = tmp_path / "s.scene"
    scene.write(path)
    loaded = penumbra.Scene.load(path)
    # A loaded scene keeps its file's hash through pickling (a cache records it).
    assert loaded.to_text() == scene.to_text()
    assert pickle.loads(pickle.dumps(loaded)).hash == loaded.hash


def test_bakes_caches_and_answers_pickle(rng, tmp_path):
    scene = some_scene(rng)
    baked = penumbra.bake(scene)
    path = tmp_path / "c.pbc"
    baked.write(path)
    cache = penumbra.Cache.open(path)
    s1, s2 = (0, 0, 1, 0), (1, 1, 0, 1)
    a = cache.query(s1, s2, max_rel_error=0.05)
    for obj in (baked, cache):
        back = pickle.loads(pickle.dumps(obj))
        assert back.matches(scene) and back.info == obj.info
        assert back.query(s1, s2, max_rel_error=0.05).form_factor == a.form_factor
    back = pickle.loads(pickle.dumps(a))
    assert repr(back) == repr(a) and back.form_factor == a.form_factor
    # A cache file that changed since it was pickled is refused.
    data = pickle.dumps(cache)
    penumbra.bake(some_scene(np.random.default_rng(5))).write(path)
    with pytest.raises(penumbra.CacheError, match="changed since it was pickled"):
        pickle.loads(data)


def test_results_pickle(rng):
    scene = some_scene(rng, n=30, names=True)
    for result in (penumbra.matrix(scene, exact=True), penumbra.solve(scene),
                   penumbra.ff_batch(scene, np.tile([0.1, 0.05, 0.9, 0.05, 0.9, 0.95, 0.1, 0.95], (3, 1)))):
        back = pickle.loads(pickle.dumps(result))
        assert type(back) is type(result)
        for name, value in vars(result).items():
            if isinstance(value, np.ndarray):
                assert np.array_equal(getattr(back, name), value)


# ---------------------------------------------------------------- threads

def test_answers_are_the_same_bits_for_any_number_of_threads(rng):
    scene = some_scene(rng, n=300, names=True)
    baked1 = penumbra.bake(scene, threads=1)
    baked2 = penumbra.bake(scene, threads=2)
    assert pickle.dumps(baked1) == pickle.dumps(baked2)
    # S1 near the floor, S2 near the ceiling, across the occluders.
    low = rng.uniform(0, 1, (300, 4)) * [1, 0.1, 1, 0.1]
    high = rng.uniform(0, 1, (300, 4)) * [1, 0.1, 1, 0.1] + [0, 0.9, 0, 0.9]
    pairs = np.ascontiguousarray(np.hstack([low, high]))
    one = penumbra.ff_batch(baked1, pairs, max_rel_error=0.01, threads=1)
    two = penumbra.ff_batch(baked1, pairs, max_rel_error=0.01, threads=2)
    assert np.array_equal(one.form_factor, two.form_factor)
    assert np.array_equal(one.error_estimate, two.error_estimate)
    m1 = penumbra.matrix(scene, threads=1)
    m2 = penumbra.matrix(scene, threads=2)
    assert np.array_equal(m1.F, m2.F)
    penumbra.set_threads(1)
    try:
        assert penumbra.get_threads() == 1
        assert np.array_equal(penumbra.matrix(scene).F, m2.F)
    finally:
        penumbra.set_threads(0)


# ---------------------------------------------------------------- Ctrl-C

def interrupted(body: str, tmp_path) -> subprocess.CompletedProcess:
    """Run `body` in a child interpreter, send it SIGINT once it prints `go`, and
    return what it printed: `interrupted` if the call raised KeyboardInterrupt."""
    code = textwrap.dedent(
        """
        import sys, time, numpy as np, penumbra
        rng = np.random.default_rng(3)
        setup = None
        try:
            BODY
            print("finished", flush=True)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
        """
    ).replace("BODY", body)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                             cwd=tmp_path)
    line = child.stdout.readline()
    assert line.strip() == "go"
    import time
    time.sleep(0.5)
    child.send_signal(signal.SIGINT)
    try:
        out, _ = child.communicate(timeout=120)
    finally:
        child.kill()
        child.wait()
    return out.strip()


def test_ctrl_c_stops_native_work(tmp_path):
    assert interrupted('print("go", flush=True); penumbra._penumbra._spin_for_tests(600.0)', tmp_path) == "interrupted"


def test_ctrl_c_stops_a_long_batch(tmp_path):
    body = (
        "rows = rng.uniform(0, 1, (3000, 4)); scene = penumbra.Scene.from_arrays(rows)\n"
        "    pairs = np.tile([0, -0.1, 1, -0.1, 1, 1.1, 0, 1.1], (200000, 1)).astype(float)\n"
        '    print("go", flush=True); penumbra.ff_batch(scene, pairs)'
    )
    assert interrupted(body, tmp_path) == "interrupted"


def test_ctrl_c_stops_a_bake_and_leaves_no_file(tmp_path):
    body = (
        "rows = rng.uniform(0, 100, (200000, 4)); scene = penumbra.Scene.from_arrays(rows)\n"
        '    print("go", flush=True); penumbra.bake(scene, n_theta=512).write("big.pbc")'
    )
    assert interrupted(body, tmp_path) == "interrupted"
    assert os.listdir(tmp_path) == []


# ---------------------------------------------------------------- documentation

def public_objects():
    for name in penumbra.__all__:
        obj = getattr(penumbra, name)
        if name == "exceptions" or (isinstance(obj, type) and issubclass(obj, Warning)):
            continue
        if isinstance(obj, (int, float)):  # constants: their comment documents them
            continue
        yield f"penumbra.{name}", obj
    yield "penumbra.distributed.map_scenes", penumbra.distributed.map_scenes
    yield "penumbra.distributed.matrix", penumbra.distributed.matrix


@pytest.mark.parametrize("name, obj", list(public_objects()), ids=lambda x: x if isinstance(x, str) else "")
def test_every_public_object_has_a_runnable_example(name, obj):
    finder = doctest.DocTestFinder(recurse=True)
    tests = [t for t in finder.find(obj, name, globs={}) if t.examples]
    if isinstance(obj, type) and issubclass(obj, penumbra.PenumbraError) and obj is not penumbra.PenumbraError:
        # The subclasses say when they are raised; the base's example shows them caught.
        return
    assert tests, f"{name} has no example in its docstring"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for t in tests:
        t.globs.setdefault("__file__", __file__)
        runner.run(t)
    assert runner.failures == 0, f"{name}: {runner.failures} of {runner.tries} examples failed"


def test_the_module_docstring_example_runs():
    r = doctest.testmod(penumbra, optionflags=doctest.ELLIPSIS)
    assert r.attempted > 0 and r.failed == 0


# Python 3.12 warns that forking a process with threads may deadlock: this is the case
# the test is about.
@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_a_forked_process_computes_with_its_own_threads():
    import multiprocessing

    scene = penumbra.Scene.from_arrays(np.array([[0.4, 0.5, 0.6, 0.5]]))
    pairs = np.tile([0, 0, 1, 0, 1, 1, 0, 1], (64, 1)).astype(np.float64)
    here = penumbra.ff_batch(scene, pairs, threads=2).form_factor  # the parent's pool exists
    ctx = multiprocessing.get_context("fork")
    with ctx.Pool(1) as p:
        there = p.apply(_batch_in_child, (pairs,))
    assert np.array_equal(here, there)


def _batch_in_child(pairs):
    scene = penumbra.Scene.from_arrays(np.array([[0.4, 0.5, 0.6, 0.5]]))
    return penumbra.ff_batch(scene, pairs, threads=2).form_factor


def test_ctrl_c_stops_a_long_pv_run(tmp_path):
    # 10^6 daylight steps of 11 trackers (one row reported, the table 48 MB): minutes
    # of work, stopped within a second.
    body = (
        "import penumbra.pv\n"
        '    a = penumbra.pv.Array.from_dict({"penumbra_pv": 1, "mounting": {"type": "tracker"},\n'
        '        "rows": {"count": 11, "width": 2.0, "height": 1.5, "gcr": 0.4, "cells_back": 6}})\n'
        "    n = 1000000\n"
        '    s = {"solar_zenith": np.full(n, 40.0), "solar_azimuth": np.full(n, 120.0),\n'
        '         "dni": np.full(n, 800.0), "dhi": np.full(n, 100.0), "tracker_theta": rng.uniform(-50, 50, n)}\n'
        '    print("go", flush=True); penumbra.pv.simulate(a, s, rows=[5])'
    )
    assert interrupted(body, tmp_path) == "interrupted"


def test_ctrl_c_stops_a_long_heat_solve(tmp_path):
    body = (
        "rows = rng.uniform(0, 10, (3000, 4))\n"
        "    scene = penumbra.Scene.from_arrays(rows, names=[f's{i}' for i in range(3000)])\n"
        '    print("go", flush=True); penumbra.heat(scene, rest_temperature=300.0, exact=True)'
    )
    assert interrupted(body, tmp_path) == "interrupted"
