"""Bifacial PV through the binding, against truths written here: the sky view factors
of a lone tilted row, Hottel's crossed strings between two rows, the beam's cosine,
and the command line's own output on the bundled example."""

import json
import math
import pickle
import subprocess

import numpy as np
import pytest

import penumbra
import penumbra.pv as pv
from conftest import cli_binary


def fixed(count=1, tilt=30.0, pitch=5.0, width=2.0, height=1.5, albedo=0.0, **extra):
    d = {
        "penumbra_pv": 1,
        "rows": {"count": count, "width": width, "height": height, "pitch": pitch},
        "mounting": {"type": "fixed", "tilt": tilt, "surface_azimuth": 90},
        "ground": {"albedo": albedo},
    }
    d.update(extra)
    return pv.Array.from_dict(d)


def tracker(count=3, **rows):
    return pv.Array.from_dict({
        "penumbra_pv": 1,
        "rows": {"count": count, "width": 2.0, "height": 1.5, "gcr": 0.4, **rows},
        "mounting": {"type": "tracker"},
    })


def day(n=1, **cols):
    base = {"solar_zenith": np.full(n, 30.0), "solar_azimuth": np.full(n, 90.0),
            "dni": np.zeros(n), "dhi": np.full(n, 100.0)}
    base.update({k: np.asarray(v, dtype=float) for k, v in cols.items()})
    return base


# ---------------------------------------------------------------- view factors

@pytest.mark.parametrize("tilt", [0.0, 10.0, 30.0, 60.0, 89.0])
def test_a_lone_row_sees_the_sky_by_the_cosine_of_its_tilt(tilt):
    b = math.radians(tilt)
    s = pv.step(fixed(tilt=tilt), solar_zenith=30, solar_azimuth=90, dni=0, dhi=100)
    assert s.face_sky(0, "front") == pytest.approx((1 + math.cos(b)) / 2, abs=1e-12)
    assert s.face_sky(0, "back") == pytest.approx((1 - math.cos(b)) / 2, abs=1e-12)
    ground = np.flatnonzero(s.side == "ground")
    for face, want in (("front", (1 - math.cos(b)) / 2), ("back", (1 + math.cos(b)) / 2)):
        i = s.face(0, face)
        to_ground = (s.length[i] @ s.F[np.ix_(i, ground)].sum(axis=1)) / s.length[i].sum()
        assert to_ground == pytest.approx(want, abs=1e-12)
    # Closure: every finite surface sends everything somewhere.
    finite = ~s.infinite
    total = s.F.sum(axis=1) + s.sky + s.tubes
    assert np.all(np.abs(total[finite] - 1) < 1e-12)
    assert np.all(s.F >= 0) and np.all(s.sky >= -1e-15)


@pytest.mark.parametrize("tilt, pitch", [(30.0, 5.0), (50.0, 3.0), (15.0, 2.5)])
def test_facing_faces_of_two_rows_follow_hottels_crossed_strings(tilt, pitch):
    w, h, b = 2.0, 1.5, math.radians(tilt)
    s = pv.step(fixed(count=2, tilt=tilt, pitch=pitch, width=w, height=h),
                solar_zenith=30, solar_azimuth=90, dni=0, dhi=100)
    # Fronts face +x (surface_azimuth 90 on a north-south axis): row 0's front looks
    # at row 1's back. Ends: upper and lower of each row.
    dx, dy = w / 2 * math.cos(b), w / 2 * math.sin(b)
    a1, a2 = (-dx, h + dy), (dx, h - dy)
    b1, b2 = (pitch - dx, h + dy), (pitch + dx, h - dy)
    dist = lambda p, q: math.hypot(p[0] - q[0], p[1] - q[1])
    crossed = (dist(a1, b2) + dist(a2, b1) - dist(a1, b1) - dist(a2, b2)) / (2 * w)
    assert s.face_view_factor(0, "front", 1, "back") == pytest.approx(crossed, abs=1e-12)
    assert s.face_view_factor(1, "back", 0, "front") == pytest.approx(crossed, abs=1e-12)
    # The faces turned away from each other do not see each other.
    assert s.face_view_factor(0, "back", 1, "front") == 0.0
    assert s.face_view_factor(0, "front", 0, "back") == 0.0


def test_the_row_ends_and_the_sun_are_where_the_frame_says():
    s = pv.step(fixed(tilt=30.0, height=1.5, width=2.0), solar_zenith=30, solar_azimuth=90,
                dni=500, dhi=100)
    b = math.radians(30)
    # The end at -width/2 is the upper one for a row facing +x.
    assert np.allclose(s.row_ends[0], [[-math.cos(b), 1.5 + math.sin(b)],
                                       [math.cos(b), 1.5 - math.sin(b)]], atol=1e-12)
    # The sun in the east at 30° from the zenith: up and towards +x.
    assert s.sun == pytest.approx((math.sin(b), math.cos(b)), abs=1e-12)


# ---------------------------------------------------------------- irradiance

@pytest.mark.parametrize("tilt", [0.0, 20.0, 45.0])
def test_a_lone_row_under_an_isotropic_sky_gets_dhi_times_its_sky_view(tilt):
    b = math.radians(tilt)
    r = pv.simulate(fixed(tilt=tilt), day(3, dhi=[100.0, 250.0, 0.0]))
    dhi = np.array([100.0, 250.0, 0.0])
    assert np.allclose(r["row0_front_incident"], dhi * (1 + math.cos(b)) / 2, rtol=1e-12, atol=0)
    assert np.allclose(r["row0_back_incident"], dhi * (1 - math.cos(b)) / 2, rtol=1e-12, atol=1e-13)
    # absorbed = incident (1 − ρ − τ), reflected = incident ρ (ρ_front 0.03 by default).
    assert np.allclose(r["row0_front_absorbed"], r["row0_front_incident"] * 0.97, rtol=1e-14)
    assert np.allclose(r["row0_front_reflected"], r["row0_front_incident"] * 0.03, rtol=1e-14)


def test_the_beam_on_a_row_in_the_sun_is_dni_times_the_cosine_of_incidence():
    tilt, zenith = 25.0, np.array([10.0, 40.0, 70.0])
    r = pv.simulate(fixed(tilt=tilt), day(3, solar_zenith=zenith, dni=[800.0, 700.0, 300.0]),
                    parts=True)
    want = np.array([800.0, 700.0, 300.0]) * np.cos(np.radians(zenith - tilt))
    assert np.allclose(r["row0_front_direct"], want, rtol=1e-12)
    assert np.all(r["row0_back_direct"] == 0)
    # The parts add up to the incident light.
    parts = ["direct", "circumsolar", "horizon", "isotropic", "ground", "rows"]
    total = sum(r[f"row0_front_{p}"] for p in parts)
    assert np.allclose(total, r["row0_front_incident"], rtol=1e-12)


def test_nights_are_nan_and_flagged():
    r = pv.simulate(fixed(), day(3, solar_zenith=[30.0, 95.0, float("nan")],
                                 dni=[0.0, float("nan"), float("nan")]))
    assert r.night.tolist() == [False, True, True]
    assert not np.isnan(r["row0_front_incident"][0])
    assert np.all(np.isnan(r.table[1:]))
    assert r.stats["daylight"] == 1


def test_the_answer_has_the_same_bits_for_any_thread_count():
    rng = np.random.default_rng(7)
    n = 200
    series = day(n, solar_zenith=rng.uniform(0, 85, n), solar_azimuth=rng.uniform(0, 360, n),
                 dni=rng.uniform(0, 900, n), dhi=rng.uniform(0, 300, n),
                 tracker_theta=rng.uniform(-55, 55, n))
    one = pv.simulate(tracker(5), series, cells=True, threads=1)
    two = pv.simulate(tracker(5), series, cells=True, threads=2)
    assert list(one) == list(two)
    assert np.array_equal(one.table, two.table, equal_nan=True)


def test_the_table_is_moved_out_of_rust_and_columns_are_views_of_it():
    r = pv.simulate(tracker(3), day(4, tracker_theta=[10.0, 20.0, -30.0, 0.0]))
    base = r.table.base
    while isinstance(base, np.ndarray):
        base = base.base
    assert type(base).__name__ == "PySliceContainer"
    assert r.table.shape == (4, len(r)) and r.table.flags["C_CONTIGUOUS"]
    for c, name in enumerate(r):
        assert np.shares_memory(r[name], r.table)
        assert np.array_equal(r[name], r.table[:, c])


def test_surface_tilt_and_azimuth_give_the_same_run_as_tracker_theta():
    theta = np.array([30.0, -20.0, 0.0, 45.0])
    by_theta = pv.simulate(tracker(3), day(4, tracker_theta=theta))
    # pvlib: positive theta turns the front towards axis + 90° (east here).
    by_tilt = pv.simulate(tracker(3), day(4, surface_tilt=np.abs(theta),
                                          surface_azimuth=np.where(theta >= 0, 90.0, 270.0)))
    assert np.array_equal(by_theta.table, by_tilt.table)


def test_timestamps_as_text_datetime64_or_day_of_year_give_the_same_perez_sky():
    a = pv.Array.from_dict({"penumbra_pv": 1, "mounting": {"type": "tracker"},
                            "rows": {"count": 3, "width": 2.0, "height": 1.5, "gcr": 0.4},
                            "sky": {"model": "perez"}})
    text = np.array(["2026-01-05 10:00", "2026-06-21T12:00", "2026-12-31 15:30"])
    cols = day(3, solar_zenith=[60.0, 20.0, 70.0], dni=[600.0, 850.0, 300.0],
               tracker_theta=[-30.0, 5.0, 40.0])
    from_text = pv.simulate(a, {**cols, "timestamp": text})
    from_dt64 = pv.simulate(a, {**cols, "timestamp": text.astype("datetime64[m]")})
    # Spencer's series, written here: the extraterrestrial irradiance of each day.
    doy = np.array([5, 172, 365])
    g = 2 * np.pi * (doy - 1) / 365
    extra = 1366.1 * (1.00011 + 0.034221 * np.cos(g) + 0.00128 * np.sin(g)
                      + 0.000719 * np.cos(2 * g) + 7.7e-05 * np.sin(2 * g))
    from_extra = pv.simulate(a, {**cols, "dni_extra": extra})
    assert np.array_equal(from_text.table, from_dt64.table)
    assert np.allclose(from_text.table, from_extra.table, rtol=1e-12, atol=1e-12)
    assert from_text.timestamps[0] == "2026-01-05 10:00"


def test_a_pandas_frame_with_a_datetime_index_is_a_series():
    pd = pytest.importorskip("pandas")
    a = pv.Array.from_dict({"penumbra_pv": 1, "mounting": {"type": "tracker"},
                            "rows": {"count": 3, "width": 2.0, "height": 1.5, "gcr": 0.4},
                            "sky": {"model": "perez"}})
    index = pd.date_range("2026-03-20 08:00", periods=5, freq="2h", tz="Etc/GMT+7")
    cols = day(5, solar_zenith=[70.0, 45.0, 30.0, 45.0, 70.0],
               solar_azimuth=[100.0, 130.0, 180.0, 230.0, 260.0],
               dni=[300.0, 700.0, 850.0, 700.0, 300.0], tracker_theta=[-50.0, -25.0, 0, 25, 50])
    frame = pd.DataFrame(cols, index=index)
    from_frame = pv.simulate(a, frame)
    text = [str(t) for t in index]
    from_dict = pv.simulate(a, {**cols, "timestamp": np.array(text)})
    assert np.array_equal(from_frame.table, from_dict.table)
    out = pd.DataFrame(from_frame, index=index)
    assert list(out.columns) == list(from_frame)


def test_unknown_columns_are_ignored_with_a_warning():
    with pytest.warns(penumbra.PenumbraWarning, match="temp_air"):
        r = pv.simulate(fixed(), {**day(1), "temp_air": np.array([25.0]), "ghi": np.array([1.0])})
    assert len(r["row0_front_incident"]) == 1


def test_arrays_and_results_pickle():
    a = tracker(3)
    b = pickle.loads(pickle.dumps(a))
    assert a.to_dict() == b.to_dict() and len(b) == 3 and b.tracker
    r = pv.simulate(b, day(2, tracker_theta=[10.0, -10.0]))
    again = pickle.loads(pickle.dumps(r))
    assert np.array_equal(again["row1_back_incident"], r["row1_back_incident"])


# ---------------------------------------------------------------- the command line

def test_the_bundled_example_matches_penumbra_pv(root, tmp_path):
    binary = cli_binary()
    if binary is None:
        pytest.skip("the penumbra command is not built (scripts/test.sh builds it first)")
    array_path, series_path = root / "scenes/pv/tracker.json", root / "scenes/pv/clear-day.csv"
    out_csv, out_npy = tmp_path / "out.csv", tmp_path / "out.npy"
    subprocess.run([binary, "pv", array_path, series_path, "--parts", "--cells", "-o", out_csv,
                    "--npy", out_npy], check=True, capture_output=True)
    header = out_csv.read_text().splitlines()[0].split(",")
    cli = np.load(out_npy)
    a = pv.Array.load(array_path)
    from_file = pv.simulate(a, series_path, parts=True, cells=True)
    assert header[2:] == list(from_file)
    assert cli.shape == from_file.table.shape
    assert np.allclose(from_file.table, cli, rtol=0, atol=1e-12, equal_nan=True)
    # The arrays the reader gives, through the numpy path, and the CSV parsed here by
    # numpy (timestamps as text: the Perez sky's dates read by the binding).
    read = pv.read_series(series_path, a)
    from_arrays = pv.simulate(a, read, parts=True, cells=True)
    assert np.allclose(from_arrays.table, cli, rtol=0, atol=1e-12, equal_nan=True)
    raw = np.genfromtxt(series_path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    cols = {n: raw[n] for n in raw.dtype.names}
    from_numpy = pv.simulate(a, cols, parts=True, cells=True)
    assert np.allclose(from_numpy.table, cli, rtol=0, atol=1e-12, equal_nan=True)
    csv_night = np.array([line.split(",")[1] == "1" for line in out_csv.read_text().splitlines()[1:]])
    assert np.array_equal(from_file.night, csv_night)


# ---------------------------------------------------------------- errors

def test_a_bad_array_dict_names_the_field():
    with pytest.raises(penumbra.PvError, match=r"rows\.gcr: 1\.5 is not a ground coverage ratio") as e:
        pv.Array.from_dict({"penumbra_pv": 1, "mounting": {"type": "tracker"},
                            "rows": {"count": 3, "width": 2.0, "height": 1.5, "gcr": 1.5}})
    assert e.value.path == "<in-memory array>" and e.value.line == 1 and e.value.column > 1
    with pytest.raises(TypeError):
        pv.Array.from_dict([1, 2])


def test_a_bad_array_file_names_its_line_and_column(tmp_path):
    p = tmp_path / "a.json"
    p.write_text('{\n  "penumbra_pv": 1,\n  "mounting": {"type": "tracker"},\n'
                 '  "rows": {"count": 3, "width": 2.0, "height": 1.5, "pitch": 5, "colour": 1}\n}\n')
    with pytest.raises(penumbra.PvError) as e:
        pv.Array.load(p)
    assert e.value.path == str(p) and e.value.line == 4
    assert str(e.value).startswith(f"{p}:4:") and "colour" in str(e.value)
    with pytest.raises(FileNotFoundError):
        pv.Array.load(tmp_path / "missing.json")
    with pytest.raises(IsADirectoryError):
        pv.Array.load(tmp_path)


def test_a_bad_series_file_names_its_line(tmp_path, root):
    p = tmp_path / "s.csv"
    p.write_text("solar_zenith,solar_azimuth,dni,dhi,tracker_theta\n"
                 "30,90,800,100,10\n30,90,-5,100,10\n")
    with pytest.raises(penumbra.PvError) as e:
        pv.simulate(tracker(), p)
    assert e.value.path == str(p) and e.value.line == 3
    assert "dni" in str(e.value)
    binary = cli_binary()
    if binary is not None:
        array = tmp_path / "a.json"
        array.write_text(json.dumps(tracker().to_dict()))
        cli = subprocess.run([binary, "pv", array, p], capture_output=True, text=True)
        assert cli.returncode != 0
        assert f"error: {e.value}" in cli.stderr.splitlines()


def test_a_bad_value_at_a_step_names_the_step_the_field_and_the_time():
    cols = day(3, dni=[800.0, -1.0, 800.0])
    with pytest.raises(penumbra.PvError) as e:
        pv.simulate(fixed(), {**cols, "timestamp": np.array(["2026-06-21 10:00", "2026-06-21 11:00",
                                                             "2026-06-21 12:00"])})
    assert e.value.step == 1 and e.value.path is None
    assert "step 1: dni = -1" in str(e.value) and "(2026-06-21 11:00)" in str(e.value)


def test_a_geometry_that_fails_at_a_step_names_its_line(tmp_path):
    p = tmp_path / "s.csv"
    p.write_text("solar_zenith,solar_azimuth,dni,dhi,tracker_theta\n30,90,800,100,10\n"
                 "30,90,800,100,60\n")
    # Rows 2 m wide on axes 0.8 m high: turned 60°, their lower edges go underground.
    a = tracker(3, height=0.8)
    with pytest.raises(penumbra.PvError, match="reaches the ground") as e:
        pv.simulate(a, p)
    assert e.value.step == 1 and e.value.line == 3 and e.value.path == str(p)


@pytest.mark.parametrize("cols, exc, words", [
    ({"solar_zenith": [30.0], "solar_azimuth": [90.0], "dni": [0.0]}, ValueError, "no dhi column"),
    ({**day(2), "dni": [1.0, 2.0, 3.0]}, ValueError, "dni has 3 values for 2 steps"),
    ({**day(1), "dhi": ["lots"]}, TypeError, "series['dhi']"),
    ({**day(1), "dhi": [[1.0]]}, ValueError, "one-dimensional"),
])
def test_bad_columns(cols, exc, words):
    with pytest.raises(exc) as e:
        pv.simulate(fixed(), cols)
    assert words in str(e.value)


def test_what_a_tracker_or_the_perez_sky_needs_is_asked_for():
    with pytest.raises(penumbra.PvError, match="tracker_theta"):
        pv.simulate(tracker(), day(1))
    with pytest.raises(ValueError, match="one way"):
        pv.simulate(tracker(), day(1, tracker_theta=[0.0], surface_tilt=[0.0], surface_azimuth=[90.0]))
    with pytest.raises(ValueError, match="together"):
        pv.simulate(tracker(), day(1, surface_tilt=[10.0]))
    with pytest.raises(penumbra.PvError, match="does not face across the rows") as e:
        pv.simulate(tracker(), day(2, surface_tilt=[10.0, 10.0], surface_azimuth=[90.0, 180.0]))
    assert e.value.step == 1
    perez = pv.Array.from_dict({"penumbra_pv": 1, "mounting": {"type": "tracker"},
                                "rows": {"count": 3, "width": 2.0, "height": 1.5, "gcr": 0.4},
                                "sky": {"model": "perez"}})
    with pytest.raises(penumbra.PvError, match="extraterrestrial"):
        pv.simulate(perez, day(1, tracker_theta=[0.0]))
    with pytest.raises(penumbra.PvError, match="timestamp 'noon'") as e:
        pv.simulate(perez, {**day(1, tracker_theta=[0.0]), "timestamp": np.array(["noon"])})
    assert e.value.step == 0


def test_a_row_that_does_not_exist_and_a_night_step_are_refused():
    with pytest.raises(penumbra.PvError, match="row 7 asked for, but the array has 3 rows"):
        pv.simulate(tracker(), day(1, tracker_theta=[0.0]), rows=[7])
    with pytest.raises(ValueError, match="0-based"):
        pv.simulate(tracker(), day(1, tracker_theta=[0.0]), rows=[-1])
    with pytest.raises(ValueError, match="the sun is down"):
        pv.step(fixed(), solar_zenith=95, solar_azimuth=90, dni=0, dhi=0)
    with pytest.raises(TypeError):
        pv.simulate(42, day(1))
    with pytest.raises(TypeError):
        pv.simulate(fixed(), 42)


def test_a_long_series_gives_each_step_what_that_step_alone_gives():
    # Longer than the slices the binding runs between its Ctrl-C checks.
    rng = np.random.default_rng(11)
    n = 2600
    cols = day(n, solar_zenith=rng.uniform(0, 85, n), solar_azimuth=rng.uniform(0, 360, n),
               dni=rng.uniform(0, 900, n), dhi=rng.uniform(0, 300, n),
               tracker_theta=rng.uniform(-55, 55, n))
    a = tracker(4)
    r = pv.simulate(a, cols, rows=[1])
    assert len(r["row1_back_incident"]) == n and r.stats["daylight"] == n
    for t in (0, 1023, 1024, 2047, 2048, n - 1):
        s = pv.step(a, **{k: float(v[t]) for k, v in cols.items()})
        for face in ("front", "back"):
            i = s.face(1, face)
            mean = s.length[i] @ s.irradiance["incident"][i] / s.length[i].sum()
            assert r[f"row1_{face}_incident"][t] == pytest.approx(mean, rel=1e-12, abs=1e-12)
    cols["dni"][1900] = -3.0
    with pytest.raises(penumbra.PvError, match="step 1900: dni = -3") as e:
        pv.simulate(a, cols)
    assert e.value.step == 1900
