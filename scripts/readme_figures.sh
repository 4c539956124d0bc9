#!/usr/bin/env bash
# The README's figures are what the binary prints: this reruns every `$ penumbra ...`
# command quoted in the README's ```text blocks (in a temporary folder that sees the
# repository's scenes/) and compares each quoted output line with what the command
# prints now (standard output, then standard error).
#
#   scripts/readme_figures.sh           check: list every drifted line, exit 1 if any
#   scripts/readme_figures.sh --write   rewrite the drifted lines of README.md in place
#
# What is compared: a quoted line must equal the printed line, except that
#   - timings (`34.522 ms`, `time_ms 51.498`, `0.06 s`) are not compared (nor rewritten),
#     being the machine's, not the program's;
#   - a quoted line ending in `...` quotes only the start of its line (the fields before
#     the `...`), and a line that is just `...` stands for the rest of the output.
# A command that fails and quotes no output (its input is the reader's own file, as
# `penumbra matrix model.vs2`) is reported and skipped.
#
# The pictures the README shows that the tool draws (scenes/pv/step.svg, from the PV
# section's command) are redrawn the same way and compared byte for byte; --write
# replaces a drifted one.
#
# Environment: PENUMBRA (the binary; default target/release/penumbra, built if missing).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
root="$PWD"
mode="${1:---check}"
case "$mode" in
    --check|--write) ;;
    *) echo "usage: scripts/readme_figures.sh [--check|--write]" >&2; exit 2 ;;
esac
bin="${PENUMBRA:-$root/target/release/penumbra}"
if [ ! -x "$bin" ]; then
    cargo build --release --quiet
fi
work="$(mktemp -d "${TMPDIR:-/tmp}/penumbra-readme.XXXXXX")"
trap 'rm -rf "$work"' EXIT
ln -s "$root/scenes" "$work/scenes"

status=0
python3 - "$root/README.md" "$bin" "$work" "$mode" <<'PY' || status=$?
import re, subprocess, sys

readme, binary, work, mode = sys.argv[1:5]
lines = open(readme, encoding="utf-8").read().split("\n")

# Timings: masked on both sides, kept as the README has them when rewriting.
TIMING = re.compile(r"(?<![\w.])\d+(\.\d+)?(?= ms\b| s\b)|(?<=time_ms )\d+(\.\d+)?")


def masked(s):
    return TIMING.sub("T", s)


def matches(quoted, printed):
    if quoted.endswith("..."):
        return masked(printed).startswith(masked(quoted[:-3]))
    return masked(quoted) == masked(printed)


def rewritten(quoted, printed):
    """The printed line, as much of it as the quote shows, with the quote's timings."""
    if quoted.endswith("..."):
        fields = quoted[:-3].count("; ")
        printed = "; ".join(printed.split("; ")[:fields]) + "; ..."
    stamps = iter(m.group(0) for m in TIMING.finditer(quoted))
    return TIMING.sub(lambda m: next(stamps, m.group(0)), printed)


# The commands and the line numbers of their quoted output, block by block.
commands = []
in_text = False
for i, line in enumerate(lines):
    if line.startswith("```"):
        in_text = line == "```text" and not in_text
        continue
    if not in_text:
        continue
    if line.startswith("$ penumbra"):
        commands.append((i, line[2:], []))
    elif commands:
        commands[-1][2].append(i)

drift = 0
for at, command, quoted in commands:
    shell = command.replace("penumbra", binary, 1)
    run = subprocess.run(["bash", "-c", shell], cwd=work, capture_output=True, text=True)
    printed = run.stdout.splitlines() + run.stderr.splitlines()
    if run.returncode != 0:
        if not quoted:
            print(f"README.md:{at + 1}: skipped (exit {run.returncode}): {command}", file=sys.stderr)
            continue
        print(f"README.md:{at + 1}: fails (exit {run.returncode}): {command}\n  {run.stderr.strip()}")
        drift += 1
        continue
    for k, i in enumerate(quoted):
        if lines[i] == "...":
            break
        got = printed[k] if k < len(printed) else None
        if got is not None and matches(lines[i], got):
            continue
        drift += 1
        print(f"README.md:{i + 1}: {command}\n  quoted:  {lines[i]}\n  printed: {got}")
        if mode == "--write" and got is not None:
            lines[i] = rewritten(lines[i], got)

if mode == "--write":
    open(readme, "w", encoding="utf-8").write("\n".join(lines))
    print(f"{drift} line(s) rewritten in README.md")
elif drift:
    print(f"{drift} quoted line(s) of README.md differ from what the commands print;"
          " scripts/readme_figures.sh --write updates them")
    sys.exit(1)
else:
    print(f"README.md: {len(commands)} commands, every quoted line as printed")
PY

# The pictures: the README's PV command draws scenes/pv/step.svg (its sh block, run here
# with the same arguments).
(
    cd "$work"
    "$bin" pv scenes/pv/tracker.json scenes/pv/clear-day.csv --rows 2 --parts -o out.csv \
        --svg step.svg --svg-step 5 >/dev/null 2>&1
)
if ! grep -q -- '--svg step.svg --svg-step 5' README.md; then
    echo "README.md: the PV command that draws scenes/pv/step.svg is no longer quoted; update scripts/readme_figures.sh"
    status=1
fi
if cmp -s "$work/step.svg" scenes/pv/step.svg; then
    echo "scenes/pv/step.svg: as the README's PV command draws it"
elif [ "$mode" = --write ]; then
    cp "$work/step.svg" scenes/pv/step.svg
    echo "scenes/pv/step.svg: redrawn"
else
    echo "scenes/pv/step.svg differs from what the README's PV command draws; scripts/readme_figures.sh --write redraws it"
    status=1
fi
exit "$status"
