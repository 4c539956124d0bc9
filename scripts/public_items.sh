#!/usr/bin/env bash
# Counts the public items of the crate as rustdoc shows them: one item page per struct,
# enum, function, trait, constant, static, type alias, macro or union under
# target/doc/penumbra (module pages, methods and re-export lines are not items; the small
# redirect pages rustdoc leaves for a re-exported item are not counted either).
#
#   bash scripts/public_items.sh [--no-build] [--list]
#
# Prints the total, the count outside `penumbra::pv` and the count inside it, and with
# --list every counted page. The documentation is built with the default features, as a
# user's `cargo doc` would.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

build=1
list=0
for arg in "$@"; do
    case "$arg" in
        --no-build) build=0 ;;
        --list) list=1 ;;
        *) echo "error: unknown argument '$arg' (use --no-build, --list)" >&2; exit 2 ;;
    esac
done

doc="${CARGO_TARGET_DIR:-target}/doc/penumbra"
if [ "$build" = 1 ]; then
    # Pages of items that are gone would otherwise stay behind and be counted.
    rm -rf "$doc"
    cargo doc --no-deps --quiet
fi
[ -d "$doc" ] || { echo "error: $doc does not exist (run without --no-build)" >&2; exit 1; }

pages="$(find "$doc" -type f \
    -regex '.*/\(struct\|enum\|fn\|trait\|constant\|static\|type\|macro\|union\|traitalias\)\.[^/]*\.html' \
    -exec grep -L 'Redirecting to' {} + | sed "s#^$doc/##" | sort)"
total="$(printf '%s\n' "$pages" | grep -c . || true)"
pv="$(printf '%s\n' "$pages" | grep -c '^pv/' || true)"
echo "public items (rustdoc item pages): $total"
echo "  outside penumbra::pv: $((total - pv))"
echo "  in penumbra::pv:      $pv"
if [ "$list" = 1 ]; then
    printf '%s\n' "$pages"
fi
