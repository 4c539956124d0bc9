//! The sampled matrix's estimate against the exact matrix on random boxes holding one
//! to three two-sided plates and an occluder on a wall (the scenes of
//! tests/api/zero_thickness.rs): per scene, the worst |error| over the largest estimate
//! and over max_error; the entries above their own estimate; and the largest error
//! beyond an entry's own estimate in units of the largest window hidden between two
//! samples, `D h² / 4` over `2 A_i` with D the box's diagonal √2 (`matrix/integrate.rs`,
//! `add_hidden_window`, takes the pair's own box). Before that window was part of the estimate, the last figure
//! was at most 0.49 and 1 scene in 100 had its largest error above its largest
//! estimate (up to 2.9 times); now both are 0. `DUMP=1` prints the scenes whose largest
//! error exceeds 1.5 times their largest estimate.
//!
//! `cargo run --release --example plates_study -- [SCENES] [MAX_ERROR] [SEED]`

use penumbra::enclosure::matrix::{compute_scene, MatrixOptions, Method};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

const BOX: &str = "#penumbra-scene 2\nenclosure=1\n\
    0 0 1 0 name=floor emissivity=0.9\n\
    1 0 1 1 name=right emissivity=0.9\n\
    1 1 0 1 name=ceiling emissivity=0.9\n\
    0 1 0 0 name=left emissivity=0.9\n";

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let scenes: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(200);
    let max_error: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1e-5);
    let seed: u64 = args
        .get(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x9E4B_2026);
    let mut rng = Rng(seed | 1);
    let mut ratios = Vec::new();
    let (mut over_target, mut over_own, mut entries) = (0usize, 0usize, 0usize);
    let mut worst_own_excess = 0.0f64;
    for _ in 0..scenes {
        let mut text = BOX.to_string();
        let plates = 1 + (rng.next() * 3.0) as usize;
        for n in 0..plates {
            let (x, y) = (rng.range(0.15, 0.85), rng.range(0.15, 0.85));
            let (phi, h) = (rng.range(0.0, std::f64::consts::PI), rng.range(0.02, 0.14));
            let (c, s) = (phi.cos() * h, phi.sin() * h);
            text += &format!(
                "{:?} {:?} {:?} {:?} name=f{n}\n",
                x - c,
                y - s,
                x + c,
                y + s
            );
            text += &format!(
                "{:?} {:?} {:?} {:?} name=b{n}\n",
                x + c,
                y + s,
                x - c,
                y - s
            );
        }
        let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        let w = (rng.next() * 4.0) as usize % 4;
        let (p, q) = (corners[w], corners[(w + 1) % 4]);
        let (lo, len) = (rng.range(0.0, 0.5), rng.range(0.05, 0.5));
        let at = |t: f64| (p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t);
        let (a, b) = (at(lo), at(lo + len));
        text += &format!("{:?} {:?} {:?} {:?}\n", a.0, a.1, b.0, b.1);
        let s = penumbra::scene::parse(text.as_bytes(), "study").unwrap();
        let ex = compute_scene(
            &s,
            &MatrixOptions {
                method: Method::Exact,
                ..Default::default()
            },
        )
        .unwrap();
        let sm = compute_scene(
            &s,
            &MatrixOptions {
                method: Method::Sampled,
                max_error: Some(max_error),
                ..Default::default()
            },
        )
        .unwrap();
        let k = ex.k();
        let mut worst = 0.0f64;
        for i in 0..k {
            for j in 0..k {
                let e = (sm.get(i, j) - ex.get(i, j)).abs();
                worst = worst.max(e);
                entries += 1;
                if e > sm.error_estimate[i * k + j] + 1e-11 {
                    over_own += 1;
                }
            }
        }
        let h = std::f64::consts::PI / sm.directions as f64;
        for i in 0..k {
            for j in 0..k {
                let e = (sm.get(i, j) - ex.get(i, j)).abs();
                let window = std::f64::consts::SQRT_2 * h * h / (8.0 * sm.lengths[i]);
                let y = (e - sm.error_estimate[i * k + j]).max(0.0) / window;
                worst_own_excess = worst_own_excess.max(y);
            }
        }
        if worst > max_error {
            over_target += 1;
        }
        if std::env::var("DUMP").is_ok() && worst > 1.5 * sm.max_error_estimate() {
            let mut wi = (0, 0, 0.0f64);
            for i in 0..k {
                for j in 0..k {
                    let e = (sm.get(i, j) - ex.get(i, j)).abs();
                    if e > wi.2 {
                        wi = (i, j, e);
                    }
                }
            }
            println!("---- N {} worst F[{}][{}] exact {} sampled {} err {:e} own est {:e} largest {:e}\n{text}", sm.directions, sm.names[wi.0], sm.names[wi.1], ex.get(wi.0, wi.1), sm.get(wi.0, wi.1), wi.2, sm.error_estimate[wi.0 * k + wi.1], sm.max_error_estimate());
        }
        ratios.push((
            worst / sm.max_error_estimate(),
            worst / max_error,
            sm.directions,
        ));
    }
    ratios.sort_by(|a, b| a.0.total_cmp(&b.0));
    let q = |f: f64| ratios[((ratios.len() - 1) as f64 * f) as usize].0;
    let over15 = ratios.iter().filter(|r| r.0 > 1.5).count();
    let over1 = ratios.iter().filter(|r| r.0 > 1.0).count();
    println!(
        "{scenes} scenes at max_error {max_error:e}: worst/largest estimate median {:.2} p90 {:.2} p99 {:.2} max {:.2}; \
         scenes over 1x {over1}, over 1.5x {over15}; scenes over target {over_target}; entries over own {over_own}/{entries}",
        q(0.5), q(0.9), q(0.99), q(1.0)
    );
    let worst_t = ratios.iter().map(|r| r.1).fold(0.0, f64::max);
    println!("worst error / max_error {worst_t:.2}; largest error beyond its own estimate / window {worst_own_excess:.3}");
}
