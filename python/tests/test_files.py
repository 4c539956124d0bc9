"""The bundled scene files (scene format 2, View2D .vs2) through the binding and
through the command line: the same matrix."""

import json
import subprocess

import numpy as np
import pytest

import penumbra
from conftest import cli_binary


@pytest.mark.parametrize("name", ["scenes/room.scene", "scenes/vs2/box.vs2", "scenes/vs2/room.vs2"])
def test_bundled_scenes_load_and_their_matrices_match_the_command(root, name):
    path = root / name
    scene = penumbra.Scene.load(path)
    assert scene.surfaces and len(scene) >= len(scene.surfaces)
    assert scene.source == str(path)
    m = penumbra.matrix(scene, exact=True)
    assert m.reciprocity_defect() < 1e-12
    assert np.all(m.F >= 0) and np.all(m.row_sums() <= 1 + 1e-12)
    binary = cli_binary()
    if binary is None:
        pytest.skip("the penumbra command is not built (scripts/test.sh builds it first)")
    out = subprocess.run([binary, "matrix", path, "--exact", "--json"], capture_output=True,
                         text=True, check=True)
    cli = json.loads(out.stdout)
    assert cli["names"] == m.names
    assert np.array_equal(np.asarray(cli["F"], dtype=float).reshape(m.F.shape), m.F)


def test_the_validation_scene_form_factor_matches_the_readme(root):
    scene = penumbra.Scene.load(root / "scenes/validation.scene")
    a = penumbra.ff(scene, (0, 0.5, 0, -0.5), (3, -0.5, 3, 0.5))
    # The README's example: `penumbra ff scenes/validation.scene ...` prints 0.062002207555778.
    assert a.form_factor == pytest.approx(0.062002207555778, abs=1e-14)
    assert a.segments == 1092
