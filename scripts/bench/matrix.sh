#!/usr/bin/env bash
# The exact matrix's speed, every figure in one run (docs/design.md §5.3):
#   - `penumbra matrix --exact` against NIST View2D at its tightest setting (eps 1e-7,
#     its floor; 12 recursions, the most it accepts without a warning) on the same
#     enclosures, 40 walls x 1000 occluders and 20 x 4000 (goal: 5x faster), runs
#     alternated, with View2D's largest error against the exact matrix;
#   - the exact matrix against the pair-by-pair exact cost (`visibility::form_factor` on
#     every ordered pair of walls, as `penumbra ff` computes each) on 200 x 2000 (goal:
#     200x), from `studies/matrix_vs_ff.rs` on every STRIDE-th pair.
#
#   bash scripts/bench/matrix.sh [REPEATS] [STRIDE]
#
# View2D (part of View3D 3.5, public domain) is cloned from VIEW3D_GIT (default its
# GitHub repository) into a temporary folder and built there with
# `gcc -O2 -fcommon -DANSI`; none of it is kept. Times are wall-clock seconds (penumbra
# on all the machine's threads, View2D on one, as each runs) and CPU seconds (user +
# system), medians of REPEATS (default 5); ratios are the medians of the ratios of
# runs made one after the other.
set -euo pipefail

repeats="${1:-5}"
stride="${2:-40}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$root"
cargo build --release --quiet --bin penumbra --example matrix_vs_ff
target="${CARGO_TARGET_DIR:-$root/target}/release"
bin="$target/penumbra"

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
git clone --quiet --depth 1 "${VIEW3D_GIT:-https://github.com/JakeOShannessy/view3d}" "$tmp/view3d"
(
    cd "$tmp/view3d"
    sed 's/@V3D_VERSION@/3.5/' config.h.in >config.h
    gcc -O2 -fcommon -DANSI -w -o view2d v2main.c ctrans.c heap.c polygn.c savevf.c \
        viewobs.c viewunob.c getdat.c misc.c readvf.c readvs.c test3d.c view3d.c viewpp.c \
        common.c view2d.c test2d.c -lm
)
view2d="$tmp/view3d/view2d"

# `timed FILE CMD...`: appends "wall cpu" of one run of CMD to FILE.
timed() {
    local file="$1"
    shift
    /usr/bin/time -f "%e %U %S" -o "$tmp/t" "$@" >/dev/null 2>&1
    awk '{ print $1, $2 + $3 }' "$tmp/t" >>"$file"
}

echo "penumbra $(git rev-parse --short HEAD) vs View2D 3.5; $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg)"
for case in "40 1000" "20 4000"; do
    set -- $case
    name="e$1_$2"
    "$bin" scene enclosure --walls "$1" --n "$2" --seed 1 -o "$tmp/$name.scene"
    python3 "$root/scripts/bench/scene_to_vs2.py" "$tmp/$name.scene" 1e-7 12 >"$tmp/$name.vs2"
    rm -f "$tmp/p.txt" "$tmp/v.txt"
    for _ in $(seq "$repeats"); do
        timed "$tmp/p.txt" "$bin" matrix --exact "$tmp/$name.scene" -o "$tmp/$name.csv"
        timed "$tmp/v.txt" "$view2d" "$tmp/$name.vs2" "$tmp/$name.out"
    done
    python3 - "$tmp/p.txt" "$tmp/v.txt" "$tmp/$name.csv" "$tmp/$name.out" "$1 walls x $2 occluders" <<'EOF'
import statistics as st, sys
p = [tuple(map(float, l.split())) for l in open(sys.argv[1])]
v = [tuple(map(float, l.split())) for l in open(sys.argv[2])]
exact = [list(map(float, l.split(",")[3:])) for l in open(sys.argv[3]).read().splitlines()[1:]]
rows = open(sys.argv[4]).read().splitlines()[2:2 + len(exact)]
v2d = [list(map(float, r.split())) for r in rows]
err = max(abs(a - b) for ra, rb in zip(exact, v2d) for a, b in zip(ra, rb))
med = lambda xs: st.median(xs)
print(f"{sys.argv[5]}: penumbra --exact {med([x[0] for x in p]):.3f} s wall, "
      f"{med([x[1] for x in p]):.3f} s CPU; View2D {med([x[0] for x in v]):.3f} s wall, "
      f"{med([x[1] for x in v]):.3f} s CPU; View2D / penumbra: "
      f"{med([b[0] / a[0] for a, b in zip(p, v)]):.2f}x wall, "
      f"{med([b[1] / a[1] for a, b in zip(p, v)]):.2f}x CPU (goal 5x); "
      f"View2D's largest |F - exact| {err:.1e}")
EOF
done

"$bin" scene enclosure --walls 200 --n 2000 --seed 1 -o "$tmp/e200_2000.scene"
rm -f "$tmp/pairs.txt"
for _ in $(seq "$repeats"); do
    "$target/examples/matrix_vs_ff" "$tmp/e200_2000.scene" "$stride" >>"$tmp/pairs.txt"
done
python3 - "$tmp/pairs.txt" <<'EOF'
import re, statistics as st, sys
runs = [re.search(r"matrix ([0-9.]+) s .* ([0-9.]+) ms each, ([0-9.]+) s for all \(x([0-9]+) .*largest \|F - ff\| (\S+)", l)
        for l in open(sys.argv[1])]
m = [float(r.group(1)) for r in runs]
each = [float(r.group(2)) for r in runs]
x = [float(r.group(4)) for r in runs]
print(f"200 walls x 2000 occluders: matrix --exact {st.median(m):.3f} s wall; ff {st.median(each):.3f} ms "
      f"a pair, {st.median(each) * 200 * 199 / 1e3:.1f} s for all 39800 ordered pairs on one thread; "
      f"pair-by-pair / matrix {st.median(x):.0f}x (goal 200x); largest |F - ff| {runs[-1].group(5)}")
EOF
