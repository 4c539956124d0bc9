#!/usr/bin/env bash
# B-PV1 side by side: the Tucson clear-sky single-axis-tracker year (8760 hourly steps,
# pvlib's pvfactors_timeseries defaults: width 2 m, height 1.5 m, gcr 0.3, albedo 0.2,
# reflectances 0.03 front and 0.05 back, horizon band 15°) at 3, 11 and 31 rows, with
# solarfactors 1.6.1 (the maintained pvfactors) and with `penumbra pv`, isotropic and
# Perez skies, pvfactors' ±100 m ground and the infinite one. Prints the middle row's
# largest differences and the wall and CPU times and largest resident memory of both,
# run alternately, each run in a process of its own.
#
# solarfactors and pvlib are installed from the registry into a virtual environment in
# $PV_BENCH_DIR (default /tmp/penumbra-pv-bench), never into the project. The input file
# ships in solarfactors' source package (the tutorials' data); it is read from there
# and not copied into the repository.
#
# Usage: scripts/bench/pv.sh [ROWS...]        (default: 3 11 31)
#   PV_BENCH_PENUMBRA=EXE  the penumbra binary to time (default: build this tree's)
#   PV_BENCH_FULL_MAX=N    largest row count for which solarfactors computes the year in
#                          one process (default 3; an 11-row year holds about 4 GB at
#                          once, more than a shared machine may have free)
#   PV_BENCH_CHUNK=C       above that, solarfactors runs in chunks of C steps, one
#                          process each (default 730)
#   PV_BENCH_SUBSET_MIN=N  from N rows on (default 31: a 31-row year takes hours),
#   PV_BENCH_STRIDE=K      solarfactors computes every K-th hour only (default 73, coprime
#                          with 24: every hour of the day and every season); its year
#                          time is extrapolated from them, and the table says so
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
ROOT=$PWD
DIR=${PV_BENCH_DIR:-/tmp/penumbra-pv-bench}
mkdir -p "$DIR"
VENV=$DIR/venv
if [ ! -x "$VENV/bin/python" ]; then
    python3 -m venv "$VENV"
    "$VENV/bin/pip" install --quiet --upgrade pip
    "$VENV/bin/pip" install --quiet "solarfactors==1.6.1" "pvlib==0.16.1"
fi
TUCSON=$DIR/file_test_inputs_MET_clearsky_tucson.csv
if [ ! -s "$TUCSON" ]; then
    # The file is not in the wheel; the source distribution has its copy in the
    # tutorials' data (the same 8760 lines as pvfactors/tests/test_files/).
    "$VENV/bin/pip" download --quiet --no-deps --no-binary :all: "solarfactors==1.6.1" -d "$DIR/sdist"
    tar -xzf "$DIR"/sdist/solarfactors-1.6.1.tar.gz -C "$DIR/sdist"
    cp "$DIR"/sdist/solarfactors-1.6.1/docs/tutorials/data/test_df_inputs_MET_clearsky_tucson.csv "$TUCSON"
fi
if [ "${1:-}" = "--setup-only" ]; then
    echo "venv and input ready in $DIR"
    exit 0
fi
# The binary timed: this tree's, or PV_BENCH_PENUMBRA (e.g. a copy, so that a build
# during a long run does not change what is measured).
PENUMBRA=${PV_BENCH_PENUMBRA:-$ROOT/target/release/penumbra}
[ -n "${PV_BENCH_PENUMBRA:-}" ] || cargo build --release --quiet
ROWS=("$@")
[ ${#ROWS[@]} -eq 0 ] && ROWS=(3 11 31)
"$VENV/bin/python" "$ROOT/scripts/bench/pv_side_by_side.py" \
    --penumbra "$PENUMBRA" --tucson "$TUCSON" --work "$DIR" \
    --full-max "${PV_BENCH_FULL_MAX:-3}" --chunk "${PV_BENCH_CHUNK:-730}" \
    --subset-min "${PV_BENCH_SUBSET_MIN:-31}" --stride "${PV_BENCH_STRIDE:-73}" \
    --rows "${ROWS[@]}"
