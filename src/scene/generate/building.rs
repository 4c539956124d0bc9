//! The building floor plan: `rows × cols` square rooms between thick walls, a door
//! through every inner wall (with its two jambs), a lamp in every room, furniture boxes
//! and plants made of many small leaves. It is the test scene of the hierarchical
//! solve (`penumbra solve --hierarchical`): tens of thousands of surfaces and 10^5
//! occluders at the top size, mostly hidden from each other by the walls.
//!
//! Layout, with pitch `P = room + wall`: the wall bands are `[kP, kP + wall]` in x
//! (k = 0 ..= cols) and in y; room (r, c) is the square `[cP + wall, (c+1)P] ×
//! [rP + wall, (r+1)P]`. Each room's boundary is traversed counter-clockwise, so the
//! front of every wall surface faces into its room; a door of width `door` is cut in
//! the middle of every side that has a room behind it, and the door's two jambs (the
//! faces of the wall through its thickness) belong to the room above it or on its right. The outside of the building is four
//! opaque occluders, not surfaces: no light reaches them. Every surface is cut into
//! equal pieces no longer than `piece`.
//!
//! Each room is a 3 × 3 grid of cells: the lamp (a small emitting square, fronts
//! outward) in a random spot of the middle cell, then furniture boxes (surfaces, fronts
//! outward) and plants (discs of small semi-transparent leaves, occluders only) in
//! distinct outer cells drawn at random. Cells keep a margin from the walls, so doors
//! stay open and nothing overlaps.

use super::{check_count, unit_vector, Bundled, GenerateError, Rng};
use crate::geometry::{DVec2, Segment};
use crate::scene::{SceneSegment, Surface};

/// The parameters of `building`. Lengths in scene units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildingParams {
    /// Rooms per column (the `R` of `--rooms R,C`).
    pub rows: usize,
    /// Rooms per row.
    pub cols: usize,
    /// Longest piece of a surface.
    pub piece: f64,
    /// Side of a (square) room.
    pub room: f64,
    /// Wall thickness.
    pub wall: f64,
    /// Door width.
    pub door: f64,
    /// Furniture boxes per room.
    pub furniture: usize,
    /// Plants per room.
    pub plants: usize,
    /// Leaves per plant.
    pub leaves: usize,
    /// Transmittance of a leaf.
    pub leaf_t: f64,
    /// Emission of a lamp's surfaces, per unit length.
    pub lamp_emission: f64,
    /// Reflectance of walls and jambs.
    pub wall_reflectance: f64,
    /// Reflectance of furniture.
    pub furniture_reflectance: f64,
    /// The furnace variant: every surface emits 1 and reflects `wall_reflectance`, and
    /// there are no plants (so `B = 1 / (1 − ρ)` everywhere, the interior being closed).
    pub furnace: bool,
    /// Seed of the placement.
    pub seed: u64,
}

impl Default for BuildingParams {
    fn default() -> Self {
        BuildingParams {
            rows: 3,
            cols: 3,
            piece: 0.1,
            room: 5.0,
            wall: 0.2,
            door: 1.0,
            furniture: 3,
            plants: 2,
            leaves: 60,
            leaf_t: 0.3,
            lamp_emission: 1.0,
            wall_reflectance: 0.6,
            furniture_reflectance: 0.5,
            furnace: false,
            seed: 1,
        }
    }
}

/// Side of a lamp (a square luminaire).
const LAMP_SIDE: f64 = 0.3;
/// Length of a leaf.
const LEAF_LENGTH: f64 = 0.06;
/// Most rooms a side (keeps names and counts sane).
const MAX_ROOMS_PER_SIDE: usize = 1000;

/// Collects segments and surfaces.
struct Out {
    segments: Vec<SceneSegment>,
    surfaces: Vec<Surface>,
    piece: f64,
}

impl Out {
    /// The surface `a → b` (front = left normal) cut into equal pieces of at most `piece`.
    fn surface(&mut self, a: DVec2, b: DVec2, name: &str, emission: f64, reflectance: f64) {
        let n = ((b - a).length() / self.piece).ceil().max(1.0) as usize;
        let at = |i: usize| {
            if i == n {
                b
            } else {
                a + (b - a) * (i as f64 / n as f64)
            }
        };
        for i in 0..n {
            self.surfaces.push(Surface {
                segment: self.segments.len(),
                name: format!("{name}-{i}"),
                emission,
                reflectance,
                combine: None,
            });
            self.segments
                .push(SceneSegment::opaque(Segment::new(at(i), at(i + 1))));
        }
    }
}

/// Checks the parameters; the message names the option.
fn check(p: &BuildingParams) -> Result<(), GenerateError> {
    let bad = |param: &'static str, value: f64, why: &'static str| {
        Err(GenerateError::BadLength { param, value, why })
    };
    check_count("rooms", p.rows.min(p.cols), 1, "a building needs a room", 0)?;
    if p.rows.max(p.cols) > MAX_ROOMS_PER_SIDE {
        return Err(GenerateError::TooMany {
            param: "rooms",
            value: p.rows.max(p.cols),
            max: MAX_ROOMS_PER_SIDE,
            why: "a side of more rooms than that is not a floor plan we test".into(),
        });
    }
    if !(p.room.is_finite() && p.room >= 3.0 && p.room <= 1e6) {
        return bad("room", p.room, "a room side must be in [3, 1e6]");
    }
    if !(p.wall > 0.0 && p.wall <= 0.25 * p.room) {
        return bad("wall", p.wall, "the wall thickness must be in (0, room/4]");
    }
    if !(p.door > 0.0 && p.door <= 0.5 * p.room) {
        return bad("door", p.door, "the door width must be in (0, room/2]");
    }
    let min_piece = p.room * 1e-5;
    if !(p.piece >= min_piece && p.piece.is_finite()) {
        return bad(
            "piece",
            p.piece,
            "the piece length must be at least room/1e5 (and finite)",
        );
    }
    if !(0.0..=1.0).contains(&p.leaf_t) {
        return bad("leaf-t", p.leaf_t, "a transmittance is in [0, 1]");
    }
    if !(p.wall_reflectance >= 0.0 && p.wall_reflectance < 1.0) {
        return bad(
            "reflectance",
            p.wall_reflectance,
            "a reflectance is in [0, 1)",
        );
    }
    if p.furniture + p.plants > 8 {
        return Err(GenerateError::TooMany {
            param: "furniture",
            value: p.furniture + p.plants,
            max: 8,
            why: "furniture and plants share the 8 outer cells of a room".into(),
        });
    }
    // Rough count before allocating: walls, jambs, lamp, boxes, leaves.
    let per_room_surfaces = (4.0 * p.room + 4.0 * p.wall) / p.piece
        + 8.0
        + 4.0 * (LAMP_SIDE / p.piece).ceil()
        + p.furniture as f64 * (4.0 * p.room / 3.0 / p.piece + 4.0);
    let total =
        (p.rows * p.cols) as f64 * (per_room_surfaces + (p.plants as f64) * p.leaves as f64) + 4.0;
    if total > super::MAX_GENERATED_SEGMENTS as f64 {
        return Err(GenerateError::TooMany {
            param: "piece",
            value: total as usize,
            max: super::MAX_GENERATED_SEGMENTS,
            why: "the building would have more segments than a scene file holds".into(),
        });
    }
    Ok(())
}

/// The building of `p` (see the module docs): its segments and surfaces, deterministic
/// in `p`.
pub(crate) fn building(
    p: &BuildingParams,
) -> Result<(Vec<SceneSegment>, Vec<Surface>), GenerateError> {
    check(p)?;
    let mut out = Out {
        segments: Vec::new(),
        surfaces: Vec::new(),
        piece: p.piece,
    };
    let mut rng = Rng::new(p.seed);
    let pitch = p.room + p.wall;
    let (wall_e, lamp_e) = if p.furnace {
        (1.0, 1.0)
    } else {
        (0.0, p.lamp_emission)
    };
    let wall_r = p.wall_reflectance;
    let (furn_r, lamp_r) = if p.furnace {
        (wall_r, wall_r)
    } else {
        (p.furniture_reflectance, 0.0)
    };
    for r in 0..p.rows {
        for c in 0..p.cols {
            // Each coordinate from its own product, so that a door's jambs end exactly
            // where the neighbour's side starts.
            let (xw, yw) = (c as f64 * pitch, r as f64 * pitch);
            let (x0, y0) = (xw + p.wall, yw + p.wall);
            let (x1, y1) = ((c + 1) as f64 * pitch, (r + 1) as f64 * pitch);
            let (xm, ym) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
            let (da, db) = (0.5 * p.door, 0.5 * p.door);
            let v = DVec2::new;
            let name = |what: &str| format!("r{r}c{c}-{what}");
            let wall = |out: &mut Out, a: DVec2, b: DVec2, what: &str| {
                out.surface(a, b, &name(what), wall_e, wall_r)
            };
            // Bottom side, with the door to the room below and its jambs.
            if r > 0 {
                wall(&mut out, v(x0, y0), v(xm - da, y0), "bottom-a");
                wall(&mut out, v(xm - da, y0), v(xm - da, yw), "jamb-b1");
                wall(&mut out, v(xm + db, yw), v(xm + db, y0), "jamb-b2");
                wall(&mut out, v(xm + db, y0), v(x1, y0), "bottom-b");
            } else {
                wall(&mut out, v(x0, y0), v(x1, y0), "bottom");
            }
            // Right and top sides: the door of the neighbour there (whose jambs are its).
            if c + 1 < p.cols {
                wall(&mut out, v(x1, y0), v(x1, ym - da), "right-a");
                wall(&mut out, v(x1, ym + db), v(x1, y1), "right-b");
            } else {
                wall(&mut out, v(x1, y0), v(x1, y1), "right");
            }
            if r + 1 < p.rows {
                wall(&mut out, v(x1, y1), v(xm + db, y1), "top-a");
                wall(&mut out, v(xm - da, y1), v(x0, y1), "top-b");
            } else {
                wall(&mut out, v(x1, y1), v(x0, y1), "top");
            }
            // Left side, with the door to the room on the left and its jambs.
            if c > 0 {
                wall(&mut out, v(x0, y1), v(x0, ym + db), "left-a");
                wall(&mut out, v(x0, ym + db), v(xw, ym + db), "jamb-l1");
                wall(&mut out, v(xw, ym - da), v(x0, ym - da), "jamb-l2");
                wall(&mut out, v(x0, ym - da), v(x0, y0), "left-b");
            } else {
                wall(&mut out, v(x0, y1), v(x0, y0), "left");
            }
            let cell = p.room / 3.0;
            let margin = 0.15 * cell;
            let cell_box = |i: usize| {
                let (ci, cj) = ((i % 3) as f64, (i / 3) as f64);
                (
                    v(x0 + ci * cell + margin, y0 + cj * cell + margin),
                    v(
                        x0 + (ci + 1.0) * cell - margin,
                        y0 + (cj + 1.0) * cell - margin,
                    ),
                )
            };
            // The lamp: anywhere in the middle cell.
            let (lo, hi) = cell_box(4);
            let lc = v(
                rng.range(lo.x + LAMP_SIDE, hi.x - LAMP_SIDE),
                rng.range(lo.y + LAMP_SIDE, hi.y - LAMP_SIDE),
            );
            let h = 0.5 * LAMP_SIDE;
            square_out(
                &mut out,
                lc - v(h, h),
                lc + v(h, h),
                &name("lamp"),
                lamp_e,
                lamp_r,
            );
            // The outer cells in a random order (Fisher–Yates).
            let mut cells = [0usize, 1, 2, 3, 5, 6, 7, 8];
            for i in (1..cells.len()).rev() {
                let j = rng.below(i as u64 + 1) as usize;
                cells.swap(i, j);
            }
            for (k, &cell_i) in cells.iter().take(p.furniture).enumerate() {
                let (lo, hi) = cell_box(cell_i);
                let (w, hgt) = (
                    rng.range(0.3, 1.0) * (hi.x - lo.x),
                    rng.range(0.3, 1.0) * (hi.y - lo.y),
                );
                let a = v(rng.range(lo.x, hi.x - w), rng.range(lo.y, hi.y - hgt));
                let fe = if p.furnace { 1.0 } else { 0.0 };
                square_out(
                    &mut out,
                    a,
                    a + v(w, hgt),
                    &name(&format!("box{k}")),
                    fe,
                    furn_r,
                );
            }
            if !p.furnace {
                for &cell_i in cells.iter().skip(p.furniture).take(p.plants) {
                    let (lo, hi) = cell_box(cell_i);
                    let centre = (lo + hi) * 0.5;
                    let radius = 0.5 * (hi.x - lo.x).min(hi.y - lo.y) - LEAF_LENGTH;
                    for _ in 0..p.leaves {
                        let q = loop {
                            let q = v(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                            if q.length_squared() <= 1.0 {
                                break centre + q * radius;
                            }
                        };
                        let d = unit_vector(&mut rng) * (0.5 * LEAF_LENGTH);
                        out.segments.push(SceneSegment {
                            seg: Segment::new(q - d, q + d),
                            t: p.leaf_t,
                        });
                    }
                }
            }
        }
    }
    // The outside of the building: opaque, not surfaces.
    let (w, hgt) = (
        p.cols as f64 * pitch + p.wall,
        p.rows as f64 * pitch + p.wall,
    );
    for (a, b) in [
        ((0.0, 0.0), (w, 0.0)),
        ((w, 0.0), (w, hgt)),
        ((w, hgt), (0.0, hgt)),
        ((0.0, hgt), (0.0, 0.0)),
    ] {
        out.segments.push(SceneSegment::opaque(Segment::from_coords(
            a.0, a.1, b.0, b.1,
        )));
    }
    Ok((out.segments, out.surfaces))
}

/// The four sides of the box `[lo, hi]` as surfaces whose fronts face outward
/// (clockwise traversal).
fn square_out(out: &mut Out, lo: DVec2, hi: DVec2, name: &str, e: f64, r: f64) {
    let (a, b, c, d) = (lo, DVec2::new(lo.x, hi.y), hi, DVec2::new(hi.x, lo.y));
    out.surface(a, b, &format!("{name}-w"), e, r);
    out.surface(b, c, &format!("{name}-n"), e, r);
    out.surface(c, d, &format!("{name}-e"), e, r);
    out.surface(d, a, &format!("{name}-s"), e, r);
}

/// [`building`] as a [`Bundled`] scene with its header notes.
pub(super) fn building_bundled(p: &BuildingParams) -> Result<Bundled, GenerateError> {
    let (segments, surfaces) = building(p)?;
    let occluders = segments.len() - surfaces.len();
    Ok(Bundled {
        name: "building",
        notes: vec![
            format!(
                "A floor plan of {} x {} rooms ({} x {} with walls {} thick, doors {} wide):",
                p.rows, p.cols, p.room, p.room, p.wall, p.door
            ),
            format!(
                "{} surfaces (pieces of at most {}), {occluders} occluders (leaves of t {} and the outside).",
                surfaces.len(),
                p.piece,
                p.leaf_t
            ),
            if p.furnace {
                format!("Furnace: every surface emits 1 and reflects {}.", p.wall_reflectance)
            } else {
                format!(
                    "Lamps emit {} per unit length; walls reflect {}, furniture {}.",
                    p.lamp_emission, p.wall_reflectance, p.furniture_reflectance
                )
            },
        ],
        segments,
        s1: None,
        s2: None,
        surfaces,
        enclosure: false,
    })
}
