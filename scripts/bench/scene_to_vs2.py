#!/usr/bin/env python3
"""Write a penumbra scene (formats/scene.md, version 2, opaque occluders) as a View2D
.vs2 input file, for measuring View2D on the same geometry (scripts/bench/matrix.sh).

    scene_to_vs2.py SCENE EPS MAXR > OUT.vs2

Surfaces (segment lines with keys) become S records, in file order; the other segments
O records (View2D has no transmittance: a semi-transparent occluder is refused). Every
segment end is its own vertex, written with 17 significant digits (View2D reads them as
32-bit floats, one of its known limits)."""
import sys


def main():
    path, eps, maxr = sys.argv[1], sys.argv[2], sys.argv[3]
    surfaces, occluders = [], []
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            fields = line.split()
            nums = [x for x in fields if "=" not in x]
            keys = dict(x.split("=", 1) for x in fields if "=" in x)
            if not nums:
                continue  # a directive such as enclosure=1
            if len(nums) not in (4, 5):
                sys.exit(f"error: {path}: a segment line with {len(nums)} numbers")
            x0, y0, x1, y1 = (float(v) for v in nums[:4])
            t = float(nums[4]) if len(nums) == 5 else 0.0
            if keys:
                if "combine" in keys:
                    sys.exit(f"error: {path}: combine= is not written as View2D records")
                surfaces.append((x0, y0, x1, y1))
            elif t == 0.0:
                occluders.append((x0, y0, x1, y1))
            elif t < 1.0:
                sys.exit(f"error: {path}: View2D has no transmittance (t = {t})")
    out = ["T  penumbra scene " + path.rsplit("/", 1)[-1],
           "! encl list eps maxr minr emit",
           f"C  0 0 {eps} {maxr} 0 0",
           "G  2"]
    segs = surfaces + occluders
    for i, (x0, y0, x1, y1) in enumerate(segs):
        out.append(f"V {2 * i + 1} {x0:.17g} {y0:.17g}")
        out.append(f"V {2 * i + 2} {x1:.17g} {y1:.17g}")
    for i in range(len(surfaces)):
        out.append(f"S {i + 1} {2 * i + 1} {2 * i + 2} 0 0 0 0.9 s{i + 1}")
    for j in range(len(occluders)):
        i = len(surfaces) + j
        out.append(f"O {i + 1} {2 * i + 1} {2 * i + 2}")
    out.append("End of data")
    print("\n".join(out))


main()
