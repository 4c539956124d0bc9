#!/usr/bin/env bash
# The exact pair's three timing figures (docs/design.md §2.3): band 4000, band 16000
# and the 8000-occluder strip, for this tree and a baseline commit side by side.
#
#   bash scripts/bench/exact.sh [BASE_COMMIT] [ROUNDS]
#
# BASE_COMMIT (default: `main`) is exported with `git archive` into /tmp and built
# there with its own target directory; both binaries of `studies/exact_sweeps.rs` then
# run alternately, ROUNDS times (default 3), each run the median of PENUMBRA_RUNS (3)
# in-process evaluations, on the threads rayon picks (RAYON_NUM_THREADS=1 for one).
# Printed: each run's medians in ms, then per case the minimum over rounds of both and
# their ratio (new / base), and whether F agrees to 1e-12.
set -euo pipefail

root=$(cd "$(dirname "$0")/../.." && pwd)
base=${1:-main}
rounds=${2:-3}
commit=$(git -C "$root" rev-parse --verify "$base^{commit}")
work=/tmp/penumbra-exact-bench
src=$work/base-${commit:0:12}
export PENUMBRA_RUNS=${PENUMBRA_RUNS:-3}

if [ ! -f "$src/Cargo.toml" ]; then
    rm -rf "$src"
    mkdir -p "$src"
    git -C "$root" archive "$commit" | tar -x -C "$src"
fi
echo "building the baseline ${commit:0:12} in $src" >&2
(cd "$src" && CARGO_TARGET_DIR=$work/target-base cargo build --release --quiet --example exact_sweeps)
echo "building this tree" >&2
(cd "$root" && cargo build --release --quiet --example exact_sweeps)
old=$work/target-base/release/examples/exact_sweeps
new=$root/target/release/examples/exact_sweeps

cases=(4000 16000 strip:8000)
out=$work/runs.txt
: >"$out"
# One line per run: binary, case, median ms, F.
run() {
    "$1" "$3" | sed -n 's/^\(.*\): median \([0-9.]*\) ms.* F = \([0-9.e+-]*\),.*/\1|\2|\3/p' |
        while IFS='|' read -r name ms f; do echo "$2|$name|$ms|$f"; done
}
for r in $(seq "$rounds"); do
    for c in "${cases[@]}"; do
        run "$old" base "$c" | tee -a "$out"
        run "$new" new "$c" | tee -a "$out"
    done
done

echo
printf '%-12s %12s %12s %8s  %s\n' case "base ms" "new ms" ratio "same F (1e-12)"
python3 - "$out" <<'EOF'
import sys
rows = [l.rstrip("\n").split("|") for l in open(sys.argv[1]) if l.strip()]
names = []
for _, n, _, _ in rows:
    if n not in names:
        names.append(n)
for n in names:
    b = [(float(ms), float(f)) for w, m, ms, f in rows if m == n and w == "base"]
    c = [(float(ms), float(f)) for w, m, ms, f in rows if m == n and w == "new"]
    tb, tc = min(x[0] for x in b), min(x[0] for x in c)
    same = all(abs(x[1] - b[0][1]) <= 1e-12 for x in b + c)
    print(f"{n:<12} {tb:12.1f} {tc:12.1f} {tc / tb:8.2f}  {'yes' if same else 'NO'}")
EOF
