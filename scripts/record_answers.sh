#!/usr/bin/env bash
# Records what penumbra answers on the bundled and generated scenes, with every timing
# removed, so that a change meant to keep behaviour (a refactor) can be checked bit for
# bit: run it before and after and compare the two folders with `diff -r`.
#
#   bash scripts/record_answers.sh DIR [PENUMBRA_BINARY]
#
# DIR receives one file per command (its standard output, its standard error and exit
# status) and the bytes of every file the command wrote.
set -euo pipefail

out="${1:?usage: record_answers.sh DIR [BINARY]}"
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${2:-${CARGO_TARGET_DIR:-$root/target}/release/penumbra}"
[ -x "$bin" ] || { echo "error: $bin is not an executable (cargo build --release)" >&2; exit 1; }
bin="$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
# The scratch folder's path appears in messages; it is written WORK in the recording, so
# that two recordings compare whatever folder each used.
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$root"

n=0
# Runs one command; timings (time_ms, "…ms", "time_s") are masked in what it prints.
run() {
    n=$((n + 1))
    local f
    f="$(printf '%s/%03d' "$out" "$n")"
    # The binary's path is not part of the answer.
    printf '%s\n' "$*" | sed "s#$bin#penumbra#g" >"$f.cmd"
    set +e
    "$@" >"$f.out" 2>"$f.err"
    echo "exit $?" >>"$f.err"
    set -e
    sed -i -E 's/"time_(ms|s)":[-0-9.e+]+/"time":_/g; s/time_(ms|s) [0-9.e+-]+/time _/g; s/[0-9.]+ (ms|s)\b/_ \1/g; s/\([0-9.]+x (faster|slower)/(_x \1/g' "$f.out" "$f.err"
    sed -i "s#$work#WORK#g" "$f.out" "$f.err" "$f.cmd"
}

P() { run "$bin" "$@"; }
# Keeps a file a command wrote, if it wrote one.
keep() { if [ -f "$work/$1" ]; then cp "$work/$1" "$out/$2"; fi; }

for g in "cloud --n 300 --seed 3" "band --n 1000 --seed 1" "band --n 4000 --seed 2" \
    "enclosure --walls 12 --n 200" "validation" "room" "blinds"; do
    name="$(echo "$g" | tr ' ' '_' | tr -d -)"
    # To standard output, so that no path of this run is written into the scene's header
    # (the scene's hash, and so its cache's bytes, would depend on it).
    # shellcheck disable=SC2086
    P scene $g
    cp "$(printf '%s/%03d' "$out" "$n").out" "$work/$name.scene"
done
(cd "$work" && "$bin" scene enclosure --walls 8 --n 50 -o e8.scene --batch e8.batch)
cp "$work/e8.batch" "$work/e8.scene" "$out/"

v="--s1 0,0.5,0,-0.5 --s2 3,-0.5,3,0.5"
r="--s1 2.6,2.55,2.0,2.55 --s2 0.8,0.0,3.8,0.0"
b="--s1 -1.0,6.0,-4.0,3.0 --s2 0.2,0.0,4.0,0.0"
band="--s1 0,0,1,0 --s2 1.2,2,-0.2,2"

declare -A req=(
    [scenes/validation.scene]="$v" [scenes/room.scene]="$r" [scenes/blinds.scene]="$b"
    [$work/band_n_1000_seed_1.scene]="$band" [$work/band_n_4000_seed_2.scene]="$band"
    [$work/cloud_n_300_seed_3.scene]="--s1 0,0,1,0 --s2 1,1,0,1")
for s in scenes/validation.scene scenes/room.scene scenes/blinds.scene \
    "$work/band_n_1000_seed_1.scene" "$work/band_n_4000_seed_2.scene" "$work/cloud_n_300_seed_3.scene"; do
    q="${req[$s]}"
    c="$work/$(basename "$s" .scene).pbc"
    # shellcheck disable=SC2086
    {
        P ff "$s" $q
        P ff "$s" $q --json
        P bake "$s" -o "$c"
        cp "$c" "$out/$(basename "$c")"
        P info "$c" --json
        P verify "$c"
        P query "$c" $q --exact --json
        for e in 0 0.001 0.01 0.03; do P query "$c" $q --eps $e --json; done
        P query "$c" $q --eps 0.01 --criterion bound --json
        for t in 1e-2 1e-3 1e-4; do P query "$c" $q --max-rel-error $t --json; done
        P query "$c" $q --max-error 1e-4 --json
        P query "$c" $q --eps 0.02
    }
done

P bake "$work/e8.scene" -o "$work/e8.pbc"
P query "$work/e8.pbc" --batch "$work/e8.batch" --json
P query "$work/e8.pbc" --batch "$work/e8.batch"

for s in scenes/room.scene "$work/enclosure_walls_12_n_200.scene" scenes/vs2/box.vs2 scenes/vs2/room.vs2; do
    base="$(basename "$s")"
    rm -f "$work"/m.csv "$work"/m.npy "$work"/m2.csv "$work"/s.csv "$work"/s.svg
    P matrix "$s" -o "$work/m.csv" --npy "$work/m.npy"
    keep m.csv "$n.$base.m.csv"; keep m.npy "$n.$base.m.npy"
    P matrix "$s" --json
    P matrix "$s" --max-error 1e-3 --json
    P matrix "$s" --enforce reciprocity -o "$work/m2.csv"
    keep m2.csv "$n.$base.m2.csv"
    P solve "$s" --json
    P solve "$s" --max-error 1e-3 -o "$work/s.csv" --svg "$work/s.svg"
    keep s.csv "$n.$base.s.csv"; keep s.svg "$n.$base.s.svg"
done
P matrix "$work/enclosure_walls_12_n_200.scene" --enforce closure --json
P matrix scenes/room.scene --exact --json
P solve scenes/room.scene --exact --json
for f in scenes/vs2/*.vs2; do P import "$f"; done
P render scenes/validation.scene -o "$work/r.svg" $v
cp "$work/r.svg" "$out/render.svg"
P sweep "$work/validation.pbc" $v --samples 20 --repeat 1 --out-dir "$work/sw"
# Columns 10 (time_s) is a timing.
awk -F, -v OFS=, '{ if (NR > 1) $10 = "_"; print }' "$work/sw/sweep.csv" >"$out/sweep.csv"
echo "recorded $n commands in $out"
