//! The building generator (`penumbra scene building`): a valid scene that reads back,
//! counts that scale with the rooms and the pieces, closed room boundaries, nothing
//! that crosses or overlaps, determinism, and the refusals of bad parameters.

use penumbra::geometry::{DVec2, Segment};
use penumbra::scene::generate::{BuildingParams, Bundled, GenerateError};
use penumbra::scene::{SceneSegment, Surface};
use std::collections::HashMap;
use std::process::Command;

/// The building's segments and surfaces.
fn building(p: &BuildingParams) -> Result<(Vec<SceneSegment>, Vec<Surface>), GenerateError> {
    Bundled::building(p).map(|b| (b.segments, b.surfaces))
}

fn params(rows: usize, cols: usize, piece: f64) -> BuildingParams {
    BuildingParams {
        rows,
        cols,
        piece,
        ..Default::default()
    }
}

#[test]
fn building_reads_back_as_the_same_scene() {
    let p = params(2, 3, 0.25);
    let b = Bundled::building(&p).unwrap();
    let text = b.to_file_text("test");
    let scene = penumbra::scene::parse(text.as_bytes(), "b.scene").unwrap();
    assert_eq!(scene.segments.len(), b.segments.len());
    assert_eq!(scene.surfaces.len(), b.surfaces.len());
    for (x, y) in scene.segments.iter().zip(&b.segments) {
        assert_eq!(x, y);
    }
    let emitters = scene.surfaces.iter().filter(|s| s.emission > 0.0).count();
    // One lamp of four sides per room, each side at least one piece.
    assert!(emitters >= 4 * 6, "{emitters} emitting pieces");
    assert!(scene.surfaces.iter().all(|s| s.reflectance < 1.0));
}

#[test]
fn building_counts_scale_with_rooms_and_pieces() {
    let count = |r, c, h| {
        let (segs, surfs) = building(&params(r, c, h)).unwrap();
        (surfs.len(), segs.len() - surfs.len())
    };
    let (s1, o1) = count(2, 2, 0.1);
    let (s4, o4) = count(4, 4, 0.1);
    let d = BuildingParams::default();
    // Leaves: plants × leaves per room, plus the 4 outside walls.
    assert_eq!(o1, 4 * d.plants * d.leaves + 4);
    assert_eq!(o4, 16 * d.plants * d.leaves + 4);
    let ratio = s4 as f64 / s1 as f64;
    assert!(
        (3.6..4.4).contains(&ratio),
        "rooms x4 gave surfaces x{ratio}"
    );
    // Halving the piece about doubles the surfaces (the lamp's short sides round up).
    let (s_half, _) = count(2, 2, 0.05);
    let ratio = s_half as f64 / s1 as f64;
    assert!(
        (1.8..2.1).contains(&ratio),
        "piece / 2 gave surfaces x{ratio}"
    );
}

/// Whether two segments meet anywhere but at a shared end.
fn cross_or_overlap(a: &Segment, b: &Segment) -> bool {
    let cross = |o: DVec2, p: DVec2, q: DVec2| (p - o).perp_dot(q - o);
    let shared = |p: DVec2| p == b.a || p == b.b;
    let (d1, d2) = (cross(a.a, a.b, b.a), cross(a.a, a.b, b.b));
    let (d3, d4) = (cross(b.a, b.b, a.a), cross(b.a, b.b, a.b));
    if d1 == 0.0 && d2 == 0.0 {
        // Collinear: overlap when the projections share more than a point.
        let u = a.b - a.a;
        let t = |p: DVec2| (p - a.a).dot(u) / u.length_squared();
        let (lo, hi) = {
            let (x, y) = (t(b.a), t(b.b));
            (x.min(y), x.max(y))
        };
        return hi.min(1.0) - lo.max(0.0) > 1e-12;
    }
    let proper = d1 * d2 < 0.0 && d3 * d4 < 0.0;
    let touch =
        (d1 == 0.0 || d2 == 0.0 || d3 == 0.0 || d4 == 0.0) && !(shared(a.a) || shared(a.b)) && {
            // Touching at an interior point of one of them.
            let on = |p: DVec2, s: &Segment| {
                cross(s.a, s.b, p).abs() <= 1e-12 && (p - s.a).dot(p - s.b) < 0.0
            };
            on(b.a, a) || on(b.b, a) || on(a.a, b) || on(a.b, b)
        };
    proper || touch
}

#[test]
fn building_has_no_crossing_or_overlapping_segments() {
    let (segs, surfs) = building(&params(2, 2, 0.5)).unwrap();
    let surface: Vec<bool> = {
        let mut v = vec![false; segs.len()];
        for s in &surfs {
            v[s.segment] = true;
        }
        v
    };
    for i in 0..segs.len() {
        for j in i + 1..segs.len() {
            // Leaves may cross each other (a plant is a tangle); nothing else may.
            if !surface[i] && !surface[j] {
                continue;
            }
            assert!(
                !cross_or_overlap(&segs[i].seg, &segs[j].seg),
                "segments {i} {:?} and {j} {:?} cross or overlap",
                segs[i].seg,
                segs[j].seg
            );
        }
    }
}

#[test]
fn building_room_boundaries_are_closed() {
    // Every end of a surface is the start of exactly one surface and the end of exactly
    // one: the walls, jambs, lamps and boxes are closed polygons, so the interior is
    // sealed (light leaves only into occluders).
    let (segs, surfs) = building(&params(3, 2, 0.3)).unwrap();
    let key = |p: DVec2| (p.x.to_bits(), p.y.to_bits());
    let mut starts: HashMap<_, usize> = HashMap::new();
    let mut ends: HashMap<_, usize> = HashMap::new();
    for s in &surfs {
        *starts.entry(key(segs[s.segment].seg.a)).or_default() += 1;
        *ends.entry(key(segs[s.segment].seg.b)).or_default() += 1;
    }
    assert_eq!(starts.len(), ends.len());
    for (k, n) in &starts {
        assert_eq!(*n, 1, "{k:?} starts {n} surfaces");
        assert_eq!(ends.get(k), Some(&1), "{k:?} ends a different count");
    }
}

#[test]
fn building_is_deterministic_in_its_seed() {
    let p = params(2, 2, 0.2);
    assert_eq!(building(&p).unwrap(), building(&p).unwrap());
    let q = BuildingParams { seed: 2, ..p };
    assert_ne!(building(&p).unwrap(), building(&q).unwrap());
}

#[test]
fn building_furnace_has_every_surface_emitting_and_no_leaves() {
    let p = BuildingParams {
        furnace: true,
        wall_reflectance: 0.5,
        ..params(2, 2, 0.3)
    };
    let (segs, surfs) = building(&p).unwrap();
    assert_eq!(segs.len() - surfs.len(), 4);
    assert!(surfs
        .iter()
        .all(|s| s.emission == 1.0 && s.reflectance == 0.5));
}

#[test]
fn building_refuses_bad_parameters() {
    let bad = |p: BuildingParams| building(&p).unwrap_err();
    assert!(matches!(
        bad(params(0, 3, 0.1)),
        GenerateError::TooFew { .. }
    ));
    assert!(matches!(
        bad(params(2, 2, 0.0)),
        GenerateError::BadLength { param: "piece", .. }
    ));
    assert!(matches!(
        bad(params(2, 2, f64::NAN)),
        GenerateError::BadLength { param: "piece", .. }
    ));
    let p = BuildingParams {
        furniture: 5,
        plants: 4,
        ..params(2, 2, 0.1)
    };
    assert!(matches!(bad(p), GenerateError::TooMany { .. }));
    let p = BuildingParams {
        room: 1.0,
        ..params(2, 2, 0.1)
    };
    assert!(matches!(
        bad(p),
        GenerateError::BadLength { param: "room", .. }
    ));
    // A piece so small the file would exceed its caps: refused before allocating.
    assert!(matches!(
        bad(params(1000, 1000, 1e-4)),
        GenerateError::TooMany { .. }
    ));
}

#[test]
fn building_cli_refusals_are_one_located_line() {
    for args in [
        &["scene", "building", "--rooms", "3"][..],
        &["scene", "building", "--rooms", "0,2"],
        &["scene", "building", "--piece", "-1"],
        &["scene", "building", "--furniture", "9"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.starts_with("error: "), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(out.stdout.is_empty());
    }
}
