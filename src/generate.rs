//! Deterministic scene generators.
//!
//! Every generator is a pure function of its arguments: the same call gives the same
//! segments, bit for bit, on every platform. To keep that promise the generators use
//! only `+ - * /` and `sqrt` (all correctly rounded by IEEE 754) on the numbers of
//! [`crate::rng::Rng`]; no `sin`, `cos` or `ln`, whose last bit depends on the platform's
//! math library. Random directions come from rejection sampling in the unit disc.
//!
//! The bundled scenes ([`validation_scene`], [`room`], [`blinds`]) put their query
//! segments S1 and S2 first, as scene segments 0 and 1, with S1's front facing S2 and
//! S2's front facing S1 (front = left normal of `b - a`, DESIGN.md §1). A query segment
//! that is also a scene segment is not its own occluder, so they can stay in the scene.

use crate::geometry::{DVec2, Segment};
use crate::hierarchy::{Hierarchy, HierarchyParams};
use crate::rng::Rng;
use crate::scene::{to_text, SceneSegment};

/// A unit vector of uniformly random direction (rejection in the unit disc: only
/// `sqrt`, so bit-exact everywhere). The tiny-radius cut keeps the normalisation exact
/// enough and away from 0/0.
fn unit_vector(rng: &mut Rng) -> DVec2 {
    loop {
        let p = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        let r2 = p.length_squared();
        if r2 <= 1.0 && r2 > 1e-12 {
            return p / r2.sqrt();
        }
    }
}

/// A point uniformly distributed in the disc of centre `c` and radius `r`.
fn point_in_disc(rng: &mut Rng, c: DVec2, r: f64) -> DVec2 {
    loop {
        let p = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        if p.length_squared() <= 1.0 {
            return c + p * r;
        }
    }
}

/// An opaque segment of centre `c`, direction `dir` (unit) and length `len`.
fn centred(c: DVec2, dir: DVec2, len: f64) -> SceneSegment {
    let h = dir * (0.5 * len);
    SceneSegment::opaque(Segment::new(c - h, c + h))
}

fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> SceneSegment {
    SceneSegment::opaque(Segment::from_coords(x0, y0, x1, y1))
}

fn seg_t(x0: f64, y0: f64, x1: f64, y1: f64, t: f64) -> SceneSegment {
    SceneSegment {
        seg: Segment::from_coords(x0, y0, x1, y1),
        t,
    }
}

/// The four sides of the box `[x0, x1] × [y0, y1]`: solid furniture seen edge-on.
fn rect(out: &mut Vec<SceneSegment>, x0: f64, y0: f64, x1: f64, y1: f64) {
    out.push(seg(x0, y0, x1, y0));
    out.push(seg(x1, y0, x1, y1));
    out.push(seg(x1, y1, x0, y1));
    out.push(seg(x0, y1, x0, y0));
}

/// Mean length of the segments of [`random_cloud`] for `n` segments.
///
/// A line that crosses the unit square meets on average `n · 2ℓ / 4 = nℓ / 2` of `n`
/// segments of length `ℓ` spread over it (Cauchy–Crofton: the lines meeting a segment
/// have measure `2ℓ`, those meeting the square `4`). `ℓ = 4 / n` makes that about 2
/// whatever `n`: an optical depth where clusters are partly transparent, neither empty
/// nor black, which is the regime the multi-scale tables are for. Below `n = 80` the
/// length is capped at 0.05 so that a few segments stay small against the square.
pub fn cloud_segment_length(n: usize) -> f64 {
    (4.0 / n.max(1) as f64).min(0.05)
}

/// `n` opaque segments with midpoints uniform in the unit square `[0, 1]²`, directions
/// uniform, lengths uniform in `[0.5, 1.5] ·` [`cloud_segment_length`]`(n)` (so a segment
/// may stick out of the square by half its length). Deterministic in `(n, seed)`.
pub fn random_cloud(n: usize, seed: u64) -> Vec<SceneSegment> {
    let mut rng = Rng::new(seed);
    let l0 = cloud_segment_length(n);
    (0..n)
        .map(|_| {
            let c = DVec2::new(rng.f64(), rng.f64());
            let dir = unit_vector(&mut rng);
            let len = l0 * rng.range(0.5, 1.5);
            centred(c, dir, len)
        })
        .collect()
}

/// A generated scene with its query segments and how to describe it.
#[derive(Clone, Debug, PartialEq)]
pub struct Bundled {
    /// The name given to `penumbra scene`.
    pub name: &'static str,
    pub segments: Vec<SceneSegment>,
    /// The suggested query, when the scene has one (it is then segments 0 and 1).
    pub s1: Option<Segment>,
    pub s2: Option<Segment>,
    /// Comment lines for the file's header (without the leading `# `).
    pub notes: Vec<String>,
}

/// `X0,Y0,X1,Y1` as `--s1`/`--s2` accept it (shortest round-trip decimals).
pub fn segment_arg(s: &Segment) -> String {
    format!("{:?},{:?},{:?},{:?}", s.a.x, s.a.y, s.b.x, s.b.y)
}

impl Bundled {
    /// The scene file: a `#` comment header saying how it was made (`command`), which
    /// S1 and S2 go with it and the notes, then one segment a line (DESIGN.md §8).
    pub fn to_file_text(&self, command: &str) -> String {
        let mut s = String::new();
        s.push_str(&format!("# penumbra scene: {}\n", self.name));
        s.push_str(&format!("# made by: {command}\n"));
        if let (Some(s1), Some(s2)) = (self.s1, self.s2) {
            s.push_str("# S1 and S2 (scene segments 0 and 1; each one's front faces the other):\n");
            s.push_str(&format!(
                "#   --s1 {} --s2 {}\n",
                segment_arg(&s1),
                segment_arg(&s2)
            ));
        }
        for n in &self.notes {
            s.push_str(&format!("# {n}\n"));
        }
        s.push_str(&format!(
            "# {} segments: x0 y0 x1 y1 [t]\n",
            self.segments.len()
        ));
        s.push_str(&to_text(&self.segments));
        s
    }
}

/// A cloud as a [`Bundled`] scene (no query segments).
pub fn cloud_bundled(n: usize, seed: u64) -> Bundled {
    Bundled {
        name: "cloud",
        segments: random_cloud(n, seed),
        s1: None,
        s2: None,
        notes: vec![format!(
            "{n} opaque segments, midpoints uniform in [0,1]^2, random directions, mean length {:?}",
            cloud_segment_length(n)
        )],
    }
}

/// Number of small occluders in the central cluster of [`validation_scene`].
pub const VALIDATION_OCCLUDERS: usize = 1100;

/// S1 of [`validation_scene`]: a unit light on x = 0 facing +x.
pub const VALIDATION_S1: Segment = Segment::new(DVec2::new(0.0, 0.5), DVec2::new(0.0, -0.5));
/// S2 of [`validation_scene`]: a unit screen on x = 3 facing -x.
pub const VALIDATION_S2: Segment = Segment::new(DVec2::new(3.0, -0.5), DVec2::new(3.0, 0.5));

/// The shape of the paper's experiment (its Fig. 5): a light S1 and a screen S2 facing
/// each other 3 apart, and between them a central cluster of
/// [`VALIDATION_OCCLUDERS`] small opaque segments in a disc of radius 0.55 around
/// (1.5, 0). Three quarters of them are grouped in 9 clumps of radius 0.05 to 0.15 and
/// the rest are scattered, so the cluster has structure at several scales: dense clumps
/// that are nearly black, thin scatter, and gaps that let light through. Lengths are
/// uniform in [0.0006, 0.002]: with this many segments that puts the cluster's optical
/// depth near 1, so the exact form factor (about 0.06 of the unoccluded 0.162) is a
/// partial occlusion like the paper's 0.059.
///
/// With the default hierarchy parameters (spatial splits, `leaf_size` 8) this gives
/// the paper's 7 levels, with 318 central sub-clusters (the paper has 383); the count
/// stays near 1100 because the exact form factor costs about the square of the number
/// of occluders.
///
/// Segments 0 and 1 are S1 and S2; the occluders are segments 2 onwards.
pub fn validation_scene() -> Vec<SceneSegment> {
    let mut rng = Rng::new(0x5EED_0005);
    let c = DVec2::new(1.5, 0.0);
    let clumps: Vec<(DVec2, f64)> = (0..9)
        .map(|_| (point_in_disc(&mut rng, c, 0.4), rng.range(0.05, 0.15)))
        .collect();
    let mut out = vec![
        SceneSegment::opaque(VALIDATION_S1),
        SceneSegment::opaque(VALIDATION_S2),
    ];
    for _ in 0..VALIDATION_OCCLUDERS {
        let p = if rng.f64() < 0.75 {
            let (cc, r) = clumps[rng.below(clumps.len() as u64) as usize];
            point_in_disc(&mut rng, cc, r)
        } else {
            point_in_disc(&mut rng, c, 0.55)
        };
        let dir = unit_vector(&mut rng);
        let len = rng.range(0.0006, 0.002);
        out.push(centred(p, dir, len));
    }
    out
}

/// [`validation_scene`] with its query and the hierarchy figures of the default
/// parameters.
pub fn validation_bundled() -> Bundled {
    let segments = validation_scene();
    let params = HierarchyParams::default();
    let h = Hierarchy::build(&segments, &params);
    let central = h.count_nodes_within(|i| i >= 2);
    Bundled {
        name: "validation",
        notes: vec![
            "The shape of the paper's Fig. 5: light S1 and screen S2 facing each other, and".into(),
            format!("between them a central cluster of {VALIDATION_OCCLUDERS} small opaque segments (segments 2..)."),
            format!(
                "Hierarchy (leaf_size {}, max_depth {}): {} levels, {} nodes ({} internal, {} leaves);",
                params.leaf_size,
                params.max_depth,
                h.levels(),
                h.nodes.len(),
                h.internal_count(),
                h.leaf_count()
            ),
            format!("{central} of them hold only central-cluster segments (its sub-clusters)."),
        ],
        segments,
        s1: Some(VALIDATION_S1),
        s2: Some(VALIDATION_S2),
    }
}

/// S1 of [`room`]: the underside of a ceiling lamp, facing down.
pub const ROOM_S1: Segment = Segment::new(DVec2::new(2.6, 2.55), DVec2::new(2.0, 2.55));
/// S2 of [`room`]: the stretch of floor around the table, facing up.
pub const ROOM_S2: Segment = Segment::new(DVec2::new(0.8, 0.0), DVec2::new(3.8, 0.0));

/// A 6 × 3 room seen in section: floor, ceiling, walls with a window (a glass pane of
/// transmittance 0.9 and a pleated curtain of transmittance 0.5), a table, a bookcase
/// with books, a sofa, and a ceiling lamp with its shade and cord. S1 is the lamp, S2
/// the floor under and around the table, which shadows part of it.
pub fn room() -> Vec<SceneSegment> {
    let mut out = vec![SceneSegment::opaque(ROOM_S1), SceneSegment::opaque(ROOM_S2)];
    // Floor around S2, ceiling, left wall.
    out.push(seg(0.0, 0.0, 0.8, 0.0));
    out.push(seg(3.8, 0.0, 6.0, 0.0));
    out.push(seg(6.0, 3.0, 0.0, 3.0));
    out.push(seg(0.0, 3.0, 0.0, 0.0));
    // Right wall with a window opening from y = 1 to 2.2, its pane, sill and curtain.
    out.push(seg(6.0, 0.0, 6.0, 1.0));
    out.push(seg(6.0, 2.2, 6.0, 3.0));
    out.push(seg_t(6.0, 1.0, 6.0, 2.2, 0.9));
    out.push(seg(5.8, 1.0, 6.0, 1.0));
    // The curtain: a zigzag of pleats hanging from a rail, half drawn.
    out.push(seg(5.6, 2.3, 6.0, 2.3));
    let pleats = 8;
    for k in 0..pleats {
        let y0 = 2.3 - 0.15 * k as f64;
        let y1 = y0 - 0.15;
        let (x0, x1) = if k % 2 == 0 {
            (5.75, 5.85)
        } else {
            (5.85, 5.75)
        };
        out.push(seg_t(x0, y0, x1, y1, 0.5));
    }
    // The table: a top with thickness and two legs.
    rect(&mut out, 1.5, 0.72, 3.1, 0.76);
    out.push(seg(1.6, 0.0, 1.6, 0.72));
    out.push(seg(3.0, 0.0, 3.0, 0.72));
    // The bookcase against the left wall: sides, shelves, and books of varied heights.
    out.push(seg(0.05, 0.0, 0.05, 2.0));
    out.push(seg(0.45, 0.0, 0.45, 2.0));
    let mut rng = Rng::new(0x5EED_0001);
    for s in 0..5 {
        let y = 0.05 + 0.4 * s as f64;
        out.push(seg(0.05, y, 0.45, y));
        if s < 4 {
            // Books seen from the side are vertical strokes standing on the shelf.
            let mut x = 0.08;
            while x < 0.42 {
                let hgt = rng.range(0.18, 0.33);
                out.push(seg(x, y, x, y + hgt));
                x += rng.range(0.03, 0.06);
            }
        }
    }
    // The sofa: seat, back and two armrests.
    rect(&mut out, 4.0, 0.1, 5.4, 0.45);
    rect(&mut out, 4.9, 0.45, 5.4, 0.95);
    rect(&mut out, 3.85, 0.1, 4.0, 0.65);
    rect(&mut out, 5.4, 0.1, 5.55, 0.65);
    // The sofa's feet.
    out.push(seg(4.05, 0.0, 4.05, 0.1));
    out.push(seg(5.5, 0.0, 5.5, 0.1));
    // The lamp: cord from the ceiling, a conical shade open at the bottom (S1 is the
    // bulb's diffuser between its lower edges).
    out.push(seg(2.3, 3.0, 2.3, 2.8));
    out.push(seg(2.2, 2.8, 2.4, 2.8));
    out.push(seg(2.2, 2.8, 1.95, 2.5));
    out.push(seg(2.4, 2.8, 2.65, 2.5));
    out
}

pub fn room_bundled() -> Bundled {
    Bundled {
        name: "room",
        segments: room(),
        s1: Some(ROOM_S1),
        s2: Some(ROOM_S2),
        notes: vec![
            "A room in section: walls, window with a glass pane (t 0.9) and curtain (t 0.5),"
                .into(),
            "table, bookcase, sofa, ceiling lamp. S1: the lamp; S2: the floor around the table."
                .into(),
        ],
    }
}

/// S1 of [`blinds`]: a patch of sky outside, up to the left, facing down-right.
pub const BLINDS_S1: Segment = Segment::new(DVec2::new(-1.0, 6.0), DVec2::new(-4.0, 3.0));
/// S2 of [`blinds`]: the floor inside, facing up.
pub const BLINDS_S2: Segment = Segment::new(DVec2::new(0.2, 0.0), DVec2::new(4.0, 0.0));

/// Number of slats of [`blinds`].
pub const BLINDS_SLATS: usize = 28;

/// Venetian blinds: the sky (S1) shines through a window in the wall x = 0 (opening
/// y = 1 to 2.4, glass pane of transmittance 0.9) onto the floor of the room (S2).
/// Just inside the glass hang [`BLINDS_SLATS`] slats, 5 cm apart and 6 cm wide, tilted
/// 30° down into the room under a head rail: the floor gets light in stripes.
pub fn blinds() -> Vec<SceneSegment> {
    let mut out = vec![
        SceneSegment::opaque(BLINDS_S1),
        SceneSegment::opaque(BLINDS_S2),
    ];
    // The wall with its opening, the glass, the ceiling, the far wall, the floor around S2.
    out.push(seg(0.0, 0.0, 0.0, 1.0));
    out.push(seg(0.0, 2.4, 0.0, 3.0));
    out.push(seg_t(0.0, 1.0, 0.0, 2.4, 0.9));
    out.push(seg(0.0, 3.0, 5.0, 3.0));
    out.push(seg(5.0, 3.0, 5.0, 0.0));
    out.push(seg(0.0, 0.0, 0.2, 0.0));
    out.push(seg(4.0, 0.0, 5.0, 0.0));
    // The slats: unit direction (cos 30°, -sin 30°) = (√3/2, -1/2) (sqrt only).
    let dir = DVec2::new(3.0f64.sqrt() * 0.5, -0.5);
    let spacing = (2.4 - 1.0) / BLINDS_SLATS as f64;
    for k in 0..BLINDS_SLATS {
        let c = DVec2::new(0.06, 1.0 + (k as f64 + 0.5) * spacing);
        out.push(centred(c, dir, 0.06));
    }
    // The head rail. (No ladder cords: in a 2D section a cord is a wall across the
    // whole opening.)
    out.push(seg(0.02, 2.42, 0.1, 2.42));
    out
}

pub fn blinds_bundled() -> Bundled {
    Bundled {
        name: "blinds",
        segments: blinds(),
        s1: Some(BLINDS_S1),
        s2: Some(BLINDS_S2),
        notes: vec![
            format!("Venetian blinds: {BLINDS_SLATS} slats tilted 30 degrees behind a window (glass t 0.9)"),
            "in the wall x = 0. S1: the sky outside; S2: the floor of the room.".into(),
        ],
    }
}
