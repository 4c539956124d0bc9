#!/usr/bin/env bash
# Performance at scale, every figure in one run (docs/design.md §2.3, §5, §5.3, §11):
# the exact pair on bands and the long strip (exact.sh), the hierarchical solve on the
# buildings and the convex enclosure (hier.sh), the exact matrix against View2D and
# against pair-by-pair exact form factors (matrix.sh), and target queries on every
# generated family (targets.sh). Each script measures its ratios side by side in its own
# part of this run and prints its table; see each one's header for what it compares and
# its options (their defaults are used here).
#
#   bash scripts/bench/scale.sh
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
for part in exact hier matrix targets; do
    printf '\n======== %s (scripts/bench/%s.sh), %s\n' "$part" "$part" "$(date -u +%H:%M:%S)"
    bash "$here/$part.sh"
done
