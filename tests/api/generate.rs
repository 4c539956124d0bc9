//! The benchmark generators (`band`, `enclosure`) and the count checks of every
//! generator: geometry against the definitions, determinism, the batch file read back
//! by the batch parser, and the binary's refusals (one `error:` line, exit 1, nothing
//! written).

use crate::support::cli;

use penumbra::geometry::{DVec2, Segment};
use penumbra::scene::generate::{self, band_cloud, enclosure_walls, Bundled, GenerateError};
use penumbra::scene::{to_text, SceneSegment};
use std::path::PathBuf;

fn temp_dir(test: &str) -> PathBuf {
    cli::temp_dir("penumbra-generate", test)
}

use cli::penumbra;

const PERIMETER: f64 = 2.0 * (3.4 + 2.0);

/// The band's S1 and S2 (`penumbra scene band --help`).
const BAND_S1: Segment = Segment::new(DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0));
const BAND_S2: Segment = Segment::new(DVec2::new(1.2, 2.0), DVec2::new(-0.2, 2.0));

/// The corners of the enclosure's box [-1.2, 2.2] x [0, 2], counter-clockwise from the
/// bottom left.
const ENCLOSURE_CORNERS: [DVec2; 4] = [
    DVec2::new(-1.2, 0.0),
    DVec2::new(2.2, 0.0),
    DVec2::new(2.2, 2.0),
    DVec2::new(-1.2, 2.0),
];

/// Longest line the scene writer writes for an opaque segment: four numbers of at most
/// 24 characters each (`-2.2250738585072014e-308` is the longest shortest-round-trip
/// f64), three spaces and the newline.
const MAX_SEGMENT_LINE_BYTES: usize = 4 * 24 + 3 + 1;

/// Most segments a generated scene may have: the scene format's count cap, lowered so
/// that even the longest lines keep the file under its size cap with 1 MiB left for
/// the header.
const MAX_GENERATED_SEGMENTS: usize = {
    use penumbra::scene::{MAX_FILE_BYTES, MAX_SEGMENTS};
    let by_bytes = ((MAX_FILE_BYTES - (1 << 20)) / MAX_SEGMENT_LINE_BYTES as u64) as usize;
    if by_bytes < MAX_SEGMENTS {
        by_bytes
    } else {
        MAX_SEGMENTS
    }
};

/// The band's mean occluder length for `n` occluders (`penumbra scene band --help`).
fn band_segment_length(n: usize) -> f64 {
    (4.8 / n as f64).min(0.05)
}

/// How many of the `k` walls of the enclosure lie on each side of its box (bottom,
/// right, top, left), read from the walls themselves.
fn wall_counts(k: usize) -> [usize; 4] {
    let mut counts = [0; 4];
    for w in enclosure_walls(k) {
        let side = if w.a.y == 0.0 && w.b.y == 0.0 {
            0
        } else if w.a.x == 2.2 && w.b.x == 2.2 {
            1
        } else if w.a.y == 2.0 && w.b.y == 2.0 {
            2
        } else {
            assert!(w.a.x == -1.2 && w.b.x == -1.2, "{w:?} on no side");
            3
        };
        counts[side] += 1;
    }
    counts
}

/// Most walls `penumbra scene enclosure` takes (its `--help`): the ordered pairs of
/// 4096 walls fit in one batch file, those of 4097 do not.
const MAX_WALLS: usize = 4096;

fn in_band(p: DVec2, margin: f64) -> bool {
    p.x >= -1.0 - margin && p.x <= 2.0 + margin && p.y >= 0.6 - margin && p.y <= 1.4 + margin
}

#[test]
fn band_has_s1_s2_first_then_n_occluders() {
    for n in [1, 95, 96, 250, 1000] {
        let b = Bundled::band(n, 3).unwrap();
        assert_eq!(b.segments.len(), n + 2, "n = {n}");
        assert_eq!(b.segments[0], SceneSegment::opaque(BAND_S1));
        assert_eq!(b.segments[1], SceneSegment::opaque(BAND_S2));
        assert_eq!((b.s1, b.s2), (Some(BAND_S1), Some(BAND_S2)));
        assert_eq!(&b.segments[2..], &band_cloud(n, 3)[..]);
        assert!(b.segments.iter().all(|s| s.t == 0.0));
    }
    // Fronts facing each other: each one's midpoint is on the other's front side.
    assert!(BAND_S1.side(BAND_S2.midpoint()) > 0.0);
    assert!(BAND_S2.side(BAND_S1.midpoint()) > 0.0);
    assert_eq!(BAND_S1, Segment::from_coords(0.0, 0.0, 1.0, 0.0));
    assert_eq!(BAND_S2, Segment::from_coords(1.2, 2.0, -0.2, 2.0));
}

#[test]
fn band_segments_are_centred_in_the_band_with_lengths_in_range() {
    for (n, seed) in [(1, 1), (50, 2), (250, 1), (4000, 1)] {
        let l0 = band_segment_length(n);
        let cloud = band_cloud(n, seed);
        assert_eq!(cloud.len(), n);
        for s in &cloud {
            let len = s.seg.length();
            assert!(
                in_band(s.seg.midpoint(), 1e-12),
                "{s:?} not centred in band"
            );
            assert!(
                len >= 0.5 * l0 * (1.0 - 1e-12) && len <= 1.5 * l0 * (1.0 + 1e-12),
                "{s:?}: length {len} outside [0.5, 1.5] x {l0}"
            );
            // No end further out of the band than half the longest length.
            let reach = 0.75 * l0 * (1.0 + 1e-12);
            assert!(in_band(s.seg.a, reach) && in_band(s.seg.b, reach), "{s:?}");
        }
    }
}

#[test]
fn band_centres_and_directions_are_uniform() {
    let n = 20_000;
    let cloud = band_cloud(n, 5);
    // Directions: an isotropic distribution of undirected angles has E[cos 2θ] =
    // E[sin 2θ] = 0; the standard error of each mean is 1/sqrt(2n) = 0.005.
    let (mut c2, mut s2) = (0.0, 0.0);
    // Centres: each half of the band (in x, in y) holds half of them, sd 0.0035.
    let (mut left, mut low) = (0usize, 0usize);
    for s in &cloud {
        let d = (s.seg.b - s.seg.a).normalize();
        c2 += d.x * d.x - d.y * d.y;
        s2 += 2.0 * d.x * d.y;
        let m = s.seg.midpoint();
        left += (m.x < 0.5) as usize;
        low += (m.y < 1.0) as usize;
    }
    let nf = n as f64;
    assert!((c2 / nf).abs() < 0.025, "mean cos 2θ = {}", c2 / nf);
    assert!((s2 / nf).abs() < 0.025, "mean sin 2θ = {}", s2 / nf);
    assert!((left as f64 / nf - 0.5).abs() < 0.02, "left half: {left}");
    assert!((low as f64 / nf - 0.5).abs() < 0.02, "low half: {low}");
}

#[test]
fn band_optical_depth_is_about_one_whatever_n() {
    // Averaged over the vertical lines x = x0, x0 uniform in the band's [-1, 2], the
    // number of segments a line crosses is the sum of the segments' |Δx| over 3 (each
    // segment is crossed by the lines of an x-interval of length |Δx|). Cauchy–Crofton
    // predicts n E[ℓ] E|cos θ| / 3 = 4.8 (2/π) / 3 = 1.0186 whatever n.
    for n in [250, 1000, 4000, 16000] {
        let cloud = band_cloud(n, 1);
        let mean: f64 = cloud
            .iter()
            .map(|s| (s.seg.b.x - s.seg.a.x).abs())
            .sum::<f64>()
            / 3.0;
        // About 5 standard errors: |Δx| = ℓ |cos θ| has a relative spread near 0.6.
        let tol = 3.0 / (n as f64).sqrt();
        assert!(
            (mean - 9.6 / (3.0 * std::f64::consts::PI)).abs() < tol,
            "n = {n}: mean crossings {mean}"
        );
    }
}

#[test]
fn wall_counts_share_the_walls_in_proportion_and_cover_every_side() {
    let lengths = [3.4, 2.0, 3.4, 2.0];
    for k in 4..=MAX_WALLS {
        let c = wall_counts(k);
        assert_eq!(c.iter().sum::<usize>(), k, "k = {k}: {c:?}");
        assert!(c.iter().all(|&x| x >= 1), "k = {k}: {c:?}");
        for i in 0..4 {
            let quota = k as f64 * lengths[i] / PERIMETER;
            // Largest remainders stay within one of the quota (the minimum of one wall
            // only matters for k = 4, 5, where a short side's quota is below 1).
            assert!(
                (c[i] as f64 - quota).abs() < 1.0,
                "k = {k}: side {i} has {} for quota {quota}",
                c[i]
            );
        }
        // The box is symmetric: opposite sides get the same share, up to the tie
        // that goes to the earlier side.
        assert!(c[0] >= c[2] && c[0] - c[2] <= 1, "k = {k}: {c:?}");
        assert!(c[1] >= c[3] && c[1] - c[3] <= 1, "k = {k}: {c:?}");
    }
    // By hand: quotas 12.59 and 7.41, remainders .59 > .41.
    assert_eq!(wall_counts(40), [13, 7, 13, 7]);
    assert_eq!(wall_counts(4), [1, 1, 1, 1]);
}

#[test]
fn walls_tile_the_box_exactly_with_fronts_inward() {
    let centre = DVec2::new(0.5, 1.0);
    for k in [4, 5, 6, 7, 40, 41, 333, MAX_WALLS] {
        let walls = enclosure_walls(k);
        assert_eq!(walls.len(), k);
        let counts = wall_counts(k);
        let mut w = 0;
        let mut total = 0.0;
        for (side, &c) in counts.iter().enumerate() {
            let (a, b) = (ENCLOSURE_CORNERS[side], ENCLOSURE_CORNERS[(side + 1) % 4]);
            // The side's pieces start at its first corner and end at its second.
            assert_eq!(walls[w].a, a, "k = {k}, side {side}");
            assert_eq!(walls[w + c - 1].b, b, "k = {k}, side {side}");
            for piece in &walls[w..w + c] {
                // On the side's line, exactly, and advancing along it.
                let d = piece.b - piece.a;
                if a.y == b.y {
                    assert!(piece.a.y == a.y && piece.b.y == a.y, "{piece:?}");
                    assert!(d.x * (b.x - a.x) > 0.0, "{piece:?}");
                } else {
                    assert!(piece.a.x == a.x && piece.b.x == a.x, "{piece:?}");
                    assert!(d.y * (b.y - a.y) > 0.0, "{piece:?}");
                }
                assert!(piece.side(centre) > 0.0, "{piece:?} faces out of the box");
                total += piece.length();
            }
            w += c;
        }
        // Each piece starts exactly where the previous one ends, round the box.
        for i in 0..k {
            assert_eq!(walls[i].b, walls[(i + 1) % k].a, "k = {k}, wall {i}");
        }
        assert!(
            (total - PERIMETER).abs() < 1e-12,
            "k = {k}: perimeter {total}"
        );
    }
    assert_eq!(
        ENCLOSURE_CORNERS,
        [
            DVec2::new(-1.2, 0.0),
            DVec2::new(2.2, 0.0),
            DVec2::new(2.2, 2.0),
            DVec2::new(-1.2, 2.0)
        ]
    );
}

#[test]
fn enclosure_is_walls_then_the_band_cloud_inside_the_box() {
    for (k, n) in [(4, 1), (40, 1000), (7, 20)] {
        let b = Bundled::enclosure(k, n, 9).unwrap();
        assert_eq!(b.segments.len(), k + n);
        assert_eq!((b.s1, b.s2), (None, None));
        let walls: Vec<Segment> = b.segments[..k].iter().map(|s| s.seg).collect();
        assert_eq!(walls, enclosure_walls(k));
        assert_eq!(&b.segments[k..], &band_cloud(n, 9)[..]);
        for s in &b.segments[k..] {
            for p in [s.seg.a, s.seg.b] {
                assert!(
                    p.x > -1.2 && p.x < 2.2 && p.y > 0.0 && p.y < 2.0,
                    "{s:?} reaches out of the box"
                );
            }
        }
    }
}

#[test]
fn batch_text_parses_back_to_every_request() {
    let walls = enclosure_walls(5);
    let mut reqs = Vec::new();
    for (i, (a, b)) in walls.iter().zip(walls.iter().skip(1)).enumerate() {
        let (eps, target) = match i % 3 {
            0 => (1e-7, None),
            1 => (0.0, Some(penumbra::query::Target::Abs(0.001))),
            _ => (0.0, Some(penumbra::query::Target::Rel(0.25))),
        };
        reqs.push(penumbra::query::Request {
            s1: *a,
            s2: *b,
            eps,
            target,
            line: i + 1,
        });
    }
    let text = penumbra::query::to_batch_text(&reqs);
    assert_eq!(text.lines().count(), reqs.len());
    let back = penumbra::query::parse_batch(text.as_bytes(), "b").unwrap();
    assert_eq!(back, reqs);
}

#[test]
fn wall_pair_batch_parses_to_every_ordered_pair() {
    let dir = temp_dir("wall_pairs");
    for (k, eps) in [(4, "0.0"), (40, "0.001"), (41, "1e-7")] {
        let batch = dir.join(format!("{k}.batch"));
        let out = penumbra(&[
            "scene",
            "enclosure",
            "--walls",
            &k.to_string(),
            "--n",
            "10",
            "--batch",
            batch.to_str().unwrap(),
            "--batch-eps",
            eps,
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(&batch).unwrap();
        let reqs = penumbra::query::parse_batch(text.as_bytes(), "b").unwrap();
        assert_eq!(reqs.len(), k * (k - 1));
        let walls = enclosure_walls(k);
        let eps: f64 = eps.parse().unwrap();
        let mut r = reqs.iter();
        for i in 0..k {
            for j in 0..k {
                if i != j {
                    let q = r.next().unwrap();
                    assert_eq!((q.s1, q.s2, q.eps), (walls[i], walls[j], eps));
                }
            }
        }
    }
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let text = |b: generate::Bundled| b.to_file_text("cmd");
    assert_eq!(
        text(Bundled::band(300, 4).unwrap()),
        text(Bundled::band(300, 4).unwrap())
    );
    assert_ne!(to_text(&band_cloud(300, 4)), to_text(&band_cloud(300, 5)));
    assert_eq!(
        text(Bundled::enclosure(40, 300, 4).unwrap()),
        text(Bundled::enclosure(40, 300, 4).unwrap())
    );
    assert_ne!(
        text(Bundled::enclosure(40, 300, 4).unwrap()),
        text(Bundled::enclosure(40, 300, 5).unwrap())
    );
}

#[test]
fn band_and_enclosure_bytes_are_pinned() {
    // The generators promise the same bytes on every platform: a change of these
    // hashes means every scene made from a seed has changed (the benchmark scenes with
    // them), which must be deliberate.
    let hash = |s: &[SceneSegment]| blake3::hash(to_text(s).as_bytes()).to_hex().to_string();
    assert_eq!(
        hash(&Bundled::band(1000, 1).unwrap().segments),
        "efa930e297541f3473d88a0f386c0afdb959ccdbcdf1e98be5de333007211080"
    );
    assert_eq!(
        hash(&Bundled::enclosure(40, 1000, 1).unwrap().segments),
        "1fa34936427e5287a102c4ce761e42537f89644d0e061d71f75a7136295cb5c2"
    );
}

#[test]
fn count_caps_keep_every_generated_file_readable() {
    use penumbra::scene::{MAX_FILE_BYTES, MAX_SEGMENTS};
    const { assert!(MAX_GENERATED_SEGMENTS <= MAX_SEGMENTS) };
    assert!((MAX_GENERATED_SEGMENTS * MAX_SEGMENT_LINE_BYTES) as u64 + (1 << 20) <= MAX_FILE_BYTES);
    // The line bound holds for the longest numbers f64 prints.
    let x = -2.2250738585072014e-308;
    let line = to_text(&[SceneSegment::opaque(Segment::from_coords(x, x, -x, x))]);
    assert!(line.len() <= MAX_SEGMENT_LINE_BYTES, "{line:?}");
    assert_eq!(line.len(), MAX_SEGMENT_LINE_BYTES - 1, "{line:?}");
    // Ordered wall pairs fit a batch, one more wall would not.
    let max_batch = penumbra::query::MAX_BATCH;
    assert!(MAX_WALLS * (MAX_WALLS - 1) <= max_batch);
    assert!((MAX_WALLS + 1) * MAX_WALLS > max_batch);
    // The library makes a box of more walls than a batch holds pairs of.
    assert_eq!(
        Bundled::enclosure(MAX_WALLS + 1, 10, 1)
            .unwrap()
            .surfaces
            .len(),
        MAX_WALLS + 1
    );
}

#[test]
fn library_refuses_counts_out_of_range() {
    let m = MAX_GENERATED_SEGMENTS;
    let too_few = |r: Result<generate::Bundled, GenerateError>, p: &str| match r {
        Err(GenerateError::TooFew { param, .. }) => assert_eq!(param, p),
        other => panic!("expected TooFew for {p}, got {other:?}"),
    };
    let too_many = |r: Result<generate::Bundled, GenerateError>, p: &str, max: usize| match r {
        Err(GenerateError::TooMany { param, max: m, .. }) => assert_eq!((param, m), (p, max)),
        other => panic!("expected TooMany for {p}, got {other:?}"),
    };
    too_few(generate::Bundled::cloud(0, 1), "n");
    too_few(Bundled::band(0, 1), "n");
    too_few(Bundled::enclosure(40, 0, 1), "n");
    too_few(Bundled::enclosure(3, 10, 1), "walls");
    too_few(Bundled::enclosure(0, 10, 1), "walls");
    too_many(generate::Bundled::cloud(m + 1, 1), "n", m);
    too_many(generate::Bundled::cloud(usize::MAX, 1), "n", m);
    too_many(Bundled::band(m - 1, 1), "n", m - 2);
    too_many(Bundled::enclosure(usize::MAX, 10, 1), "walls", m - 1);
    too_many(Bundled::enclosure(40, m - 39, 1), "n", m - 40);
}

// --- The binary ---

/// `penumbra scene ARGS -o FILE` must fail with exit 1, one `error:` line starting
/// with `want`, and no file written.
fn refused(test: &str, args: &[&str], want: &str) {
    let dir = temp_dir(test);
    let out_file = dir.join("out.scene");
    let batch_file = dir.join("out.batch");
    let mut all = vec!["scene"];
    all.extend_from_slice(args);
    let (o, b) = (out_file.to_str().unwrap(), batch_file.to_str().unwrap());
    all.extend_from_slice(&["-o", o]);
    if args[0] == "enclosure" && !args.contains(&"--batch") {
        all.extend_from_slice(&["--batch", b]);
    }
    let out = penumbra(&all);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr:?}");
    assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr:?}");
    assert!(
        stderr.starts_with(&format!("error: {want}")),
        "{args:?}: expected {want:?}..., got {stderr:?}"
    );
    assert!(out.stdout.is_empty(), "{args:?}");
    assert!(!out_file.exists(), "{args:?} wrote the scene");
    assert!(!batch_file.exists(), "{args:?} wrote the batch");
}

#[test]
fn cloud_n_zero_is_refused_not_written_as_an_empty_scene() {
    refused("cloud0", &["cloud", "--n", "0"], "--n 0: ");
    refused("band0", &["band", "--n", "0"], "--n 0: ");
    refused(
        "encl_n0",
        &["enclosure", "--walls", "40", "--n", "0"],
        "--n 0: ",
    );
}

#[test]
fn cloud_n_huge_is_refused_before_allocating() {
    let over = (MAX_GENERATED_SEGMENTS + 1).to_string();
    let huge = u64::MAX.to_string();
    for n in [
        over.as_str(),
        "100000000000000000",
        "1000000000000000000",
        &huge,
    ] {
        refused("cloud_huge", &["cloud", "--n", n], &format!("--n {n}: "));
        refused("band_huge", &["band", "--n", n], &format!("--n {n}: "));
        refused(
            "encl_huge",
            &["enclosure", "--walls", "4", "--n", n],
            &format!("--n {n}: "),
        );
    }
    let max = MAX_GENERATED_SEGMENTS.to_string();
    let stderr = {
        let out = penumbra(&["scene", "band", "--n", &max]);
        assert_eq!(out.status.code(), Some(1));
        String::from_utf8(out.stderr).unwrap()
    };
    assert!(
        stderr.contains(&format!("give --n {} or less", MAX_GENERATED_SEGMENTS - 2)),
        "{stderr}"
    );
}

#[test]
fn enclosure_walls_out_of_range_are_refused() {
    for k in ["0", "3"] {
        refused(
            "walls_few",
            &["enclosure", "--walls", k, "--n", "10"],
            &format!("--walls {k}: "),
        );
    }
    let over = (MAX_WALLS + 1).to_string();
    for k in [over.as_str(), "18446744073709551615"] {
        refused(
            "walls_many",
            &["enclosure", "--walls", k, "--n", "10"],
            &format!("--walls {k}: "),
        );
    }
}

#[test]
fn enclosure_bad_batch_eps_or_clashing_files_are_refused() {
    for eps in ["-1", "nan", "inf", "-0.5"] {
        let arg = format!("--batch-eps={eps}");
        refused(
            "eps",
            &["enclosure", "--walls", "4", "--n", "10", &arg],
            "--batch-eps ",
        );
    }
    let dir = temp_dir("clash");
    let f = dir.join("same");
    let f = f.to_str().unwrap();
    let out = penumbra(&[
        "scene",
        "enclosure",
        "--walls",
        "4",
        "--n",
        "10",
        "-o",
        f,
        "--batch",
        f,
    ]);
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.starts_with("error: --batch "), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(!std::path::Path::new(f).exists());
}

#[test]
fn binary_writes_what_the_library_makes_and_the_readers_accept_it() {
    let dir = temp_dir("roundtrip");
    let scene = dir.join("band.scene");
    let out = penumbra(&[
        "scene",
        "band",
        "--n",
        "250",
        "--seed",
        "1",
        "-o",
        scene.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&scene).unwrap();
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(
        text.contains("#   --s1 0.0,0.0,1.0,0.0 --s2 1.2,2.0,-0.2,2.0\n"),
        "{text}"
    );
    let parsed = penumbra::scene::parse(&bytes, "band.scene").unwrap();
    assert_eq!(parsed.segments, Bundled::band(250, 1).unwrap().segments);
    // Standard output gets the same segments.
    let out = penumbra(&["scene", "band", "--n", "250", "--seed", "1"]);
    assert!(out.status.success());
    let parsed = penumbra::scene::parse(&out.stdout, "-").unwrap();
    assert_eq!(parsed.segments, Bundled::band(250, 1).unwrap().segments);

    let (es, eb) = (dir.join("box.scene"), dir.join("box.batch"));
    let out = penumbra(&[
        "scene",
        "enclosure",
        "--walls",
        "40",
        "--n",
        "1000",
        "--seed",
        "2",
        "-o",
        es.to_str().unwrap(),
        "--batch",
        eb.to_str().unwrap(),
        "--batch-eps",
        "0.01",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let parsed = penumbra::scene::parse(&std::fs::read(&es).unwrap(), "box.scene").unwrap();
    assert_eq!(
        parsed.segments,
        Bundled::enclosure(40, 1000, 2).unwrap().segments
    );
    let reqs = penumbra::query::parse_batch(&std::fs::read(&eb).unwrap(), "box.batch").unwrap();
    assert_eq!(reqs.len(), 40 * 39);
    assert!(reqs.iter().all(|r| r.eps == 0.01));
    let walls = enclosure_walls(40);
    assert_eq!((reqs[0].s1, reqs[0].s2), (walls[0], walls[1]));
    assert_eq!(
        (reqs[40 * 39 - 1].s1, reqs[40 * 39 - 1].s2),
        (walls[39], walls[38])
    );
}

#[test]
fn cloud_is_unchanged_by_the_checks() {
    let b = generate::Bundled::cloud(500, 7).unwrap();
    assert_eq!(b.segments, generate::random_cloud(500, 7));
    assert_eq!(b.name, "cloud");
}

/// The front (left normal of b − a) of `s` points towards the midpoint of `o`.
fn faces(s: &Segment, o: &Segment) -> bool {
    let d = s.b - s.a;
    let normal = DVec2::new(-d.y, d.x);
    normal.dot(0.5 * (o.a + o.b) - s.a) > 0.0
}

#[test]
fn strip_and_louvres_same_args_same_bytes_and_the_binary_writes_them() {
    let text = |b: generate::Bundled| b.to_file_text("cmd");
    assert_eq!(
        text(generate::Bundled::strip(500, 3).unwrap()),
        text(generate::Bundled::strip(500, 3).unwrap())
    );
    assert_ne!(
        text(generate::Bundled::strip(500, 3).unwrap()),
        text(generate::Bundled::strip(500, 4).unwrap())
    );
    assert_eq!(
        text(generate::Bundled::louvres(200).unwrap()),
        text(generate::Bundled::louvres(200).unwrap())
    );
    for (args, lib) in [
        (
            vec!["scene", "strip", "--n", "300", "--seed", "2"],
            generate::Bundled::strip(300, 2).unwrap(),
        ),
        (
            vec!["scene", "louvres", "--n", "70"],
            generate::Bundled::louvres(70).unwrap(),
        ),
    ] {
        let out = penumbra(&args);
        assert!(out.status.success(), "{args:?}");
        let cmd = format!("penumbra {}", args.join(" "));
        assert_eq!(
            String::from_utf8(out.stdout).unwrap(),
            lib.to_file_text(&cmd)
        );
        // Two runs of the binary, the same bytes.
        assert_eq!(penumbra(&args).stdout, penumbra(&args).stdout);
    }
}

#[test]
fn strip_has_s1_s2_facing_each_other_then_n_small_occluders_between() {
    let b = generate::Bundled::strip(2000, 1).unwrap();
    let (s1, s2) = (b.s1.unwrap(), b.s2.unwrap());
    assert_eq!(b.segments.len(), 2002);
    assert_eq!((b.segments[0].seg, b.segments[1].seg), (s1, s2));
    assert!(faces(&s1, &s2) && faces(&s2, &s1));
    assert_eq!((s1.length(), (s1.a - s2.b).length()), (1000.0, 1.0));
    let mut mean_x = 0.0;
    for s in &b.segments[2..] {
        assert_eq!(s.t, 0.0);
        assert!((s.seg.length() - 0.01).abs() < 1e-12);
        let c = 0.5 * (s.seg.a + s.seg.b);
        assert!(
            (0.0..=1000.0).contains(&c.x) && (0.1..=0.9).contains(&c.y),
            "{c:?}"
        );
        mean_x += c.x / 2000.0;
    }
    // Uniform in [0, 1000]: mean 500, standard error 1000/√12/√2000 ≈ 6.5.
    assert!((mean_x - 500.0).abs() < 30.0, "{mean_x}");
    // The default count is the issue's: 8000 occluders.
    let out = penumbra(&["scene", "strip"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("# 8002 segments"), "{}", &text[..400]);
}

#[test]
fn louvres_are_n_equal_parallel_slats_evenly_spaced_between_facing_plates() {
    let n = 300;
    let b = generate::Bundled::louvres(n).unwrap();
    let (s1, s2) = (b.s1.unwrap(), b.s2.unwrap());
    assert_eq!(b.segments.len(), n + 2);
    assert!(faces(&s1, &s2) && faces(&s2, &s1));
    let d = 3.0 / n as f64;
    for (k, s) in b.segments[2..].iter().enumerate() {
        let v = s.seg.b - s.seg.a;
        // Parallel, at 45°, of length 0.9 d √2, centred on y = 1 every d.
        assert!((v.x - v.y).abs() < 1e-12 && v.x > 0.0);
        assert!((v.length() - 0.9 * d * 2f64.sqrt()).abs() < 1e-12);
        let c = 0.5 * (s.seg.a + s.seg.b);
        assert!((c.y - 1.0).abs() < 1e-12);
        assert!((c.x - (-1.0 + (k as f64 + 0.5) * d)).abs() < 1e-12);
        // Seen straight up, a slat covers 90% of its spacing: gaps, no overlap.
        assert!((v.x - 0.9 * d).abs() < 1e-12);
    }
}

#[test]
fn strip_and_louvres_refuse_zero_and_huge_counts() {
    assert!(generate::Bundled::strip(0, 1).is_err());
    assert!(generate::Bundled::louvres(0).is_err());
    assert!(generate::Bundled::louvres(MAX_GENERATED_SEGMENTS).is_err());
    refused("strip_zero", &["strip", "--n", "0"], "--n");
    refused("louvres_zero", &["louvres", "--n", "0"], "--n");
}
