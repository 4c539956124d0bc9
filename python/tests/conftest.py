import os
import pathlib

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def root() -> pathlib.Path:
    return ROOT


@pytest.fixture
def rng() -> np.random.Generator:
    # Fixed seed: the same random scenes on every run.
    return np.random.default_rng(20240611)


def cli_binary() -> pathlib.Path | None:
    """The `penumbra` command built by `cargo test --release` (scripts/test.sh runs it
    first), for the tests that compare messages with the command's."""
    env = os.environ.get("PENUMBRA_BIN")
    for p in ([pathlib.Path(env)] if env else []) + [ROOT / "target" / "release" / "penumbra"]:
        if p.is_file() and os.access(p, os.X_OK):
            return p
    return None
