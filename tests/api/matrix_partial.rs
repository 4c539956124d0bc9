//! The exact matrix by ranges of directions (docs/design.md §5.3, formats/partial.md):
//! partials over any partition of [0, π) add up to the one-shot exact matrix, on scenes
//! with plates, unions (`combine=`) and semi-transparent occluders; the file form is
//! read back exactly and every rule of formats/partial.md refuses what it forbids.

use penumbra::enclosure::matrix::{
    self, Enforce, Matrix, MatrixError, MatrixOptions, Method, PartialMatrix, THETA_SPAN,
};
use penumbra::scene::generate::Rng;
use penumbra::scene::Scene;
use std::f64::consts::PI;
use std::fmt::Write;

fn exact() -> MatrixOptions<'static> {
    MatrixOptions {
        method: Method::Exact,
        ..Default::default()
    }
}

/// A closed box of 12 walls (the floor's three pieces combined into one when `unions`)
/// around two two-sided plates and `n` random occluders, every other one at t = 0.5
/// when `transparent`.
fn scene(seed: u64, n: usize, unions: bool, transparent: bool) -> Scene {
    let mut rng = Rng::new(seed);
    let mut s = String::from("#penumbra-scene 2\n");
    let corners = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.5), (0.0, 1.5)];
    for side in 0..4 {
        let (a, b) = (corners[side], corners[(side + 1) % 4]);
        for p in 0..3 {
            let (t0, t1) = (p as f64 / 3.0, (p + 1) as f64 / 3.0);
            let at = |t: f64| (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            let (x0, y0) = if p == 0 { a } else { at(t0) };
            let (x1, y1) = if p == 2 { b } else { at(t1) };
            let combine = if unions && side == 0 && p > 0 {
                " combine=w0"
            } else {
                ""
            };
            writeln!(s, "{x0} {y0} {x1} {y1} name=w{}{combine}", 3 * side + p).unwrap();
        }
    }
    for i in 0..2 {
        let (x, y) = (rng.range(0.3, 1.4), rng.range(0.3, 1.1));
        let (dx, dy) = (rng.range(0.1, 0.4), rng.range(-0.2, 0.2));
        writeln!(s, "{x} {y} {} {} name=p{i}up", x + dx, y + dy).unwrap();
        writeln!(s, "{} {} {x} {y} name=p{i}down", x + dx, y + dy).unwrap();
    }
    for i in 0..n {
        let (x, y) = (rng.range(0.1, 1.9), rng.range(0.1, 1.4));
        let a = rng.range(0.0, PI);
        let l = rng.range(0.02, 0.2);
        let t = if transparent && i % 2 == 1 { 0.5 } else { 0.0 };
        writeln!(s, "{x} {y} {} {} {t}", x + l * a.cos(), y + l * a.sin()).unwrap();
    }
    penumbra::scene::parse(s.as_bytes(), "partial-test.scene").expect("a valid scene")
}

/// `parts` ranges partitioning [0, π) at random cuts.
fn partition(rng: &mut Rng, parts: usize) -> Vec<(f64, f64)> {
    let mut cuts: Vec<f64> = (1..parts).map(|_| rng.range(0.0, PI)).collect();
    cuts.sort_by(f64::total_cmp);
    let mut bounds = vec![0.0];
    bounds.extend(cuts);
    bounds.push(THETA_SPAN);
    bounds.windows(2).map(|w| (w[0], w[1])).collect()
}

fn worst_difference(a: &Matrix, b: &Matrix) -> f64 {
    assert_eq!(a.names, b.names);
    assert_eq!(a.lengths, b.lengths);
    a.f.iter()
        .zip(&b.f)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Partitions of [0, π) into 1, 2, 3 and 7 random ranges, computed in shuffled order,
/// add up to the one-shot exact matrix within 1e-12 (max abs), with plates, unions and
/// semi-transparent occluders; one range is the one-shot matrix bit for bit.
#[test]
fn partials_over_any_partition_sum_to_the_exact_matrix() {
    let mut rng = Rng::new(24);
    for (seed, unions, transparent) in [(1, false, false), (2, true, false), (3, true, true)] {
        let sc = scene(seed, 60, unions, transparent);
        let whole = matrix::compute_scene(&sc, &exact()).unwrap();
        assert!(whole.exact);
        for parts in [1, 2, 3, 7] {
            let ranges = partition(&mut rng, parts);
            let mut partials: Vec<PartialMatrix> = ranges
                .iter()
                .map(|&(lo, hi)| {
                    matrix::matrix_partial(&sc, lo, hi, &MatrixOptions::default()).unwrap()
                })
                .collect();
            partials.reverse();
            let m = matrix::finish(&sc, &partials, &exact()).unwrap();
            let d = worst_difference(&m, &whole);
            assert!(d <= 1e-12, "seed {seed}, {parts} ranges {ranges:?}: {d:e}");
            if parts == 1 {
                assert_eq!(m.f, whole.f, "one range is the whole sweep");
                assert_eq!(m.directions, whole.directions);
            }
            let swaps: u64 = partials.iter().map(|p| p.swaps()).sum();
            assert_eq!(swaps as usize, m.directions);
        }
    }
}

/// Merging adjacent partials in a fixed tree gives the same matrix; reciprocity and
/// closure are imposed once, at the end, as on the one-shot matrix.
#[test]
fn merged_partials_and_enforcement_match_the_one_shot_matrix() {
    let sc = scene(5, 0, true, false);
    assert!(!sc.enclosure);
    let ranges = [(0.0, 0.5), (0.5, 2.0), (2.0, 2.5), (2.5, THETA_SPAN)];
    let p: Vec<PartialMatrix> = ranges
        .iter()
        .map(|&(lo, hi)| matrix::matrix_partial(&sc, lo, hi, &MatrixOptions::default()).unwrap())
        .collect();
    let left = p[0].merge(&p[1]).unwrap();
    let right = p[2].merge(&p[3]).unwrap();
    let all = left.merge(&right).unwrap();
    assert_eq!(all.theta_range(), (0.0, THETA_SPAN));
    let recip = MatrixOptions {
        enforce: Some(Enforce::Reciprocity),
        ..exact()
    };
    let one = matrix::compute_scene(&sc, &recip).unwrap();
    let from_tree = matrix::finish(&sc, &[all], &recip).unwrap();
    let from_list = matrix::finish(&sc, &p, &recip).unwrap();
    assert!(worst_difference(&from_tree, &one) <= 1e-12);
    assert!(worst_difference(&from_list, &one) <= 1e-12);
    assert!(from_tree.reciprocity_defect() <= 1e-15);
    // Closure needs a scene marked closed: refused at the end as on the one-shot path.
    let closure = MatrixOptions {
        enforce: Some(Enforce::Closure),
        ..exact()
    };
    assert!(matches!(
        matrix::finish(&sc, &p, &closure),
        Err(MatrixError::ClosureNotApplicable(_))
    ));
    // Not adjacent, or of another scene.
    assert!(matches!(
        p[0].merge(&p[2]),
        Err(MatrixError::PartialsNotAdjacent { .. })
    ));
    let other = matrix::matrix_partial(
        &scene(6, 0, true, false),
        0.5,
        2.0,
        &MatrixOptions::default(),
    )
    .unwrap();
    assert_eq!(
        p[0].merge(&other).unwrap_err(),
        MatrixError::PartialOfAnotherScene
    );
}

/// P-PARTITION, P-SCENE and the range's own rule: a gap, an overlap, a missing end, a
/// partial of another scene and an empty or out-of-range range are refused, naming
/// where.
#[test]
fn partials_that_do_not_partition_the_half_turn_are_refused() {
    let sc = scene(7, 20, false, true);
    let part = |lo, hi| matrix::matrix_partial(&sc, lo, hi, &MatrixOptions::default()).unwrap();
    let (a, b, c) = (part(0.0, 1.0), part(1.0, 2.0), part(2.0, THETA_SPAN));
    let gap = matrix::finish(&sc, &[a.clone(), c.clone()], &exact()).unwrap_err();
    assert_eq!(
        gap,
        MatrixError::PartialsDoNotPartition { at: 1.0, next: 2.0 }
    );
    assert!(gap
        .to_string()
        .contains("covered up to 1, the next starts at 2"));
    let overlap = part(0.5, 2.0);
    assert!(matches!(
        matrix::finish(&sc, &[a.clone(), overlap, c.clone()], &exact()),
        Err(MatrixError::PartialsDoNotPartition { at, next }) if at == 1.0 && next == 0.5
    ));
    assert_eq!(
        matrix::finish(&sc, &[a.clone(), b.clone()], &exact()).unwrap_err(),
        MatrixError::PartialsDoNotPartition {
            at: 2.0,
            next: THETA_SPAN
        }
    );
    assert!(matches!(
        matrix::finish(&sc, &[], &exact()),
        Err(MatrixError::PartialsDoNotPartition { .. })
    ));
    let other = scene(8, 20, false, true);
    assert_eq!(
        matrix::finish(&other, &[a, b, c], &exact()).unwrap_err(),
        MatrixError::PartialOfAnotherScene
    );
    for (lo, hi) in [
        (1.0, 1.0),
        (2.0, 1.0),
        (-0.1, 1.0),
        (0.0, 3.2),
        (f64::NAN, 1.0),
        (0.0, f64::INFINITY),
    ] {
        let e = matrix::matrix_partial(&sc, lo, hi, &MatrixOptions::default()).unwrap_err();
        assert!(
            matches!(e, MatrixError::BadThetaRange { .. }),
            "{lo} {hi}: {e}"
        );
    }
}

/// Replace the checksum after an edit (so that a rule other than P-CHECKSUM is tested).
fn reseal(bytes: &mut [u8]) {
    let n = bytes.len() - 32;
    let sum = *blake3::hash(&bytes[..n]).as_bytes();
    bytes[n..].copy_from_slice(&sum);
}

fn refused_at(bytes: &[u8], offset: usize, words: &str) {
    match PartialMatrix::from_bytes(bytes) {
        Err(MatrixError::BadPartial { offset: o, problem }) => {
            assert_eq!(o, offset, "{problem}");
            assert!(problem.contains(words), "{problem}");
        }
        other => panic!("expected a refusal at {offset}, got {other:?}"),
    }
}

/// formats/partial.md: the bytes read back to the same partial, and each rule (P-MAGIC,
/// P-VERSION, P-K, P-SIZE, P-CHECKSUM, P-RANGE) refuses a file that breaks it at the
/// offset of what is wrong.
#[test]
fn partial_files_round_trip_and_every_rule_refuses_at_its_offset() {
    let sc = scene(9, 10, true, true);
    let p = matrix::matrix_partial(&sc, 0.25, 1.75, &MatrixOptions::default()).unwrap();
    let bytes = p.to_bytes();
    let k = sc.surfaces.len();
    assert_eq!(bytes.len(), 88 + 8 * k * (k - 1) / 2 + 32, "P-LAYOUT");
    assert_eq!(&bytes[..8], b"PNBRPART");
    let back = PartialMatrix::from_bytes(&bytes).unwrap();
    assert_eq!(back, p);
    assert_eq!(back.to_bytes(), bytes, "same bytes");

    let mut b = bytes.clone();
    b[0] = b'X';
    refused_at(&b, 0, "magic");
    let mut b = bytes.clone();
    b[8] = 2;
    reseal(&mut b);
    refused_at(&b, 8, "version 2");
    let mut b = bytes.clone();
    b[12] = 1;
    reseal(&mut b);
    refused_at(&b, 12, "reserved");
    let mut b = bytes.clone();
    b[16..24].copy_from_slice(&0u64.to_le_bytes());
    reseal(&mut b);
    refused_at(&b, 16, "0 surfaces");
    let mut b = bytes.clone();
    b[16..24].copy_from_slice(&(1u64 << 40).to_le_bytes());
    reseal(&mut b);
    refused_at(&b, 16, "outside 1..=16384");
    refused_at(
        &bytes[..bytes.len() - 8],
        bytes.len() - 8,
        "make a file of exactly",
    );
    let mut longer = bytes.clone();
    longer.extend_from_slice(&[0; 8]);
    refused_at(&longer, bytes.len(), "make a file of exactly");
    refused_at(&bytes[..100], 100, "before the end of its header");
    let mut b = bytes.clone();
    b[200] ^= 1;
    refused_at(&b, bytes.len() - 32, "checksum");
    let mut b = bytes.clone();
    b[24..32].copy_from_slice(&2.0f64.to_le_bytes());
    reseal(&mut b);
    refused_at(&b, 24, "[2, 1.75)");
    let mut b = bytes.clone();
    b[48..56].copy_from_slice(&f64::NAN.to_le_bytes());
    reseal(&mut b);
    refused_at(&b, 48, "time NaN");
    let mut b = bytes.clone();
    b[88 + 16..88 + 24].copy_from_slice(&(-1.0f64).to_le_bytes());
    reseal(&mut b);
    refused_at(&b, 88 + 16, "sum 3 of");
}
