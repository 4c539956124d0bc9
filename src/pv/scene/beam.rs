//! The beam of one step: which fraction of the sun's light reaches each point of the
//! rows and the ground, through semi-transparent modules, and pvfactors' shadow ends.

use super::ground::{ground_hit, BaseGround};
use super::{Beam, StepScene};
use crate::geometry::{perp, DVec2};
use crate::pv::model::PvArray;

/// An item of the beam sweep: a segment (or half-line), its transmittance and whether
/// the light on it is asked for.
struct BeamItem {
    a: DVec2,
    b: DVec2,
    inf: bool,
    t: f64,
    receiver: bool,
}

/// The fraction of the beam reaching each receiver, as intervals `(u0, u1, fraction)`
/// of `u = x·perp(sun)`: in each stretch of `u` between two ends, the segments met by
/// the rays are ordered towards the sun and the transmittances multiplied down.
fn beam_sweep(items: &[BeamItem], sun: DVec2) -> Vec<Vec<(f64, f64, f64)>> {
    let sp = perp(sun);
    let mut out: Vec<Vec<(f64, f64, f64)>> = items.iter().map(|_| Vec::new()).collect();
    // (lo, hi, depth at lo side, slope of depth in u, item)
    struct Span {
        lo: f64,
        hi: f64,
        ua: f64,
        wa: f64,
        slope: f64,
        item: usize,
    }
    let mut spans: Vec<Span> = Vec::new();
    for (i, it) in items.iter().enumerate() {
        let ua = it.a.dot(sp);
        let wa = it.a.dot(sun);
        let (ub, slope) = if it.inf {
            let du = it.b.dot(sp);
            if du == 0.0 {
                continue;
            }
            (
                if du > 0.0 {
                    f64::INFINITY
                } else {
                    f64::NEG_INFINITY
                },
                it.b.dot(sun) / du,
            )
        } else {
            let ub = it.b.dot(sp);
            if ub == ua {
                continue;
            }
            (ub, (it.b.dot(sun) - wa) / (ub - ua))
        };
        spans.push(Span {
            lo: ua.min(ub),
            hi: ua.max(ub),
            ua,
            wa,
            slope,
            item: i,
        });
    }
    let mut cuts: Vec<f64> = spans
        .iter()
        .flat_map(|s| [s.lo, s.hi])
        .filter(|u| u.is_finite())
        .collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    spans.sort_by(|a, b| a.lo.total_cmp(&b.lo));
    let mut bounds = Vec::with_capacity(cuts.len() + 2);
    bounds.push(f64::NEG_INFINITY);
    bounds.extend_from_slice(&cuts);
    bounds.push(f64::INFINITY);
    let mut active: Vec<usize> = Vec::new();
    let mut next = 0;
    let mut ordered: Vec<(f64, usize)> = Vec::new();
    for w in bounds.windows(2) {
        let (l, r) = (w[0], w[1]);
        if l == r {
            continue;
        }
        while next < spans.len() && spans[next].lo <= l {
            active.push(next);
            next += 1;
        }
        active.retain(|&s| spans[s].hi > l);
        let um = match (l.is_finite(), r.is_finite()) {
            (true, true) => 0.5 * (l + r),
            (true, false) => l + 1.0,
            (false, true) => r - 1.0,
            (false, false) => 0.0,
        };
        ordered.clear();
        for &s in &active {
            let sp = &spans[s];
            if sp.lo <= um && um <= sp.hi {
                ordered.push((sp.wa + (um - sp.ua) * sp.slope, s));
            }
        }
        ordered.sort_by(|a, b| b.0.total_cmp(&a.0));
        let mut t = 1.0;
        for &(_, s) in &ordered {
            let it = spans[s].item;
            if items[it].receiver {
                out[it].push((l, r, t));
            }
            t *= items[it].t;
        }
    }
    out
}

/// Merge intervals of equal fraction; the points where the fraction changes, in the
/// order of the intervals, and the fraction of each stretch between.
fn changes(mut iv: Vec<(f64, f64, f64)>) -> Vec<(f64, f64, f64)> {
    iv.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64, f64)> = Vec::new();
    for (l, r, f) in iv {
        match out.last_mut() {
            Some(last) if last.2 == f && last.1 == l => last.1 = r,
            _ => out.push((l, r, f)),
        }
    }
    out
}

impl StepScene {
    /// The beam on every row and on the ground, and pvfactors' shadow ends.
    pub(super) fn cast_beam(&self, array: &PvArray, base: &BaseGround, sun: DVec2) -> Beam {
        let tau = array.modules.transmittance;
        let mut items: Vec<BeamItem> = Vec::new();
        for r in &self.rows {
            items.push(BeamItem {
                a: r[0],
                b: r[1],
                inf: false,
                t: tau,
                receiver: true,
            });
        }
        for t in &self.tubes {
            for j in 0..t.len() {
                items.push(BeamItem {
                    a: t[j],
                    b: t[(j + 1) % t.len()],
                    inf: false,
                    t: 0.0,
                    receiver: false,
                });
            }
        }
        let first_ground_item = items.len();
        for &(a, b, inf) in &base.pieces {
            items.push(BeamItem {
                a,
                b,
                inf,
                t: 0.0,
                receiver: true,
            });
        }
        let lit = beam_sweep(&items, sun);
        let sp = perp(sun);
        let mut beam = Beam {
            rows: vec![Vec::new(); self.rows.len()],
            ..Beam::default()
        };
        for (k, r) in self.rows.iter().enumerate() {
            let (u1, u2) = (r[0].dot(sp), r[1].dot(sp));
            if u1 == u2 {
                continue;
            }
            let iv = lit[k]
                .iter()
                .map(|&(l, h, f)| {
                    let (a, b) = ((l - u1) / (u2 - u1), (h - u1) / (u2 - u1));
                    (a.min(b).max(0.0), a.max(b).min(1.0), f)
                })
                .collect();
            beam.rows[k] = changes(iv);
        }
        for (j, &(a, b, inf)) in base.pieces.iter().enumerate() {
            let v = if inf { b } else { b - a };
            let du = v.dot(sp);
            if du == 0.0 {
                continue;
            }
            let ua = a.dot(sp);
            for &(l, h, f) in &lit[first_ground_item + j] {
                let xl = a.x + (l - ua) / du * v.x;
                let xh = a.x + (h - ua) / du * v.x;
                beam.ground.push((xl.min(xh), xl.max(xh), f));
            }
        }
        beam.ground = changes(std::mem::take(&mut beam.ground));
        // pvfactors' shadow ends: each row's shadow, its far end dropped where the
        // next shadow begins before it.
        let mut shadows: Vec<(f64, f64)> = Vec::new();
        for r in &self.rows {
            let h1 = ground_hit(base, r[0], sun);
            let h2 = ground_hit(base, r[1], sun);
            if let (Some(p), Some(q)) = (h1, h2) {
                shadows.push((p.x.min(q.x), p.x.max(q.x)));
            }
        }
        shadows.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (i, s) in shadows.iter().enumerate() {
            beam.shadow_cuts.push(s.0);
            let covered = shadows.get(i + 1).is_some_and(|n| s.1 > n.0);
            if !covered {
                beam.shadow_cuts.push(s.1);
            }
        }
        beam
    }
}
