"""The exceptions penumbra raises.

Every error of the library is a ``PenumbraError``; its subclass says which stage
refused, its message is the one line the ``penumbra`` command prints after
``error:``, and ``path``, ``line`` and ``column`` say where when the error is about a
file (``step`` too, for a time step of a PV run). Bad arguments and arrays raise the builtin ``ValueError`` and ``TypeError``,
and files that cannot be read ``FileNotFoundError`` and the other ``OSError``.
"""

from __future__ import annotations

__all__ = [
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
]


class PenumbraError(Exception):
    """Base of every error of the library.

    >>> import penumbra
    >>> try:
    ...     penumbra.Cache.open(__file__)
    ... except penumbra.PenumbraError as e:
    ...     print(type(e).__name__, e.path is not None)
    CacheError True
    """

    def __init__(
        self,
        message: str,
        path: str | None = None,
        line: int | None = None,
        column: int | None = None,
        step: int | None = None,
    ) -> None:
        super().__init__(message, path, line, column, step)
        self.message = message
        self.path = path
        self.line = line
        self.column = column
        self.step = step

    def __str__(self) -> str:
        return self.message


class SceneError(PenumbraError):
    """A scene file (or View2D file) breaks a rule of its format; ``line`` and
    ``column`` say where."""


class CacheError(PenumbraError):
    """A cache file is not a cache, is damaged, or is of another format version
    (bake the scene again)."""


class BakeError(PenumbraError):
    """The bake refused a parameter or a segment; the message names it."""


class QueryError(PenumbraError):
    """A request cannot be answered (for example an S1 far too short for its distance
    to S2 in 64-bit floats)."""


class MatrixError(PenumbraError):
    """The view-factor matrix cannot be computed (no surfaces, too many, an error
    target out of range, closure refused)."""


class SolveError(PenumbraError):
    """The radiosity cannot be solved (reflectance >= 1, nothing emits, the energy
    balance does not close, a memory cap)."""


class PvError(PenumbraError):
    """Bifacial PV refused an input: an array (file or dict) or a series file breaks a
    rule of its format (``path``, ``line`` and ``column`` say where; for a dict, the
    message names the field), or a value at a time step cannot be used (``step`` is
    the 0-based step, ``line`` its line when the series came from a file), or the
    rows' geometry at a step cannot be modelled (rows that cross, a row that reaches
    the ground)."""


class HeatError(PenumbraError):
    """A thermal problem cannot be solved: a surface without a condition, a name the
    scene does not have, a value out of range, a flux no temperature gives, or
    temperatures left undetermined; the message names the surface and the fix."""


class InternalError(PenumbraError):
    """A bug in penumbra: the native code panicked. The interpreter keeps running;
    please report the input that caused it."""


class PenumbraWarning(UserWarning):
    """Something to look at, not an error: for example a scene marked as a closed
    enclosure whose matrix rows do not sum to 1."""
