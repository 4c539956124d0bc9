"""Matrices and solves: crossed strings, reciprocity, closure, the furnace identity."""

import math

import numpy as np
import pytest
import scipy.sparse

import penumbra
from truths import polygon, polygon_matrix


def closed(sides, **kw):
    names = [f"side{i}" for i in range(len(sides))]
    return penumbra.Scene.from_arrays(sides, names=names, enclosure=True, **kw)


@pytest.mark.parametrize("n", [3, 4, 7])
def test_convex_polygon_matrix_is_crossed_strings_and_closes(n):
    sides = polygon(n, radius=2.0)
    m = penumbra.matrix(closed(sides), exact=True)
    assert m.exact
    assert m.names == [f"side{i}" for i in range(n)]
    assert np.allclose(m.areas, [math.hypot(s[2] - s[0], s[3] - s[1]) for s in sides], atol=1e-14)
    assert np.abs(m.F - polygon_matrix(sides)).max() < 1e-12
    assert np.abs(m.row_sums() - 1).max() < 1e-12
    assert m.reciprocity_defect() < 1e-12


def test_sampled_matrix_meets_its_target_and_reciprocity(rng):
    sides = polygon(12)
    inner = rng.uniform(-0.4, 0.4, (30, 2))
    occ = np.column_stack([inner, inner + rng.uniform(-0.1, 0.1, (30, 2))])
    rows = np.vstack([sides, occ])
    names = [f"w{i}" for i in range(12)] + [None] * 30
    t = np.r_[np.zeros(12), rng.uniform(0, 0.8, 30)]
    scene = penumbra.Scene.from_arrays(rows, t, names=names)
    exact = penumbra.matrix(scene, exact=True)
    sampled = penumbra.matrix(scene, sampled=True, max_error=1e-4)
    assert not sampled.exact
    assert np.abs(sampled.F - exact.F).max() <= 1e-4
    assert exact.reciprocity_defect() < 1e-12
    # Occluders absorb: rows sum to less than 1.
    assert np.all(exact.row_sums() < 1)
    rec = penumbra.matrix(scene, sampled=True, max_error=1e-4, enforce="reciprocity")
    assert rec.reciprocity_defect() < 1e-14


def test_sparse_matrix_is_the_dense_one():
    sides = polygon(6)
    scene = closed(sides)
    dense = penumbra.matrix(scene, exact=True)
    sp = penumbra.matrix(scene, exact=True, sparse=True)
    assert scipy.sparse.issparse(sp.F)
    assert np.array_equal(sp.F.toarray(), dense.F)
    assert np.abs(sp.row_sums() - 1).max() < 1e-12


def test_an_open_enclosure_marked_closed_warns():
    sides = polygon(5)[:4]  # one side missing
    with pytest.warns(penumbra.PenumbraWarning, match="marked enclosure=1"):
        penumbra.matrix(closed(sides), exact=True)


@pytest.mark.parametrize("hierarchical", [False, True])
def test_furnace_uniform_emission_gives_e_over_1_minus_rho(hierarchical):
    # A closed enclosure with uniform E and ρ: every row of F sums to 1, so
    # B = E + ρ B everywhere, B = E / (1 − ρ).
    sides = polygon(8, radius=1.5)
    e, rho = 2.0, 0.6
    scene = closed(sides, emission=e, reflectance=rho)
    r = penumbra.solve(scene, hierarchical=hierarchical)
    expected = e / (1 - rho)
    tol = 1e-9 if not hierarchical else 0.02 * expected
    assert np.abs(r.radiosity - expected).max() <= tol
    assert np.abs(r.irradiance - expected).max() <= tol
    assert r.hierarchical == hierarchical
    if not hierarchical:
        assert abs(r.imbalance) < 1e-9
        # Nothing escapes a closed box with nothing inside: all emitted is absorbed.
        assert r.absorbed == pytest.approx(r.emitted, rel=1e-9)


def test_dense_solve_against_the_matrix():
    sides = polygon(5)
    em = np.array([1.0, 0, 0, 0.5, 0])
    rho = np.array([0.1, 0.5, 0.7, 0.2, 0.9])
    scene = penumbra.Scene.from_arrays(sides, names=list("abcde"), emission=em, reflectance=rho)
    f = penumbra.matrix(scene).F
    r = penumbra.solve(scene)
    b = np.linalg.solve(np.eye(5) - rho[:, None] * f, em)
    assert np.abs(r.radiosity - b).max() < 1e-9
    assert np.abs(r.irradiance - f @ b).max() < 1e-9
