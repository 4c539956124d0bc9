"""penumbra: radiosity visibility in flatland, numpy in and out.

penumbra answers what fraction of the light leaving a segment S1 reaches a segment S2,
with a scene of other segments (opaque or semi-transparent) in between: the form
factor F(S1 → S2). It computes it exactly, or to a requested error from a baked cache
of multi-scale visibility tables (C. Soler's method), every view factor of an
enclosure at once (``matrix``), and the radiosity on top (``solve``).

Conventions (the same as the ``penumbra`` command's):

- a segment is ``(x0, y0, x1, y1)`` in scene units; any unit will do, since form
  factors do not change when everything is scaled;
- the *front* of a segment, the side that emits or receives, is the side of its left
  normal: the left of the direction from (x0, y0) to (x1, y1);
- scene segments block light from both sides, with a transmittance in [0, 1]
  (0 is opaque);
- form factors are fractions in [0, 1]; reciprocity is
  ``|S1| F(S1 → S2) = |S2| F(S2 → S1)``;
- radiosity and emission are flux per unit length; ``B = E + ρ F B``.

Long calls release the GIL, run on ``threads`` threads (``set_threads``; answers are
the same for any number), and stop on Ctrl-C with ``KeyboardInterrupt``.

>>> import numpy as np, penumbra
>>> occluders = np.array([[0.4, 0.5, 0.6, 0.5]])          # one opaque segment
>>> scene = penumbra.Scene.from_arrays(occluders)
>>> round(float(penumbra.ff(scene, (0, 0, 1, 0), (1, 1, 0, 1))), 6)
0.280625
"""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any, Sequence

import numpy as np

from . import exceptions
from ._penumbra import (
    Baked,
    Cache,
    FormFactor,
    PartialMatrix,
    Scene,
    bake,
    ff,
    get_threads,
    matrix_partial,
    set_threads,
)
from . import _penumbra as _native
from .exceptions import (
    BakeError,
    CacheError,
    InternalError,
    HeatError,
    MatrixError,
    PenumbraError,
    PenumbraWarning,
    PvError,
    QueryError,
    SceneError,
    SolveError,
)
from . import pv

__all__ = [
    "Scene",
    "Baked",
    "Cache",
    "FormFactor",
    "FormFactors",
    "ViewFactors",
    "Radiosity",
    "Heat",
    "ff",
    "ff_batch",
    "bake",
    "matrix",
    "matrix_partial",
    "matrix_from_partials",
    "PartialMatrix",
    "solve",
    "heat",
    "pv",
    "STEFAN_BOLTZMANN",
    "set_threads",
    "get_threads",
    "PenumbraError",
    "SceneError",
    "CacheError",
    "BakeError",
    "QueryError",
    "MatrixError",
    "SolveError",
    "PvError",
    "HeatError",
    "InternalError",
    "PenumbraWarning",
    "exceptions",
]

__version__ = "0.1.0"

_STOP_NAMES = np.array(_native.STOP_NAMES)

#: The Stefan–Boltzmann constant σ, W m⁻² K⁻⁴ (CODATA 2018, exact in the SI).
STEFAN_BOLTZMANN: float = _native.STEFAN_BOLTZMANN


@dataclasses.dataclass(frozen=True, eq=False)
class FormFactors:
    """The answers of ``ff_batch``, one entry per row of ``pairs``, as numpy arrays
    (owned by numpy: they were moved out of Rust, not copied).

    ``form_factor``, ``error_estimate``, ``error_bound``, ``correction`` and
    ``time_s`` are float64; ``clusters_visited``, ``clusters_approximated``,
    ``segments`` and ``samples`` int64; ``exact`` bool; ``stopped_by`` the names
    ``"exact"``, ``"eps"``, ``"target"`` or ``"rounds"`` (see ``FormFactor``).
    ``len(answers)`` is the number of rows.

    >>> import numpy as np, penumbra
    >>> scene = penumbra.Scene.from_arrays(np.array([[5.0, 5, 6, 5]]))
    >>> pairs = np.array([[0, 0, 1, 0, 1, 1, 0, 1], [0, 0, 1, 0, 1, 2, 0, 2]], dtype=float)
    >>> penumbra.ff_batch(scene, pairs).form_factor.round(6).tolist()
    [0.414214, 0.236068]
    """

    form_factor: np.ndarray
    error_estimate: np.ndarray
    error_bound: np.ndarray
    correction: np.ndarray
    clusters_visited: np.ndarray
    clusters_approximated: np.ndarray
    segments: np.ndarray
    samples: np.ndarray
    exact: np.ndarray
    stopped_by: np.ndarray
    time_s: np.ndarray

    def __len__(self) -> int:
        return len(self.form_factor)


def ff_batch(
    source: Scene | Baked | Cache,
    pairs: np.ndarray,
    *,
    exact: bool | None = None,
    max_error: float | None = None,
    max_rel_error: float | None = None,
    eps: float | None = None,
    criterion: str = "paper",
    threads: int | None = None,
) -> FormFactors:
    """Many form factors in one call: one request per row of ``pairs``.

    ``pairs`` is a C-contiguous float64 array of shape (M, 8), a row
    ``(s1.x0, s1.y0, s1.x1, s1.y1, s2.x0, s2.y0, s2.x1, s2.y1)``. ``source`` and the
    options are those of ``ff`` (see ``help(penumbra.ff)`` for the units and
    conventions); every row is asked the same. The rows are answered in parallel on
    ``threads`` threads (``None``: ``get_threads()``) with the GIL released, each on
    its own, so the answers do not depend on the number of threads. Ctrl-C stops
    the batch within a fraction of a second (``KeyboardInterrupt``).

    The whole array is checked first: a non-finite or out-of-range coordinate or a
    zero-length segment raises ``ValueError`` naming its row (and column), and
    nothing is answered; a request that fails (``QueryError``, ``CacheError``)
    names its row too.

    >>> import numpy as np, penumbra
    >>> scene = penumbra.Scene.from_arrays(np.array([[0.4, 0.5, 0.6, 0.5]]))
    >>> baked = penumbra.bake(scene)
    >>> pairs = np.tile([0, 0, 1, 0, 1, 1, 0, 1], (3, 1)).astype(float)
    >>> a = penumbra.ff_batch(baked, pairs, max_rel_error=0.01, threads=2)
    >>> len(a), bool(abs(a.form_factor - 0.280625).max() < 0.01 * 0.280625)
    (3, True)
    """
    d = _native._ff_batch(
        source,
        pairs,
        exact=exact,
        max_error=max_error,
        max_rel_error=max_rel_error,
        eps=eps,
        criterion=criterion,
        threads=threads,
    )
    d["stopped_by"] = _STOP_NAMES[d.pop("stopped_by_code")]
    return FormFactors(**d)


@dataclasses.dataclass(frozen=True, eq=False)
class ViewFactors:
    """The view factors of an enclosure (``matrix``).

    ``F[i, j]`` is the fraction of the light leaving the front of surface ``i`` that
    reaches the front of surface ``j`` (a float64 ndarray of shape (K, K), moved out
    of Rust without a copy, or a ``scipy.sparse.csr_array`` with ``sparse=True``).
    ``names`` and ``areas`` (the surfaces' lengths, scene units) are in row order
    (combined surfaces appear once, under the first member's name). ``error_estimate``
    is the per-entry estimate of ``|F - exact|`` (the rounding on the exact path).
    ``exact`` says which path ran; ``directions`` counts its sampled directions or,
    exact, its swaps; ``time_s`` is the wall-clock time.

    >>> import numpy as np, penumbra
    >>> box = np.array([[0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]], dtype=float)
    >>> m = penumbra.matrix(penumbra.Scene.from_arrays(box, names=list("abcd")), exact=True)
    >>> m.row_sums().round(12).tolist(), round(float(m.F[0, 2]), 6)
    ([1.0, 1.0, 1.0, 1.0], 0.414214)
    """

    F: Any
    names: list[str]
    areas: np.ndarray
    error_estimate: np.ndarray
    exact: bool
    directions: int
    time_s: float

    def row_sums(self) -> np.ndarray:
        """``Σ_j F[i, j]`` per surface: 1 for a closed enclosure with nothing
        absorbing inside.

        >>> import numpy as np, penumbra
        >>> two = np.array([[0, 0, 1, 0], [1, 1, 0, 1]], dtype=float)
        >>> penumbra.matrix(penumbra.Scene.from_arrays(two, names=["a", "b"])).row_sums().round(6).tolist()
        [0.414214, 0.414214]
        """
        return np.asarray(self.F.sum(axis=1)).ravel()

    def reciprocity_defect(self) -> float:
        """The largest ``|A_i F_ij − A_j F_ji|``: 0 up to rounding on the exact path.

        >>> import numpy as np, penumbra
        >>> two = np.array([[0, 0, 1, 0], [2, 1, 0, 1]], dtype=float)
        >>> bool(penumbra.matrix(penumbra.Scene.from_arrays(two, names=["a", "b"])).reciprocity_defect() < 1e-12)
        True
        """
        g = self.areas[:, None] * _dense(self.F)
        return float(np.abs(g - g.T).max())


def _dense(f: Any) -> np.ndarray:
    return f.toarray() if hasattr(f, "toarray") else np.asarray(f)


def matrix(
    scene: Scene,
    *,
    exact: bool = False,
    max_error: float | None = None,
    sampled: bool = False,
    enforce: str | None = None,
    sparse: bool = False,
    threads: int | None = None,
) -> ViewFactors:
    """Every view factor ``F[i, j]`` between the scene's surfaces (``penumbra matrix``).

    Surfaces are the rows that ``Scene.from_arrays`` got a name for (or the surfaces
    of the scene file); every other segment is an occluder. Surfaces are one-sided and
    opaque: the front (left of (x0, y0) → (x1, y1)) emits and receives, and each
    surface also blocks the others.

    - ``exact=True``: one kinetic sweep of line space, exact up to rounding
      (about E²/2 swaps for E segment ends);
    - ``max_error=E`` (default 1e-5): the sampled path doubles its directions until
      every entry's estimate is below E; by default the exact sweep runs wherever it
      is predicted to cost less (``sampled=True`` forces sampling);
    - ``enforce="reciprocity"`` or ``"closure"`` imposes the identity on the result;
    - ``sparse=True`` returns ``F`` as a ``scipy.sparse.csr_array`` (needs scipy).

    A scene marked ``enclosure=True`` whose rows do not sum to 1 within their error
    gives a ``PenumbraWarning``. Raises ``MatrixError`` (the scene's source named
    first, as the command does), ``KeyboardInterrupt`` on Ctrl-C.

    >>> import numpy as np, penumbra
    >>> walls = np.array([[0, 0, 1, 0], [1, 1, 0, 1]], dtype=float)   # facing, one apart
    >>> m = penumbra.matrix(penumbra.Scene.from_arrays(walls, names=["floor", "ceiling"]), exact=True)
    >>> m.names, round(float(m.F[0, 1]), 9)
    (['floor', 'ceiling'], 0.414213562)
    """
    d = _native._matrix(
        scene,
        exact=exact,
        sampled=sampled,
        max_error=max_error,
        enforce=enforce,
        threads=threads,
    )
    for name, total, allowed in d.pop("defects"):
        warnings.warn(
            f"{scene.source}: marked enclosure=1, but surface {name}'s row sums to "
            f"{total} (1 ± {allowed:e} allowed by its error estimate): a gap, or a "
            "surface facing out?",
            PenumbraWarning,
            stacklevel=2,
        )
    if sparse:
        try:
            import scipy.sparse
        except ImportError as e:  # pragma: no cover - scipy is in the test environment
            raise ImportError(
                "matrix(..., sparse=True) needs scipy: pip install scipy"
            ) from e
        d["F"] = scipy.sparse.csr_array(d["F"])
    return ViewFactors(**d)


def matrix_from_partials(
    scene: Scene, partials: Sequence[PartialMatrix], *, enforce: str | None = None
) -> ViewFactors:
    """The exact matrix from ``PartialMatrix`` objects of ``scene`` (``matrix_partial``)
    whose θ-ranges partition [0, π), in any order: their sums added in θ order, the
    matrix ``matrix(scene, exact=True)`` computes in one process up to rounding (a
    range that cuts one of the sweep's fixed stretches sums it in two parts);
    ``enforce`` as in ``matrix``. ``directions`` is the swaps of all the ranges,
    ``time_s`` the time of the sum.

    Raises ``MatrixError`` for partials of another scene, or ranges that leave a gap
    or overlap.

    >>> import math, numpy as np, penumbra
    >>> box = np.array([[0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]], dtype=float)
    >>> s = penumbra.Scene.from_arrays(box, names=list("abcd"))
    >>> edges = [0.0, 0.5, 2.0, math.pi]
    >>> parts = [penumbra.matrix_partial(s, lo, hi) for lo, hi in zip(edges, edges[1:])]
    >>> m = penumbra.matrix_from_partials(s, parts[::-1])
    >>> bool(abs(m.F - penumbra.matrix(s, exact=True).F).max() < 1e-12), m.row_sums().round(12).tolist()
    (True, [1.0, 1.0, 1.0, 1.0])
    """
    d = _native._matrix_finish(scene, list(partials), enforce=enforce)
    d.pop("defects")
    return ViewFactors(**d)


@dataclasses.dataclass(frozen=True, eq=False)
class Radiosity:
    """The radiosity of a scene's surfaces (``solve``), in row order of ``names``.

    ``radiosity`` B and ``irradiance`` H (flux per unit length; ``H = F B``),
    ``emission`` E and ``reflectance`` ρ as given, ``areas`` the lengths, all float64
    arrays. ``residual`` is ``max |B − E − ρ H|``; ``imbalance`` the share of the
    emitted flux left unaccounted for; ``emitted`` and ``absorbed`` the totals.
    ``details`` holds what the path reports besides (the dense path: the matrix's
    error estimate and ``error_bound``; the hierarchical one: elements, links, memory,
    ``error_estimate`` relative to the brightest non-emitter, the energy balance).

    >>> import numpy as np, penumbra
    >>> box = np.array([[0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]], dtype=float)
    >>> s = penumbra.Scene.from_arrays(box, names=list("abcd"), emission=[1.0, 0, 0, 0], reflectance=0.5)
    >>> r = penumbra.solve(s)
    >>> bool(abs(r.imbalance) < 1e-9), r.names
    (True, ['a', 'b', 'c', 'd'])
    """

    names: list[str]
    areas: np.ndarray
    emission: np.ndarray
    reflectance: np.ndarray
    radiosity: np.ndarray
    irradiance: np.ndarray
    residual: float
    imbalance: float
    emitted: float
    absorbed: float
    hierarchical: bool
    time_s: float
    details: dict


def solve(
    scene: Scene,
    *,
    hierarchical: bool = False,
    max_error: float | None = None,
    tol: float | None = None,
    exact: bool = False,
    sampled: bool = False,
    memory_cap: int | None = None,
    threads: int | None = None,
) -> Radiosity:
    """Diffuse grey radiosity ``B = E + ρ F B`` on the scene's surfaces (``penumbra solve``).

    Emission E (flux per unit length) and reflectance ρ in [0, 1) are the surfaces'
    (``Scene.from_arrays(..., emission=, reflectance=)`` or the scene file).

    - dense (default): the view-factor matrix (``exact``, ``sampled`` and
      ``max_error`` as in ``matrix``), then a direct solve up to 2000 surfaces
      (Gauss–Seidel above), refused unless the energy balance closes within ``tol``
      (default 1e-10) of the emitted flux; ``memory_cap`` (bytes, default 16 GiB)
      refuses a matrix too large;
    - ``hierarchical=True``: clustered hierarchical radiosity without the K × K
      matrix, to ``max_error`` relative to the brightest surface that does not emit
      (default 0.01), holding at most ``memory_cap`` bytes (default 4 GiB).

    Raises ``SolveError`` or ``MatrixError`` (the scene's source named first),
    ``KeyboardInterrupt`` on Ctrl-C.

    >>> import numpy as np, penumbra
    >>> walls = np.array([[0, 0, 1, 0], [1, 1, 0, 1]], dtype=float)
    >>> s = penumbra.Scene.from_arrays(walls, names=["lamp", "screen"], emission=[1.0, 0.0])
    >>> r = penumbra.solve(s, exact=True)
    >>> round(float(r.irradiance[1]), 6)                    # F(screen → lamp) · B_lamp
    0.414214
    """
    d = _native._solve(
        scene,
        hierarchical=hierarchical,
        exact=exact,
        sampled=sampled,
        max_error=max_error,
        tol=tol,
        memory_cap=memory_cap,
        threads=threads,
    )
    fields = {f.name for f in dataclasses.fields(Radiosity)} - {"details"}
    main = {k: d.pop(k) for k in list(d) if k in fields}
    return Radiosity(**main, details=d)


@dataclasses.dataclass(frozen=True, eq=False)
class Heat:
    """Temperatures and net radiative heat fluxes on a scene's surfaces (``heat``), in
    row order of ``names`` (combined surfaces once, under the first member's name).

    Per surface, float64 arrays: ``areas`` (lengths, scene units), ``emissivity``
    (ε = 1 − ρ), ``temperature`` (K: as given, or computed for a surface of given
    flux), ``flux`` (q = J − G, W/m², the net flux leaving the front: positive, the
    surface loses heat by radiation), ``radiosity`` J and ``irradiation`` G (W/m²),
    and their estimated errors ``temperature_error``, ``flux_error``,
    ``radiosity_error``, ``irradiation_error`` (the view factors' error estimates
    propagated to first order with the worst signs; 0 where given);
    ``temperature_given`` (bool: else the flux was given).

    ``surroundings``: the black body at that temperature (K) that receives what
    leaves through openings or is stopped by occluders, or ``None`` for a closed
    enclosure. ``net`` = Σ A q and ``to_surroundings`` (per unit depth: W/m for a
    scene in metres), ``imbalance`` the relative energy balance and
    ``imbalance_allowed`` what the view factors' reciprocity and the solve allow it;
    ``view_factors_exact``, ``view_factor_max_error``; ``notes``: what to know about
    the model of this scene, one sentence each.

    >>> import numpy as np, penumbra
    >>> box = np.array([[0, 0, 1, 0], [1, 0, 1, 1], [1, 1, 0, 1], [0, 1, 0, 0]], dtype=float)
    >>> s = penumbra.Scene.from_arrays(box, names=list("abcd"), enclosure=True)
    >>> h = penumbra.heat(s, temperature={"a": 400.0}, rest_flux=0.0, exact=True)
    >>> h.surroundings, h.temperature.round(6).tolist()     # adiabatic walls reach 400 K
    (None, [400.0, 400.0, 400.0, 400.0])
    """

    names: list[str]
    areas: np.ndarray
    emissivity: np.ndarray
    temperature_given: np.ndarray
    temperature: np.ndarray
    flux: np.ndarray
    radiosity: np.ndarray
    irradiation: np.ndarray
    temperature_error: np.ndarray
    flux_error: np.ndarray
    radiosity_error: np.ndarray
    irradiation_error: np.ndarray
    surroundings: float | None
    reference_temperature: float
    net: float
    to_surroundings: float
    imbalance: float
    imbalance_allowed: float
    view_factors_exact: bool
    view_factor_max_error: float
    notes: list[str]


def heat(
    scene: Scene,
    *,
    temperature: dict[str, float] | None = None,
    flux: dict[str, float] | None = None,
    rest_temperature: float | None = None,
    rest_flux: float | None = None,
    surroundings: float | None = None,
    exact: bool = False,
    max_error: float | None = None,
    sampled: bool = False,
    memory_cap: int | None = None,
    threads: int | None = None,
) -> Heat:
    """Temperatures and radiative heat fluxes by the net radiation method
    (``penumbra heat``): grey, diffuse, opaque surfaces, each with an emissivity
    ε = 1 − ρ (the scene's reflectance) and one condition, a temperature (K) or a
    net flux (W/m²).

    Per surface ``J = ε σ T⁴ + (1 − ε) G`` and
    ``G = Σ_j F_ij J_j + (1 − Σ_j F_ij) σ T_sur⁴``, ``q = J − G``, with
    σ = ``STEFAN_BOLTZMANN`` and F the view factors of ``matrix`` (``exact``,
    ``sampled`` and ``max_error`` as there).

    Conditions by surface name: ``temperature={"hot": 1000.0}`` (kelvin),
    ``flux={"wall": 0.0}`` (W/m²; 0 is a re-radiating, adiabatic wall), replacing the
    scene file's ``T=``/``q=``; ``rest_temperature=`` or ``rest_flux=`` for every
    surface left without one. ``surroundings`` (K, default the scene's, else 0):
    where what leaves through openings goes, unused for a closed enclosure. Units:
    a 2D scene is a cross-section, so ``q · A`` is a power per unit depth;
    temperatures and fluxes do not depend on the length unit. ``memory_cap`` (bytes,
    default 16 GiB) refuses a problem too large before computing it.

    Raises ``HeatError`` naming the surface and the fix (no condition, unknown
    name, value out of range, a flux no temperature gives, temperatures left
    undetermined), ``MatrixError`` for the view factors, ``KeyboardInterrupt`` on
    Ctrl-C; errors start with the scene's source.

    >>> import numpy as np, penumbra
    >>> plates = np.array([[0, 0, 1000, 0], [1000, 1, 0, 1]], dtype=float)   # 1 apart, 1000 long
    >>> s = penumbra.Scene.from_arrays(plates, names=["hot", "cold"], reflectance=[0.2, 0.5])
    >>> h = penumbra.heat(s, temperature={"hot": 1000.0, "cold": 300.0}, exact=True)
    >>> sigma = penumbra.STEFAN_BOLTZMANN
    >>> q = sigma * (1000.0**4 - 300.0**4) / (1 / 0.8 + 1 / 0.5 - 1)   # infinite plates
    >>> bool(abs(h.flux[0] - q) < 2e-3 * q)        # the plates' ends leak about 1/1000
    True
    """
    d = _native._heat(
        scene,
        temperature=temperature,
        flux=flux,
        rest_temperature=rest_temperature,
        rest_flux=rest_flux,
        surroundings=surroundings,
        exact=exact,
        sampled=sampled,
        max_error=max_error,
        memory_cap=memory_cap,
        threads=threads,
    )
    return Heat(**d)
