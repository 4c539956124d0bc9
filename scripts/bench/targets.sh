#!/usr/bin/env bash
# Target queries on every generated family (docs/design.md §5.1): per family, the exact
# time and the target time (relative targets 1e-2 and 1e-3 on jittered requests, one
# thread, in process, the two measured side by side in this run), their ratio, the
# share of targets met and the median error estimate / true error.
#
# Usage: scripts/bench/targets.sh [--enclosure]
#   PENUMBRA_RUNS=N      fastest of N runs per answer (default 3; the machine is shared)
#   PENUMBRA_REQUESTS=N  jittered requests a family (default 5)
#   STRIP_N=N            occluders of the long strip (default 4000)
#   PENUMBRA_FAMILIES=a,b   only the families whose name holds a or b
#   PENUMBRA_EPS=0       no ε answers (for profiling the target and exact answers alone)
# The goals: target/exact <= 1.1, met >= 95%, median estimate/true <= 3.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
cargo build --release --quiet --example bench_targets
exec "${CARGO_TARGET_DIR:-target}/release/examples/bench_targets" "$@"
