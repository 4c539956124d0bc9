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
    const OUTER_CELLS: usize = 8;
    let why_cells = "furniture and plants share the 8 outer cells of a room";
    if p.furniture > OUTER_CELLS {
        return Err(GenerateError::TooMany {
            param: "furniture",
            value: p.furniture,
            max: OUTER_CELLS,
            why: why_cells.into(),
        });
    }
    if p.furniture + p.plants > OUTER_CELLS {
        return Err(GenerateError::TooMany {
            param: "plants",
            value: p.plants,
            max: OUTER_CELLS - p.furniture,
            why: format!(
                "{why_cells}, and --furniture {} takes {0} of them",
                p.furniture
            ),
        });
    }
    check_size(p)
}

/// About how many segments the building of `p` has with pieces of at most `piece` and
/// `leaves` leaves a plant (walls, jambs, lamp, boxes, leaves and the outside), counted
/// before anything is allocated; never below the true count.
fn segment_estimate(p: &BuildingParams, piece: f64, leaves: usize) -> f64 {
    let per_room = (4.0 * p.room + 4.0 * p.wall) / piece
        + 8.0
        + 4.0 * (LAMP_SIDE / piece).ceil()
        + p.furniture as f64 * (4.0 * p.room / 3.0 / piece + 4.0)
        + p.plants as f64 * leaves as f64;
    (p.rows * p.cols) as f64 * per_room + 4.0
}

/// The building fits in a scene file, or the message names the option that makes it too
/// large and the value that fits: `--leaves` when the leaves are most of it, else
/// `--piece` (a shorter piece means more segments, so the advice is a longer one), and
/// `--rooms` when neither can help.
fn check_size(p: &BuildingParams) -> Result<(), GenerateError> {
    let max = super::MAX_GENERATED_SEGMENTS;
    let fits = |piece: f64, leaves: usize| segment_estimate(p, piece, leaves) <= max as f64;
    let total = segment_estimate(p, p.piece, p.leaves);
    if total <= max as f64 {
        return Ok(());
    }
    let why = format!(
        "the building would have about {} segments, more than the {max} a generated scene holds",
        total.round()
    );
    let leaves_part = total - segment_estimate(p, p.piece, 0);
    // The most leaves that fit with this piece length (the estimate is linear in them).
    let room_for_leaves = max as f64 - segment_estimate(p, p.piece, 0);
    if leaves_part >= 0.5 * total && room_for_leaves >= (p.rows * p.cols * p.plants) as f64 {
        let max_leaves = (room_for_leaves / (p.rows * p.cols * p.plants) as f64).floor() as usize;
        return Err(GenerateError::TooMany {
            param: "leaves",
            value: p.leaves,
            max: max_leaves,
            why,
        });
    }
    // The shortest piece that fits, rounded up to two significant digits: the walls'
    // share of the estimate falls as 1/piece, so it is found by doubling and bisection.
    let mut hi = p.piece;
    // Past a room's side the estimate no longer counts one piece a wall: stop there.
    while !fits(hi, p.leaves) && hi < p.room {
        hi = (2.0 * hi).min(p.room);
    }
    if fits(hi, p.leaves) {
        let mut lo = p.piece;
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if fits(mid, p.leaves) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let step = 10f64.powi(hi.log10().floor() as i32 - 1);
        let mut min = (hi / step).ceil();
        let suggestion = loop {
            // Through the decimal text, so that the advice prints as two digits.
            let s: f64 = format!("{}e{}", min, step.log10().round())
                .parse()
                .unwrap_or(hi);
            if fits(s, p.leaves) {
                break s;
            }
            min += 1.0;
        };
        return Err(GenerateError::TooShort {
            param: "piece",
            value: p.piece,
            min: suggestion,
            why,
        });
    }
    Err(GenerateError::TooMany {
        param: "rooms",
        value: p.rows.max(p.cols),
        // The count grows as the product of the sides.
        max: ((max as f64 / total).sqrt() * p.rows.max(p.cols) as f64).floor() as usize,
        why,
    })
}

/// What the surfaces of a room emit and reflect: the walls, the lamp and the furniture.
struct Materials {
    wall_e: f64,
    wall_r: f64,
    lamp_e: f64,
    lamp_r: f64,
    furniture_e: f64,
    furniture_r: f64,
}

impl Materials {
    /// The furnace variant makes every surface emit 1 and reflect the walls' reflectance.
    fn of(p: &BuildingParams) -> Materials {
        let wall_r = p.wall_reflectance;
        if p.furnace {
            Materials {
                wall_e: 1.0,
                wall_r,
                lamp_e: 1.0,
                lamp_r: wall_r,
                furniture_e: 1.0,
                furniture_r: wall_r,
            }
        } else {
            Materials {
                wall_e: 0.0,
                wall_r,
                lamp_e: p.lamp_emission,
                lamp_r: 0.0,
                furniture_e: 0.0,
                furniture_r: p.furniture_reflectance,
            }
        }
    }
}

/// The inner corners of room `(r, c)`, `[x0, x1] × [y0, y1]`, and the outer corner
/// `(xw, yw)` of its wall, each coordinate from its own product, so that a door's jambs
/// end exactly where the neighbour's side starts.
struct RoomFrame {
    xw: f64,
    yw: f64,
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl RoomFrame {
    fn of(p: &BuildingParams, r: usize, c: usize) -> RoomFrame {
        let pitch = p.room + p.wall;
        let (xw, yw) = (c as f64 * pitch, r as f64 * pitch);
        RoomFrame {
            xw,
            yw,
            x0: xw + p.wall,
            y0: yw + p.wall,
            x1: (c + 1) as f64 * pitch,
            y1: (r + 1) as f64 * pitch,
        }
    }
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
    let materials = Materials::of(p);
    for r in 0..p.rows {
        for c in 0..p.cols {
            let frame = RoomFrame::of(p, r, c);
            let prefix = format!("r{r}c{c}");
            room_walls(&mut out, p, (r, c), &frame, &prefix, &materials);
            room_contents(&mut out, &mut rng, p, &frame, &prefix, &materials);
        }
    }
    // The outside of the building: opaque, not surfaces.
    let pitch = p.room + p.wall;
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

/// The four sides of room `(r, c)`: a room owns the doors (with their jambs) to the
/// rooms below and on its left, and leaves a gap where its right and top neighbours'
/// doors are.
fn room_walls(
    out: &mut Out,
    p: &BuildingParams,
    (r, c): (usize, usize),
    f: &RoomFrame,
    prefix: &str,
    m: &Materials,
) {
    let RoomFrame {
        xw,
        yw,
        x0,
        y0,
        x1,
        y1,
    } = *f;
    let (xm, ym) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (da, db) = (0.5 * p.door, 0.5 * p.door);
    let v = DVec2::new;
    let mut wall = |a: DVec2, b: DVec2, what: &str| {
        out.surface(a, b, &format!("{prefix}-{what}"), m.wall_e, m.wall_r)
    };
    // Bottom side, with the door to the room below and its jambs.
    if r > 0 {
        wall(v(x0, y0), v(xm - da, y0), "bottom-a");
        wall(v(xm - da, y0), v(xm - da, yw), "jamb-b1");
        wall(v(xm + db, yw), v(xm + db, y0), "jamb-b2");
        wall(v(xm + db, y0), v(x1, y0), "bottom-b");
    } else {
        wall(v(x0, y0), v(x1, y0), "bottom");
    }
    // Right and top sides: the door of the neighbour there (whose jambs are its).
    if c + 1 < p.cols {
        wall(v(x1, y0), v(x1, ym - da), "right-a");
        wall(v(x1, ym + db), v(x1, y1), "right-b");
    } else {
        wall(v(x1, y0), v(x1, y1), "right");
    }
    if r + 1 < p.rows {
        wall(v(x1, y1), v(xm + db, y1), "top-a");
        wall(v(xm - da, y1), v(x0, y1), "top-b");
    } else {
        wall(v(x1, y1), v(x0, y1), "top");
    }
    // Left side, with the door to the room on the left and its jambs.
    if c > 0 {
        wall(v(x0, y1), v(x0, ym + db), "left-a");
        wall(v(x0, ym + db), v(xw, ym + db), "jamb-l1");
        wall(v(xw, ym - da), v(x0, ym - da), "jamb-l2");
        wall(v(x0, ym - da), v(x0, y0), "left-b");
    } else {
        wall(v(x0, y1), v(x0, y0), "left");
    }
}

/// What stands in a room, drawn from `rng` in a fixed order (the building is
/// deterministic in its seed): the lamp in the middle of its 3 × 3 cells, then the
/// outer cells shuffled, the first for furniture boxes and the next for plants.
fn room_contents(
    out: &mut Out,
    rng: &mut Rng,
    p: &BuildingParams,
    f: &RoomFrame,
    prefix: &str,
    m: &Materials,
) {
    let v = DVec2::new;
    let cell = p.room / 3.0;
    let margin = 0.15 * cell;
    let cell_box = |i: usize| {
        let (ci, cj) = ((i % 3) as f64, (i / 3) as f64);
        (
            v(f.x0 + ci * cell + margin, f.y0 + cj * cell + margin),
            v(
                f.x0 + (ci + 1.0) * cell - margin,
                f.y0 + (cj + 1.0) * cell - margin,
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
        out,
        lc - v(h, h),
        lc + v(h, h),
        &format!("{prefix}-lamp"),
        m.lamp_e,
        m.lamp_r,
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
        square_out(
            out,
            a,
            a + v(w, hgt),
            &format!("{prefix}-box{k}"),
            m.furniture_e,
            m.furniture_r,
        );
    }
    if p.furnace {
        return;
    }
    for &cell_i in cells.iter().skip(p.furniture).take(p.plants) {
        let (lo, hi) = cell_box(cell_i);
        plant(
            out,
            rng,
            p,
            (lo + hi) * 0.5,
            0.5 * (hi.x - lo.x).min(hi.y - lo.y),
        );
    }
}

/// A plant: `p.leaves` leaves of transmittance `p.leaf_t` at uniform points of the disc
/// whose leaves stay within `half_cell` of `centre`, each in a uniform direction.
fn plant(out: &mut Out, rng: &mut Rng, p: &BuildingParams, centre: DVec2, half_cell: f64) {
    let radius = half_cell - LEAF_LENGTH;
    for _ in 0..p.leaves {
        let q = loop {
            let q = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            if q.length_squared() <= 1.0 {
                break centre + q * radius;
            }
        };
        let d = unit_vector(rng) * (0.5 * LEAF_LENGTH);
        out.segments.push(SceneSegment {
            seg: Segment::new(q - d, q + d),
            t: p.leaf_t,
        });
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn params(rows: usize, cols: usize, piece: f64) -> BuildingParams {
        BuildingParams {
            rows,
            cols,
            piece,
            ..BuildingParams::default()
        }
    }

    /// The advice of a refusal is taken: the value it names passes the check (and the
    /// check is the one the generator runs before allocating).
    #[test]
    fn building_size_advice_is_accepted() {
        let p = params(300, 300, 0.001);
        let min = match check(&p) {
            Err(GenerateError::TooShort {
                param: "piece",
                min,
                ..
            }) => min,
            other => panic!("{other:?}"),
        };
        assert!(check(&BuildingParams { piece: min, ..p }).is_ok());
        // Two significant digits, rounded up: one step of the last digit less is refused.
        let step = 10f64.powi(min.log10().floor() as i32 - 1);
        assert!(check(&BuildingParams {
            piece: min - step,
            ..p
        })
        .is_err());
        let p = BuildingParams {
            plants: 5,
            leaves: 100_000_000,
            ..params(10, 10, 0.3)
        };
        let max = match check(&p) {
            Err(GenerateError::TooMany {
                param: "leaves",
                max,
                ..
            }) => max,
            other => panic!("{other:?}"),
        };
        assert!(check(&BuildingParams { leaves: max, ..p }).is_ok());
        assert!(check(&BuildingParams {
            leaves: max + 1,
            ..p
        })
        .is_err());
        let p = BuildingParams {
            plants: 6,
            ..params(4, 4, 0.3)
        };
        match check(&p) {
            Err(GenerateError::TooMany {
                param: "plants",
                max: 5,
                ..
            }) => {}
            other => panic!("{other:?}"),
        }
        assert!(check(&BuildingParams { plants: 5, ..p }).is_ok());
    }
}
