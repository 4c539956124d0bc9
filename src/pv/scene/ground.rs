//! The ground of one step: its straight parts before any cut (flat, sloped or a
//! terrain polyline; infinite or cut at given `x`), where it is cut, and its pieces,
//! half-lines and carriers.

use super::{merge_cuts, Beam, Interval, StepScene, Surface, SurfaceKind, GROUND_LINE_BASE};
use crate::geometry::{cross, perp, DVec2};
use crate::pv::model::{Albedo, Extent, Profile, PvArray};
use crate::pv::sweep::{Carrier, Piece, NONE};

/// The ground's straight parts before any cut: the terrain's corners, the directions it
/// goes on in at both ends, and its pieces (finite, or half-lines).
pub(super) struct BaseGround {
    pub(super) corners: Vec<DVec2>,
    pub(super) left: DVec2,
    pub(super) right: DVec2,
    pub(super) pieces: Vec<(DVec2, DVec2, bool)>,
}

pub(super) fn base_ground(array: &PvArray) -> BaseGround {
    let (corners, left, right) = match &array.ground.profile {
        Profile::Flat => (Vec::new(), DVec2::new(-1.0, 0.0), DVec2::new(1.0, 0.0)),
        Profile::Slope(deg) => {
            let (s, c) = deg.to_radians().sin_cos();
            (Vec::new(), DVec2::new(-c, -s), DVec2::new(c, s))
        }
        Profile::Polyline(p) => {
            let n = p.len();
            let l = (p[0] - p[1]).normalize();
            let r = (p[n - 1] - p[n - 2]).normalize();
            let inner = if n > 2 {
                p[1..n - 1].to_vec()
            } else {
                Vec::new()
            };
            (inner, l, r)
        }
    };
    let y = |x: f64| array.ground_y(x);
    let mut pieces = Vec::new();
    match array.ground.extent {
        Extent::Infinite => {
            let first = corners.first().copied().unwrap_or(DVec2::new(0.0, y(0.0)));
            let last = corners.last().copied().unwrap_or(first);
            pieces.push((first, left, true));
            for w in corners.windows(2) {
                pieces.push((w[0], w[1], false));
            }
            pieces.push((last, right, true));
        }
        Extent::Truncated { from, to } => {
            let mut xs = vec![from];
            xs.extend(corners.iter().map(|c| c.x).filter(|&x| x > from && x < to));
            xs.push(to);
            for w in xs.windows(2) {
                pieces.push((DVec2::new(w[0], y(w[0])), DVec2::new(w[1], y(w[1])), false));
            }
        }
    }
    BaseGround {
        corners,
        left,
        right,
        pieces,
    }
}

/// Where the ray `p − λ·dir` (λ > 0) first meets the ground, if it does.
pub(super) fn ground_hit(base: &BaseGround, p: DVec2, dir: DVec2) -> Option<DVec2> {
    let mut best: Option<(f64, DVec2)> = None;
    for &(a, b, inf) in &base.pieces {
        let v = if inf { b } else { b - a };
        let den = cross(-dir, v);
        if den == 0.0 {
            continue;
        }
        // p − λ dir = a + μ v
        let r = a - p;
        let lambda = cross(r, v) / den;
        let mu = cross(r, -dir) / den;
        let inside = if inf {
            mu >= 0.0
        } else {
            (0.0..=1.0).contains(&mu)
        };
        if lambda > 0.0 && inside && best.is_none_or(|(l, _)| lambda < l) {
            best = Some((lambda, p - lambda * dir));
        }
    }
    best.map(|b| b.1)
}

/// Where the line through `a` and `b` meets the ground's pieces.
pub(super) fn line_ground_hits(base: &BaseGround, a: DVec2, b: DVec2, out: &mut Vec<f64>) {
    let d = b - a;
    for &(p, q, inf) in &base.pieces {
        let v = if inf { q } else { q - p };
        let den = cross(d, v);
        if den == 0.0 {
            continue;
        }
        let r = p - a;
        let mu = cross(r, d) / den;
        let inside = if inf {
            mu >= 0.0
        } else {
            (0.0..=1.0).contains(&mu)
        };
        if inside {
            out.push(p.x + mu * v.x);
        }
    }
}

/// What a ground piece needs to know of the light and the terrain.
pub(super) struct GroundLight<'a> {
    pub(super) beam: &'a [Interval],
    pub(super) albedo: Option<f64>,
    pub(super) runs: &'a [DVec2],
}

impl GroundLight<'_> {
    /// The straight run of the terrain that `x` lies on (0 before its first corner).
    fn run_of(&self, x: f64) -> u32 {
        self.runs.iter().filter(|c| c.x <= x).count() as u32
    }
}

/// The scale of the ground's cut merging at `x`.
pub(super) fn ground_scale(x: f64) -> f64 {
    x.abs().max(1.0)
}

impl StepScene {
    /// Where the ground is cut: the terrain's corners, where the beam changes, the
    /// shadows' ends, where each row's plane meets it, where the albedo changes, and the
    /// far cells; sorted and merged.
    pub(super) fn ground_cuts(&self, array: &PvArray, base: &BaseGround, beam: &Beam) -> Vec<f64> {
        let mut xs: Vec<f64> = base.corners.iter().map(|c| c.x).collect();
        xs.extend(beam.ground.iter().flat_map(|&(l, h, _)| [l, h]));
        xs.extend_from_slice(&beam.shadow_cuts);
        for r in &self.rows {
            if r[0].y != r[1].y {
                line_ground_hits(base, r[0], r[1], &mut xs);
            }
        }
        if let Albedo::Pieces(p) = &array.ground.albedo {
            xs.extend(p.iter().map(|q| q.0));
        }
        merge_cuts(&mut xs, ground_scale);
        if array.ground.far_cells > 0 && !xs.is_empty() {
            let (lo, hi) = (xs[0], xs[xs.len() - 1]);
            let mut d = 0.0;
            let mut step = array.ground.far_first;
            for _ in 0..array.ground.far_cells {
                d += step;
                step *= 2.0;
                xs.push(lo - d);
                xs.push(hi + d);
            }
            merge_cuts(&mut xs, ground_scale);
        }
        xs
    }

    /// A finite piece of ground from the point `pa` at `xa` to the point `pb` at `xb`.
    fn push_ground_piece(
        &mut self,
        array: &PvArray,
        light: &GroundLight,
        (pa, xa): (u32, f64),
        (pb, xb): (u32, f64),
    ) {
        let y = |x: f64| array.ground_y(x);
        let (a, b) = (DVec2::new(xa, y(xa)), DVec2::new(xb, y(xb)));
        let id = self.surfaces.len() as u32;
        let mid = 0.5 * (xa + xb);
        let normal = perp(b - a).normalize();
        self.surfaces.push(Surface {
            kind: SurfaceKind::Ground,
            a,
            b,
            infinite: false,
            length: (b - a).length(),
            normal,
            beam: beam_at(light.beam, mid),
            reflectance: albedo_at(array, light.albedo, mid),
            transmittance: 0.0,
        });
        self.pieces.push(Piece {
            a: pa,
            b: pb,
            t: 0.0,
            front: id,
            back: NONE,
            line: GROUND_LINE_BASE + light.run_of(mid),
            normal,
        });
    }

    /// The ground from `from` to `to`, cut at `xs`.
    pub(super) fn add_truncated_ground(
        &mut self,
        array: &PvArray,
        light: &GroundLight,
        mut xs: Vec<f64>,
        from: f64,
        to: f64,
    ) {
        xs.retain(|&x| x > from && x < to);
        xs.insert(0, from);
        xs.push(to);
        merge_cuts(&mut xs, ground_scale);
        if xs.len() < 2 {
            xs = vec![from, to];
        }
        let y = |x: f64| array.ground_y(x);
        let mut prev = self.points.push(DVec2::new(xs[0], y(xs[0])), false);
        for w in xs.windows(2) {
            let next = self.points.push(DVec2::new(w[1], y(w[1])), false);
            self.push_ground_piece(array, light, (prev, w[0]), (next, w[1]));
            prev = next;
        }
    }

    /// The ground without end, cut at `xs`: a half-line, the finite pieces, a half-line.
    pub(super) fn add_infinite_ground(
        &mut self,
        array: &PvArray,
        light: &GroundLight,
        base: &BaseGround,
        mut xs: Vec<f64>,
    ) {
        if xs.is_empty() {
            xs.push(array.rows.first().map_or(0.0, |r| r.x));
        }
        let y = |x: f64| array.ground_y(x);
        let pts: Vec<u32> = xs
            .iter()
            .map(|&x| self.points.push(DVec2::new(x, y(x)), false))
            .collect();
        let left_dir = self.points.push(base.left, true);
        let right_dir = self.points.push(base.right, true);
        let (x0, xn) = (xs[0], xs[xs.len() - 1]);
        let half_line = |at: f64, dir: DVec2, normal: DVec2, beam_x: f64, albedo_x: f64| Surface {
            kind: SurfaceKind::Ground,
            a: DVec2::new(at, y(at)),
            b: dir,
            infinite: true,
            length: f64::INFINITY,
            normal,
            beam: beam_at(light.beam, beam_x),
            reflectance: albedo_at(array, light.albedo, albedo_x),
            transmittance: 0.0,
        };
        let nl = perp(-base.left);
        let left = self.surfaces.len() as u32;
        self.surfaces
            .push(half_line(x0, base.left, nl, x0 - 1.0, f64::NEG_INFINITY));
        self.pieces.push(Piece {
            a: left_dir,
            b: pts[0],
            t: 0.0,
            front: left,
            back: NONE,
            line: GROUND_LINE_BASE,
            normal: nl,
        });
        for (i, w) in xs.windows(2).enumerate() {
            self.push_ground_piece(array, light, (pts[i], w[0]), (pts[i + 1], w[1]));
        }
        let nr = perp(base.right);
        let right = self.surfaces.len() as u32;
        self.surfaces
            .push(half_line(xn, base.right, nr, xn + 1.0, f64::INFINITY));
        self.pieces.push(Piece {
            a: pts[pts.len() - 1],
            b: right_dir,
            t: 0.0,
            front: right,
            back: NONE,
            line: GROUND_LINE_BASE + base.corners.len() as u32,
            normal: nr,
        });
        self.far = Some((left, right));
    }

    /// One carrier per straight run of finite ground pieces.
    pub(super) fn add_ground_carriers(&mut self) {
        let mut i = self.first_ground;
        while i < self.surfaces.len() {
            if self.surfaces[i].infinite {
                i += 1;
                continue;
            }
            let line = self.ground_line(i);
            let start = i;
            let mut j = i;
            while j + 1 < self.surfaces.len()
                && !self.surfaces[j + 1].infinite
                && self.ground_line(j + 1) == line
            {
                j += 1;
            }
            let origin = self.surfaces[start].a;
            let end = self.surfaces[j].b;
            let length = (end - origin).length();
            let dir = (end - origin) / length;
            let pieces = (start..=j)
                .map(|s| {
                    let e = if s == j {
                        length
                    } else {
                        (self.surfaces[s].b - origin).length()
                    };
                    (e, s as u32)
                })
                .collect();
            self.carriers.push(Carrier {
                origin,
                dir,
                length,
                line,
                pieces,
                blockers: Vec::new(),
            });
            i = j + 1;
        }
    }

    fn ground_line(&self, surface: usize) -> u32 {
        self.pieces
            .iter()
            .find(|p| p.front == surface as u32)
            .map_or(NONE, |p| p.line)
    }
}

fn albedo_at(array: &PvArray, series: Option<f64>, x: f64) -> f64 {
    match &array.ground.albedo {
        Albedo::Uniform(a) => series.unwrap_or(*a),
        Albedo::Pieces(p) => p.iter().find(|q| x < q.0).or(p.last()).map_or(0.0, |q| q.1),
    }
}

/// The fraction of the beam at `x` of the intervals `iv` (0 outside them).
fn beam_at(iv: &[(f64, f64, f64)], x: f64) -> f64 {
    iv.iter()
        .find(|&&(l, h, _)| l <= x && x <= h)
        .map_or(0.0, |p| p.2)
}
