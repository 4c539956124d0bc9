//! The sampled matrix's error estimate against the exact matrix (the kinetic sweep of
//! line space, which equals the pair-by-pair `ff` to 1e-12: tests/api/matrix_exact.rs).
//!
//! The estimate was 10 to 100 times the true error (asked 1e-4, the worst
//! entry erred by 7e-6), so the refinement took 2 to 4 times the directions it needed.
//! The thresholds are those measured on these scenes and others (docs/design.md §5.2,
//! `studies/matrix_estimate_study.rs`), with some room: coverage at least 98.3%
//! (asserted 95%), the median entry's estimate 4.4 to 6.9 times its error at 1e-3 and
//! 1e-4 (asserted at most 8; the old estimate had 20 to 740), the largest estimate 1.1
//! to 2.4 times the largest error (asserted 1 to 5; it was 2.6 to 50).

use penumbra::enclosure::matrix::{self, MatrixOptions, Method};
use penumbra::scene::generate::{enclosure_walls, Bundled};
use penumbra::scene::SceneSegment;
use penumbra::Segment;

/// The walls of `penumbra scene enclosure --walls 40 --n 1000 --seed SEED` and its
/// occluders, every other one with transmittance `t`.
fn enclosure(seed: u64, t: f64) -> (Vec<(String, Segment)>, Vec<SceneSegment>) {
    let walls: Vec<(String, Segment)> = enclosure_walls(40)
        .into_iter()
        .enumerate()
        .map(|(i, s)| (format!("w{i}"), s))
        .collect();
    let mut occ = Bundled::enclosure(40, 1000, seed)
        .unwrap()
        .segments
        .split_off(40);
    for o in occ.iter_mut().step_by(2) {
        o.t = t;
    }
    (walls, occ)
}

#[test]
fn sampled_estimate_tracks_the_true_error_instead_of_over_refining() {
    for (seed, t) in [(1, 0.0), (2, 0.0), (3, 0.5)] {
        let (walls, occ) = enclosure(seed, t);
        let exact = MatrixOptions {
            method: Method::Exact,
            ..Default::default()
        };
        let truth = matrix::compute(&walls, &occ, &exact).unwrap();
        for max_error in [1e-3, 1e-4] {
            let opts = MatrixOptions {
                max_error: Some(max_error),
                method: Method::Sampled,
                ..Default::default()
            };
            let m = matrix::compute(&walls, &occ, &opts).unwrap();
            let mut ratios = Vec::new();
            let (mut covered, mut worst_err) = (0usize, 0.0f64);
            for (x, (f, e)) in m.f.iter().zip(&m.error_estimate).enumerate() {
                let err = (f - truth.f[x]).abs();
                worst_err = worst_err.max(err);
                if err > 1e-12 {
                    ratios.push(e / err);
                    covered += usize::from(*e >= err);
                }
            }
            let case = format!("seed {seed}, t {t}, max_error {max_error:e}");
            assert!(ratios.len() > 500, "{case}: {} entries err", ratios.len());
            ratios.sort_by(f64::total_cmp);
            let median = ratios[ratios.len() / 2];
            let coverage = covered as f64 / ratios.len() as f64;
            let largest = m.max_error_estimate();
            assert!(coverage >= 0.95, "{case}: coverage {coverage}");
            assert!(median <= 8.0, "{case}: median estimate/error {median}");
            assert!(
                largest >= worst_err && largest <= 5.0 * worst_err,
                "{case}: largest estimate {largest:e}, largest error {worst_err:e}"
            );
            assert!(largest <= max_error, "{case}: {largest:e}");
        }
    }
}
