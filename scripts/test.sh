#!/usr/bin/env bash
# Every test of the project, from a fresh clone: this is the README's test command and
# exactly what CI runs (.ci/run). Each step says what it checks; the first failure stops
# the run with a non-zero status.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

step() { printf '\n== %s\n' "$*"; }

step "Rust: unit, integration and doc tests"
cargo test --release

step "Rust: the crate documentation builds without a warning"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps

step "Rust: the usage examples run (examples/)"
for example in bake_and_query enclosure_matrix view2d_import; do
    cargo run --release --quiet --example "$example" >/dev/null
done

step "README: every output it quotes is what its command prints (scripts/readme_figures.sh)"
bash scripts/readme_figures.sh --check

step "Python: the package built into a virtual environment, and its pytest suite"
bash python/test.sh
