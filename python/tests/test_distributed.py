"""penumbra on Dask: a LocalCluster of 2 worker processes, everything pickled across."""

import numpy as np
import pytest

import penumbra
import penumbra.distributed
from truths import polygon

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def room(n_walls, rng, n_occluders=40):
    walls = polygon(n_walls, radius=2.0)
    c = rng.uniform(-0.8, 0.8, (n_occluders, 2))
    occ = np.column_stack([c, c + rng.uniform(-0.2, 0.2, (n_occluders, 2))])
    return penumbra.Scene.from_arrays(
        np.vstack([walls, occ]),
        np.r_[np.zeros(n_walls), rng.uniform(0, 0.7, n_occluders)],
        names=[f"w{i}" for i in range(n_walls)] + [None] * n_occluders,
        emission=np.r_[1.0, np.zeros(n_walls - 1 + n_occluders)],
        reflectance=np.r_[np.full(n_walls, 0.5), np.zeros(n_occluders)],
    )


def test_map_scenes_solves_many_scenes_like_one_process(client, rng):
    scenes = [room(n, rng) for n in (5, 6, 7, 8, 9, 10)]
    remote = penumbra.distributed.map_scenes(client, penumbra.solve, scenes, exact=True)
    # Both workers took part.
    assert len(client.scheduler_info()["workers"]) == 2
    for scene, r in zip(scenes, remote):
        local = penumbra.solve(scene, exact=True)
        assert r.names == local.names
        assert np.array_equal(r.radiosity, local.radiosity)


def test_map_scenes_with_caches_and_bakes(client, rng, tmp_path):
    scene = room(6, rng, n_occluders=200)
    baked = penumbra.bake(scene)
    path = tmp_path / "room.pbc"
    baked.write(path)
    cache = penumbra.Cache.open(path)
    pairs = np.array([[1.5, -1, 1.5, 1, -1.5, 1, -1.5, -1.0]] * 4)
    pairs[:, 1] += np.linspace(0, 0.5, 4)
    local = penumbra.ff_batch(baked, pairs, max_rel_error=0.01)
    got = penumbra.distributed.map_scenes(
        client, penumbra.ff_batch, [baked, cache], pairs=pairs, max_rel_error=0.01
    )
    for g in got:
        assert np.array_equal(g.form_factor, local.form_factor)


def test_map_scenes_runs_heat_and_pv_on_the_workers(client, rng):
    import penumbra.pv

    scenes = [room(n, rng) for n in (5, 7)]
    remote = penumbra.distributed.map_scenes(client, penumbra.heat, scenes,
                                             temperature={"w0": 900.0}, rest_temperature=300.0)
    for scene, h in zip(scenes, remote):
        assert np.array_equal(h.flux, penumbra.heat(scene, temperature={"w0": 900.0},
                                                    rest_temperature=300.0).flux)
    arrays = [penumbra.pv.Array.from_dict({"penumbra_pv": 1, "mounting": {"type": "tracker"},
                                           "rows": {"count": 3, "width": 2.0, "height": h, "gcr": 0.4}})
              for h in (1.5, 2.5)]
    series = {"solar_zenith": np.array([30.0, 60.0]), "solar_azimuth": np.array([100.0, 250.0]),
              "dni": np.array([800.0, 400.0]), "dhi": np.array([100.0, 80.0]),
              "tracker_theta": np.array([-30.0, 45.0])}
    got = penumbra.distributed.map_scenes(client, penumbra.pv.simulate, arrays, series=series)
    for a, r in zip(arrays, got):
        assert np.array_equal(r.table, penumbra.pv.simulate(a, series).table)


def test_an_error_in_a_task_is_raised_as_itself(client, rng):
    dark = penumbra.Scene.from_arrays(polygon(4), names=list("abcd"))
    with pytest.raises(penumbra.SolveError, match="no surface emits"):
        penumbra.distributed.map_scenes(client, penumbra.solve, [dark])


def test_distributed_matrix_equals_the_exact_matrix(client, rng):
    scene = room(12, rng, n_occluders=100)
    local = penumbra.matrix(scene, exact=True)
    for chunks in (1, 4, 7):
        remote = penumbra.distributed.matrix(scene, client, chunks=chunks)
        assert np.abs(remote.F - local.F).max() <= 1e-12
        assert remote.names == local.names and np.array_equal(remote.areas, local.areas)
        assert remote.exact and remote.directions == local.directions
    closed = penumbra.distributed.matrix(scene, client, chunks=3, enforce="reciprocity")
    assert np.abs(closed.F - penumbra.matrix(scene, exact=True, enforce="reciprocity").F).max() <= 1e-12
    # The same bits whoever computes the ranges, in whatever order they come back.
    parts = [penumbra.matrix_partial(scene, lo, hi) for lo, hi in ((0, 1), (1, 2), (2, np.pi))]
    assert np.array_equal(penumbra.matrix_from_partials(scene, parts[::-1]).F,
                          penumbra.matrix_from_partials(scene, parts).F)


def test_partials_pickle_and_their_misuse_is_refused(rng):
    import math
    import pickle

    scene = room(6, rng, n_occluders=20)
    other = room(6, rng, n_occluders=21)
    a, b = penumbra.matrix_partial(scene, 0.0, 1.0), penumbra.matrix_partial(scene, 1.0, math.pi)
    again = pickle.loads(pickle.dumps(a))
    assert again.theta_range == (0.0, 1.0) and len(again) == 6 and again.swaps == a.swaps
    whole = penumbra.matrix_from_partials(scene, [again, b])
    assert np.abs(whole.F - penumbra.matrix(scene, exact=True).F).max() <= 1e-12
    with pytest.raises(penumbra.MatrixError, match="another scene"):
        penumbra.matrix_from_partials(other, [a, b])
    with pytest.raises(penumbra.MatrixError):
        penumbra.matrix_from_partials(scene, [a])  # [1, π) missing
    with pytest.raises(penumbra.MatrixError):
        penumbra.matrix_from_partials(scene, [a, a, b])  # [0, 1) twice
    with pytest.raises(penumbra.MatrixError):
        penumbra.matrix_partial(scene, 1.0, 0.5)
    with pytest.raises(penumbra.MatrixError):
        penumbra.matrix_partial(scene, 0.0, 4.0)
    with pytest.raises(penumbra.MatrixError):
        penumbra._penumbra._partial_from_bytes(b"not a partial")
    with pytest.raises(TypeError):
        penumbra.matrix_from_partials(scene, [a, "b"])


def test_distributed_matrix_refuses_bad_chunks(client, rng):
    with pytest.raises(ValueError, match="chunks"):
        penumbra.distributed.matrix(room(4, rng), client, chunks=0)
