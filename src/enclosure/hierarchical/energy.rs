//! Where the light that leaves each element ends up, from rays independent of the
//! links: on a surface, in an occluder, or out of the scene.
//!
//! From every element, [`RAYS`] rays leave in the diffuse (cosine) distribution of
//! flatland: the angle φ from the normal has density `cos φ / 2`, so `sin φ` is uniform
//! in (−1, 1), stratified here, from points along the element at the van der Corput
//! sequence (together a Hammersley point set, of low discrepancy in both). A ray is
//! followed through every crossing in order: an occluder of transmittance t absorbs
//! `1 − t` of what reaches it, a surface takes all that is left, and what is left past
//! the scene's box has escaped. The energy balance compares these fractions, weighted
//! by each element's leaving flux `A B`, with the flux the links deliver: emitted =
//! absorbed by surfaces (from the links) + absorbed by occluders + escaped (from the
//! rays), to within what the links and the rays each get wrong.

use super::rays::Rays;
use super::tree::Tree;
use glam::DVec2;
use rayon::prelude::*;

/// Rays per element.
pub(crate) const RAYS: usize = 32;

/// Per element: (fraction absorbed by occluders, fraction escaped).
pub(crate) fn fates(t: &Tree, rays: &Rays, reach: f64) -> Vec<(f64, f64)> {
    (0..t.elements())
        .into_par_iter()
        .map(|s| {
            let sg = t.seg[s];
            let n = t.normal[s];
            let tan = (sg.b - sg.a) / sg.length();
            let (mut occ, mut esc) = (0.0, 0.0);
            for i in 0..RAYS {
                let sin = 2.0 * (i as f64 + 0.5) / RAYS as f64 - 1.0;
                let cos = (1.0 - sin * sin).sqrt();
                let f = van_der_corput(i as u32);
                let a = sg.a + (sg.b - sg.a) * f;
                let dir: DVec2 = n * cos + tan * sin;
                let b = a + dir * reach;
                let mut left = 1.0;
                let mut stopped = false;
                for (_, tr, surf) in rays.hits(a, b, t.hseg_of[s]) {
                    if surf {
                        stopped = true;
                        break;
                    }
                    occ += left * (1.0 - tr);
                    left *= tr;
                    if left == 0.0 {
                        stopped = true;
                        break;
                    }
                }
                if !stopped {
                    esc += left;
                }
            }
            (occ / RAYS as f64, esc / RAYS as f64)
        })
        .collect()
}

/// The base-2 radical inverse of `i`, in [0, 1).
fn van_der_corput(i: u32) -> f64 {
    (i.reverse_bits() as f64 + 0.5) / 4294967296.0
}
