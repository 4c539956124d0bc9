//! What the criteria need of a request (S1, S2), computed once: the θ-range of the
//! lines meeting both, the distance, the paper's T factor; and reading a θ-table at a
//! direction or over that range.

use std::f64::consts::PI;

use crate::geometry::DVec2;
use crate::visibility::{normal_angle_of_line, Prepared};

/// What Γ needs of a request, computed once.
pub(super) struct RequestGeometry {
    pub(super) prep: Prepared,
    pub(super) theta12: f64,
    /// Half-width of the θ-range of the lines meeting both, around θ12.
    pub(super) delta_theta: f64,
    /// [θ12 − δθ, θ12 + δθ], unwrapped (may leave [0, π)).
    range: (f64, f64),
    pub(super) rmin: f64,
    pub(super) t_factor: f64,
}

/// Signed angular difference of two line directions, in (−π/2, π/2].
fn angle_diff(a: f64, b: f64) -> f64 {
    let mut d = (a - b) % PI;
    if d > 0.5 * PI {
        d -= PI;
    }
    if d <= -0.5 * PI {
        d += PI;
    }
    d
}

impl RequestGeometry {
    pub(super) fn new(prep: Prepared) -> RequestGeometry {
        let m1 = prep.s1.midpoint();
        let m2 = prep.s2.midpoint();
        let theta12 = normal_angle_of_line(m1, m2).unwrap_or(0.0);
        // The θ-set of the lines meeting both is bounded by critical directions of the
        // four ends; its farthest point from θ12 gives δθ.
        let bounds = prep.beam_directions();
        let mut delta = 0.0f64;
        for w in bounds.windows(2) {
            if w[1] > w[0] && prep.has_beam(0.5 * (w[0] + w[1])) {
                delta = delta
                    .max(angle_diff(w[0], theta12).abs())
                    .max(angle_diff(w[1], theta12).abs());
            }
        }
        let rmin = prep.s1.distance(&prep.s2);
        let (alpha, beta) = (prep.world_s1.angle(), prep.world_s2.angle());
        // The paper's T = ½cos(α − β) − ½cos(α + β − 2θ) = sin(θ − α) sin(θ − β) takes θ
        // as the direction of the line (the angles it makes with S1 and S2), while our θ
        // is the angle of its normal: with the normal angle, T would vanish for the
        // paper's own set-up of two facing parallel segments.
        let dir12 = theta12 + 0.5 * PI;
        let t_factor =
            (0.5 * (alpha - beta).cos() - 0.5 * (alpha + beta - 2.0 * dir12).cos()).abs();
        RequestGeometry {
            prep,
            theta12,
            delta_theta: delta,
            range: (theta12 - delta, theta12 + delta),
            rmin,
            t_factor,
        }
    }

    /// The largest table value over the samples whose θ-cell meets the request's
    /// θ-range (period π).
    pub(super) fn max_over_range(&self, values: &[f32]) -> f64 {
        let n = values.len();
        let h = PI / n as f64;
        let (a, b) = self.range;
        let first = ((a / h).floor() as i64) - 1;
        let last = (((b / h).ceil() as i64) + 1).min(first + n as i64);
        let mut best = 0.0f64;
        for k in first..=last {
            let v = values[k.rem_euclid(n as i64) as usize] as f64;
            if v > best {
                best = v;
            }
        }
        best
    }

    /// max of w(θ) = W|cos θ| + H|sin θ| over the request's θ-range.
    pub(super) fn max_width(&self, size: DVec2) -> f64 {
        let w = |t: f64| size.x * t.cos().abs() + size.y * t.sin().abs();
        let (a, b) = self.range;
        let mut best = w(a).max(w(b)).max(w(self.theta12));
        // Interior maxima of W|cos| + H|sin| sit at ±atan(H/W) (mod π).
        let c = size.y.atan2(size.x);
        for base in [c, PI - c] {
            for k in -2..=2 {
                let t = base + k as f64 * PI;
                if t > a && t < b {
                    best = best.max(w(t));
                }
            }
        }
        best
    }
}

/// Linear interpolation of a θ-table (samples at iπ/n, period π).
pub(super) fn table_at(values: &[f32], theta: f64) -> f64 {
    let n = values.len();
    let x = theta.rem_euclid(PI) / PI * n as f64;
    let i = (x.floor() as usize) % n;
    let f = x - x.floor();
    let j = (i + 1) % n;
    (1.0 - f) * values[i] as f64 + f * values[j] as f64
}
