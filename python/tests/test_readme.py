"""The README's Python examples run as written, and say what is true."""

import contextlib
import io
import math
import os
import re

import numpy as np
import pytest

import penumbra


def python_blocks(root):
    text = (root / "README.md").read_text()
    section = text.split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def run(code, root):
    here = os.getcwd()
    out = io.StringIO()
    glob: dict = {}
    try:
        os.chdir(root)
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README.md", "exec"), glob)
    finally:
        os.chdir(here)
    return glob, out.getvalue()


def test_the_numpy_example_gives_the_numbers_its_comments_say(root):
    (block,) = [b for b in python_blocks(root) if "Scene.from_arrays" in b]
    g, out = run(block, root)
    assert float(penumbra.ff(g["scene"], g["walls"][0], g["walls"][2])) == pytest.approx(0.34118980896, abs=1e-10)
    assert "0.34118980896" in out
    assert g["m"].names == ["floor", "right", "ceiling", "left"]


def test_the_heat_and_pv_example_runs_and_agrees_with_the_commands_figures(root):
    (block,) = [b for b in python_blocks(root) if "penumbra.pv" in b]
    g, out = run(block, root)
    h, r = g["h"], g["r"]
    # The README's `penumbra heat` table of the same duct.
    assert h.temperature[1] == pytest.approx(842.5940824971589, rel=1e-9)
    assert h.flux[0] == pytest.approx(38568.75940932927, rel=1e-9)
    assert h.flux[2] == pytest.approx(-h.flux[0], rel=1e-9)
    assert "842.59" in out
    back = r["row2_back_incident"]
    assert len(back) == 17 and math.isnan(back[0]) and np.all(back[~r.night] > 0)
    parts = ("direct", "circumsolar", "horizon", "isotropic", "ground", "rows")
    total = sum(r[f"row2_back_{p}"] for p in parts)
    assert np.allclose(total[~r.night], back[~r.night], rtol=1e-12)
