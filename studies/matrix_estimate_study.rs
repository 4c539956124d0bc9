//! The sampled matrix's error estimate against the exact matrix (docs/design.md §5.3's
//! table): enclosures of W walls around N occluders (every other one at t = 0.5 when
//! asked) and the bundled room, at 1e-3, 1e-4 and 1e-5. Per case: the stopping number
//! of directions, the time, the share of entries (erring by more than 1e-12) whose
//! estimate covers their error, the median estimate / error, and the largest estimate
//! over the largest error.
//!
//! `cargo run --release --example matrix_estimate_study`

use penumbra::enclosure::matrix::{self, Matrix, MatrixOptions, Method};
use penumbra::scene::generate::{enclosure_walls, Bundled};
use penumbra::Segment;
use std::time::Instant;

fn report(case: &str, truth: &Matrix, run: &dyn Fn(f64) -> Matrix) {
    for max_error in [1e-3, 1e-4, 1e-5] {
        let t0 = Instant::now();
        let m = run(max_error);
        let dt = t0.elapsed().as_secs_f64();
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
        ratios.sort_by(f64::total_cmp);
        let median = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
        println!(
            "{case} max_error {max_error:e}: N {} {dt:.3} s, coverage {:.4}, median {median:.2}, largest/largest error {:.2}",
            m.directions,
            covered as f64 / ratios.len().max(1) as f64,
            m.max_error_estimate() / worst_err
        );
    }
}

fn main() {
    let exact = MatrixOptions {
        method: Method::Exact,
        ..Default::default()
    };
    let sampled = |e: f64| MatrixOptions {
        max_error: Some(e),
        method: Method::Sampled,
        ..Default::default()
    };
    for (w, n, seed, t) in [
        (20usize, 500usize, 1u64, 0.0),
        (40, 1000, 1, 0.0),
        (40, 1000, 2, 0.0),
        (40, 1000, 3, 0.5),
        (100, 1000, 1, 0.0),
        (200, 2000, 1, 0.0),
        (200, 2000, 3, 0.5),
    ] {
        let walls: Vec<(String, Segment)> = enclosure_walls(w)
            .into_iter()
            .enumerate()
            .map(|(i, s)| (format!("w{i}"), s))
            .collect();
        let mut occ = Bundled::enclosure(w, n, seed)
            .expect("generator")
            .segments
            .split_off(w);
        for o in occ.iter_mut().step_by(2) {
            o.t = t;
        }
        let truth = matrix::compute(&walls, &occ, &exact).expect("exact");
        let case = format!("{w} walls x {n} (seed {seed}, t {t})");
        report(&case, &truth, &|e| {
            matrix::compute(&walls, &occ, &sampled(e)).expect("sampled")
        });
    }
    let room = penumbra::Scene::load(std::path::Path::new("scenes/room.scene"))
        .expect("scenes/room.scene");
    let truth = matrix::compute_scene(&room, &exact).expect("exact");
    report("room", &truth, &|e| {
        matrix::compute_scene(&room, &sampled(e)).expect("sampled")
    });
}
