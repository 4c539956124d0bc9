"""Independent truths, written in Python from the definitions (docs/design.md §2):
Hottel's crossed strings, the taut strings around one blocker, and a direct
quadrature of the line-space integral, exact in ρ at each θ."""

from __future__ import annotations

import math

import numpy as np


def dist(p, q) -> float:
    return math.hypot(q[0] - p[0], q[1] - p[1])


def length(s) -> float:
    return dist(s[:2], s[2:])


def crossed_strings(s1, s2) -> float:
    """F(S1 → S2) with nothing in between, S1 and S2 each wholly in front of the
    other: (crossed − uncrossed strings) / (2 |S1|). With S1 = a1→b1 and S2 = a2→b2
    facing, the crossed strings are a1a2 and b1b2."""
    a1, b1, a2, b2 = s1[:2], s1[2:], s2[:2], s2[2:]
    return (dist(a1, a2) + dist(b1, b2) - dist(a1, b2) - dist(b1, a2)) / (2 * length(s1))


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def crosses(p, q, a, b) -> bool:
    """Whether the open segments pq and ab cross at one interior point."""
    d1, d2 = _cross(a, b, p), _cross(a, b, q)
    d3, d4 = _cross(p, q, a), _cross(p, q, b)
    return d1 * d2 < 0 and d3 * d4 < 0


def taut(p, q, blocker) -> float:
    """The shortest path from p to q around one opaque segment."""
    a, b = blocker[:2], blocker[2:]
    if not crosses(p, q, a, b):
        return dist(p, q)
    return min(dist(p, a) + dist(a, q), dist(p, b) + dist(b, q))


def taut_strings(s1, s2, blocker) -> float:
    """Hottel's strings stretched around one blocker that leaves a single window
    between S1 and S2 (it reaches past one side of both)."""
    a1, b1, a2, b2 = s1[:2], s1[2:], s2[:2], s2[2:]
    crossed = taut(a1, a2, blocker) + taut(b1, b2, blocker)
    uncrossed = taut(a1, b2, blocker) + taut(b1, a2, blocker)
    return (crossed - uncrossed) / (2 * length(s1))


def _hit(seg, u, v, rho):
    """Where the line {x·u = rho} meets segment `seg`, as the coordinate along v, or
    None when it misses."""
    p, q = np.array(seg[:2]), np.array(seg[2:])
    dp, dq = p @ u - rho, q @ u - rho
    if dp == dq:
        return None
    s = dp / (dp - dq)
    if not (0.0 <= s <= 1.0):
        return None
    x = p + s * (q - p)
    return float(x @ v)


def quadrature(s1, s2, occluders=(), n_theta=20000) -> float:
    """F(S1 → S2) = 1/(2|S1|) ∫∫ χ V dρ dθ (S1 and S2 each wholly in front of the
    other): at each θ the visible measure is exact (χ and V are constant between the
    ρ of all end points and crossings, tested at each interval's midpoint); θ by the
    midpoint rule on n_theta cells."""
    segs = [s1, s2] + [o[0] for o in occluders]
    pts = [np.array(s[:2]) for s in segs] + [np.array(s[2:]) for s in segs]
    # Crossings of the occluders' supporting lines with S1's and S2's.
    for o, _ in occluders:
        for s in (s1, s2):
            a, b = np.array(o[:2]), np.array(o[2:])
            c, d = np.array(s[:2]), np.array(s[2:])
            m = np.array([[b[0] - a[0], c[0] - d[0]], [b[1] - a[1], c[1] - d[1]]])
            if abs(np.linalg.det(m)) > 1e-15:
                t = np.linalg.solve(m, c - a)
                pts.append(a + t[0] * (b - a))
    total = 0.0
    h = math.pi / n_theta
    for i in range(n_theta):
        th = (i + 0.5) * h
        u = np.array([math.cos(th), math.sin(th)])
        v = np.array([-math.sin(th), math.cos(th)])
        rhos = sorted({float(p @ u) for p in pts})
        m = 0.0
        for r0, r1 in zip(rhos[:-1], rhos[1:]):
            rho = 0.5 * (r0 + r1)
            t1, t2 = _hit(s1, u, v, rho), _hit(s2, u, v, rho)
            if t1 is None or t2 is None:
                continue
            lo, hi = min(t1, t2), max(t1, t2)
            vis = 1.0
            for o, tr in occluders:
                to = _hit(o, u, v, rho)
                if to is not None and lo < to < hi:
                    vis *= tr
            m += vis * (r1 - r0)
        total += m * h
    return total / (2 * length(s1))


def polygon(n: int, radius: float = 1.0, phase: float = 0.1) -> np.ndarray:
    """The n sides of a regular polygon, counter-clockwise, each side's front (its
    left) facing the inside."""
    ang = phase + 2 * math.pi * np.arange(n + 1) / n
    x, y = radius * np.cos(ang), radius * np.sin(ang)
    return np.column_stack([x[:-1], y[:-1], x[1:], y[1:]]).astype(np.float64)


def polygon_matrix(sides: np.ndarray) -> np.ndarray:
    """The view factors of a convex polygon by crossed strings (every pair sees the
    whole of the other; neighbours share a corner, F_ii = 0)."""
    k = len(sides)
    f = np.zeros((k, k))
    for i in range(k):
        for j in range(k):
            if i != j:
                # Side j runs counter-clockwise too, so it faces side i as a2→b2.
                f[i, j] = crossed_strings(sides[i], sides[j])
    return f
