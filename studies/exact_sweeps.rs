//! Times the exact form factor (docs/design.md §2.3): band clouds and the long strip, in process, the median
//! of several runs, with the sweep's counters (both cores; `RAYON_NUM_THREADS=1` for one).
//!
//! `cargo run --release --example exact_sweeps -- [band sizes...] [strip]`; with no
//! arguments: band 1000, 4000, 16000 and the strip (`strip:N` for N occluders). `PENUMBRA_RUNS` sets the runs (5).
//!
//! The strip: S1 = (0,0)-(1000,0), S2 = (1000,1)-(0,1), 8000 opaque occluders of length
//! 0.01, centres uniform in [0,1000]×[0.1,0.9], directions uniform (seed 1).

use penumbra::scene::generate::{band_cloud, Rng};
use penumbra::scene::SceneSegment;
use penumbra::visibility::form_factor_with_stats;
use penumbra::Segment;
use std::time::Instant;

fn strip(n: usize, seed: u64) -> (Segment, Segment, Vec<SceneSegment>) {
    let mut rng = Rng::new(seed);
    let occ = (0..n)
        .map(|_| {
            let (x, y) = (rng.range(0.0, 1000.0), rng.range(0.1, 0.9));
            let a = rng.range(0.0, std::f64::consts::PI);
            let (dx, dy) = (0.005 * a.cos(), 0.005 * a.sin());
            SceneSegment::opaque(Segment::from_coords(x - dx, y - dy, x + dx, y + dy))
        })
        .collect();
    (
        Segment::from_coords(0.0, 0.0, 1000.0, 0.0),
        Segment::from_coords(1000.0, 1.0, 0.0, 1.0),
        occ,
    )
}

fn main() {
    let runs: usize = std::env::var("PENUMBRA_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    if args.is_empty() {
        args = ["1000", "4000", "16000", "strip"]
            .map(String::from)
            .to_vec();
    }
    for a in args {
        let (name, s1, s2, occ) = if let Some(n) = a.strip_prefix("strip") {
            let n = n.trim_start_matches(':').parse().unwrap_or(8000);
            let (s1, s2, occ) = strip(n, 1);
            (format!("strip {n}"), s1, s2, occ)
        } else {
            let n: usize = a.parse().expect("a band size or `strip`");
            (
                format!("band {n}"),
                Segment::from_coords(0.0, 0.0, 1.0, 0.0),
                Segment::from_coords(1.2, 2.0, -0.2, 2.0),
                band_cloud(n, 1),
            )
        };
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..runs {
            let t = Instant::now();
            let r = form_factor_with_stats(&s1, &s2, &occ);
            times.push(t.elapsed().as_secs_f64());
            last = Some(r);
        }
        times.sort_by(|x, y| x.total_cmp(y));
        let (f, st) = last.expect("at least one run").expect("a valid request");
        let med = times[times.len() / 2];
        let events = st.swaps + st.hidden_events;
        println!(
            "{name}: median {:.1} ms of {runs} (min {:.1}), F = {f:.15}, swaps {} ({} free), resums {}, hidden events {}, \
             stretches {} ({} hiding), {:.0} ns/event",
            med * 1e3,
            times[0] * 1e3,
            st.swaps,
            st.free_swaps,
            st.resums,
            st.hidden_events,
            st.stretches,
            st.hiding_stretches,
            med * 1e9 / events.max(1) as f64
        );
    }
}
