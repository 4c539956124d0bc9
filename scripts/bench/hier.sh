#!/usr/bin/env bash
# The hierarchical solve's goals, measured in one run (docs/design.md §11):
#   - the 10 x 10 building (`--piece 0.04 --leaves 500`: about 70k surfaces, 10^5
#     occluders): wall time, peak RSS (/usr/bin/time -v), links per element;
#   - the 3 x 3 and 6 x 6 buildings: wall time, and the length-weighted L2 error (and
#     the largest) of the hierarchical radiosities against the dense solve's, relative to
#     the brightest surface that does not emit;
#   - the furnace (every surface emits 1 and reflects 0.5 in a closed building, so
#     B = 2 exactly): the largest |B - 2| / 2;
#   - the 4000-gon (a convex enclosure of 4000 equal sides, 40 of them lamps): links per
#     element, and the hierarchical and dense wall times side by side.
# Usage: scripts/bench/hier.sh [WORKDIR]   (scenes and outputs go to WORKDIR, default a
# new folder under /tmp; nothing is written in the repository but target/).
# Set SKIP_BIG=1 to leave out the 10 x 10 building, SKIP_DENSE6=1 the dense 6 x 6.
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
work="${1:-$(mktemp -d /tmp/penumbra-hier-bench.XXXXXX)}"
mkdir -p "$work"
cargo build --release --quiet --manifest-path "$here/Cargo.toml"
bin="$here/target/release/penumbra"
echo "# penumbra $(git -C "$here" rev-parse --short HEAD) $(date -u +%FT%TZ), $(nproc) threads, load $(cut -d' ' -f1 /proc/loadavg); work in $work"

# timed NAME ARGS...: runs penumbra, keeps its summary (stdout and stderr) in NAME.err
# and /usr/bin/time's in NAME.time.
timed() {
  local name="$1"; shift
  /usr/bin/time -v -o "$work/$name.time" "$bin" "$@" >"$work/$name.err" 2>&1
}
wall() { awk -F': ' '/Elapsed \(wall clock\)/ {n=split($2,a,":"); s=0; for(i=1;i<=n;i++) s=s*60+a[i]; printf "%.2f", s}' "$work/$1.time"; }
rss_mb() { awk -F': ' '/Maximum resident set size/ {printf "%.0f", $2/1024}' "$work/$1.time"; }
per_element() { grep -o '[0-9.]* per element' "$work/$1.err" | tail -1 | cut -d' ' -f1; }
estimate() { grep -o 'estimated error [^ ]*' "$work/$1.err" | tail -1 | cut -d' ' -f3; }
# compare HIER.csv DENSE.csv: L2 and max of B_h - B_d relative to the brightest non-emitter.
compare() {
  python3 - "$work/$1" "$work/$2" <<'PY'
import csv, math, sys
def read(p):
    rows = {}
    with open(p) as f:
        for r in csv.DictReader(l for l in f if not l.startswith('#')):
            rows[r['surface']] = (float(r['length']), float(r['emission']), float(r['radiosity']))
    return rows
h, d = read(sys.argv[1]), read(sys.argv[2])
ref = max(b for (_, e, b) in d.values() if e == 0)
num = sum(l * (h[k][2] - b) ** 2 for k, (l, _, b) in d.items())
den = sum(l for (l, _, _) in d.values())
mx = max(abs(h[k][2] - b) for k, (_, _, b) in d.items())
print(f"{math.sqrt(num / den) / ref * 100:.3f}% {mx / ref * 100:.3f}%")
PY
}

scene() { local out="$work/$1.scene"; shift; [ -s "$out" ] || "$bin" scene "$@" -o "$out"; }
scene b3 building --rooms 3,3
scene b6 building --rooms 6,6
scene furnace building --rooms 3,3 --furnace
# The same building claimed closed (enclosure=1, formats/scene.md S-CLOSED): its four
# outside faces, which no line from a surface's front reaches, left out so that nothing
# absorbs; the solve then scales each row of the links to 1 (docs/design.md §11).
[ -s "$work/furnace-closed.scene" ] || awk 'NR == 1 {print; print "enclosure=1"; next} /^#/ || /=/ {print}' \
  "$work/furnace.scene" >"$work/furnace-closed.scene"
[ -n "${SKIP_BIG:-}" ] || scene b10 building --rooms 10,10 --piece 0.04 --leaves 500
[ -s "$work/gon4000.scene" ] || python3 - "$work/gon4000.scene" <<'PY'
import math, sys
n = 4000
with open(sys.argv[1], 'w') as f:
    f.write('#penumbra-scene 2\nenclosure=1\n')
    for i in range(n):
        a0, a1 = 2 * math.pi * i / n, 2 * math.pi * (i + 1) / n
        lamp = ' emission=1' if i < 40 else ''
        f.write(f'{math.cos(a0)!r} {math.sin(a0)!r} {math.cos(a1)!r} {math.sin(a1)!r} name=s{i} reflectance=0.5{lamp}\n')
PY

echo
echo "goal                         | figure"
echo "-----------------------------|-------"
for b in b3 b6; do
  timed "$b-h" solve "$work/$b.scene" --hierarchical -o "$work/$b-h.csv"
  echo "$b hierarchical              | $(wall "$b-h") s, $(rss_mb "$b-h") MB, $(per_element "$b-h") links/element, estimate $(estimate "$b-h")"
  if [ "$b" = b3 ] || [ -z "${SKIP_DENSE6:-}" ]; then
    timed "$b-d" solve "$work/$b.scene" -o "$work/$b-d.csv"
    echo "$b dense                     | $(wall "$b-d") s, $(rss_mb "$b-d") MB"
    echo "$b L2, max vs dense (<= 1%)  | $(compare "$b-h.csv" "$b-d.csv")"
  fi
done
furnace() {
  python3 - "$work/$1.csv" <<'PY'
import csv, sys
with open(sys.argv[1]) as f:
    b = [float(r['radiosity']) for r in csv.DictReader(l for l in f if not l.startswith('#'))]
print(f"{max(abs(x - 2) for x in b) / 2:.3e}")
PY
}
for f in furnace furnace-closed; do
  timed "$f-h" solve "$work/$f.scene" --hierarchical -o "$work/$f-h.csv"
done
echo "furnace max |B-2|/2 (<= 1e-9)| closed claim: $(furnace furnace-closed-h) ($(wall furnace-closed-h) s, estimate $(estimate furnace-closed-h)); without: $(furnace furnace-h) ($(wall furnace-h) s)"
# The 4000-gon: hierarchical and dense alternated, twice.
for i in 1 2; do
  timed gon-h$i solve "$work/gon4000.scene" --hierarchical -o "$work/gon-h.csv"
  timed gon-d$i solve "$work/gon4000.scene" -o "$work/gon-d.csv"
done
echo "4000-gon links (<= 60)       | $(per_element gon-h1) links/element, estimate $(estimate gon-h1), L2, max vs dense $(compare gon-h.csv gon-d.csv)"
echo "4000-gon hier vs dense       | $(wall gon-h1) / $(wall gon-d1) s, $(wall gon-h2) / $(wall gon-d2) s"
if [ -z "${SKIP_BIG:-}" ]; then
  timed b10-h solve "$work/b10.scene" --hierarchical -o "$work/b10-h.csv"
  echo "10x10 (<= 60 s, <= 600 MB, <= 100 links) | $(wall b10-h) s, $(rss_mb b10-h) MB, $(per_element b10-h) links/element, estimate $(estimate b10-h)"
fi
