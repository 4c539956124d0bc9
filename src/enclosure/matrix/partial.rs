//! The exact matrix by ranges of directions (docs/design.md §5.3): the sweep of line space
//! over θ cut into ranges whose raw sums add up, so that the ranges can run apart (other
//! processes, other machines) and be added once at the end.
//!
//! The sweep's directions are `θ0 + t` for t in [0, π) (θ0 a fixed offset off every axis,
//! see [`matrix_partial`]). A [`PartialMatrix`] holds, for every pair of surfaces, the
//! integral `∫∫ χ V dρ dθ` over the lines of one t-range, not divided by any length:
//! partials whose ranges partition [0, π) add, in θ order, to the sums of the whole
//! half-turn, and [`finish`] then divides them by the lengths, combines unions and
//! imposes reciprocity or closure once. The file form is formats/partial.md.

use super::groups::{combine, surface_groups};
use super::{check_exact_size, limits, MatrixOptions, Progress};
use super::{enforce, line_space, pieces, scene_inputs, scene_segments, Matrix, MatrixError};
use crate::scene::Scene;
use std::f64::consts::PI;
use std::time::Instant;

/// The end of the range of t: the sweep's half-turn.
pub const THETA_SPAN: f64 = PI;

/// File magic of formats/partial.md (P-MAGIC).
const MAGIC: &[u8; 8] = b"PNBRPART";
/// The format version this reader and writer know (P-VERSION).
const VERSION: u32 = 1;
/// Bytes before the sums (P-LAYOUT).
const HEADER: usize = 88;
/// Bytes of the checksum after the sums (P-CHECKSUM).
const CHECKSUM: usize = 32;

/// The raw sums of the exact sweep over one range of directions, for every pair of
/// surfaces of one scene (see the module's documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct PartialMatrix {
    k: usize,
    theta_lo: f64,
    theta_hi: f64,
    /// `∫∫ χ V dρ dθ` over the range for the pair (i, j), i < j, the upper triangle by
    /// rows: `sums[i (2K − i − 1) / 2 + j − i − 1]`.
    sums: Vec<f64>,
    swaps: u64,
    time_s: f64,
    key: [u8; 32],
}

impl PartialMatrix {
    /// Number of surfaces K of the scene (every surface, before `combine=`).
    pub fn k(&self) -> usize {
        self.k
    }

    /// The range `[lo, hi)` of t it covers, within [0, π].
    pub fn theta_range(&self) -> (f64, f64) {
        (self.theta_lo, self.theta_hi)
    }

    /// The raw sums, the upper triangle by rows (see the struct's field docs): the
    /// integral over the range of the lines between surfaces i and j, both ways.
    pub fn sums(&self) -> &[f64] {
        &self.sums
    }

    /// Swaps the sweep followed over the range.
    pub fn swaps(&self) -> u64 {
        self.swaps
    }

    /// Seconds the sweep of the range took.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The fingerprint of the sweep's input (the surfaces and the occluders that absorb,
    /// every coordinate's bits): partials of different scenes are refused by [`finish`].
    pub fn scene_key(&self) -> [u8; 32] {
        self.key
    }

    /// The partial of the range `[self.lo, next.hi)`: `next` must start where `self`
    /// ends, on the same scene. Its sums are `self`'s plus `next`'s, so a fixed tree of
    /// merges gives the same bits whatever ran where.
    pub fn merge(&self, next: &PartialMatrix) -> Result<PartialMatrix, MatrixError> {
        if next.key != self.key || next.k != self.k {
            return Err(MatrixError::PartialOfAnotherScene);
        }
        if next.theta_lo != self.theta_hi {
            return Err(MatrixError::PartialsNotAdjacent {
                end: self.theta_hi,
                start: next.theta_lo,
            });
        }
        Ok(PartialMatrix {
            k: self.k,
            theta_lo: self.theta_lo,
            theta_hi: next.theta_hi,
            sums: self
                .sums
                .iter()
                .zip(&next.sums)
                .map(|(a, b)| a + b)
                .collect(),
            swaps: self.swaps + next.swaps,
            time_s: self.time_s + next.time_s,
            key: self.key,
        })
    }

    /// The bytes of formats/partial.md.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(HEADER + 8 * self.sums.len() + CHECKSUM);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&(self.k as u64).to_le_bytes());
        out.extend_from_slice(&self.theta_lo.to_le_bytes());
        out.extend_from_slice(&self.theta_hi.to_le_bytes());
        out.extend_from_slice(&self.swaps.to_le_bytes());
        out.extend_from_slice(&self.time_s.to_le_bytes());
        out.extend_from_slice(&self.key);
        for s in &self.sums {
            out.extend_from_slice(&s.to_le_bytes());
        }
        let sum = blake3::hash(&out);
        out.extend_from_slice(sum.as_bytes());
        out
    }

    /// Read the bytes of formats/partial.md, every rule checked: the error names the
    /// byte offset of what is wrong.
    pub fn from_bytes(bytes: &[u8]) -> Result<PartialMatrix, MatrixError> {
        let bad = |offset: usize, problem: String| MatrixError::BadPartial { offset, problem };
        let n = bytes.len().min(MAGIC.len());
        if bytes[..n] != MAGIC[..n] || n == 0 {
            return Err(bad(
                0,
                "not a penumbra partial matrix (no PNBRPART magic)".into(),
            ));
        }
        if bytes.len() < HEADER + CHECKSUM {
            return Err(bad(
                bytes.len(),
                format!(
                    "the file ends after {} bytes, before the end of its header ({} bytes \
                     with the checksum)",
                    bytes.len(),
                    HEADER + CHECKSUM
                ),
            ));
        }
        if &bytes[..8] != MAGIC {
            return Err(bad(
                0,
                "not a penumbra partial matrix (no PNBRPART magic)".into(),
            ));
        }
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap_or([0; 4]));
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
        let f64_at = |o: usize| f64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
        let version = u32_at(8);
        if version != VERSION {
            return Err(bad(
                8,
                format!("format version {version}; this reader knows {VERSION}"),
            ));
        }
        if u32_at(12) != 0 {
            return Err(bad(12, "the reserved field is not 0".into()));
        }
        let k = u64_at(16);
        if k == 0 || k > limits::MAX_SURFACES as u64 {
            return Err(bad(
                16,
                format!("{k} surfaces, outside 1..={}", limits::MAX_SURFACES),
            ));
        }
        let k = k as usize;
        let tri = k * (k - 1) / 2;
        let want = HEADER + 8 * tri + CHECKSUM;
        if bytes.len() != want {
            return Err(bad(
                bytes.len().min(want),
                format!(
                    "{} bytes, but {k} surfaces make a file of exactly {want}",
                    bytes.len()
                ),
            ));
        }
        let body = &bytes[..want - CHECKSUM];
        if blake3::hash(body).as_bytes() != &bytes[want - CHECKSUM..] {
            return Err(bad(
                want - CHECKSUM,
                "the checksum does not match the contents (a damaged or edited file)".into(),
            ));
        }
        let (theta_lo, theta_hi) = (f64_at(24), f64_at(32));
        check_range(theta_lo, theta_hi).map_err(|_| {
            bad(
                24,
                format!("the range [{theta_lo}, {theta_hi}) is not within [0, π) with lo < hi"),
            )
        })?;
        let time_s = f64_at(48);
        if !(time_s >= 0.0 && time_s.is_finite()) {
            return Err(bad(48, format!("time {time_s} is not a finite number ≥ 0")));
        }
        let mut key = [0u8; 32];
        key.copy_from_slice(&bytes[56..88]);
        let mut sums = Vec::with_capacity(tri);
        for i in 0..tri {
            let s = f64_at(HEADER + 8 * i);
            if !(s >= 0.0 && s.is_finite()) {
                return Err(bad(
                    HEADER + 8 * i,
                    format!("sum {} of {tri} is {s}, not a finite number ≥ 0", i + 1),
                ));
            }
            sums.push(s);
        }
        Ok(PartialMatrix {
            k,
            theta_lo,
            theta_hi,
            sums,
            swaps: u64_at(40),
            time_s,
            key,
        })
    }
}

/// `0 ≤ lo < hi ≤ π`, both finite.
fn check_range(lo: f64, hi: f64) -> Result<(), MatrixError> {
    if lo >= 0.0 && hi <= THETA_SPAN && lo < hi {
        Ok(())
    } else {
        Err(MatrixError::BadThetaRange { lo, hi })
    }
}

/// The exact sweep of the scene's surfaces over the directions `θ0 + t`, t in
/// `[theta_lo, theta_hi)` with `0 ≤ theta_lo < theta_hi ≤ π` ([`THETA_SPAN`]); θ0 is the
/// sweep's fixed first direction, about 3.2e-4, off every axis, and only the t-ranges
/// matter to a caller: partials over ranges that partition [0, π), computed anywhere (other
/// processes, other machines) on the same scene, give the exact matrix through [`finish`],
/// the same bits for any cut into ranges and any order of computing them.
///
/// Of `opts` only `progress` is read here: it hears `(swaps followed, swaps predicted)`
/// as the work goes (the prediction is the half-turn's `E (E − 1) / 2` swaps for `E`
/// end points, in proportion to the range). `enforce` applies in [`finish`]; `method`
/// and `max_error` do not apply (a partial is always the exact sweep).
///
/// Errors: [`MatrixError::BadThetaRange`] for a range outside [0, π] or empty, and every
/// refusal of [`compute_scene`](super::compute_scene) with [`Method::Exact`](super::Method::Exact)
/// (a bad segment, too many surfaces, [`MatrixError::ExactTooLarge`] for the whole
/// half-turn's predicted cost). The file form of the result is formats/partial.md
/// ([`PartialMatrix::to_bytes`]).
pub fn matrix_partial(
    scene: &Scene,
    theta_lo: f64,
    theta_hi: f64,
    opts: &MatrixOptions,
) -> Result<PartialMatrix, MatrixError> {
    let start = Instant::now();
    check_range(theta_lo, theta_hi)?;
    let sweep = ExactInput::of(scene)?;
    let progress: Progress = &|done, total| opts.progress.report(done, total);
    let (sums, swaps) = line_space::sweep_range(&sweep.geometry, theta_lo, theta_hi, progress);
    Ok(PartialMatrix {
        k: sweep.lengths.len(),
        theta_lo,
        theta_hi,
        sums,
        swaps,
        time_s: start.elapsed().as_secs_f64(),
        key: sweep.key,
    })
}

/// The matrix from partials whose ranges partition [0, π) (in any order in the slice):
/// their sums added in θ order, divided by the lengths, unions combined, and
/// `opts.enforce` imposed, as [`super::compute_scene`] with `Method::Exact` does (its
/// `max_error` and `method` are not used). `scene` must be the one the partials were
/// computed on.
pub fn finish(
    scene: &Scene,
    partials: &[PartialMatrix],
    opts: &MatrixOptions,
) -> Result<Matrix, MatrixError> {
    let start = Instant::now();
    let sweep = ExactInput::of(scene)?;
    let k = sweep.lengths.len();
    let mut order: Vec<&PartialMatrix> = partials.iter().collect();
    order.sort_by(|a, b| a.theta_lo.total_cmp(&b.theta_lo));
    if order.iter().any(|p| p.key != sweep.key || p.k != k) {
        return Err(MatrixError::PartialOfAnotherScene);
    }
    let mut at = 0.0;
    for p in &order {
        if p.theta_lo != at {
            return Err(MatrixError::PartialsDoNotPartition {
                at,
                next: p.theta_lo,
            });
        }
        at = p.theta_hi;
    }
    if at != THETA_SPAN {
        return Err(MatrixError::PartialsDoNotPartition {
            at,
            next: THETA_SPAN,
        });
    }
    let mut sums = vec![0.0; k * k.saturating_sub(1) / 2];
    for p in &order {
        for (s, x) in sums.iter_mut().zip(&p.sums) {
            *s += x;
        }
    }
    let (f, error_estimate) = line_space::normalise(k, &sums, &sweep.lengths);
    let raw = Matrix {
        names: sweep.names,
        lengths: sweep.lengths,
        f,
        error_estimate,
        exact: true,
        directions: order.iter().map(|p| p.swaps as usize).sum(),
        time_s: 0.0,
    };
    let mut m = combine(raw, &surface_groups(scene));
    if let Some(e) = opts.enforce {
        super::check_closure_applies(scene, e)?;
        enforce(&mut m, e)?;
    }
    m.time_s = start.elapsed().as_secs_f64() + order.iter().map(|p| p.time_s).sum::<f64>();
    Ok(m)
}

/// What the exact sweep of a scene starts from, with the fingerprint of its input.
struct ExactInput {
    geometry: line_space::Geometry,
    names: Vec<String>,
    lengths: Vec<f64>,
    key: [u8; 32],
}

impl ExactInput {
    fn of(scene: &Scene) -> Result<ExactInput, MatrixError> {
        let (surfaces, occluders) = scene_inputs(scene)?;
        super::check_inputs(&surfaces, &occluders, &MatrixOptions::default())?;
        limits::check_dense(surfaces.len())?;
        let owner: Vec<u32> = (0..surfaces.len() as u32).collect();
        let (raw, scale) = scene_segments(&surfaces, &occluders, &owner);
        let mut h = blake3::Hasher::new();
        h.update(b"penumbra exact sweep input 1");
        h.update(&(surfaces.len() as u64).to_le_bytes());
        for (s, owner, t) in &raw {
            for x in [s.a.x, s.a.y, s.b.x, s.b.y, *t] {
                h.update(&x.to_bits().to_le_bytes());
            }
            h.update(&owner.to_le_bytes());
        }
        let pieces = pieces::split_at_crossings(&raw, scale);
        let geometry = line_space::Geometry::new(&pieces, surfaces.len());
        check_exact_size(&geometry, &raw)?;
        Ok(ExactInput {
            geometry,
            lengths: surfaces.iter().map(|(_, s)| s.length()).collect(),
            names: surfaces.into_iter().map(|(n, _)| n).collect(),
            key: *h.finalize().as_bytes(),
        })
    }
}
