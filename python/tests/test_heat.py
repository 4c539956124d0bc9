"""Temperatures and heat fluxes through the binding, against closed forms written here:
two concentric convex surfaces, nearly infinite parallel plates, the isothermal
furnace, and the energy balance; and against `penumbra heat` on a scene file."""

import csv
import io
import math
import subprocess

import numpy as np
import pytest

import penumbra
from conftest import cli_binary

SIGMA = 5.670374419e-8  # CODATA 2018, W m^-2 K^-4


def polygon(n, r, phase, clockwise):
    a = phase + 2 * np.pi * np.arange(n + 1) / n
    if clockwise:
        a = a[::-1]
    p = np.column_stack([r * np.cos(a), r * np.sin(a)])
    return np.hstack([p[:-1], p[1:]])


def concentric(n=12, r1=1.0, r2=2.5, e1=0.7, e2=0.4):
    """A regular n-gon inside another, the inner facing out, the outer in; each one
    surface (its segments combined)."""
    inner = polygon(n, r1, 0.1, clockwise=True)
    outer = polygon(n, r2, 0.0, clockwise=False)
    names = [f"inner{i}" if i else "inner" for i in range(n)] + [f"outer{i}" if i else "outer" for i in range(n)]
    combine = [None if i == 0 else "inner" for i in range(n)] + [None if i == 0 else "outer" for i in range(n)]
    refl = [1 - e1] * n + [1 - e2] * n
    scene = penumbra.Scene.from_arrays(np.vstack([inner, outer]), names=names, combine=combine,
                                       reflectance=refl, enclosure=True)
    a1, a2 = 2 * n * r1 * math.sin(math.pi / n), 2 * n * r2 * math.sin(math.pi / n)
    return scene, a1, a2


def box(length, height=1.0, e=(0.8, 1.0, 0.5, 1.0)):
    walls = np.array([[0, 0, length, 0], [length, 0, length, height], [length, height, 0, height],
                      [0, height, 0, 0]], dtype=float)
    return penumbra.Scene.from_arrays(walls, names=["bottom", "right", "top", "left"],
                                      reflectance=[1 - x for x in e], enclosure=True)


@pytest.mark.parametrize("n, e1, e2", [(8, 0.7, 0.4), (24, 0.2, 0.9), (5, 1.0, 0.05)])
def test_concentric_convex_surfaces_follow_their_closed_form(n, e1, e2):
    scene, a1, a2 = concentric(n=n, e1=e1, e2=e2)
    t1, t2 = 900.0, 350.0
    h = penumbra.heat(scene, temperature={"inner": t1, "outer": t2}, exact=True)
    assert h.names == ["inner", "outer"] and h.surroundings is None
    assert h.areas == pytest.approx([a1, a2], rel=1e-14)
    # The inner surface is convex and sees only the outer: F12 = 1, F21 = A1/A2.
    q1 = SIGMA * (t1**4 - t2**4) / (1 / e1 + (a1 / a2) * (1 / e2 - 1))
    assert h.flux[0] == pytest.approx(q1, rel=1e-10)
    # Energy balance of a closed enclosure: what one loses the other gains.
    assert h.flux[1] * a2 == pytest.approx(-q1 * a1, rel=1e-10)
    assert abs(h.net) <= 1e-10 * a1 * abs(q1)
    assert abs(h.imbalance) <= h.imbalance_allowed
    assert h.emissivity == pytest.approx([e1, e2], rel=1e-14)
    assert h.temperature.tolist() == [t1, t2] and h.temperature_given.tolist() == [True, True]


def test_a_given_flux_gives_the_closed_form_temperature():
    scene, a1, a2 = concentric(n=16, e1=0.6, e2=0.3)
    q1, t2 = 20000.0, 300.0
    h = penumbra.heat(scene, flux={"inner": q1}, temperature={"outer": t2}, exact=True)
    t1 = ((t2**4 * SIGMA + q1 * (1 / 0.6 + (a1 / a2) * (1 / 0.3 - 1))) / SIGMA) ** 0.25
    assert h.temperature[0] == pytest.approx(t1, rel=1e-10)
    assert h.flux[0] == q1 and h.temperature_given.tolist() == [False, True]
    assert h.temperature_error[0] >= 0


def test_a_long_thin_box_approaches_two_infinite_plates():
    length = 1000.0
    h = penumbra.heat(box(length), temperature={"bottom": 1000.0, "top": 300.0},
                      rest_flux=0.0, exact=True)
    plates = SIGMA * (1000.0**4 - 300.0**4) / (1 / 0.8 + 1 / 0.5 - 1)
    # The re-radiating ends (1 of 1000 of the length each) change the exchange by
    # about their share of the perimeter.
    assert h.flux[0] == pytest.approx(plates, rel=2e-3)
    assert h.flux[0] != plates
    assert h.flux[1] == 0.0 and h.flux[3] == 0.0
    # Balance: the adiabatic ends pass on what they get; bottom loses what top gains.
    assert h.flux[2] * length == pytest.approx(-h.flux[0] * length, rel=1e-9)
    # The ends settle between the plates' temperatures.
    assert 300.0 < h.temperature[1] < 1000.0 and h.temperature[1] == pytest.approx(h.temperature[3], rel=1e-9)


def test_open_plates_lose_to_the_surroundings_what_the_balance_says():
    plates = np.array([[0, 0, 10, 0], [10, 1, 0, 1]], dtype=float)
    s = penumbra.Scene.from_arrays(plates, names=["hot", "cold"], reflectance=[0.2, 0.5])
    h = penumbra.heat(s, temperature={"hot": 800.0, "cold": 400.0}, surroundings=293.15, exact=True)
    assert h.surroundings == 293.15
    scale = np.sum(h.areas * np.abs(h.flux)) + abs(h.to_surroundings)
    assert abs(h.net - h.to_surroundings) <= (h.imbalance_allowed + 1e-12) * scale
    assert h.net == pytest.approx(float(np.sum(h.areas * h.flux)), rel=1e-12)
    assert h.to_surroundings > 0  # both plates are hotter than the surroundings


def test_an_isothermal_furnace_exchanges_nothing():
    walls = np.array([[0, 0, 3, 0], [3, 0, 3, 2], [3, 2, 0, 2], [0, 2, 0, 0]], dtype=float)
    blocker = np.array([[1.0, 0.7, 1.8, 1.1]])
    s = penumbra.Scene.from_arrays(np.vstack([walls, blocker]), names=list("abcd") + [None],
                                   reflectance=[0.1, 0.5, 0.9, 0.3, 0.0])
    t = 640.0
    h = penumbra.heat(s, rest_temperature=t, surroundings=t, exact=True)
    eb = SIGMA * t**4
    assert np.all(np.abs(h.flux) <= 1e-12 * eb)
    assert np.allclose(h.radiosity, eb, rtol=1e-12) and np.allclose(h.irradiation, eb, rtol=1e-12)


def test_the_same_bits_for_any_thread_count():
    scene, _, _ = concentric(n=10)
    one = penumbra.heat(scene, temperature={"inner": 500.0, "outer": 300.0}, exact=True, threads=1)
    two = penumbra.heat(scene, temperature={"inner": 500.0, "outer": 300.0}, exact=True, threads=2)
    assert np.array_equal(one.flux, two.flux) and np.array_equal(one.radiosity, two.radiosity)


def test_scenes_with_conditions_and_answers_pickle(tmp_path):
    import pickle

    p = tmp_path / "d.scene"
    p.write_text("#penumbra-scene 2\nsurroundings=300\n0 0 4 0 name=floor T=600\n4 1 0 1 name=top q=0\n")
    s = penumbra.Scene.load(p)
    h = penumbra.heat(s, exact=True)
    again = penumbra.heat(pickle.loads(pickle.dumps(s)), exact=True)
    assert np.array_equal(h.temperature, again.temperature) and again.surroundings == 300.0
    assert np.array_equal(pickle.loads(pickle.dumps(h)).flux, h.flux)


def test_arrays_are_moved_out_of_rust():
    h = penumbra.heat(box(4.0), rest_temperature=300.0, exact=True)
    assert type(h.flux.base).__name__ == "PySliceContainer"


def test_a_scene_file_with_conditions_matches_penumbra_heat(tmp_path):
    p = tmp_path / "duct.scene"
    p.write_text("#penumbra-scene 2\n"
                 "0 0 4 0 name=floor emissivity=0.9 T=600\n"
                 "4 0 4 1 name=right emissivity=0.5 q=0\n"
                 "4 1 0 1 name=ceiling emissivity=0.3 T=350\n"
                 "0 1 0 0 name=left emissivity=0.5 q=0\n"
                 "1.5 0.4 2.5 0.6 0.25\n")
    h = penumbra.heat(penumbra.Scene.load(p), surroundings=300.0, exact=True)
    assert h.temperature[0] == 600.0 and h.flux[1] == 0.0
    binary = cli_binary()
    if binary is None:
        pytest.skip("the penumbra command is not built (scripts/test.sh builds it first)")
    out = subprocess.run([binary, "heat", p, "--exact", "--surroundings", "300"],
                         capture_output=True, text=True, check=True)
    rows = list(csv.DictReader(io.StringIO(out.stdout)))
    assert [r["surface"] for r in rows] == h.names
    for k in ("temperature", "flux", "radiosity", "irradiation"):
        cli = np.array([float(r[k]) for r in rows])
        assert np.allclose(getattr(h, k), cli, rtol=1e-12, atol=0), k


# ---------------------------------------------------------------- errors

def test_errors_name_the_surface_and_the_fix():
    s = box(2.0)
    with pytest.raises(penumbra.HeatError, match="no surface named 'nope'") as e:
        penumbra.heat(s, temperature={"nope": 300.0}, rest_flux=0.0)
    assert str(e.value).startswith("<in-memory scene>: ")
    with pytest.raises(penumbra.HeatError, match=r"surface 2 \(right\) has no thermal condition"):
        penumbra.heat(s, temperature={"bottom": 300.0, "top": 300.0, "left": 300.0})
    with pytest.raises(penumbra.HeatError, match="outside"):
        penumbra.heat(s, temperature={"bottom": -5.0}, rest_flux=0.0)
    with pytest.raises(penumbra.HeatError, match="given a condition twice"):
        penumbra.heat(s, temperature={"bottom": 300.0}, flux={"bottom": 0.0}, rest_flux=0.0)
    with pytest.raises(penumbra.HeatError, match="no surface has a temperature"):
        penumbra.heat(s, rest_flux=0.0)
    with pytest.raises(penumbra.HeatError, match="no temperature gives"):
        penumbra.heat(s, temperature={"top": 300.0}, flux={"bottom": -1e9}, rest_flux=0.0, exact=True)
    with pytest.raises(penumbra.HeatError, match="memory cap"):
        penumbra.heat(s, rest_temperature=300.0, memory_cap=10)
    scene, _, _ = concentric(n=4)
    with pytest.raises(penumbra.HeatError, match="combined into 'inner'"):
        penumbra.heat(scene, temperature={"inner2": 300.0}, rest_temperature=300.0)
    occluders = penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0]]))
    with pytest.raises(penumbra.HeatError, match="no surfaces"):
        penumbra.heat(occluders, rest_temperature=300.0)


def test_bad_arguments_are_value_and_type_errors():
    s = box(2.0)
    with pytest.raises(ValueError, match="not both"):
        penumbra.heat(s, rest_temperature=300.0, rest_flux=0.0)
    with pytest.raises(ValueError, match="max_error"):
        penumbra.heat(s, rest_temperature=300.0, exact=True, max_error=1e-3)
    with pytest.raises(TypeError, match="names must be str"):
        penumbra.heat(s, temperature={1: 300.0}, rest_flux=0.0)
    with pytest.raises(TypeError, match="must be a number"):
        penumbra.heat(s, temperature={"bottom": "hot"}, rest_flux=0.0)
    with pytest.raises(TypeError):
        penumbra.heat(s, temperature=[("bottom", 300.0)], rest_flux=0.0)
