//! The horizon band of the Perez sky as one surface of a step sees it: which part of
//! the band everything else of the scene hides.

use super::{StepScene, SurfaceKind};
use crate::geometry::DVec2;

impl StepScene {
    /// The fraction of the horizon band (elevations 0 to `band` degrees, on the side the
    /// surface faces) hidden from its middle by everything else of the scene.
    pub fn horizon_hidden(&self, surface: usize, band: f64) -> f64 {
        let s = &self.surfaces[surface];
        let side = s.normal.x.signum();
        if s.normal.x == 0.0 || !(band > 0.0) {
            return 0.0;
        }
        let own = match s.kind {
            SurfaceKind::Row { row, .. } => Some(row),
            SurfaceKind::Ground => None,
        };
        let p = s.centroid();
        let beta = band.to_radians();
        let angle = |q: DVec2, inf: bool| -> f64 {
            let d = if inf { q } else { q - p };
            d.y.atan2(side * d.x)
        };
        let mut spans: Vec<(f64, f64)> = Vec::new();
        let mut add = |a1: f64, a2: f64| {
            let (lo, hi) = (a1.min(a2), a1.max(a2));
            let parts: [(f64, f64); 2] = if hi - lo <= std::f64::consts::PI {
                [(lo, hi), (0.0, -1.0)]
            } else {
                [(hi, std::f64::consts::PI), (-std::f64::consts::PI, lo)]
            };
            for (l, h) in parts {
                let (l, h) = (l.max(0.0), h.min(beta));
                if h > l {
                    spans.push((l, h));
                }
            }
        };
        for (k, r) in self.rows.iter().enumerate() {
            if own == Some(k as u32) {
                continue;
            }
            add(angle(r[0], false), angle(r[1], false));
        }
        for t in &self.tubes {
            for j in 0..t.len() {
                add(angle(t[j], false), angle(t[(j + 1) % t.len()], false));
            }
        }
        for g in &self.surfaces[self.first_ground..] {
            add(angle(g.a, false), angle(g.b, g.infinite));
        }
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut hidden = 0.0;
        let mut reach = f64::NEG_INFINITY;
        for (l, h) in spans {
            let l = l.max(reach);
            if h > l {
                hidden += h - l;
            }
            reach = reach.max(h);
        }
        (hidden / beta).clamp(0.0, 1.0)
    }
}
