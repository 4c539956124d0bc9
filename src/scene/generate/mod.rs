//! Deterministic scene generators.
//!
//! Every generator is a pure function of its arguments: the same call gives the same
//! segments, bit for bit, on every platform. To keep that promise the generators use
//! only `+ - * /` and `sqrt` (all correctly rounded by IEEE 754) on the numbers of
//! [`crate::rng::Rng`]; no `sin`, `cos` or `ln`, whose last bit depends on the platform's
//! math library. Random directions come from rejection sampling in the unit disc.
//!
//! The bundled scenes ([`Bundled::validation`], [`Bundled::room`], [`Bundled::blinds`])
//! put their query
//! segments S1 and S2 first, as scene segments 0 and 1, with S1's front facing S2 and
//! S2's front facing S1 (front = left normal of `b - a`, docs/design.md §1). A query segment
//! that is also a scene segment is not its own occluder, so they can stay in the scene.

mod building;
mod families;

#[cfg(test)]
pub(crate) use building::building;
use building::building_bundled;
pub use building::BuildingParams;

use crate::geometry::{DVec2, Segment};
/// The generators' random numbers: the same seed gives the same scene on every platform.
pub use crate::rng::Rng;
use crate::scene::{to_text, SceneSegment, Surface};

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
fn cloud_segment_length(n: usize) -> f64 {
    (4.0 / n.max(1) as f64).min(0.05)
}

/// `n` opaque segments with midpoints uniform in the unit square `[0, 1]²`, directions
/// uniform, lengths uniform in `[0.5, 1.5] ·` `cloud_segment_length``(n)` (so a segment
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
    /// The scene's segments, S1 and S2 first when it has a query.
    pub segments: Vec<SceneSegment>,
    /// The suggested query, when the scene has one (it is then segments 0 and 1).
    pub s1: Option<Segment>,
    /// S2 of the suggested query.
    pub s2: Option<Segment>,
    /// Comment lines for the file's header (without the leading `# `).
    pub notes: Vec<String>,
    /// The segments that are surfaces (formats/scene.md §8), in segment order.
    pub surfaces: Vec<Surface>,
    /// The surfaces form a closed enclosure.
    pub enclosure: bool,
}

/// `X0,Y0,X1,Y1` as `--s1`/`--s2` accept it (shortest round-trip decimals).
fn segment_arg(s: &Segment) -> String {
    format!("{:?},{:?},{:?},{:?}", s.a.x, s.a.y, s.b.x, s.b.y)
}

impl Bundled {
    /// The scene file: a `#` comment header saying how it was made (`command`), which
    /// S1 and S2 go with it and the notes, then one segment a line (`formats/scene.md`).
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
        if self.surfaces.is_empty() && !self.enclosure {
            s.push_str(&to_text(&self.segments));
            return s;
        }
        // A version 2 file's version line must be its line 1, above the header.
        let body = crate::scene::write::scene_text(&self.segments, &self.surfaces, self.enclosure);
        let version = crate::scene::write::VERSION_LINE;
        match body
            .strip_prefix(version)
            .and_then(|r| r.strip_prefix('\n'))
        {
            Some(rest) => format!("{version}\n{s}{rest}"),
            None => s + &body,
        }
    }
}

// The constructors of the bundled and benchmark scenes: each is the scene that
// `penumbra scene NAME` writes, with its query segments and header notes.
impl Bundled {
    /// `n` small opaque segments in the unit square ([`random_cloud`]), no query; `n`
    /// at least 1, and few enough for a scene file to hold.
    pub fn cloud(n: usize, seed: u64) -> Result<Bundled, GenerateError> {
        cloud_bundled(n, seed)
    }

    /// The benchmark band: S1 = (0,0)-(1,0) facing up, S2 = (1.2,2)-(-0.2,2) facing
    /// down (segments 0 and 1), and between them [`band_cloud`]`(n, seed)`, `n` at least
    /// 1.
    pub fn band(n: usize, seed: u64) -> Result<Bundled, GenerateError> {
        band_bundled(n, seed)
    }

    /// The long strip: S1 = (0,0)-(1000,0) facing up, S2 = (1000,1)-(0,1) facing down,
    /// and between them `n` small opaque occluders of length 0.01.
    pub fn strip(n: usize, seed: u64) -> Result<Bundled, GenerateError> {
        strip_bundled(n, seed)
    }

    /// A regular grating between the band's plates: `n` equal slats tilted 45°.
    pub fn louvres(n: usize) -> Result<Bundled, GenerateError> {
        louvres_bundled(n)
    }

    /// A regular lattice between the band's plates: `rows × cols` equal slats.
    pub fn lattice(rows: usize, cols: usize) -> Result<Bundled, GenerateError> {
        lattice_bundled(rows, cols)
    }

    /// A closed box of `walls` wall pieces ([`enclosure_walls`], segments `0..walls`,
    /// the enclosure's surfaces) around [`band_cloud`]`(n, seed)`, no query; `walls`
    /// at least 4, `n` at least 1.
    pub fn enclosure(walls: usize, n: usize, seed: u64) -> Result<Bundled, GenerateError> {
        enclosure_bundled(walls, n, seed)
    }

    /// The shape of the paper's experiment (its Fig. 5): a light S1 and a screen S2
    /// facing each other 3 apart, and between them a cluster of 1100 small occluders.
    pub fn validation() -> Bundled {
        validation_bundled()
    }

    /// A 6 × 3 room seen in section, with its surfaces: a ceiling lamp S1 over the floor
    /// S2, a window with a glass pane and a curtain, furniture.
    pub fn room() -> Bundled {
        room_bundled()
    }

    /// Venetian blinds: slanted slats behind a window between the sky (S1) and the floor
    /// (S2).
    pub fn blinds() -> Bundled {
        blinds_bundled()
    }

    /// The building floor plan of `p` (`penumbra scene building`): rooms, walls, doors,
    /// lamps, furniture and plants, every surface cut into pieces.
    pub fn building(p: &BuildingParams) -> Result<Bundled, GenerateError> {
        building_bundled(p)
    }
}

/// Why a generator refused its arguments. The message names the option (`--n`,
/// `--walls`, `--batch-eps`) and the range it takes.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GenerateError {
    /// A count below the generator's minimum: an empty cloud would be a scene file the
    /// reader refuses, and a box needs a wall on each of its four sides. Give at least
    /// `min`.
    #[error("--{param} {value}: {why}; give --{param} {min} or more")]
    TooFew {
        /// The option, without its `--`.
        param: &'static str,
        /// The count given.
        value: usize,
        /// The smallest count accepted.
        min: usize,
        /// Why fewer does not work.
        why: &'static str,
    },
    /// A count that would make a scene (or a batch) larger than its reader accepts.
    /// Give at most `max`.
    #[error("--{param} {value}: {why}; give --{param} {max} or less")]
    TooMany {
        /// The option, without its `--`.
        param: &'static str,
        /// The count given.
        value: usize,
        /// The largest count accepted.
        max: usize,
        /// Which cap a larger count would exceed.
        why: String,
    },
    /// A length so short that the scene would be larger than its reader accepts (a
    /// shorter piece cuts the walls into more segments). Give at least `min`.
    #[error("--{param} {value}: {why}; give --{param} {min} or more")]
    TooShort {
        /// The option, without its `--`.
        param: &'static str,
        /// The length given.
        value: f64,
        /// A length that fits.
        min: f64,
        /// Which cap a shorter length would exceed.
        why: String,
    },
    /// A length or a fraction outside its range (the message says which). Give one
    /// inside it.
    #[error("--{param} {value}: {why}")]
    BadLength {
        /// The option, without its `--`.
        param: &'static str,
        /// The value given.
        value: f64,
        /// The range it must be in.
        why: &'static str,
    },
}

/// Longest line [`to_text`] writes for an opaque segment: four numbers of at most 24
/// characters each (`-2.2250738585072014e-308` is the longest shortest-round-trip
/// f64), three spaces and the newline.
const MAX_SEGMENT_LINE_BYTES: usize = 4 * 24 + 3 + 1;

/// Room left for a generated file's `#` header (it quotes the command line, whose
/// `-o FILE` can be long).
const HEADER_RESERVE_BYTES: u64 = 1 << 20;

/// Most segments a generated scene may have: the scene format's count cap
/// ([`crate::scene::MAX_SEGMENTS`]), lowered so that even the longest lines keep the
/// file under its size cap ([`crate::scene::MAX_FILE_BYTES`]). Checked before
/// anything is allocated, so an absurd count fails at once instead of exhausting
/// memory or writing a file the reader would refuse.
const MAX_GENERATED_SEGMENTS: usize = {
    let by_bytes = ((crate::scene::MAX_FILE_BYTES - HEADER_RESERVE_BYTES)
        / MAX_SEGMENT_LINE_BYTES as u64) as usize;
    if by_bytes < crate::scene::MAX_SEGMENTS {
        by_bytes
    } else {
        crate::scene::MAX_SEGMENTS
    }
};

/// `value` (option `--param`) must be at least `min`, and at most
/// [`MAX_GENERATED_SEGMENTS`] minus the `others` segments the scene also holds.
fn check_count(
    param: &'static str,
    value: usize,
    min: usize,
    why_min: &'static str,
    others: usize,
) -> Result<(), GenerateError> {
    if value < min {
        return Err(GenerateError::TooFew {
            param,
            value,
            min,
            why: why_min,
        });
    }
    let max = MAX_GENERATED_SEGMENTS - others;
    if value > max {
        return Err(GenerateError::TooMany {
            param,
            value,
            max,
            why: format!(
                "the scene would have more than {MAX_GENERATED_SEGMENTS} segments, the most \
                 a scene file holds within its caps ({} segments, {} bytes)",
                crate::scene::MAX_SEGMENTS,
                crate::scene::MAX_FILE_BYTES
            ),
        });
    }
    Ok(())
}

const WHY_NO_SEGMENT: &str = "a cloud needs at least one segment (the scene reader refuses an \
                              empty scene)";

/// A cloud as a [`Bundled`] scene (no query segments), `n` in
/// `1..=`[`MAX_GENERATED_SEGMENTS`].
fn cloud_bundled(n: usize, seed: u64) -> Result<Bundled, GenerateError> {
    check_count("n", n, 1, WHY_NO_SEGMENT, 0)?;
    Ok(Bundled {
        name: "cloud",
        segments: random_cloud(n, seed),
        s1: None,
        s2: None,
        surfaces: Vec::new(),
        enclosure: false,
        notes: vec![format!(
            "{n} opaque segments, midpoints uniform in [0,1]^2, random directions, mean length {:?}",
            cloud_segment_length(n)
        )],
    })
}

/// The band of the benchmark clouds ([`band_cloud`]): `x` in `[BAND_X0, BAND_X1]`, `y`
/// in `[BAND_Y0, BAND_Y1]`.
const BAND_X0: f64 = -1.0;
/// Right edge of the band.
const BAND_X1: f64 = 2.0;
/// Bottom edge of the band.
const BAND_Y0: f64 = 0.6;
/// Top edge of the band.
const BAND_Y1: f64 = 1.4;

/// S1 of [`band_bundled`]: a unit plate under the band, facing up.
const BAND_S1: Segment = Segment::new(DVec2::new(0.0, 0.0), DVec2::new(1.0, 0.0));
/// S2 of [`band_bundled`]: a plate of length 1.4 over the band, facing down.
const BAND_S2: Segment = Segment::new(DVec2::new(1.2, 2.0), DVec2::new(-0.2, 2.0));

/// Mean length of the segments of [`band_cloud`] for `n` segments: `4.8 / n`.
///
/// A fixed line meets on average `n · 2ℓL / (πA)` of `n` segments of length `ℓ`
/// spread over a region of area `A` that it crosses along a chord of length `L`
/// (Cauchy–Crofton). The band has `A = 3 × 0.8 = 2.4` and the lines from S1 to S2 cross
/// it along `L >= 0.8`, so `nℓ = 4.8` puts them at an optical depth of about 1 (1.02
/// for a vertical line, more for slanted ones), whatever `n`. Below `n = 96` the length
/// is capped at 0.05, so that a few segments stay small: no segment then reaches more
/// than 0.0375 out of the band, far from S1, S2 and the walls of [`enclosure_bundled`].
fn band_segment_length(n: usize) -> f64 {
    (4.8 / n.max(1) as f64).min(0.05)
}

/// `n` opaque segments with centres uniform in the band `[-1, 2] × [0.6, 1.4]`,
/// directions uniform, lengths uniform in `[0.5, 1.5] ·` `band_segment_length``(n)`.
/// Deterministic in `(n, seed)`; the occluders only (see `band_bundled`).
pub fn band_cloud(n: usize, seed: u64) -> Vec<SceneSegment> {
    let mut rng = Rng::new(seed);
    let l0 = band_segment_length(n);
    (0..n)
        .map(|_| {
            let c = DVec2::new(rng.range(BAND_X0, BAND_X1), rng.range(BAND_Y0, BAND_Y1));
            let dir = unit_vector(&mut rng);
            let len = l0 * rng.range(0.5, 1.5);
            centred(c, dir, len)
        })
        .collect()
}

/// The benchmark cloud: [`BAND_S1`] and [`BAND_S2`] as segments 0 and 1, then the `n`
/// occluders of [`band_cloud`]`(n, seed)`, `n` in `1..=`[`MAX_GENERATED_SEGMENTS`]` - 2`.
fn band_bundled(n: usize, seed: u64) -> Result<Bundled, GenerateError> {
    check_count("n", n, 1, "a band cloud needs at least one occluder", 2)?;
    let mut segments = vec![SceneSegment::opaque(BAND_S1), SceneSegment::opaque(BAND_S2)];
    segments.extend(band_cloud(n, seed));
    Ok(Bundled {
        name: "band",
        segments,
        s1: Some(BAND_S1),
        s2: Some(BAND_S2),
        surfaces: Vec::new(),
        enclosure: false,
        notes: vec![
            format!(
                "{n} opaque occluders (segments 2..), centres uniform in the band [-1, 2] x [0.6, 1.4],"
            ),
            format!(
                "random directions, lengths uniform in [0.5, 1.5] x {:?} (optical depth about 1).",
                band_segment_length(n)
            ),
        ],
    })
}

/// The box of [`enclosure_bundled`]: `[ENCLOSURE_X0, ENCLOSURE_X1] × [ENCLOSURE_Y0,
/// ENCLOSURE_Y1]`, around the band of [`band_cloud`].
const ENCLOSURE_X0: f64 = -1.2;
/// Right side of the box.
const ENCLOSURE_X1: f64 = 2.2;
/// Bottom side of the box.
const ENCLOSURE_Y0: f64 = 0.0;
/// Top side of the box.
const ENCLOSURE_Y1: f64 = 2.0;

/// The corners of the box counter-clockwise from the bottom left: side `i` runs from
/// corner `i` to corner `i + 1`, so its front (left normal) points into the box.
const ENCLOSURE_CORNERS: [DVec2; 4] = [
    DVec2::new(ENCLOSURE_X0, ENCLOSURE_Y0),
    DVec2::new(ENCLOSURE_X1, ENCLOSURE_Y0),
    DVec2::new(ENCLOSURE_X1, ENCLOSURE_Y1),
    DVec2::new(ENCLOSURE_X0, ENCLOSURE_Y1),
];

/// Side lengths of the box in tenths (bottom, right, top, left), so that the share of
/// the walls is integer arithmetic: exact, the same everywhere.
const SIDE_TENTHS: [usize; 4] = [34, 20, 34, 20];

/// How many of `k >= 4` walls each side of the box gets (bottom, right, top, left): in
/// proportion to the side lengths by largest remainders, at least one per side, ties to
/// the earlier side.
fn wall_counts(k: usize) -> [usize; 4] {
    let total: usize = SIDE_TENTHS.iter().sum();
    let quota = SIDE_TENTHS.map(|l| k * l);
    let mut counts = quota.map(|q| (q / total).max(1));
    // The remainder of each quota over what its side already has (negative for a
    // side raised to its one wall): the largest get the walls still to give.
    let mut order = [0usize, 1, 2, 3];
    order.sort_by_key(|&i| std::cmp::Reverse(quota[i] as i64 - (counts[i] * total) as i64));
    let given: usize = counts.iter().sum();
    for &i in order.iter().take(k.saturating_sub(given)) {
        counts[i] += 1;
    }
    counts
}

/// Point `j` of `c` on the side from `a` to `b`: the ends exactly, and the coordinate
/// the side keeps constant copied, so that consecutive pieces share their ends and the
/// pieces tile the side exactly.
fn along(a: DVec2, b: DVec2, j: usize, c: usize) -> DVec2 {
    if j == 0 {
        return a;
    }
    if j == c {
        return b;
    }
    let t = j as f64 / c as f64;
    let lerp = |p: f64, q: f64| if p == q { p } else { p + (q - p) * t };
    DVec2::new(lerp(a.x, b.x), lerp(a.y, b.y))
}

/// The `k >= 4` walls of the box, counter-clockwise from its bottom left corner (fronts
/// inward), split over the sides by `wall_counts`.
pub fn enclosure_walls(k: usize) -> Vec<Segment> {
    let counts = wall_counts(k);
    let mut out = Vec::with_capacity(k);
    for (i, &c) in counts.iter().enumerate() {
        let (a, b) = (ENCLOSURE_CORNERS[i], ENCLOSURE_CORNERS[(i + 1) % 4]);
        for j in 0..c {
            out.push(Segment::new(along(a, b, j, c), along(a, b, j + 1, c)));
        }
    }
    out
}

/// A closed box of `walls` wall pieces ([`enclosure_walls`], segments `0..walls`)
/// around `n` occluders ([`band_cloud`]`(n, seed)`, segments `walls..`), with no S1
/// and S2: the requests are the wall pairs (`penumbra scene enclosure --batch`). `walls`
/// at least 4, `n >= 1`, and the total within [`MAX_GENERATED_SEGMENTS`].
fn enclosure_bundled(walls: usize, n: usize, seed: u64) -> Result<Bundled, GenerateError> {
    if walls < 4 {
        return Err(GenerateError::TooFew {
            param: "walls",
            value: walls,
            min: 4,
            why: "the box needs at least one wall on each of its four sides",
        });
    }
    check_count(
        "walls",
        walls,
        4,
        "the box needs at least one wall on each of its four sides",
        1,
    )?;
    check_count(
        "n",
        n,
        1,
        "the enclosure's cloud needs at least one occluder",
        walls,
    )?;
    let counts = wall_counts(walls);
    let mut segments: Vec<SceneSegment> = enclosure_walls(walls)
        .into_iter()
        .map(SceneSegment::opaque)
        .collect();
    segments.extend(band_cloud(n, seed));
    // The walls are the enclosure's surfaces (for `penumbra matrix` and `solve`): grey,
    // half reflecting, the first one a lamp.
    let surfaces = (0..walls)
        .map(|i| Surface {
            segment: i,
            name: format!("w{i}"),
            emission: if i == 0 { 1.0 } else { 0.0 },
            reflectance: 0.5,
            combine: None,
        })
        .collect();
    Ok(Bundled {
        name: "enclosure",
        segments,
        s1: None,
        s2: None,
        surfaces,
        enclosure: true,
        notes: vec![
            format!(
                "Segments 0 to {}: the {walls} walls of the box [-1.2, 2.2] x [0, 2], counter-clockwise",
                walls - 1
            ),
            format!(
                "from (-1.2, 0), fronts inward: {} bottom, {} right, {} top, {} left.",
                counts[0], counts[1], counts[2], counts[3]
            ),
            format!(
                "Segments {walls} to {}: {n} opaque occluders, centres uniform in the band [-1, 2] x [0.6, 1.4],",
                walls + n - 1
            ),
            format!(
                "random directions, lengths uniform in [0.5, 1.5] x {:?}.",
                band_segment_length(n)
            ),
            "The walls are surfaces w0, w1, ... (reflectance 0.5; w0 emits 1 per unit length)."
                .to_string(),
        ],
    })
}

/// Number of small occluders in the central cluster of [`validation_scene`].
const VALIDATION_OCCLUDERS: usize = 1100;

/// S1 of [`validation_scene`]: a unit light on x = 0 facing +x.
pub(crate) const VALIDATION_S1: Segment = Segment::new(DVec2::new(0.0, 0.5), DVec2::new(0.0, -0.5));
/// S2 of [`validation_scene`]: a unit screen on x = 3 facing -x.
pub(crate) const VALIDATION_S2: Segment = Segment::new(DVec2::new(3.0, -0.5), DVec2::new(3.0, 0.5));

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
pub(crate) fn validation_scene() -> Vec<SceneSegment> {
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

/// [`validation_scene`] with its query.
fn validation_bundled() -> Bundled {
    let segments = validation_scene();
    Bundled {
        name: "validation",
        notes: vec![
            "The shape of the paper's Fig. 5: light S1 and screen S2 facing each other, and".into(),
            format!("between them a central cluster of {VALIDATION_OCCLUDERS} small opaque segments (segments 2..)."),
        ],
        segments,
        s1: Some(VALIDATION_S1),
        s2: Some(VALIDATION_S2),
        surfaces: Vec::new(),
        enclosure: false,
    }
}

/// S1 of [`room`]: the underside of a ceiling lamp, facing down.
const ROOM_S1: Segment = Segment::new(DVec2::new(2.6, 2.55), DVec2::new(2.0, 2.55));
/// S2 of [`room`]: the stretch of floor around the table, facing up.
const ROOM_S2: Segment = Segment::new(DVec2::new(0.8, 0.0), DVec2::new(3.8, 0.0));

/// A 6 × 3 room seen in section: floor, ceiling, walls with a window (a glass pane of
/// transmittance 0.9 and a pleated curtain of transmittance 0.5), a table, a bookcase
/// with books, a sofa, and a ceiling lamp with its shade and cord. S1 is the lamp, S2
/// the floor under and around the table, which shadows part of it.
fn room() -> Vec<SceneSegment> {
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

/// Emission of the room's lamp ([`ROOM_S1`]), flux per unit length.
const ROOM_LAMP_EMISSION: f64 = 100.0;

/// The surfaces of [`room`]: the lamp emits, the floor (three pieces, S2 first), the
/// ceiling and the walls (the right one in two pieces around the window) reflect. The
/// window pane, the curtain and the furniture are occluders only, so the room is not a
/// closed enclosure: light leaves through the glass.
fn room_surfaces() -> Vec<Surface> {
    let s = |segment: usize, name: &str, emission: f64, reflectance: f64, combine| Surface {
        segment,
        name: name.into(),
        emission,
        reflectance,
        combine,
    };
    vec![
        s(0, "lamp", ROOM_LAMP_EMISSION, 0.0, None),
        s(1, "floor", 0.0, 0.3, None),
        s(2, "floor-left", 0.0, 0.3, Some(1)),
        s(3, "floor-right", 0.0, 0.3, Some(1)),
        s(4, "ceiling", 0.0, 0.8, None),
        s(5, "wall-left", 0.0, 0.6, None),
        s(6, "wall-right", 0.0, 0.6, None),
        s(7, "wall-right-top", 0.0, 0.6, Some(6)),
    ]
}

/// The bundled scene `room`: [`room`] with its query [`ROOM_S1`] → [`ROOM_S2`] and
/// the surfaces of [`room_surfaces`].
fn room_bundled() -> Bundled {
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
            format!(
                "Surfaces (format version 2): the lamp emits {ROOM_LAMP_EMISSION:?} per unit length; floor"
            ),
            "(reflectance 0.3, three pieces combined), ceiling (0.8) and walls (0.6) reflect;".into(),
            "the window and the furniture are occluders. Not a closed enclosure (the window).".into(),
        ],
        surfaces: room_surfaces(),
        enclosure: false,
    }
}

/// S1 of [`blinds`]: a patch of sky outside, up to the left, facing down-right.
const BLINDS_S1: Segment = Segment::new(DVec2::new(-1.0, 6.0), DVec2::new(-4.0, 3.0));
/// S2 of [`blinds`]: the floor inside, facing up.
const BLINDS_S2: Segment = Segment::new(DVec2::new(0.2, 0.0), DVec2::new(4.0, 0.0));

/// Number of slats of [`blinds`].
const BLINDS_SLATS: usize = 28;

/// Venetian blinds: the sky (S1) shines through a window in the wall x = 0 (opening
/// y = 1 to 2.4, glass pane of transmittance 0.9) onto the floor of the room (S2).
/// Just inside the glass hang [`BLINDS_SLATS`] slats, 5 cm apart and 6 cm wide, tilted
/// 30° down into the room under a head rail: the floor gets light in stripes.
fn blinds() -> Vec<SceneSegment> {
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

/// The bundled scene `blinds`: [`blinds`] with its query [`BLINDS_S1`] →
/// [`BLINDS_S2`], occluders only.
fn blinds_bundled() -> Bundled {
    Bundled {
        name: "blinds",
        segments: blinds(),
        s1: Some(BLINDS_S1),
        s2: Some(BLINDS_S2),
        surfaces: Vec::new(),
        enclosure: false,
        notes: vec![
            format!("Venetian blinds: {BLINDS_SLATS} slats tilted 30 degrees behind a window (glass t 0.9)"),
            "in the wall x = 0. S1: the sky outside; S2: the floor of the room.".into(),
        ],
    }
}

/// S1 of [`strip_bundled`]: a plate of length 1000 on the x axis, facing up.
const STRIP_S1: Segment = Segment::new(DVec2::new(0.0, 0.0), DVec2::new(1000.0, 0.0));
/// S2 of [`strip_bundled`]: the parallel plate 1 above, facing down.
const STRIP_S2: Segment = Segment::new(DVec2::new(1000.0, 1.0), DVec2::new(0.0, 1.0));
/// Length of every occluder of [`strip_bundled`].
const STRIP_OCCLUDER_LENGTH: f64 = 0.01;

/// The long strip: [`STRIP_S1`] and [`STRIP_S2`] (segments 0 and 1), 1000 long and 1
/// apart, and between them `n` opaque occluders of length [`STRIP_OCCLUDER_LENGTH`],
/// centres uniform in `[0, 1000] × [0.1, 0.9]`, random directions. A line from S1 to
/// S2 at angle φ from the normal crosses about `n · 2ℓ/π · 0.8 / (1000 · 0.8 cos φ)`
/// of them: optical depth `≈ 0.05 / cos φ` at the default `n = 8000`, so almost every
/// swap of two ends happens on a line that crosses hundreds of occluders.
fn strip_bundled(n: usize, seed: u64) -> Result<Bundled, GenerateError> {
    check_count("n", n, 1, "a strip needs at least one occluder", 2)?;
    let mut rng = Rng::new(seed);
    let mut segments = vec![
        SceneSegment::opaque(STRIP_S1),
        SceneSegment::opaque(STRIP_S2),
    ];
    for _ in 0..n {
        let c = DVec2::new(rng.range(0.0, 1000.0), rng.range(0.1, 0.9));
        let dir = unit_vector(&mut rng);
        segments.push(centred(c, dir, STRIP_OCCLUDER_LENGTH));
    }
    Ok(Bundled {
        name: "strip",
        segments,
        s1: Some(STRIP_S1),
        s2: Some(STRIP_S2),
        surfaces: Vec::new(),
        enclosure: false,
        notes: vec![
            format!("{n} opaque occluders (segments 2..) of length {STRIP_OCCLUDER_LENGTH:?}, centres uniform in"),
            format!(
                "[0, 1000] x [0.1, 0.9], random directions (optical depth about {:.3} across).",
                n as f64 * 2.0 * STRIP_OCCLUDER_LENGTH / std::f64::consts::PI / 1000.0
            ),
        ],
    })
}

/// S1 of [`louvres_bundled`]: the band's unit plate, facing up.
const LOUVRES_S1: Segment = BAND_S1;
/// S2 of [`louvres_bundled`]: the band's upper plate, facing down.
const LOUVRES_S2: Segment = BAND_S2;

/// A regular grating between the band's plates: [`LOUVRES_S1`] and [`LOUVRES_S2`]
/// (segments 0 and 1), then `n` equal opaque slats tilted 45°, centres evenly spaced
/// on `y = 1` over `x ∈ [-1, 2]` (spacing `d = 3/n`), each of length `0.9 · d · √2`: a
/// vertical line finds a 10% gap between two slats, a line at 45° runs between them
/// freely. The integrand is periodic in ρ, the hard case for a sampled estimate.
fn louvres_bundled(n: usize) -> Result<Bundled, GenerateError> {
    check_count("n", n, 1, "a grating needs at least one slat", 2)?;
    let mut segments = vec![
        SceneSegment::opaque(LOUVRES_S1),
        SceneSegment::opaque(LOUVRES_S2),
    ];
    let d = 3.0 / n as f64;
    let h = 0.5f64.sqrt();
    let dir = DVec2::new(h, h);
    let len = 0.9 * d * 2.0f64.sqrt();
    for k in 0..n {
        let c = DVec2::new(-1.0 + (k as f64 + 0.5) * d, 1.0);
        segments.push(centred(c, dir, len));
    }
    Ok(Bundled {
        name: "louvres",
        segments,
        s1: Some(LOUVRES_S1),
        s2: Some(LOUVRES_S2),
        surfaces: Vec::new(),
        enclosure: false,
        notes: vec![
            format!(
                "{n} opaque slats (segments 2..) tilted 45 degrees, centres every {d:?} on y = 1"
            ),
            format!("over x in [-1, 2], each of length {len:?} (10% gaps seen straight up)."),
        ],
    })
}

/// A regular lattice between the band's plates ([`LOUVRES_S1`], [`LOUVRES_S2`], segments
/// 0 and 1): `rows × cols` equal opaque slats tilted 45°, centres on the grid of
/// `cols` columns over `x ∈ [-1, 2]` and `rows` rows over `y ∈ [0.6, 1.4]` (the band's
/// region), each of length `4.8 / (rows · cols)` (the band's optical depth of about 1).
/// Unlike the louvres, its ends swap (rows pass each other as θ turns), so its exact
/// answer is not cheap; lines along the lattice's rational directions run down empty
/// channels, so the residual of a cut is periodic in θ: the regular structure that the
/// sampled estimate must survive.
fn lattice_bundled(rows: usize, cols: usize) -> Result<Bundled, GenerateError> {
    check_count("rows", rows, 1, "a lattice needs at least one row", 2)?;
    check_count("cols", cols, 1, "a lattice needs at least one column", 2)?;
    check_count(
        "rows x cols",
        rows.saturating_mul(cols),
        1,
        "a lattice needs a slat",
        2,
    )?;
    let mut segments = vec![
        SceneSegment::opaque(LOUVRES_S1),
        SceneSegment::opaque(LOUVRES_S2),
    ];
    let (dx, dy) = (3.0 / cols as f64, 0.8 / rows as f64);
    let h = 0.5f64.sqrt();
    let dir = DVec2::new(h, h);
    let len = 4.8 / (rows * cols) as f64;
    for i in 0..rows {
        for j in 0..cols {
            let c = DVec2::new(-1.0 + (j as f64 + 0.5) * dx, 0.6 + (i as f64 + 0.5) * dy);
            segments.push(centred(c, dir, len));
        }
    }
    Ok(Bundled {
        name: "lattice",
        segments,
        s1: Some(LOUVRES_S1),
        s2: Some(LOUVRES_S2),
        surfaces: Vec::new(),
        enclosure: false,
        notes: vec![
            format!(
                "{rows} x {cols} opaque slats (segments 2..) tilted 45 degrees, of length {len:?},"
            ),
            format!("centres on a grid of spacing {dx:?} x {dy:?} over [-1, 2] x [0.6, 1.4]."),
        ],
    })
}
