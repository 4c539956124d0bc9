"""Type stubs of the native module (the public names are documented in penumbra)."""

from os import PathLike
from typing import Any, Sequence, final

import numpy as np
import numpy.typing as npt

_Segment = Sequence[float] | npt.NDArray[np.float64]
_Column = float | npt.NDArray[np.float64] | None
_Path = str | PathLike[str]

__all__ = [
    "Array",
    "Baked",
    "Cache",
    "FormFactor",
    "HIERARCHICAL_MAX_ERROR",
    "MATRIX_MAX_ERROR",
    "PartialMatrix",
    "THETA_SPAN",
    "PV_SERIES_COLUMNS",
    "STEFAN_BOLTZMANN",
    "SOLVE_TOL",
    "STOP_NAMES",
    "Scene",
    "_baked_from_bytes",
    "_cache_reopen",
    "_ff_batch",
    "_form_factor_from_state",
    "_heat",
    "_matrix",
    "_matrix_finish",
    "_partial_from_bytes",
    "matrix_partial",
    "_panic_for_tests",
    "_pv_array_from_state",
    "_pv_read_series",
    "_pv_simulate",
    "_pv_simulate_file",
    "_pv_step",
    "_scene_from_state",
    "_solve",
    "_spin_for_tests",
    "bake",
    "ff",
    "get_threads",
    "set_threads",
]

MATRIX_MAX_ERROR: float
HIERARCHICAL_MAX_ERROR: float
SOLVE_TOL: float
STOP_NAMES: list[str]
PV_SERIES_COLUMNS: list[str]
STEFAN_BOLTZMANN: float
THETA_SPAN: float

@final
class Scene:
    @staticmethod
    def from_arrays(
        segments: npt.NDArray[np.float64],
        transmittance: _Column = None,
        *,
        names: Sequence[str | None] | None = None,
        emission: _Column = None,
        reflectance: _Column = None,
        combine: Sequence[str | None] | None = None,
        enclosure: bool = False,
    ) -> Scene: ...
    @staticmethod
    def load(path: _Path) -> Scene: ...
    def to_arrays(self) -> dict[str, Any]: ...
    def to_text(self) -> str: ...
    def write(self, path: _Path) -> None: ...
    @property
    def surfaces(self) -> list[str]: ...
    @property
    def enclosure(self) -> bool: ...
    @property
    def hash(self) -> str: ...
    @property
    def source(self) -> str: ...
    def __len__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

@final
class FormFactor:
    @property
    def form_factor(self) -> float: ...
    @property
    def error_estimate(self) -> float: ...
    @property
    def error_bound(self) -> float: ...
    @property
    def correction(self) -> float: ...
    @property
    def clusters_visited(self) -> int: ...
    @property
    def clusters_approximated(self) -> int: ...
    @property
    def segments(self) -> int: ...
    @property
    def samples(self) -> int: ...
    @property
    def exact(self) -> bool: ...
    @property
    def stopped_by(self) -> str: ...
    @property
    def time_s(self) -> float: ...
    def __float__(self) -> float: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

@final
class Baked:
    def query(
        self,
        s1: _Segment,
        s2: _Segment,
        *,
        exact: bool | None = None,
        max_error: float | None = None,
        max_rel_error: float | None = None,
        eps: float | None = None,
        criterion: str = "paper",
    ) -> FormFactor: ...
    def query_batch(
        self,
        pairs: npt.NDArray[np.float64],
        *,
        exact: bool | None = None,
        max_error: float | None = None,
        max_rel_error: float | None = None,
        eps: float | None = None,
        criterion: str = "paper",
        threads: int | None = None,
    ) -> Any: ...
    def verify(self) -> None: ...
    def matches(self, scene: Scene) -> bool: ...
    @property
    def info(self) -> dict[str, Any]: ...
    def __len__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, ...]: ...
    def write(self, path: _Path) -> None: ...

@final
class Cache:
    def query(
        self,
        s1: _Segment,
        s2: _Segment,
        *,
        exact: bool | None = None,
        max_error: float | None = None,
        max_rel_error: float | None = None,
        eps: float | None = None,
        criterion: str = "paper",
    ) -> FormFactor: ...
    def query_batch(
        self,
        pairs: npt.NDArray[np.float64],
        *,
        exact: bool | None = None,
        max_error: float | None = None,
        max_rel_error: float | None = None,
        eps: float | None = None,
        criterion: str = "paper",
        threads: int | None = None,
    ) -> Any: ...
    def verify(self) -> None: ...
    def matches(self, scene: Scene) -> bool: ...
    @property
    def info(self) -> dict[str, Any]: ...
    def __len__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, ...]: ...
    @staticmethod
    def open(path: _Path) -> Cache: ...
    @property
    def path(self) -> str: ...

def ff(
    source: Scene | Baked | Cache,
    s1: _Segment,
    s2: _Segment,
    *,
    exact: bool | None = None,
    max_error: float | None = None,
    max_rel_error: float | None = None,
    eps: float | None = None,
    criterion: str = "paper",
) -> FormFactor: ...
def _ff_batch(
    source: Scene | Baked | Cache,
    pairs: npt.NDArray[np.float64],
    *,
    exact: bool | None = None,
    max_error: float | None = None,
    max_rel_error: float | None = None,
    eps: float | None = None,
    criterion: str = "paper",
    threads: int | None = None,
) -> dict[str, Any]: ...
def bake(
    scene: Scene,
    *,
    leaf_size: int | None = None,
    max_depth: int | None = None,
    n_theta: int | None = None,
    n_r: int | None = None,
    k: int | None = None,
    density_cap: float | None = None,
    r1_scales: int | None = None,
    threads: int | None = None,
) -> Baked: ...
def _matrix(
    scene: Scene,
    *,
    exact: bool = False,
    sampled: bool = False,
    max_error: float | None = None,
    enforce: str | None = None,
    threads: int | None = None,
) -> dict[str, Any]: ...
def _solve(
    scene: Scene,
    *,
    hierarchical: bool = False,
    exact: bool = False,
    sampled: bool = False,
    max_error: float | None = None,
    tol: float | None = None,
    memory_cap: int | None = None,
    threads: int | None = None,
) -> dict[str, Any]: ...
def set_threads(n: int) -> None: ...
def get_threads() -> int: ...
def _scene_from_state(text: str, hash: bytes, source: str) -> Scene: ...
def _form_factor_from_state(
    floats: tuple[float, float, float, float, float],
    counts: tuple[int, int, int, int],
    exact: bool,
    stopped_by: str,
) -> FormFactor: ...
def _baked_from_bytes(bytes: bytes) -> Baked: ...
def _cache_reopen(path: _Path, content_hash: bytes) -> Cache: ...
def _panic_for_tests(pooled: bool) -> None: ...
def _spin_for_tests(seconds: float) -> bool: ...

@final
class Array:
    @staticmethod
    def load(path: _Path) -> Array: ...
    @staticmethod
    def from_dict(d: dict[str, Any], source: str | None = None) -> Array: ...
    def to_dict(self) -> dict[str, Any]: ...
    @property
    def tracker(self) -> bool: ...
    @property
    def axis_azimuth(self) -> float: ...
    @property
    def source(self) -> str: ...
    def __len__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

def _pv_array_from_state(text: str, source: str) -> Array: ...
def _pv_simulate(
    array: Array,
    columns: dict[str, npt.NDArray[np.float64]],
    timestamps: list[str] | None = None,
    *,
    rows: list[int] | None = None,
    cells: bool = False,
    parts: bool = False,
    threads: int | None = None,
) -> dict[str, Any]: ...
def _pv_simulate_file(
    array: Array,
    path: _Path,
    *,
    rows: list[int] | None = None,
    cells: bool = False,
    parts: bool = False,
    threads: int | None = None,
) -> dict[str, Any]: ...
def _pv_read_series(array: Array, path: _Path) -> dict[str, Any]: ...
def _pv_step(
    array: Array,
    columns: dict[str, npt.NDArray[np.float64]],
    timestamps: list[str] | None = None,
) -> dict[str, Any]: ...
def _heat(
    scene: Scene,
    *,
    temperature: dict[str, float] | None = None,
    flux: dict[str, float] | None = None,
    rest_temperature: float | None = None,
    rest_flux: float | None = None,
    surroundings: float | None = None,
    exact: bool = False,
    sampled: bool = False,
    max_error: float | None = None,
    memory_cap: int | None = None,
    threads: int | None = None,
) -> dict[str, Any]: ...

@final
class PartialMatrix:
    @property
    def theta_range(self) -> tuple[float, float]: ...
    @property
    def swaps(self) -> int: ...
    @property
    def time_s(self) -> float: ...
    def __len__(self) -> int: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

def matrix_partial(
    scene: Scene, theta_lo: float, theta_hi: float, *, threads: int | None = None
) -> PartialMatrix: ...
def _matrix_finish(
    scene: Scene, partials: list[PartialMatrix], *, enforce: str | None = None
) -> dict[str, Any]: ...
def _partial_from_bytes(bytes: bytes) -> PartialMatrix: ...
