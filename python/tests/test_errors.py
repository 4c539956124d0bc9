"""Every error path: bad arrays and arguments, bad files, library refusals, panics."""

import pickle
import subprocess

import numpy as np
import pytest

import penumbra
from conftest import cli_binary

ONE = np.array([[0.0, 0.0, 1.0, 0.0]])
PAIR = np.array([[0, 0, 1, 0, 1, 1, 0, 1]], dtype=np.float64)


# ---------------------------------------------------------------- arrays

@pytest.mark.parametrize(
    "value, exc, words",
    [
        ([[0.0, 0, 1, 0]], TypeError, "numpy array"),
        (np.array([[0, 0, 1, 0]]), TypeError, "dtype float64"),
        (np.zeros((2, 3)), ValueError, "shape (M, 4)"),
        (np.zeros(4), ValueError, "shape (M, 4)"),
        (np.asfortranarray(np.arange(8.0).reshape(2, 4)), ValueError, "C-contiguous"),
        (np.arange(16.0).reshape(2, 8)[:, ::2], ValueError, "C-contiguous"),
        (np.zeros((0, 4)), ValueError, "empty"),
    ],
)
def test_bad_segment_arrays(value, exc, words):
    with pytest.raises(exc, match=None) as e:
        penumbra.Scene.from_arrays(value)
    assert words in str(e.value)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 2e150])
def test_a_bad_value_names_its_row_and_column(bad):
    rows = np.array([[0.0, 0, 1, 0], [0, 1, 1, 1], [2, 2, 3, 3]])
    rows[2, 1] = bad
    with pytest.raises(ValueError, match=r"segments\[2, 1\] \(y0\)"):
        penumbra.Scene.from_arrays(rows)


def test_bad_rows_of_a_scene():
    with pytest.raises(ValueError, match=r"segments\[1\]: zero-length"):
        penumbra.Scene.from_arrays(np.array([[0.0, 0, 1, 0], [2, 2, 2, 2]]))
    with pytest.raises(ValueError, match=r"segments\[0\]: the transmittance"):
        penumbra.Scene.from_arrays(ONE, 1.5)
    with pytest.raises(ValueError, match=r"transmittance\[1\] is nan"):
        penumbra.Scene.from_arrays(np.vstack([ONE, ONE + 1]), np.array([0.5, np.nan]))
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        penumbra.Scene.from_arrays(np.vstack([ONE, ONE + 1]), np.zeros(3))
    with pytest.raises(TypeError, match="dtype float64"):
        penumbra.Scene.from_arrays(ONE, np.zeros(1, dtype=np.float32))


def test_bad_surfaces():
    two = np.vstack([ONE, ONE + 1])
    with pytest.raises(ValueError, match="one per segment"):
        penumbra.Scene.from_arrays(two, names=["a"])
    with pytest.raises(TypeError, match="not a str"):
        penumbra.Scene.from_arrays(two, names="ab")
    with pytest.raises(ValueError, match=r"emission\[1\] is 2 but row 1 is not a surface"):
        penumbra.Scene.from_arrays(two, names=["a", None], emission=np.array([0.0, 2.0]))
    with pytest.raises(ValueError, match=r"segments\[1\]:.*a"):
        penumbra.Scene.from_arrays(two, names=["a", "a"])
    with pytest.raises(ValueError, match=r"segments\[1\]: combine=zz"):
        penumbra.Scene.from_arrays(two, names=["a", "b"], combine=[None, "zz"])
    with pytest.raises(ValueError, match=r"segments\[0\]:.*reflectance"):
        penumbra.Scene.from_arrays(two, names=["a", "b"], reflectance=1.0)


def test_bad_pairs():
    scene = penumbra.Scene.from_arrays(ONE + 5)
    bad = PAIR.copy()
    bad[0, 6] = np.nan
    with pytest.raises(ValueError, match=r"pairs\[0, 6\] \(s2.x1\)"):
        penumbra.ff_batch(scene, bad)
    with pytest.raises(ValueError, match=r"shape \(M, 8\)"):
        penumbra.ff_batch(scene, PAIR[:, :7].copy())
    with pytest.raises(TypeError, match="dtype float64"):
        penumbra.ff_batch(scene, PAIR.astype(np.int64))
    with pytest.raises(ValueError, match="C-contiguous"):
        penumbra.ff_batch(scene, np.asfortranarray(np.vstack([PAIR, PAIR])))
    zero = np.vstack([PAIR, PAIR])
    zero[1, 4:6] = zero[1, 6:8]
    with pytest.raises(ValueError, match=r"pairs\[1\]: S2 has zero length"):
        penumbra.ff_batch(scene, zero)
    with pytest.raises(TypeError, match="a Scene, a Baked or a Cache"):
        penumbra.ff_batch("scene.scene", PAIR)


def test_bad_segments_and_options_of_ff():
    scene = penumbra.Scene.from_arrays(ONE + 5)
    with pytest.raises(ValueError, match=r"s1\[2\] \(x1\) is nan"):
        penumbra.ff(scene, (0, 0, float("nan"), 0), (1, 1, 0, 1))
    with pytest.raises(ValueError, match="s2 has zero length"):
        penumbra.ff(scene, (0, 0, 1, 0), (1, 1, 1, 1))
    with pytest.raises(TypeError, match="four numbers"):
        penumbra.ff(scene, (0, 0, 1), (1, 1, 0, 1))
    with pytest.raises(ValueError, match="at most one"):
        penumbra.ff(scene, (0, 0, 1, 0), (1, 1, 0, 1), max_error=1e-3, eps=0.1)
    with pytest.raises(ValueError, match="needs the bake's tables"):
        penumbra.ff(scene, (0, 0, 1, 0), (1, 1, 0, 1), max_error=1e-3)
    baked = penumbra.bake(scene)
    with pytest.raises(ValueError, match="not a finite number >= 0"):
        penumbra.ff(baked, (0, 0, 1, 0), (1, 1, 0, 1), eps=-1)
    with pytest.raises(ValueError, match="not a finite number > 0"):
        penumbra.ff(baked, (0, 0, 1, 0), (1, 1, 0, 1), max_rel_error=0)
    with pytest.raises(ValueError, match="criterion"):
        penumbra.ff(baked, (0, 0, 1, 0), (1, 1, 0, 1), eps=0.1, criterion="paperr")
    with pytest.raises(ValueError, match="exact=False needs"):
        penumbra.ff(baked, (0, 0, 1, 0), (1, 1, 0, 1), exact=False)


def test_a_request_f64_cannot_compute_is_a_query_error():
    scene = penumbra.Scene.from_arrays(ONE + 5)
    with pytest.raises(penumbra.QueryError):
        penumbra.ff(scene, (0, 0, 5e-324, 0), (1e100, 1e100, -1e100, 1e100))


# ---------------------------------------------------------------- files

def test_scene_file_errors_carry_the_command_lines_message(tmp_path):
    bad = tmp_path / "bad.scene"
    bad.write_text("0 0 1 0\n0 0 1 nan\n")
    with pytest.raises(penumbra.SceneError) as e:
        penumbra.Scene.load(bad)
    err = e.value
    assert (err.path, err.line, err.column) == (str(bad), 2, 7)
    assert str(err).startswith(f"{bad}:2:7: field 4 (y1)")
    binary = cli_binary()
    if binary is None:
        pytest.skip("the penumbra command is not built (scripts/test.sh builds it first)")
    out = subprocess.run(
        [binary, "ff", bad, "--s1", "0,0,1,0", "--s2", "1,1,0,1"], capture_output=True, text=True
    )
    assert out.returncode != 0
    assert out.stderr.strip() == f"error: {err}"


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere.scene"):
        penumbra.Scene.load(tmp_path / "nowhere.scene")
    with pytest.raises(FileNotFoundError):
        penumbra.Cache.open(tmp_path / "nowhere.pbc")
    with pytest.raises(IsADirectoryError):
        penumbra.Cache.open(tmp_path)


def test_a_file_that_is_not_a_cache(tmp_path):
    p = tmp_path / "x.pbc"
    p.write_bytes(b"not a cache at all, not even close" * 10)
    with pytest.raises(penumbra.CacheError) as e:
        penumbra.Cache.open(p)
    assert str(p) in str(e.value)


def test_a_damaged_cache_fails_verify_and_a_truncated_one_fails_to_open(tmp_path):
    scene = penumbra.Scene.from_arrays(np.random.default_rng(1).uniform(0, 1, (50, 4)))
    p = tmp_path / "s.pbc"
    penumbra.bake(scene).write(p)
    data = bytearray(p.read_bytes())
    penumbra.Cache.open(p).verify()
    data[-9] ^= 0xFF  # a byte of the tables
    damaged = tmp_path / "damaged.pbc"
    damaged.write_bytes(bytes(data))
    with pytest.raises(penumbra.CacheError, match="hash"):
        penumbra.Cache.open(damaged).verify()
    short = tmp_path / "short.pbc"
    short.write_bytes(bytes(data[: len(data) // 2]))
    with pytest.raises(penumbra.CacheError):
        penumbra.Cache.open(short)


def test_bake_refuses_a_parameter_out_of_range():
    scene = penumbra.Scene.from_arrays(ONE)
    with pytest.raises(penumbra.BakeError, match="n_r"):
        penumbra.bake(scene, n_r=3)
    with pytest.raises(TypeError):
        penumbra.bake(scene, no_such_parameter=1)


def test_matrix_and_solve_refusals():
    occluders = penumbra.Scene.from_arrays(ONE)
    with pytest.raises(penumbra.MatrixError, match=r"<in-memory scene>: .*surface"):
        penumbra.matrix(occluders)
    walls = np.array([[0, 0, 1, 0], [1, 1, 0, 1]], dtype=np.float64)
    dark = penumbra.Scene.from_arrays(walls, names=["a", "b"])
    with pytest.raises(penumbra.SolveError, match="no surface emits"):
        penumbra.solve(dark)
    with pytest.raises(penumbra.SolveError, match="no surface emits"):
        penumbra.solve(dark, hierarchical=True)
    with pytest.raises(penumbra.MatrixError):
        penumbra.matrix(dark, max_error=-1.0)
    with pytest.raises(ValueError, match="enforce"):
        penumbra.matrix(dark, enforce="both")
    with pytest.raises(ValueError, match="exact=True or sampled=True"):
        penumbra.matrix(dark, exact=True, sampled=True)
    lit = penumbra.Scene.from_arrays(walls, names=["a", "b"], emission=[1.0, 0.0])
    with pytest.raises(penumbra.SolveError, match="memory cap"):
        penumbra.solve(lit, memory_cap=10)
    with pytest.raises(penumbra.SolveError, match="tol"):
        penumbra.solve(lit, tol=-1.0)
    with pytest.raises(ValueError, match="threads must be at least 1"):
        penumbra.matrix(lit, threads=0)


def test_exceptions_pickle_and_derive_from_the_base():
    e = penumbra.SceneError("f:1:2: what", "f", 1, 2)
    back = pickle.loads(pickle.dumps(e))
    assert (type(back), str(back), back.line, back.column) == (penumbra.SceneError, "f:1:2: what", 1, 2)
    for cls in (penumbra.SceneError, penumbra.CacheError, penumbra.BakeError, penumbra.QueryError,
                penumbra.MatrixError, penumbra.SolveError, penumbra.InternalError):
        assert issubclass(cls, penumbra.PenumbraError) and issubclass(cls, Exception)


# ---------------------------------------------------------------- panics

@pytest.mark.parametrize("pooled", [False, True])
def test_a_panic_becomes_an_internal_error_and_the_interpreter_goes_on(pooled):
    with pytest.raises(penumbra.InternalError, match="raised on purpose"):
        penumbra._penumbra._panic_for_tests(pooled)
    # Still alive and working.
    assert penumbra.ff(penumbra.Scene.from_arrays(ONE + 5), (0, 0, 1, 0), (1, 1, 0, 1)).form_factor > 0.4
