"""Form factors against independent truths (truths.py), and the identities."""

import math

import numpy as np
import pytest

import penumbra
from truths import crossed_strings, quadrature, taut_strings

FAR = np.array([[50.0, 50.0, 51.0, 50.0]])  # an occluder out of the way


def scene_of(rows, t=None):
    return penumbra.Scene.from_arrays(np.asarray(rows, dtype=np.float64), t)


def test_facing_unit_segments_give_sqrt2_minus_1():
    a = penumbra.ff(scene_of(FAR), (0, 0, 1, 0), (1, 1, 0, 1))
    assert a.form_factor == pytest.approx(math.sqrt(2) - 1, abs=1e-13)
    assert a.exact and a.stopped_by == "exact" and a.error_estimate == 0.0
    assert float(a) == a.form_factor


def test_perpendicular_segments_sharing_a_corner():
    a = penumbra.ff(scene_of(FAR), (0, 0, 1, 0), (0, 1, 0, 0))
    assert a.form_factor == pytest.approx(1 - math.sqrt(2) / 2, abs=1e-13)


def random_facing_pair(rng):
    """S1 on y = 0 facing up, S2 above it facing down, each wholly in front of the
    other."""
    x0, x1 = np.sort(rng.uniform(-1, 1, 2))
    y = rng.uniform(0.6, 3)
    u0, u1 = np.sort(rng.uniform(-1, 1, 2))
    slope = rng.uniform(-0.2, 0.2)  # S2's line stays above S1 over [-1, 1]
    return (x0, 0.0, x1, 0.0), (u1, y + slope * u1, u0, y + slope * u0)


def test_crossed_strings_on_random_pairs(rng):
    scene = scene_of(FAR)
    for _ in range(50):
        s1, s2 = random_facing_pair(rng)
        f = penumbra.ff(scene, s1, s2).form_factor
        assert f == pytest.approx(crossed_strings(s1, s2), abs=1e-12)


def test_a_blocker_of_every_line_gives_0_and_a_filter_multiplies_by_t():
    s1, s2 = (0, 0, 1, 0), (1, 1, 0, 1)
    wide = [[-5.0, 0.5, 6.0, 0.5]]  # every line between S1 and S2 crosses it once
    assert penumbra.ff(scene_of(wide), s1, s2).form_factor == 0.0
    for t in (0.25, 0.5, 0.9):
        f = penumbra.ff(scene_of(wide, t), s1, s2).form_factor
        assert f == pytest.approx(t * (math.sqrt(2) - 1), abs=1e-13)


@pytest.mark.parametrize("end", [0.5, 0.3, 0.8])
def test_taut_strings_around_a_blocker_from_one_side(end):
    s1, s2 = (0, 0, 1, 0), (1, 1, 0, 1)
    blocker = (-10.0, 0.45, end, 0.45)
    truth = taut_strings(s1, s2, blocker)
    f = penumbra.ff(scene_of([blocker]), s1, s2).form_factor
    assert f == pytest.approx(truth, abs=1e-12)
    assert 0 < f < math.sqrt(2) - 1


def test_a_blocker_to_the_middle_at_mid_height_hides_half():
    # Reflecting x -> 1 - x maps the lines passing left of (0.5, 0.5) onto those passing
    # right of it: they have the same measure.
    f = penumbra.ff(scene_of([(-10.0, 0.5, 0.5, 0.5)]), (0, 0, 1, 0), (1, 1, 0, 1)).form_factor
    assert f == pytest.approx((math.sqrt(2) - 1) / 2, abs=1e-13)


def test_quadrature_with_semi_transparent_occluders(rng):
    s1, s2 = (0, 0, 1, 0), (1.2, 1.5, -0.1, 1.4)
    occ = [((0.2, 0.6, 0.5, 0.7), 0.3), ((0.6, 0.9, 0.9, 0.8), 0.0), ((0.1, 1.1, 0.3, 1.0), 0.6)]
    truth = quadrature(s1, s2, occ, n_theta=4000)
    scene = penumbra.Scene.from_arrays(
        np.array([o for o, _ in occ]), np.array([t for _, t in occ])
    )
    f = penumbra.ff(scene, s1, s2).form_factor
    assert f == pytest.approx(truth, abs=2e-6)


def test_reciprocity_with_occluders(rng):
    occ = rng.uniform(0.1, 0.9, (40, 2))
    rows = np.column_stack([occ, occ + rng.uniform(-0.05, 0.05, (40, 2))])
    scene = penumbra.Scene.from_arrays(rows, rng.uniform(0, 1, 40))
    s1, s2 = (0.0, 0.0, 1.0, 0.0), (1.0, 1.0, -0.5, 1.2)
    f12 = penumbra.ff(scene, s1, s2).form_factor
    f21 = penumbra.ff(scene, s2, s1).form_factor
    l1, l2 = 1.0, math.hypot(1.5, 0.2)
    assert l1 * f12 == pytest.approx(l2 * f21, abs=1e-12)


def test_adding_an_occluder_never_raises_the_form_factor(rng):
    rows = rng.uniform(0.1, 0.9, (30, 4))
    s1, s2 = (0.0, 0.0, 1.0, 0.0), (1.0, 1.0, 0.0, 1.0)
    last = penumbra.ff(scene_of(FAR), s1, s2).form_factor
    for n in range(1, 31):
        f = penumbra.ff(scene_of(rows[:n]), s1, s2).form_factor
        assert f <= last + 1e-15
        last = f


def test_cache_answers_agree_with_the_scene_and_meet_their_targets(rng):
    centres = rng.uniform(0.1, 0.9, (300, 2)) * [1, 0.6] + [0, 0.2]
    d = rng.uniform(-0.02, 0.02, (300, 2))
    scene = penumbra.Scene.from_arrays(np.column_stack([centres - d, centres + d]))
    baked = penumbra.bake(scene)
    s1, s2 = (0, 0, 1, 0), (1, 1, 0, 1)
    exact = penumbra.ff(scene, s1, s2).form_factor
    assert baked.query(s1, s2).form_factor == pytest.approx(exact, abs=1e-12)
    assert penumbra.ff(baked, s1, s2, eps=0).form_factor == pytest.approx(exact, abs=1e-12)
    rel = penumbra.ff(baked, s1, s2, max_rel_error=0.02)
    assert abs(rel.form_factor - exact) <= 0.02 * exact
    ab = penumbra.ff(baked, s1, s2, max_error=1e-3)
    assert abs(ab.form_factor - exact) <= 1e-3
    e = penumbra.ff(baked, s1, s2, eps=0.05)
    assert e.stopped_by in ("eps", "exact") and 0 <= e.form_factor <= 1
    assert penumbra.ff(baked, s1, s2, eps=0.05, criterion="bound").form_factor >= 0


def test_batch_equals_single_calls_and_crossed_strings(rng):
    scene = scene_of(FAR)
    pairs = np.array([np.r_[random_facing_pair(rng)] for _ in range(200)], dtype=np.float64)
    b = penumbra.ff_batch(scene, pairs)
    assert len(b) == 200
    for row in range(0, 200, 17):
        p = pairs[row]
        assert b.form_factor[row] == penumbra.ff(scene, p[:4], p[4:]).form_factor
        assert b.form_factor[row] == pytest.approx(crossed_strings(p[:4], p[4:]), abs=1e-12)
    assert b.form_factor.dtype == np.float64 and b.clusters_visited.dtype == np.int64
    assert set(b.stopped_by.tolist()) == {"exact"}


def test_batch_from_a_cache_and_a_mapped_file(tmp_path, rng):
    rows = rng.uniform(0.1, 0.9, (200, 4)) * [1, 0.5, 1, 0.5] + [0, 0.25, 0, 0.25]
    scene = penumbra.Scene.from_arrays(rows, 0.5)
    baked = penumbra.bake(scene)
    path = tmp_path / "s.pbc"
    baked.write(path)
    cache = penumbra.Cache.open(path)
    pairs = np.tile([0, 0, 1, 0, 1, 1, 0, 1], (20, 1)).astype(np.float64)
    pairs[:, 2] += np.linspace(0, 0.5, 20)
    exact = penumbra.ff_batch(scene, pairs).form_factor
    for src in (baked, cache):
        assert np.allclose(penumbra.ff_batch(src, pairs, exact=True).form_factor, exact, atol=1e-12, rtol=0)
        t = penumbra.ff_batch(src, pairs, max_rel_error=0.01)
        assert np.all(np.abs(t.form_factor - exact) <= 0.01 * exact + 1e-15)
        same = src.query_batch(pairs, max_rel_error=0.01)
        assert np.array_equal(same.form_factor, t.form_factor)
        assert src.query(pairs[3, :4], pairs[3, 4:], max_rel_error=0.01).form_factor == t.form_factor[3]


def test_returned_arrays_are_moved_out_of_rust_not_copied():
    pairs = np.tile([0, 0, 1, 0, 1, 1, 0, 1], (4, 1)).astype(np.float64)
    b = penumbra.ff_batch(scene_of(FAR), pairs)
    # numpy owns a Rust vector through its base object: no copy was made.
    assert type(b.form_factor.base).__name__ == "PySliceContainer"
    walls = np.array([[0, 0, 1, 0], [1, 1, 0, 1]], dtype=np.float64)
    m = penumbra.matrix(penumbra.Scene.from_arrays(walls, names=["a", "b"]), exact=True)
    base = m.F.base
    while isinstance(base, np.ndarray):
        base = base.base
    assert type(base).__name__ == "PySliceContainer"


def test_help_explains_units_and_conventions():
    def words(text):
        return " ".join(text.split())

    doc = words(penumbra.ff.__doc__)
    for w in ("front", "left normal", "scene units", "Reciprocity", "[0, 1]", "no unit"):
        assert w in doc
    module = words(penumbra.__doc__)
    assert "scene units" in module and "left normal" in module and "flux per unit length" in module
