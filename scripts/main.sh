#!/usr/bin/env bash
# The paper's experiment (docs/design.md §6) from a fresh clone: build, bake the validation
# scene if its cache is missing or stale, sweep ε and draw Fig. 6 and Fig. 7.
#
#   bash scripts/main.sh [SWEEP OPTIONS...]
#
# SWEEP OPTIONS go to `penumbra sweep` as they are (for example `--samples 100
# --repeat 1` for a quick run, or `--eps-max 0.02`). Two sweeps are run, one per
# refinement criterion:
#   out/        the paper's criterion Γ        (sweep.csv, fig6_time_clusters.svg, fig7_form_factor.svg)
#   out/bound/  the line-space bound criterion (same files)
# OUT_DIR=DIR moves out/ elsewhere. Exit status 0 on success; otherwise the failing
# command's status, after its `error:` line.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

scene=scenes/validation.scene
cache=cache/validation.pbc
out="${OUT_DIR:-out}"
bin="${CARGO_TARGET_DIR:-target}/release/penumbra"  # where cargo build put it

cargo build --release
[ -x "$bin" ] || { echo "error: $bin was not built" >&2; exit 1; }

# S1 and S2 come from the scene's header line `#   --s1 X0,Y0,X1,Y1 --s2 X0,Y0,X1,Y1`,
# so that the query always matches the scene file.
header="$(grep -m1 -E '^#[[:space:]]*--s1 [^ ]+ --s2 [^ ]+' "$scene" || true)"
s1="$(printf '%s\n' "$header" | sed -E 's/.*--s1 ([^ ]+).*/\1/')"
s2="$(printf '%s\n' "$header" | sed -E 's/.*--s2 ([^ ]+).*/\1/')"
if [ -z "$header" ] || [ -z "$s1" ] || [ -z "$s2" ]; then
    echo "error: $scene: no '# --s1 X0,Y0,X1,Y1 --s2 X0,Y0,X1,Y1' header line" >&2
    exit 1
fi

# Bake when the cache is missing, older than the scene, or not a bake of the scene's
# current bytes (the hash check catches an edit that kept the file's time, e.g. a
# checkout); --check-only also fails on a damaged cache, which a bake repairs too.
mkdir -p cache
if [ ! -f "$cache" ] || [ "$scene" -nt "$cache" ] \
    || ! "$bin" sweep "$cache" --s1 "$s1" --s2 "$s2" --scene "$scene" --check-only >/dev/null 2>&1; then
    echo "baking $scene -> $cache"
    "$bin" bake "$scene" -o "$cache"
else
    echo "cache $cache is up to date with $scene"
fi

for criterion in paper bound; do
    dir="$out"
    [ "$criterion" = paper ] || dir="$out/$criterion"
    echo
    echo "== sweep, criterion $criterion -> $dir"
    "$bin" sweep "$cache" --s1 "$s1" --s2 "$s2" --scene "$scene" \
        --criterion "$criterion" --out-dir "$dir" "$@"
done

echo
echo "plots (the paper's Fig. 6 and Fig. 7), one folder per criterion:"
for dir in "$out" "$out/bound"; do
    echo "  $dir/fig6_time_clusters.svg  $dir/fig7_form_factor.svg  $dir/sweep.csv"
done
