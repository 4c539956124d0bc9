#!/usr/bin/env bash
# Build the Python package into a virtual environment and run its tests: make the
# environment (once), install maturin, pytest, numpy, scipy and dask[distributed] from
# the registry, build and install the package from this folder, run pytest.
#
#   bash python/test.sh                 # the environment goes to target/python-venv
#   PENUMBRA_VENV=~/venvs/p bash python/test.sh
#   PYTHON=python3.12 bash python/test.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(dirname "$here")"
venv="${PENUMBRA_VENV:-$root/target/python-venv}"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
py="$venv/bin/python"
# maturin's build backend runs the `maturin` command: the environment's, on PATH.
export PATH="$venv/bin:$PATH"
"$py" -m pip install --quiet --disable-pip-version-check -r "$here/requirements-test.txt"
# The package itself, built by the environment's maturin (release build; the Rust
# dependencies are shared with the repository's target folder).
"$py" -m pip install --quiet --disable-pip-version-check --no-build-isolation --no-deps \
    --force-reinstall "$here"

# The hand-written stubs must match the native module (run outside the source folder,
# so that the installed package is the one checked).
(cd "$root/target" && "$py" -m mypy.stubtest penumbra._penumbra)

cd "$here"
status=0
"$py" -m pytest -q -p no:cacheprovider tests "$@" || status=$?
# pytest exits 5 when it collected no test: for this suite that is a failure (the
# tests exist; something kept them from being found), not a pass.
if [ "$status" -eq 5 ]; then
    echo "error: pytest collected no tests in $here/tests" >&2
    exit 1
fi
exit "$status"
