"""Bifacial photovoltaics: the irradiance on both faces of rows of modules, over a time
series (``penumbra pv``).

A PV array is seen in its cross-section: rows long enough for their ends not to
matter are two-sided plates over a ground (flat, sloped or a polyline; without end,
or cut at given ``x`` as pvfactors cuts it), under an isotropic or Perez sky. The beam
shadows and every view factor between rows, ground and sky are computed exactly, and
the reflections between them solved, at every step.

Conventions (formats/pv.md in the repository): ``x`` runs across the rows towards
the azimuth ``axis_azimuth + 90°`` (east for a north–south axis), ``y`` is up,
lengths in metres, angles in degrees, irradiance in W/m². A row's front faces up
when it is flat; ``tracker_theta`` has pvlib's sign (positive turns the front
towards ``axis_azimuth + 90°``). Solar azimuth is clockwise from north.

- ``Array``: the array, from a JSON file (``Array.load``) or a dict
  (``Array.from_dict``) with the content of formats/pv.md §2.
- ``simulate(array, series)``: the whole series in one call, in parallel with the
  GIL released; ``series`` is a series file (CSV, read as ``penumbra pv`` reads it),
  a dict of numpy arrays, or a pandas DataFrame, with the column names of the file
  format: ``solar_zenith``, ``solar_azimuth``, ``dni``, ``dhi`` (required), and
  ``tracker_theta`` (or ``surface_tilt`` and ``surface_azimuth``) for trackers,
  ``timestamp`` (or a DataFrame's DatetimeIndex) or ``dni_extra`` for the Perez
  sky, ``albedo`` per step, ``ghi`` (read, not used).
- ``step(array, ...)``: one step with every surface, the view-factor matrix, the
  view factors to the sky and the irradiance parts.
- ``read_series(path, array)``: a series file as a dict of numpy arrays.

A step whose ``solar_zenith`` is NaN or at least 90 (or whose ``solar_azimuth`` is
NaN) is a night: it is not computed and its values are NaN. Refused inputs raise
``PvError`` naming the step (and its line and timestamp, for a file) and the field.

>>> import numpy as np, penumbra.pv
>>> array = penumbra.pv.Array.from_dict({"penumbra_pv": 1,
...     "rows": {"count": 1, "width": 2.0, "height": 1.0, "pitch": 5.0},
...     "mounting": {"type": "fixed", "tilt": 30, "surface_azimuth": 90},
...     "ground": {"albedo": 0.0}})
>>> r = penumbra.pv.simulate(array, {"solar_zenith": np.array([30.0, 95.0]),
...     "solar_azimuth": np.array([180.0, 0.0]), "dni": np.array([0.0, 0.0]),
...     "dhi": np.array([100.0, 0.0])})
>>> r["row0_front_incident"].round(6).tolist()      # 100 (1 + cos 30°)/2, then a night
[93.30127, nan]
"""

from __future__ import annotations

import os
import warnings
from typing import Any, Mapping

import numpy as np

from . import _penumbra as _native
from ._penumbra import Array
from .exceptions import PenumbraWarning, PvError

__all__ = ["Array", "Results", "Step", "simulate", "step", "read_series", "SERIES_COLUMNS"]

#: The columns a series may have (formats/pv.md T-HEADER).
SERIES_COLUMNS: tuple[str, ...] = tuple(_native.PV_SERIES_COLUMNS)

_NUMERIC = tuple(c for c in SERIES_COLUMNS if c != "timestamp")


class Results(dict):
    """The table of ``simulate``: a dict from column name to a float64 array, one
    value per step (NaN at night), in the order of formats/pv.md §4:
    ``row{R}_{front|back}[_cell{C}]_{incident|absorbed|reflected}`` and, with
    ``parts=True``, ``direct``, ``circumsolar``, ``horizon``, ``isotropic``,
    ``ground`` and ``rows`` (where the incident light comes from). ``absorbed`` is
    incident × (1 − reflectance − transmittance), ``reflected`` incident ×
    reflectance.

    The values were computed in Rust into one table, moved into numpy without a copy:
    ``table`` (steps × columns, float64, C order); each column of the dict is a view
    of it. ``night`` (bool per step), ``timestamps`` (as given, or ``None``),
    ``stats`` (daylight steps, surfaces, sweep swaps, seconds). ``pandas.DataFrame(r)``
    makes a frame of it.
    """

    table: np.ndarray
    night: np.ndarray
    timestamps: list[str] | None
    stats: dict


def _results(d: dict, timestamps: list[str] | None) -> Results:
    table = d["table"]
    r = Results((name, table[:, c]) for c, name in enumerate(d["names"]))
    r.table = table
    r.night = d["night"]
    r.timestamps = timestamps
    r.stats = d["stats"]
    return r


def _as_array(x: Any) -> Array:
    if isinstance(x, Array):
        return x
    if isinstance(x, Mapping):
        return Array.from_dict(dict(x))
    if isinstance(x, (str, os.PathLike)):
        return Array.load(x)
    raise TypeError(
        f"array must be a penumbra.pv.Array, a dict or a path, not {type(x).__name__}"
    )


def _float_column(name: str, values: Any) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise TypeError(f"series[{name!r}]: not numbers ({e})") from None
    if a.ndim != 1:
        raise ValueError(f"series[{name!r}] must be one-dimensional, not of shape {a.shape}")
    return np.ascontiguousarray(a)


def _timestamps(values: Any) -> tuple[list[str], np.ndarray | None]:
    """The timestamps as text (for messages) and, for dates numpy or pandas know, the
    day of the year of each (1 on 1 January, the date as written)."""
    day = getattr(values, "day_of_year", None)  # a pandas DatetimeIndex
    if day is None and hasattr(values, "dt"):  # a pandas Series of datetimes
        day = getattr(values.dt, "day_of_year", None)
    if day is not None:
        text = [str(t) for t in values]
        return text, np.ascontiguousarray(np.asarray(day, dtype=np.float64))
    a = np.asarray(values)
    if a.ndim != 1:
        raise ValueError(f"series['timestamp'] must be one-dimensional, not of shape {a.shape}")
    if np.issubdtype(a.dtype, np.datetime64):
        days = a.astype("datetime64[D]")
        doy = (days - days.astype("datetime64[Y]")).astype(np.int64) + 1
        return [str(t) for t in np.datetime_as_string(a)], doy.astype(np.float64)
    return [str(t) for t in a], None


def _columns(series: Any) -> tuple[dict, list[str] | None]:
    """The series' columns (float64 arrays) and timestamps, from a dict or a DataFrame."""
    frame = hasattr(series, "columns") and hasattr(series, "index")
    if frame:
        names = [str(c) for c in series.columns]
        get = {str(c): series[c] for c in series.columns}
    elif isinstance(series, Mapping):
        names = [str(c) for c in series]
        get = {str(k): v for k, v in series.items()}
    else:
        raise TypeError(
            "series must be a path to a series file, a dict of arrays or a pandas "
            f"DataFrame, not {type(series).__name__}"
        )
    if "" in get and "timestamp" not in get:  # pandas writes its index unnamed
        get["timestamp"] = get.pop("")
        names = ["timestamp" if n == "" else n for n in names]
    ignored = [n for n in names if n not in SERIES_COLUMNS]
    if ignored:
        warnings.warn(
            f"ignoring series columns {', '.join(ignored)} (known: {', '.join(SERIES_COLUMNS)})",
            PenumbraWarning,
            stacklevel=3,
        )
    cols = {n: _float_column(n, get[n]) for n in _NUMERIC if n in get and n != "ghi"}
    stamps: list[str] | None = None
    source = get.get("timestamp")
    if source is None and frame and hasattr(series.index, "day_of_year"):
        source = series.index
    if source is not None:
        stamps, doy = _timestamps(source)
        if doy is not None:
            cols["day_of_year"] = doy
    return cols, stamps


def simulate(
    array: Array | Mapping | str | os.PathLike,
    series: Mapping | Any | str | os.PathLike,
    *,
    rows: list[int] | None = None,
    cells: bool = False,
    parts: bool = False,
    threads: int | None = None,
) -> Results:
    """The irradiance on every row's front and back at every step of ``series``.

    ``array``: an ``Array``, a dict (its content) or the path of an array file.
    ``series``: the path of a series file (CSV, formats/pv.md §3, read exactly as
    ``penumbra pv`` reads it, errors at their line), or a dict of one-dimensional
    arrays or a pandas DataFrame with the file's column names (numbers are converted
    to float64; NaN is a missing value; a DataFrame's DatetimeIndex gives the
    timestamps; other columns are ignored with a ``PenumbraWarning``). ``rows``: the
    rows to report (0-based; default all), ``cells``: each cell of each face too,
    ``parts``: the parts of the incident light too. Steps run in parallel on
    ``threads`` threads with the GIL released, and the answer has the same bits for
    any number. Ctrl-C stops it (``KeyboardInterrupt``).

    Returns ``Results``, a dict of column name → float64 array (W/m², NaN at night).

    Raises ``PvError`` for an input that breaks a rule of the formats, a value that
    cannot be used at a step where the sun is up (``step`` says which, and the
    message names the field and the timestamp), or a geometry that cannot be
    modelled; ``ValueError`` for columns of different lengths or a required column
    missing.

    >>> import numpy as np, penumbra.pv
    >>> r = penumbra.pv.simulate({"penumbra_pv": 1, "mounting": {"type": "tracker"},
    ...         "rows": {"count": 3, "width": 2.0, "height": 1.5, "gcr": 0.4}},
    ...     {"solar_zenith": [40.0], "solar_azimuth": [120.0], "dni": [800.0],
    ...      "dhi": [100.0], "tracker_theta": [-35.0]}, rows=[1])
    >>> sorted(r), bool(r["row1_front_incident"][0] > r["row1_back_incident"][0] > 0)
    (['row1_back_absorbed', 'row1_back_incident', 'row1_back_reflected', 'row1_front_absorbed', 'row1_front_incident', 'row1_front_reflected'], True)
    """
    a = _as_array(array)
    if rows is not None:
        rows = [int(i) for i in rows]
        if any(i < 0 for i in rows):
            raise ValueError(f"rows are 0-based row numbers, not {rows}")
    if isinstance(series, (str, os.PathLike)):
        d = _native._pv_simulate_file(a, series, rows=rows, cells=cells, parts=parts, threads=threads)
        if d["ignored"]:
            warnings.warn(
                f"{os.fspath(series)}: ignoring columns {', '.join(d['ignored'])} "
                f"(known: {', '.join(SERIES_COLUMNS)})",
                PenumbraWarning,
                stacklevel=2,
            )
        return _results(d, d["timestamps"])
    cols, stamps = _columns(series)
    d = _native._pv_simulate(a, cols, stamps, rows=rows, cells=cells, parts=parts, threads=threads)
    return _results(d, stamps)


def read_series(path: str | os.PathLike, array: Array | Mapping | str | os.PathLike) -> dict:
    """A series file (formats/pv.md §3) read for ``array`` as ``penumbra pv`` reads it:
    a dict of float64 arrays (``solar_zenith``, ``solar_azimuth``, ``dni``, ``dhi``,
    and ``dni_extra``, ``tracker_theta``, ``albedo`` when the array needs or the file
    gives them; a tracker's ``surface_tilt`` and ``surface_azimuth`` come out as
    ``tracker_theta``) and ``timestamp`` (a list of str). ``simulate(array, read_series(path, array))`` gives what
    ``simulate(array, path)`` gives. Raises ``PvError`` at the line and column of a
    refusal."""
    d = _native._pv_read_series(_as_array(array), path)
    return d


class Step:
    """One solved step (``step``): its surfaces, view factors and irradiance.

    Surfaces are the pieces of the rows' faces (row by row, front then back, cut where
    the light on them changes) and then of the ground from ``−x`` to ``+x`` (the two
    outermost pieces half-lines when the ground has no end). Per surface, numpy
    arrays: ``row``, ``cell`` (−1 on the ground), ``side`` (``"front"``, ``"back"``
    or ``"ground"``), ``a`` and ``b`` (its ends, shape (n, 2); for a half-line ``b``
    is its unit direction), ``infinite``, ``length`` (m, ``inf`` for a half-line),
    ``normal``, ``beam`` (the fraction of the beam that reaches it), ``reflectance``,
    ``transmittance``.

    ``F[i, j]``: the view factor from surface ``i`` to ``j`` (the fraction of what
    leaves ``i``'s face that reaches ``j``'s first; shape (n, n)); ``sky[i]`` and
    ``tubes[i]``: to the sky and to the torque tubes. ``irradiance``: a dict of
    arrays (W/m²) ``incident``, ``direct``, ``circumsolar``, ``horizon``,
    ``isotropic``, ``ground``, ``rows``. ``row_ends`` (rows, 2, 2): each row's ends;
    ``sun``: the unit direction towards the sun in the cross-section.
    """

    def __init__(self, d: dict) -> None:
        self.row: np.ndarray = d["row"]
        self.side: np.ndarray = np.array(d["side"])
        self.cell: np.ndarray = d["cell"]
        self.a: np.ndarray = d["a"]
        self.b: np.ndarray = d["b"]
        self.normal: np.ndarray = d["normal"]
        self.infinite: np.ndarray = d["infinite"]
        self.length: np.ndarray = d["length"]
        self.beam: np.ndarray = d["beam"]
        self.reflectance: np.ndarray = d["reflectance"]
        self.transmittance: np.ndarray = d["transmittance"]
        self.F: np.ndarray = d["F"]
        self.sky: np.ndarray = d["sky"]
        self.tubes: np.ndarray = d["tubes"]
        self.irradiance: dict[str, np.ndarray] = d["irradiance"]
        self.row_ends: np.ndarray = d["row_ends"]
        self.sun: tuple[float, float] | None = d["sun"]

    def __len__(self) -> int:
        return len(self.length)

    def face(self, row: int, side: str) -> np.ndarray:
        """The indices of the surfaces of one row's face (``side`` ``"front"`` or
        ``"back"``)."""
        if side not in ("front", "back"):
            raise ValueError(f'side must be "front" or "back", not {side!r}')
        return np.flatnonzero((self.row == row) & (self.side == side))

    def face_view_factor(self, row: int, side: str, to_row: int, to_side: str) -> float:
        """The view factor from one row's face to another's: the length-weighted mean
        over the first face's pieces of what they send to the second's."""
        i, j = self.face(row, side), self.face(to_row, to_side)
        w = self.length[i]
        return float(w @ self.F[np.ix_(i, j)].sum(axis=1) / w.sum())

    def face_sky(self, row: int, side: str) -> float:
        """The view factor from one row's face to the sky (length-weighted)."""
        i = self.face(row, side)
        w = self.length[i]
        return float(w @ self.sky[i] / w.sum())

    def __repr__(self) -> str:
        return f"Step({len(self)} surfaces, {len(self.row_ends)} rows)"


def step(
    array: Array | Mapping | str | os.PathLike,
    *,
    solar_zenith: float,
    solar_azimuth: float,
    dni: float,
    dhi: float,
    tracker_theta: float | None = None,
    surface_tilt: float | None = None,
    surface_azimuth: float | None = None,
    albedo: float | None = None,
    dni_extra: float | None = None,
    timestamp: Any = None,
) -> Step:
    """One daylight step of ``simulate``, with everything it computes: every surface,
    the view factors between them and to the sky, the irradiance and its parts
    (see ``Step``). The values are those of one row of a series (same names, units
    and rules); a night step is refused (``ValueError``).

    >>> import math, penumbra.pv
    >>> a = penumbra.pv.Array.from_dict({"penumbra_pv": 1,
    ...     "rows": {"count": 1, "width": 2.0, "height": 1.5, "pitch": 5.0},
    ...     "mounting": {"type": "fixed", "tilt": 20, "surface_azimuth": 90}})
    >>> s = penumbra.pv.step(a, solar_zenith=30, solar_azimuth=90, dni=0, dhi=100)
    >>> round(s.face_sky(0, "front"), 12) == round((1 + math.cos(math.radians(20))) / 2, 12)
    True
    """
    given = {
        "solar_zenith": solar_zenith,
        "solar_azimuth": solar_azimuth,
        "dni": dni,
        "dhi": dhi,
        "tracker_theta": tracker_theta,
        "surface_tilt": surface_tilt,
        "surface_azimuth": surface_azimuth,
        "albedo": albedo,
        "dni_extra": dni_extra,
    }
    series: dict[str, Any] = {k: [v] for k, v in given.items() if v is not None}
    if timestamp is not None:
        series["timestamp"] = np.asarray([timestamp]) if not isinstance(timestamp, str) else [timestamp]
    cols, stamps = _columns(series)
    return Step(_native._pv_step(_as_array(array), cols, stamps))
