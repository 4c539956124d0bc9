//! Independent reference computations for the tests. Nothing here shares code with the
//! library's line-space sweep: the point-to-segment integral works in the angle seen
//! from a point of S1, and the Monte Carlo estimator intersects lines with segments
//! directly.
#![allow(dead_code)]

pub mod cli;
pub mod enclosure;

use penumbra::geometry::{cross, DVec2, Segment};
use penumbra::scene::generate::Rng;
use penumbra::scene::SceneSegment;

/// S1 clipped to the front of S2's line, by hand (not `Segment::clip_front`).
pub fn clip(s: &Segment, other: &Segment) -> Option<Segment> {
    let n = {
        let d = other.b - other.a;
        DVec2::new(-d.y, d.x)
    };
    let fa = (s.a - other.a).dot(n);
    let fb = (s.b - other.a).dot(n);
    if fa <= 0.0 && fb <= 0.0 {
        return None;
    }
    if fa >= 0.0 && fb >= 0.0 {
        return Some(*s);
    }
    let t = fa / (fa - fb);
    let c = s.a + (s.b - s.a) * t;
    Some(if fa > 0.0 {
        Segment::new(s.a, c)
    } else {
        Segment::new(c, s.b)
    })
}

fn same(x: &Segment, y: &Segment) -> bool {
    (x.a == y.a && x.b == y.b) || (x.a == y.b && x.b == y.a)
}

/// Clip segment [p, q] to the closed triangle (x, a, b): parameter range in [0, 1].
fn clip_to_triangle(p: DVec2, q: DVec2, tri: [DVec2; 3]) -> Option<(f64, f64)> {
    let area = cross(tri[1] - tri[0], tri[2] - tri[0]);
    if area == 0.0 {
        return None;
    }
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for i in 0..3 {
        let (e0, e1) = (tri[i], tri[(i + 1) % 3]);
        // inside: sign(cross(e1 - e0, x - e0)) == sign(area)
        let f = |x: DVec2| cross(e1 - e0, x - e0) * area.signum();
        let (fp, fq) = (f(p), f(q));
        if fp < 0.0 && fq < 0.0 {
            return None;
        }
        if fp < 0.0 {
            t0 = t0.max(fp / (fp - fq));
        } else if fq < 0.0 {
            t1 = t1.min(fp / (fp - fq));
        }
        if t0 > t1 {
            return None;
        }
    }
    Some((t0, t1))
}

/// Form factor from the point `x` of S1 (unit tangent `t1`) to S2' through occluders:
/// ½ Σ V |Δ sin φ| over the visible pieces of S2', found in S2's own parameter.
pub fn point_form_factor(x: DVec2, t1: DVec2, s2: &Segment, occ: &[SceneSegment]) -> f64 {
    let (a2, b2) = (s2.a, s2.b);
    let e = b2 - a2;
    let mut ev: Vec<(f64, i32, f64)> = Vec::new(); // (s, opaque delta, log delta)
    for o in occ {
        if o.t >= 1.0 {
            continue;
        }
        let Some((t0, t1p)) = clip_to_triangle(o.seg.a, o.seg.b, [x, a2, b2]) else {
            continue;
        };
        let pa = o.seg.a + (o.seg.b - o.seg.a) * t0;
        let pb = o.seg.a + (o.seg.b - o.seg.a) * t1p;
        let proj = |p: DVec2| {
            let d = p - x;
            let den = cross(e, d);
            if den == 0.0 {
                None
            } else {
                Some(cross(x - a2, d) / den)
            }
        };
        let (Some(sa), Some(sb)) = (proj(pa), proj(pb)) else {
            continue;
        };
        let (lo, hi) = (sa.min(sb).max(0.0), sa.max(sb).min(1.0));
        if hi <= lo {
            continue;
        }
        if o.t == 0.0 {
            ev.push((lo, 1, 0.0));
            ev.push((hi, -1, 0.0));
        } else {
            let d = -o.t.ln();
            ev.push((lo, 0, d));
            ev.push((hi, 0, -d));
        }
    }
    ev.sort_by(|p, q| p.0.total_cmp(&q.0));
    // x can sit on S2 itself where S1' and S2' touch: that point sees S2 edge-on.
    let sin_phi = |s: f64| {
        let d = a2 + e * s - x;
        let l = d.length();
        if l > 0.0 {
            d.dot(t1) / l
        } else {
            0.0
        }
    };
    let mut total = 0.0;
    let (mut prev, mut op, mut den) = (0.0, 0i32, 0.0f64);
    let mut piece = |from: f64, to: f64, op: i32, den: f64| {
        if op == 0 && to > from {
            total += 0.5 * (-den.max(0.0)).exp() * (sin_phi(to) - sin_phi(from)).abs();
        }
    };
    for (s, o, d) in ev {
        piece(prev, s, op, den);
        prev = s;
        op += o;
        den += d;
    }
    piece(prev, 1.0, op, den);
    total
}

/// Adaptive Gauss–Kronrod (7, 15) on [a, b] to absolute tolerance `tol`.
#[allow(clippy::excessive_precision)] // the published nodes and weights, digit for digit
pub fn gauss_kronrod(f: &mut dyn FnMut(f64) -> f64, a: f64, b: f64, tol: f64, depth: u32) -> f64 {
    const XK: [f64; 8] = [
        0.991455371120812639206854697526329,
        0.949107912342758524526189684047851,
        0.864864423359769072789712788640926,
        0.741531185599394439863864773280788,
        0.586087235467691130294144845693013,
        0.405845151377397166906606412076961,
        0.207784955007898467600689403773245,
        0.000000000000000000000000000000000,
    ];
    const WK: [f64; 8] = [
        0.022935322010529224963732008058970,
        0.063092092629978553290700663189204,
        0.104790010322250183839876322541518,
        0.140653259715525918745189590510238,
        0.169004726639267902826583426598550,
        0.190350578064785409913256402421014,
        0.204432940075298892414161999234649,
        0.209482141084727828012999174891714,
    ];
    const WG: [f64; 4] = [
        0.129484966168869693270611432679082,
        0.279705391489276667901467771423780,
        0.381830050505118944950369775488975,
        0.417959183673469387755102040816327,
    ];
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WK[7] * fc;
    let mut g = WG[3] * fc;
    for i in 0..7 {
        let x = h * XK[i];
        let (f1, f2) = (f(c - x), f(c + x));
        k += WK[i] * (f1 + f2);
        if i % 2 == 1 {
            g += WG[i / 2] * (f1 + f2);
        }
    }
    let (k, g) = (k * h, g * h);
    // The floor keeps the recursion finite where rounding noise exceeds the halved
    // tolerance: 1e-15 relative is far below the 1e-9 the tests compare at.
    if (k - g).abs() <= tol.max(1e-14 * k.abs()).max(1e-16 * (b - a)) || depth > 22 {
        return k;
    }
    gauss_kronrod(f, a, c, 0.5 * tol, depth + 1) + gauss_kronrod(f, c, b, 0.5 * tol, depth + 1)
}

/// Independent form factor: (1/|S1|) ∫ over S1' of the point form factor.
pub fn reference_form_factor(s1: &Segment, s2: &Segment, scene: &[SceneSegment], tol: f64) -> f64 {
    reference_form_factor_halvings(s1, s2, scene, tol, 23)
}

/// [`reference_form_factor`] with each panel halved at most `halvings` times: near
/// grazing, the rounding of the point form factor (sines of nearly equal angles) can
/// stay above the tolerance however fine the panels, and 23 halvings of every panel
/// then take minutes where a dozen reach the rounding.
pub fn reference_form_factor_halvings(
    s1: &Segment,
    s2: &Segment,
    scene: &[SceneSegment],
    tol: f64,
    halvings: u32,
) -> f64 {
    let (Some(c1), Some(c2)) = (clip(s1, s2), clip(s2, s1)) else {
        return 0.0;
    };
    // Occluders lying on the line of S1 or S2 are never strictly between the two hit
    // points (docs/design.md §2); the closed triangle below would count them, so drop them.
    let on_line = |o: &Segment, l: &Segment| {
        let d = (l.b - l.a).normalize();
        cross(d, o.a - l.a).abs() < 1e-12 && cross(d, o.b - l.a).abs() < 1e-12
    };
    let occ: Vec<SceneSegment> = scene
        .iter()
        .copied()
        .filter(|o| {
            !same(&o.seg, s1) && !same(&o.seg, s2) && !on_line(&o.seg, s1) && !on_line(&o.seg, s2)
        })
        .collect();
    let t1 = (s1.b - s1.a).normalize();
    let len = c1.length();
    let mut f = |s: f64| point_form_factor(c1.a + (c1.b - c1.a) * s, t1, &c2, &occ);
    // Split at 16 panels first so the adaptive rule cannot be fooled by a lucky
    // agreement of Gauss and Kronrod on a single wide panel.
    // The point form factor has kinks where x crosses a line through two endpoints
    // (occluder ends, S2' ends). Gauss–Kronrod can be fooled by a kink inside a wide
    // panel, so split S1' at those crossings first: all pairs for small scenes, the
    // pairs with an S2' end otherwise, plus 64 uniform panels.
    let mut pts: Vec<DVec2> = vec![c2.a, c2.b];
    for o in &occ {
        pts.push(o.seg.a);
        pts.push(o.seg.b);
    }
    let all_pairs = occ.len() <= 40;
    let mut cuts: Vec<f64> = (0..=64).map(|i| i as f64 / 64.0).collect();
    let d1 = c1.b - c1.a;
    for i in 0..pts.len() {
        for j in i + 1..pts.len() {
            if !all_pairs && i >= 2 {
                break;
            }
            let e = pts[j] - pts[i];
            let den = cross(d1, e);
            if den == 0.0 {
                continue;
            }
            let t = cross(pts[i] - c1.a, e) / den;
            if t > 0.0 && t < 1.0 {
                cuts.push(t);
            }
        }
    }
    cuts.sort_by(|a, b| a.total_cmp(b));
    cuts.dedup();
    let mut total = 0.0;
    for w in cuts.windows(2) {
        total += gauss_kronrod(
            &mut f,
            w[0],
            w[1],
            tol * (w[1] - w[0]),
            23 - halvings.min(23),
        );
    }
    total * len / s1.length()
}

/// Monte Carlo over lines: returns (estimate, standard error).
pub fn monte_carlo(
    s1: &Segment,
    s2: &Segment,
    scene: &[SceneSegment],
    n: usize,
    seed: u64,
) -> (f64, f64) {
    let (Some(c1), Some(c2)) = (clip(s1, s2), clip(s2, s1)) else {
        return (0.0, 0.0);
    };
    let occ: Vec<SceneSegment> = scene
        .iter()
        .copied()
        .filter(|o| !same(&o.seg, s1) && !same(&o.seg, s2))
        .collect();
    let pts = [c1.a, c1.b, c2.a, c2.b];
    let c = (pts[0] + pts[1] + pts[2] + pts[3]) * 0.25;
    let r = pts.iter().map(|p| (*p - c).length()).fold(0.0, f64::max) * 1.0001;
    let mut rng = Rng::new(seed);
    let (mut sum, mut sum2) = (0.0, 0.0);
    // Point where the line {x·n = rho} meets segment s, as the coordinate along dir.
    let hit = |s: &Segment, n: DVec2, rho: f64, dir: DVec2| -> Option<f64> {
        let (fa, fb) = (s.a.dot(n) - rho, s.b.dot(n) - rho);
        if (fa > 0.0 && fb > 0.0) || (fa < 0.0 && fb < 0.0) || fa == fb {
            return None;
        }
        let t = fa / (fa - fb);
        Some((s.a + (s.b - s.a) * t).dot(dir))
    };
    for _ in 0..n {
        let th = rng.range(0.0, std::f64::consts::PI);
        let n_ = DVec2::new(th.cos(), th.sin());
        let dir = DVec2::new(-th.sin(), th.cos());
        let rho = c.dot(n_) + rng.range(-r, r);
        let (Some(h1), Some(h2)) = (hit(&c1, n_, rho, dir), hit(&c2, n_, rho, dir)) else {
            continue;
        };
        let (lo, hi) = (h1.min(h2), h1.max(h2));
        let mut vis = 1.0;
        for o in &occ {
            if let Some(h) = hit(&o.seg, n_, rho, dir) {
                if h > lo && h < hi {
                    vis *= o.t;
                    if vis == 0.0 {
                        break;
                    }
                }
            }
        }
        sum += vis;
        sum2 += vis * vis;
    }
    let nf = n as f64;
    let mean = sum / nf;
    let var = (sum2 / nf - mean * mean).max(0.0);
    let measure = std::f64::consts::PI * 2.0 * r;
    let k = measure / (2.0 * s1.length());
    (mean * k, (var / nf).sqrt() * k)
}

/// A random scene of `n` small occluders between a bottom S1 and a top S2.
pub fn random_occluders(n: usize, seed: u64, transparent: bool) -> Vec<SceneSegment> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let c = DVec2::new(rng.range(-0.4, 1.4), rng.range(0.15, 1.85));
            let ang = rng.range(0.0, std::f64::consts::PI);
            let len = rng.range(0.01, 0.08);
            let d = DVec2::new(ang.cos(), ang.sin()) * (0.5 * len);
            let t = if transparent && rng.f64() < 0.3 {
                rng.range(0.1, 0.9)
            } else {
                0.0
            };
            SceneSegment {
                seg: Segment::new(c - d, c + d),
                t,
            }
        })
        .collect()
}
