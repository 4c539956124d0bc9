#!/usr/bin/env python3
"""Size figures of the source tree, for judging its layout: files and their lines, the
longest functions, `pub` items, public modules at the crate root.

    python3 scripts/layout_metrics.py [SRC_DIR]

Function length is measured on rustfmt-formatted code: from a line that starts an `fn`
to the first later line holding only `}` at the same indentation.
"""
import os, re, sys

src = sys.argv[1] if len(sys.argv) > 1 else "src"
files = []
for d, _, names in os.walk(src):
    for n in names:
        if n.endswith(".rs"):
            files.append(os.path.join(d, n))
files.sort()
fn_re = re.compile(r"^(\s*)(pub(\([^)]*\))?\s+)?(const\s+)?(unsafe\s+)?(async\s+)?fn\s+(\w+)")
funcs, sizes, pub, pubcrate = [], [], 0, 0
for f in files:
    lines = open(f, encoding="utf-8").read().split("\n")
    sizes.append((len(lines) - (1 if lines[-1] == "" else 0), f))
    for i, line in enumerate(lines):
        s = line.lstrip()
        if s.startswith("pub(crate)") or s.startswith("pub(super)"):
            pubcrate += 1
        elif s.startswith("pub "):
            pub += 1
        m = fn_re.match(line)
        if m and not line.rstrip().endswith(";"):
            ind = m.group(1)
            for j in range(i + 1, len(lines)):
                if lines[j] == ind + "}":
                    funcs.append((j - i + 1, f"{f}:{i + 1} {m.group(7)}"))
                    break
lib = open(os.path.join(src, "lib.rs"), encoding="utf-8").read()
root_pub_mods = re.findall(r"^pub mod (\w+)", lib, re.M)
# A `#[doc(hidden)]` module is reachable by path but not part of the documented surface.
hidden_mods = set(re.findall(r"^#\[doc\(hidden\)\]\n(?:#\[[^\n]*\]\n)*pub mod (\w+)", lib, re.M))
hidden_mods |= set(re.findall(r"^#\[cfg\([^\n]*\)\]\n#\[doc\(hidden\)\]\npub mod (\w+)", lib, re.M))
total = sum(n for n, _ in sizes)
print(f"files {len(files)}, lines {total}, over 1000 lines: {sum(1 for n, _ in sizes if n > 1000)}")
print(f"pub lines {pub}, pub(crate)/pub(super) lines {pubcrate}")
shown = [m for m in root_pub_mods if m not in hidden_mods]
print(f"public modules at the root {len(root_pub_mods)}, documented {len(shown)}: {' '.join(shown)}"
      f" (hidden: {' '.join(m for m in root_pub_mods if m in hidden_mods) or '-'})")
print(f"functions over 100 lines: {sum(1 for n, _ in funcs if n > 100)}")
print("largest files:")
for n, f in sorted(sizes, reverse=True)[:10]:
    print(f"  {n:5} {f}")
print("longest functions:")
for n, f in [x for x in sorted(funcs, reverse=True) if x[0] > 100] or sorted(funcs, reverse=True)[:1]:
    print(f"  {n:5} {f}")
