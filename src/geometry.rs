//! Flatland geometry in f64: segments, boxes, front-side clipping and line space.
//!
//! Conventions (docs/design.md §1): a segment's front is the side of its left normal
//! `perp(b - a)`, `perp(x, y) = (-y, x)`. A line is `L(ρ, θ) = { x : x·u(θ) = ρ }` with
//! `u(θ) = (cos θ, sin θ)` and `v(θ) = (-sin θ, cos θ)` running along it.

#[doc(no_inline)]
pub use glam::DVec2;

/// The named tolerances of the whole crate, one place for each meaning (a bare `1e-12`
/// in the code says nothing about which of them it is).
pub(crate) mod tolerance {
    /// Relative slack of a geometric predicate (do two hulls touch, is a point on a
    /// line, does a swap fall inside an interval): a multiple of the coordinates' scale
    /// that absorbs the rounding of one or two products, so that a touching case is
    /// taken on the safe side.
    pub(crate) const REL_SLACK: f64 = 1e-12;
    /// A density `-ln t` below which a piece lets through all the light it meets: with
    /// `t = e^-1e-12` the difference from 1 is below f64's resolution near 1.
    pub(crate) const MIN_DENSITY: f64 = 1e-12;
    /// Two segments *lie on one another* (formats/scene.md, S-COINCIDE) when every end of
    /// each is within this multiple of the longer one's length from the other's line, and
    /// they share a stretch longer than that ([`super::Segment::lies_on`]). One rule for
    /// every path (`ff`, `query`, the matrices), relative to the pair alone: a scene's size
    /// (a sky box around a small array) does not merge its small parts.
    pub(crate) const COINCIDE_SLACK: f64 = 1e-12;
}

/// Direction of the normal of the lines of angle `theta`.
#[inline]
pub fn u(theta: f64) -> DVec2 {
    let (s, c) = theta.sin_cos();
    DVec2::new(c, s)
}

/// Direction along the lines of angle `theta`.
#[inline]
pub fn v(theta: f64) -> DVec2 {
    let (s, c) = theta.sin_cos();
    DVec2::new(-s, c)
}

/// `perp(x, y) = (-y, x)`: a quarter turn counter-clockwise.
#[inline]
pub fn perp(p: DVec2) -> DVec2 {
    DVec2::new(-p.y, p.x)
}

/// 2D cross product `a.x b.y - a.y b.x`.
#[inline]
pub fn cross(a: DVec2, b: DVec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// `|d|` without underflow or overflow. `sqrt(x² + y²)` (glam's `length`) is 0 for
/// |d| below about 1e-162 and ∞ above 1e154, and a zero length turned a short emitter's
/// form factor into 0/0. The plain formula is kept where its square is a normal number,
/// so results there keep their bits.
#[inline]
pub(crate) fn length(d: DVec2) -> f64 {
    let l2 = d.length_squared();
    if l2.is_normal() {
        l2.sqrt()
    } else {
        d.x.hypot(d.y)
    }
}

/// The segment from `a` to `b`. Its front is the side of its left normal; scene and
/// request segments must have `a != b` (the scene reader and the query check it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Start: the front is on the left looking from `a` to `b`.
    pub a: DVec2,
    /// End.
    pub b: DVec2,
}

impl Segment {
    /// The segment from `a` to `b` (not checked: see the type's docs).
    pub const fn new(a: DVec2, b: DVec2) -> Self {
        Segment { a, b }
    }

    /// The segment from `(x0, y0)` to `(x1, y1)`, the order of the scene format.
    pub fn from_coords(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Segment::new(DVec2::new(x0, y0), DVec2::new(x1, y1))
    }

    /// `|b − a|` (see `length`).
    pub fn length(&self) -> f64 {
        length(self.b - self.a)
    }

    /// `(a + b) / 2`.
    pub fn midpoint(&self) -> DVec2 {
        (self.a + self.b) * 0.5
    }

    /// Unit left normal: the front side.
    pub fn normal(&self) -> DVec2 {
        let d = self.b - self.a;
        if d.length_squared().is_normal() {
            perp(d).normalize()
        } else {
            perp(d) / length(d)
        }
    }

    /// Orientation angle of `b - a`, in (-π, π].
    pub fn angle(&self) -> f64 {
        let d = self.b - self.a;
        d.y.atan2(d.x)
    }

    /// Signed distance of `p` from the supporting line, positive on the front side.
    pub fn side(&self, p: DVec2) -> f64 {
        let d = self.b - self.a;
        let l2 = d.length_squared();
        if l2.is_normal() {
            cross(d, p - self.a) / l2.sqrt()
        } else {
            // Unit direction first: for a very short segment `cross(d, p - a)` would
            // underflow before the division restored its scale.
            cross(d / length(d), p - self.a)
        }
    }

    /// The distance below which `self` and `other` count as lying on one line:
    /// `tolerance::COINCIDE_SLACK` (1e-12) times the longer one's length.
    pub fn coincide_tolerance(&self, other: &Segment) -> f64 {
        tolerance::COINCIDE_SLACK * self.length().max(other.length())
    }

    /// Whether every end of each segment lies within [`Self::coincide_tolerance`] of the
    /// other's supporting line (formats/scene.md, S-COINCIDE), whether or not they overlap.
    pub fn on_one_line(&self, other: &Segment) -> bool {
        let tol = self.coincide_tolerance(other);
        self.side(other.a).abs() <= tol
            && self.side(other.b).abs() <= tol
            && other.side(self.a).abs() <= tol
            && other.side(self.b).abs() <= tol
    }

    /// Whether `self` and `other` lie on one another (formats/scene.md, S-COINCIDE): on
    /// one line ([`Self::on_one_line`]) and sharing a stretch longer than the tolerance.
    /// Symmetric, and blind to the segments' directions (a plate's two faces lie on one
    /// another).
    pub fn lies_on(&self, other: &Segment) -> bool {
        if !self.on_one_line(other) {
            return false;
        }
        let (long, short) = if self.length() >= other.length() {
            (self, other)
        } else {
            (other, self)
        };
        let d = (long.b - long.a) / length(long.b - long.a);
        let (p, q) = ((short.a - long.a).dot(d), (short.b - long.a).dot(d));
        let overlap = p.max(q).min(long.length()) - p.min(q).max(0.0);
        overlap > self.coincide_tolerance(other)
    }

    /// The same segment with its ends swapped (its front flips).
    pub fn reversed(&self) -> Self {
        Segment::new(self.b, self.a)
    }

    /// The part of `self` on the front side of the supporting line of `other`
    /// (`S1'` of docs/design.md §2 is `s1.clip_front(&s2)`). `None` when that part has zero
    /// length: wholly behind, or lying on the line of `other`.
    pub fn clip_front(&self, other: &Segment) -> Option<Segment> {
        let fa = other.side(self.a);
        let fb = other.side(self.b);
        if !(fa > 0.0 || fb > 0.0) {
            return None;
        }
        if fa >= 0.0 && fb >= 0.0 {
            return Some(*self);
        }
        let t = fa / (fa - fb);
        let cut = self.a + (self.b - self.a) * t;
        let s = if fa > 0.0 {
            Segment::new(self.a, cut)
        } else {
            Segment::new(cut, self.b)
        };
        if s.a == s.b {
            None
        } else {
            Some(s)
        }
    }

    /// Intersection point of the two supporting lines, `None` if parallel.
    pub fn line_intersection(&self, other: &Segment) -> Option<DVec2> {
        let d1 = self.b - self.a;
        let d2 = other.b - other.a;
        let den = cross(d1, d2);
        if den == 0.0 {
            return None;
        }
        let t = cross(other.a - self.a, d2) / den;
        Some(self.a + d1 * t)
    }

    /// The ρ-interval of the lines of angle `theta` that meet the segment.
    pub fn rho_range(&self, theta: f64) -> (f64, f64) {
        let uu = u(theta);
        let ra = self.a.dot(uu);
        let rb = self.b.dot(uu);
        if ra <= rb {
            (ra, rb)
        } else {
            (rb, ra)
        }
    }

    /// Minimum Euclidean distance between two segments (0 if they touch or cross).
    pub fn distance(&self, other: &Segment) -> f64 {
        if self.intersects(other) {
            return 0.0;
        }
        point_segment_distance(self.a, other)
            .min(point_segment_distance(self.b, other))
            .min(point_segment_distance(other.a, self))
            .min(point_segment_distance(other.b, self))
    }

    /// Closed intersection test (touching counts).
    pub fn intersects(&self, other: &Segment) -> bool {
        let o1 = orient(self.a, self.b, other.a);
        let o2 = orient(self.a, self.b, other.b);
        let o3 = orient(other.a, other.b, self.a);
        let o4 = orient(other.a, other.b, self.b);
        if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
            return true;
        }
        (o1 == 0.0 && on_segment(self.a, self.b, other.a))
            || (o2 == 0.0 && on_segment(self.a, self.b, other.b))
            || (o3 == 0.0 && on_segment(other.a, other.b, self.a))
            || (o4 == 0.0 && on_segment(other.a, other.b, self.b))
    }
}

fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    let o = cross(b - a, c - a);
    if o > 0.0 {
        1.0
    } else if o < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn on_segment(a: DVec2, b: DVec2, p: DVec2) -> bool {
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

/// Euclidean distance from `p` to the closest point of `s` (`s` of non-zero length).
pub(crate) fn point_segment_distance(p: DVec2, s: &Segment) -> f64 {
    let d = s.b - s.a;
    let l2 = d.length_squared();
    let t = ((p - s.a).dot(d) / l2).clamp(0.0, 1.0);
    (s.a + d * t - p).length()
}

/// Axis-aligned box. A box may have zero width or height (a horizontal or vertical
/// segment's box): every test here is closed so such boxes still behave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lower-left corner (smallest x and y).
    pub min: DVec2,
    /// Upper-right corner (largest x and y).
    pub max: DVec2,
}

impl Aabb {
    /// The empty box: the identity of `union`.
    pub const EMPTY: Aabb = Aabb {
        min: DVec2::new(f64::INFINITY, f64::INFINITY),
        max: DVec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    };

    /// The tight box of a segment.
    pub fn from_segment(s: &Segment) -> Self {
        Aabb {
            min: s.a.min(s.b),
            max: s.a.max(s.b),
        }
    }

    /// No point inside: `min > max` on an axis, or a NaN corner. A degenerate box (a
    /// point or a line) is not empty.
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y)
    }

    /// The smallest box holding both.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// The smallest box holding this one and `p`.
    pub fn grow_point(&self, p: DVec2) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// `(min + max) / 2`: the origin of a cluster's frame (docs/design.md §3.2).
    pub fn center(&self) -> DVec2 {
        (self.min + self.max) * 0.5
    }

    /// `(W, H) = max − min`.
    pub fn size(&self) -> DVec2 {
        self.max - self.min
    }

    /// `w(θ) = W |cos θ| + H |sin θ|`: the ρ-extent of the lines of angle θ that cross
    /// the box (the paper's δρ).
    pub fn width_at(&self, theta: f64) -> f64 {
        let s = self.size();
        s.x * theta.cos().abs() + s.y * theta.sin().abs()
    }

    /// The ρ-interval of the lines of angle θ that cross the box.
    pub fn rho_range(&self, theta: f64) -> (f64, f64) {
        let c = self.center().dot(u(theta));
        let h = 0.5 * self.width_at(theta);
        (c - h, c + h)
    }

    /// Closed test: is `p` inside or on the boundary?
    pub fn contains_point(&self, p: DVec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Closed test: is all of `o` inside this box?
    pub fn contains_box(&self, o: &Aabb) -> bool {
        self.contains_point(o.min) && self.contains_point(o.max)
    }

    /// Closed test: do the boxes share a point (touching counts)?
    pub fn intersects_box(&self, o: &Aabb) -> bool {
        self.min.x <= o.max.x
            && o.min.x <= self.max.x
            && self.min.y <= o.max.y
            && o.min.y <= self.max.y
    }

    /// The corners counter-clockwise from `min`.
    pub fn corners(&self) -> [DVec2; 4] {
        [
            self.min,
            DVec2::new(self.max.x, self.min.y),
            self.max,
            DVec2::new(self.min.x, self.max.y),
        ]
    }

    /// Closed test: does the segment touch the box?
    pub fn intersects_segment(&self, s: &Segment) -> bool {
        self.clip_segment(s).is_some()
    }

    /// The parameter range `[t0, t1]` of `s.a + t (s.b − s.a)` inside the closed box
    /// (Liang–Barsky), `None` if the segment misses it. A NaN coordinate counts as a
    /// miss.
    pub fn clip_segment(&self, s: &Segment) -> Option<(f64, f64)> {
        let d = s.b - s.a;
        let mut t0 = 0.0f64;
        let mut t1 = 1.0f64;
        for (p, q) in [
            (-d.x, s.a.x - self.min.x),
            (d.x, self.max.x - s.a.x),
            (-d.y, s.a.y - self.min.y),
            (d.y, self.max.y - s.a.y),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
                if t0 > t1 || t0.is_nan() || t1.is_nan() {
                    return None;
                }
            }
        }
        Some((t0, t1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_front_keeps_the_front_part() {
        let s2 = Segment::from_coords(0.0, 0.0, 1.0, 0.0); // front is +y
        let s1 = Segment::from_coords(0.5, -1.0, 0.5, 1.0);
        let c = s1.clip_front(&s2).unwrap();
        assert_eq!(c.a, DVec2::new(0.5, 0.0));
        assert_eq!(c.b, DVec2::new(0.5, 1.0));
        assert!(s1.reversed().clip_front(&s2).is_some());
        let behind = Segment::from_coords(0.0, -1.0, 1.0, -2.0);
        assert!(behind.clip_front(&s2).is_none());
        let on_line = Segment::from_coords(2.0, 0.0, 3.0, 0.0);
        assert!(on_line.clip_front(&s2).is_none());
    }

    #[test]
    fn box_width_matches_corner_projection() {
        let b = Aabb {
            min: DVec2::new(-1.0, 2.0),
            max: DVec2::new(3.0, 2.5),
        };
        for i in 0..64 {
            let th = i as f64 * std::f64::consts::PI / 64.0;
            let ps: Vec<f64> = b.corners().iter().map(|c| c.dot(u(th))).collect();
            let lo = ps.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = ps.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let (a, z) = b.rho_range(th);
            assert!((a - lo).abs() < 1e-12 && (z - hi).abs() < 1e-12);
        }
    }

    #[test]
    fn zero_width_box_still_intersects() {
        let s = Segment::from_coords(0.0, 0.0, 0.0, 1.0);
        let b = Aabb::from_segment(&s);
        assert_eq!(b.size().x, 0.0);
        assert!(b.intersects_segment(&Segment::from_coords(-1.0, 0.5, 1.0, 0.5)));
        assert!(b.intersects_segment(&s));
        assert!(!b.intersects_segment(&Segment::from_coords(0.1, 0.0, 0.1, 1.0)));
    }

    /// The rule of formats/scene.md S-COINCIDE: within 1e-12 of the longer length, with
    /// a shared stretch; translation and power-of-two scaling do not change it.
    #[test]
    fn lying_on_one_another_is_relative_to_the_pair() {
        let s = Segment::from_coords(0.2, 0.5, 0.8, 0.5);
        for (gap, on) in [
            (1e-15, true),
            (5e-13, true),
            (5.9e-13, true),
            (7e-13, false),
        ] {
            let t = Segment::from_coords(0.8, 0.5 + gap, 0.2, 0.5 + gap);
            assert_eq!(s.lies_on(&t), on, "gap {gap}");
            assert_eq!(t.lies_on(&s), on, "gap {gap}");
            let far = |x: &Segment| {
                let o = DVec2::new(1.0, -2.0);
                Segment::new(x.a * 0.25 + o, x.b * 0.25 + o)
            };
            assert_eq!(far(&s).lies_on(&far(&t)), on, "gap {gap}, moved");
        }
        // Collinear, touching at an end: on one line, not on one another.
        let next = Segment::from_coords(0.8, 0.5, 1.0, 0.5);
        assert!(s.on_one_line(&next) && !s.lies_on(&next));
        // A sky box does not matter: the rule looks at the pair alone.
        let tiny = Segment::from_coords(0.0, 0.0, 1e-9, 0.0);
        let twin = Segment::from_coords(1e-9, 1e-22, 0.0, 1e-22);
        assert!(tiny.lies_on(&twin));
        let apart = Segment::from_coords(1e-9, 1e-20, 0.0, 1e-20);
        assert!(!tiny.lies_on(&apart));
    }

    #[test]
    fn distances() {
        let a = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
        let b = Segment::from_coords(0.0, 1.0, 1.0, 1.0);
        assert!((a.distance(&b) - 1.0).abs() < 1e-15);
        let c = Segment::from_coords(1.0, 0.0, 1.0, 1.0);
        assert_eq!(a.distance(&c), 0.0);
    }
}
