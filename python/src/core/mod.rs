//! Every call from the binding into the penumbra library, and every library type the
//! binding holds, in this one file (with the error mapping in `errors.rs`): when the
//! library's front door is renamed, this is what changes. Nothing here touches Python.

use crate::errors::Error;

pub mod heat;
pub mod pv;
use rayon::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

pub use penumbra::cache::AlignedBytes;
pub use penumbra::enclosure::matrix::Matrix;
pub use penumbra::enclosure::radiosity::Solution;
pub use penumbra::scene::MAX_ABS_COORDINATE;
pub use penumbra::{Scene, SceneSegment, Segment};

/// A progress callback of the library: `(done, total)`, from worker threads. The
/// binding uses it only to stop work that was cancelled (see `run.rs`).
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

// ---------------------------------------------------------------- scenes

/// A surface as the binding receives it (row of the arrays, name, emission, reflectance,
/// and the name of an earlier surface it is combined into).
pub struct SurfaceSpec {
    pub row: usize,
    pub name: String,
    pub emission: f64,
    pub reflectance: f64,
    pub combine: Option<String>,
}

/// The first rule a row breaks (coordinates, transmittance, length), in the words of
/// the scene reader.
pub fn check_row(seg: [f64; 4], t: f64) -> Result<(), String> {
    let s = SceneSegment {
        seg: Segment::from_coords(seg[0], seg[1], seg[2], seg[3]),
        t,
    };
    s.check().map_err(|fault| fault.to_string())
}

/// A scene from checked rows: occluders only, or with surfaces (then built through the
/// scene format's own rules, so that it is exactly what a file of the same content
/// gives). `Err` carries the row the reader's complaint is about, when it names one.
pub fn scene_from_rows(
    rows: &[[f64; 4]],
    t: &[f64],
    surfaces: Vec<SurfaceSpec>,
    enclosure: bool,
) -> Result<Scene, (Option<usize>, String)> {
    let segments: Vec<SceneSegment> = rows
        .iter()
        .zip(t)
        .map(|(r, &t)| SceneSegment {
            seg: Segment::from_coords(r[0], r[1], r[2], r[3]),
            t,
        })
        .collect();
    if surfaces.is_empty() && !enclosure {
        return Ok(Scene::from_segments(segments));
    }
    let index_of: std::collections::HashMap<&str, usize> = surfaces
        .iter()
        .enumerate()
        .map(|(k, s)| (s.name.as_str(), k))
        .collect();
    let mut list = Vec::with_capacity(surfaces.len());
    for s in &surfaces {
        let combine = match &s.combine {
            None => None,
            Some(name) => match index_of.get(name.as_str()) {
                Some(&k) => Some(k),
                None => {
                    return Err((
                        Some(s.row),
                        format!("combine={name}: no surface of that name"),
                    ))
                }
            },
        };
        list.push(penumbra::scene::Surface {
            segment: s.row,
            name: s.name.clone(),
            emission: s.emission,
            reflectance: s.reflectance,
            combine,
        });
    }
    Scene::from_parts(segments, list, enclosure).map_err(|e| {
        // The canonical text has one line per segment after its header lines (the
        // version line, and `enclosure=1` when set): name the row, not the line.
        let (_, line, _) = e.location();
        let header = 1 + enclosure as usize;
        let text = e.to_string();
        let what = text
            .splitn(4, ':')
            .nth(3)
            .unwrap_or(&text)
            .trim()
            .to_string();
        (line.checked_sub(header + 1), what)
    })
}

/// A scene file: `.scene` (versions 1 and 2) or View2D's `.vs2`.
pub fn load_scene(path: &Path) -> Result<Scene, Error> {
    Ok(Scene::load(path)?)
}

/// The name a scene made in Python has in error messages (it has no file).
const IN_MEMORY: &str = "<in-memory scene>";

/// The scene's canonical text (it parses back to the same segments and surfaces).
pub fn scene_text(scene: &Scene) -> String {
    scene.to_text()
}

/// The scene of a canonical text, with the hash it had (a scene read from a file keeps
/// its file's hash, which is what a cache baked from that file records).
pub fn scene_from_text(text: &str, hash: [u8; 32]) -> Result<Scene, Error> {
    let mut scene = penumbra::scene::parse(text.as_bytes(), IN_MEMORY)?;
    scene.hash = hash;
    Ok(scene)
}

/// Row `i` of the scene: its coordinates and transmittance.
pub fn scene_row(scene: &Scene, i: usize) -> ([f64; 4], f64) {
    let s = &scene.segments[i];
    ([s.seg.a.x, s.seg.a.y, s.seg.b.x, s.seg.b.y], s.t)
}

/// The surfaces: `(row, name, emission, reflectance, combined into)`.
pub fn scene_surfaces(scene: &Scene) -> Vec<(usize, &str, f64, f64, Option<&str>)> {
    scene
        .surfaces
        .iter()
        .map(|s| {
            let into = s
                .combine
                .and_then(|k| scene.surfaces.get(k))
                .map(|c| c.name.as_str());
            (s.segment, s.name.as_str(), s.emission, s.reflectance, into)
        })
        .collect()
}

// ---------------------------------------------------------------- caches

/// A cache held by the binding: baked in memory, or a mapped file.
pub enum Tables {
    Memory(penumbra::Cache<AlignedBytes>),
    Mapped(penumbra::Cache<memmap2::Mmap>),
}

/// `f(cache)` whatever the storage.
macro_rules! with_cache {
    ($tables:expr, $c:ident => $body:expr) => {
        match $tables {
            Tables::Memory($c) => $body,
            Tables::Mapped($c) => $body,
        }
    };
}

/// The bake's parameters, by the library's field names; `None` keeps the default.
#[derive(Default, Clone, Copy)]
pub struct BakeSpec {
    pub leaf_size: Option<u32>,
    pub max_depth: Option<u32>,
    pub n_theta: Option<u32>,
    pub n_r: Option<u32>,
    pub k: Option<u32>,
    pub density_cap: Option<f64>,
    pub r1_scales: Option<u32>,
}

/// Bake `scene` into an in-memory cache (the same bytes `penumbra bake` writes).
pub fn bake(scene: &Scene, spec: &BakeSpec, progress: Progress) -> Result<Tables, Error> {
    let d = penumbra::BakeParams::default();
    let params = penumbra::BakeParams {
        leaf_size: spec.leaf_size.unwrap_or(d.leaf_size),
        max_depth: spec.max_depth.unwrap_or(d.max_depth),
        n_theta: spec.n_theta.unwrap_or(d.n_theta),
        n_r: spec.n_r.unwrap_or(d.n_r),
        k: spec.k.unwrap_or(d.k),
        density_cap: spec.density_cap.unwrap_or(d.density_cap),
        r1_scales: spec.r1_scales.unwrap_or(d.r1_scales),
    };
    params.validate()?;
    let baked =
        penumbra::bake::BakePlan::new(scene, &params)?.bake(penumbra::Progress::new(progress))?;
    let bytes = baked.to_aligned_bytes();
    drop(baked);
    Ok(Tables::Memory(penumbra::Cache::from_bytes(bytes)?))
}

/// A cache from its bytes (a pickled `Baked`), checked as a file is.
pub fn cache_from_bytes(bytes: &[u8]) -> Result<Tables, Error> {
    Ok(Tables::Memory(penumbra::Cache::from_bytes(
        AlignedBytes::from_slice(bytes),
    )?))
}

/// Map a cache file.
pub fn open_cache(path: &Path) -> Result<Tables, Error> {
    Ok(Tables::Mapped(penumbra::Cache::open(path)?))
}

/// Write the cache's bytes to `path`, atomically (a temporary file renamed over it:
/// a reader never sees half a file, and an interrupted write leaves no file).
pub fn write_cache(tables: &Tables, path: &Path) -> Result<(), Error> {
    Ok(penumbra::fs::write_atomic(path, tables.bytes())?)
}

/// What `penumbra info` tells about a cache.
pub struct CacheInfo {
    pub bytes: u64,
    pub version: (u16, u16),
    pub nodes: u64,
    pub segments: u64,
    pub content_hash: [u8; 32],
    pub scene_hash: [u8; 32],
    pub params: [(&'static str, f64); 7],
}

impl Tables {
    pub fn bytes(&self) -> &[u8] {
        with_cache!(self, c => c.bytes())
    }

    pub fn info(&self) -> CacheInfo {
        with_cache!(self, c => {
            let p = c.params();
            CacheInfo {
                bytes: c.len(),
                version: c.version(),
                nodes: c.node_count(),
                segments: c.segment_count(),
                content_hash: *c.content_hash(),
                scene_hash: *c.scene_hash(),
                params: [
                    ("leaf_size", p.leaf_size as f64),
                    ("max_depth", p.max_depth as f64),
                    ("n_theta", p.n_theta as f64),
                    ("n_r", p.n_r as f64),
                    ("k", p.k as f64),
                    ("density_cap", p.density_cap),
                    ("r1_scales", p.r1_scales as f64),
                ],
            }
        })
    }

    /// The full check: content hash and structure (`penumbra verify`).
    pub fn verify(&self) -> Result<(), Error> {
        with_cache!(self, c => Ok(c.verify()?))
    }

    /// Whether the cache was baked from `scene` (by the scene's hash).
    pub fn check_scene(&self, scene: &Scene) -> Result<(), Error> {
        with_cache!(self, c => Ok(c.check_scene(&scene.hash)?))
    }
}

// ---------------------------------------------------------------- form factors

/// What a request asks for.
#[derive(Clone, Copy, Debug)]
pub enum Mode {
    /// Exact: nothing approximated (with a cache, its tables ignored).
    Exact,
    /// The paper's threshold ε on its criterion (`bound`: the line-space bound).
    Eps { eps: f64, bound: bool },
    /// An absolute error target.
    MaxError(f64),
    /// A relative error target.
    MaxRelError(f64),
}

impl Mode {
    fn options(self) -> penumbra::QueryOptions {
        use penumbra::query::Target;
        let mut o = penumbra::QueryOptions::default();
        match self {
            Mode::Exact => {}
            Mode::Eps { eps, bound } => {
                o.eps = eps;
                if bound {
                    o.criterion = penumbra::Criterion::Bound;
                }
            }
            Mode::MaxError(e) => o.target = Some(Target::Abs(e)),
            Mode::MaxRelError(r) => o.target = Some(Target::Rel(r)),
        }
        o
    }
}

/// One answer, as the binding returns it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Answer {
    pub form_factor: f64,
    pub error_estimate: f64,
    pub error_bound: f64,
    pub correction: f64,
    pub clusters_visited: u64,
    pub clusters_approximated: u64,
    /// Exact segments that entered the integral (occluders in the way, without a cache).
    pub segments: u64,
    pub samples: u64,
    pub exact: bool,
    /// `exact`, `eps`, `target` or `rounds`.
    pub stopped_by: &'static str,
    pub time_s: f64,
}

fn from_answer(a: &penumbra::Answer) -> Answer {
    Answer {
        form_factor: a.form_factor,
        error_estimate: a.error_estimate,
        error_bound: a.error_bound,
        correction: a.correction,
        clusters_visited: a.clusters_visited as u64,
        clusters_approximated: a.clusters_approximated as u64,
        segments: a.segments as u64,
        samples: a.samples as u64,
        exact: a.exact,
        stopped_by: a.stopped_by.name(),
        time_s: a.time_s,
    }
}

fn seg(c: &[f64]) -> Segment {
    Segment::from_coords(c[0], c[1], c[2], c[3])
}

/// The exact form factor with the scene's segments as occluders (`penumbra ff`).
pub fn ff_scene(scene: &Scene, s1: &[f64], s2: &[f64]) -> Result<Answer, Error> {
    let (s1, s2) = (seg(s1), seg(s2));
    penumbra::visibility::check_request(&s1, &s2)?;
    let start = Instant::now();
    let (f, stats) = penumbra::visibility::form_factor_with_stats(&s1, &s2, &scene.segments)?;
    Ok(Answer {
        form_factor: f,
        segments: stats.occluders as u64,
        exact: true,
        stopped_by: "exact",
        time_s: start.elapsed().as_secs_f64(),
        ..Answer::default()
    })
}

/// One request from a cache (`penumbra query`).
pub fn ff_cache(tables: &Tables, s1: &[f64], s2: &[f64], mode: Mode) -> Result<Answer, Error> {
    let (s1, s2) = (seg(s1), seg(s2));
    let a = with_cache!(tables, c => match mode {
        Mode::Exact => c.query_exact(&s1, &s2),
        _ => c.query(&s1, &s2, &mode.options()),
    })?;
    Ok(from_answer(&a))
}

/// Where a batch's answers go: whatever asks for a scene or a cache.
pub enum Source<'a> {
    Scene(&'a Scene),
    Tables(&'a Tables),
}

/// Answer every row of `pairs` (row-major, S1 then S2: 8 coordinates a row) in parallel on the
/// current thread pool, in row order. Each answer is computed on its own, so the
/// answers do not depend on the number of threads. Stops early (returning `None`) once
/// `cancel` is set; `Err` names the first row (in row order) that failed.
pub fn ff_batch(
    source: &Source,
    pairs: &[f64],
    mode: Mode,
    cancel: &AtomicBool,
) -> Option<Result<Vec<Answer>, (usize, Error)>> {
    let opts = mode.options();
    let one = |p: &[f64]| -> Result<Answer, Error> {
        match source {
            Source::Scene(scene) => ff_scene(scene, &p[..4], &p[4..]),
            Source::Tables(t) => {
                let (s1, s2) = (seg(&p[..4]), seg(&p[4..]));
                let a = with_cache!(*t, c => match mode {
                    Mode::Exact => c.query_exact(&s1, &s2),
                    _ => c.query(&s1, &s2, &opts),
                })?;
                Ok(from_answer(&a))
            }
        }
    };
    let answers: Vec<Option<Result<Answer, Error>>> = pairs
        .par_chunks_exact(8)
        .map(|p| {
            if cancel.load(Ordering::Relaxed) {
                None
            } else {
                Some(one(p))
            }
        })
        .collect();
    let mut out = Vec::with_capacity(answers.len());
    for (row, a) in answers.into_iter().enumerate() {
        match a? {
            Ok(a) => out.push(a),
            Err(e) => return Some(Err((row, e))),
        }
    }
    Some(Ok(out))
}

// ---------------------------------------------------------------- enclosures

/// How to compute a matrix: `exact` forces the kinetic sweep, `sampled` the sampled
/// path, neither the cheaper of the two for `max_error`.
#[derive(Clone, Copy, Debug, Default)]
pub struct MatrixSpec {
    pub exact: bool,
    pub sampled: bool,
    pub max_error: Option<f64>,
    /// 0: none, 1: reciprocity, 2: closure.
    pub enforce: u8,
}

/// The library's default `max_error` of a matrix.
pub const MATRIX_MAX_ERROR: f64 = penumbra::enclosure::matrix::DEFAULT_MAX_ERROR;
/// The library's default `max_error` of a hierarchical solve.
pub const HIERARCHICAL_MAX_ERROR: f64 = penumbra::enclosure::hierarchical::DEFAULT_MAX_ERROR;
/// The library's default tolerance of a solve.
pub const SOLVE_TOL: f64 = penumbra::enclosure::radiosity::DEFAULT_TOL;

pub(crate) fn matrix_options<'a>(
    spec: &MatrixSpec,
    progress: Progress<'a>,
) -> penumbra::enclosure::matrix::MatrixOptions<'a> {
    use penumbra::enclosure::matrix::{Enforce, MatrixOptions, Method};
    MatrixOptions {
        max_error: Some(spec.max_error.unwrap_or(MATRIX_MAX_ERROR)),
        method: match (spec.exact, spec.sampled) {
            (true, _) => Method::Exact,
            (_, true) => Method::Sampled,
            _ => Method::Auto,
        },
        enforce: match spec.enforce {
            1 => Some(Enforce::Reciprocity),
            2 => Some(Enforce::Closure),
            _ => None,
        },
        progress: penumbra::Progress::new(progress),
    }
}

/// Every view factor between the scene's surfaces (`penumbra matrix`).
pub fn matrix(scene: &Scene, spec: &MatrixSpec, progress: Progress) -> Result<Matrix, Error> {
    Ok(penumbra::enclosure::matrix::compute_scene(
        scene,
        &matrix_options(spec, progress),
    )?)
}

pub use penumbra::enclosure::matrix::{PartialMatrix, THETA_SPAN};

/// The exact sweep's sums over the directions `t ∈ [lo, hi)` of `[0, π)`: partials of
/// ranges that partition `[0, π)` give the exact matrix through [`finish`].
pub fn matrix_partial(
    scene: &Scene,
    lo: f64,
    hi: f64,
    progress: Progress,
) -> Result<PartialMatrix, Error> {
    Ok(penumbra::enclosure::matrix::matrix_partial(
        scene,
        lo,
        hi,
        &matrix_options(&MatrixSpec::default(), progress),
    )?)
}

/// A partial from its bytes (formats/partial.md), every rule checked.
pub fn partial_from_bytes(bytes: &[u8]) -> Result<PartialMatrix, Error> {
    Ok(PartialMatrix::from_bytes(bytes)?)
}

/// The exact matrix from partials that partition `[0, π)`, as `matrix` with `exact`
/// gives it.
pub fn finish(
    scene: &Scene,
    partials: &[PartialMatrix],
    spec: &MatrixSpec,
) -> Result<Matrix, Error> {
    Ok(penumbra::enclosure::matrix::finish(
        scene,
        partials,
        &matrix_options(spec, &|_, _| {}),
    )?)
}

/// Surfaces whose rows contradict `enclosure=1`: `(name, row sum, allowed slack)`.
pub fn enclosure_defects(scene: &Scene, m: &Matrix) -> Vec<(String, f64, f64)> {
    penumbra::enclosure::matrix::enclosure_defects(scene, m)
        .into_iter()
        .map(|d| (d.name.to_string(), d.sum, d.allowed))
        .collect()
}

/// Bytes a dense solve of `k` surfaces holds at least on `threads` threads.
pub fn dense_memory_need(k: usize, threads: usize) -> u64 {
    penumbra::enclosure::matrix::memory_need(k, threads)
}

/// A dense solve: the matrix, then `B = E + ρ F B` on it (`penumbra solve`).
pub fn solve_dense(
    scene: &Scene,
    spec: &MatrixSpec,
    tol: f64,
    progress: Progress,
) -> Result<(Matrix, Solution), Error> {
    use penumbra::enclosure::radiosity::{self, SolveError, SolveOptions};
    if !(tol > 0.0 && tol.is_finite()) {
        return Err(SolveError::BadTolerance(tol).into());
    }
    let m = matrix(scene, spec, progress)?;
    let opts = SolveOptions {
        tol,
        ..Default::default()
    };
    let sol = radiosity::solve_scene(scene, &m, &opts)?;
    Ok((m, sol))
}

/// What a hierarchical solve reports besides the solution.
pub struct HierarchicalReport {
    pub solution: Solution,
    pub elements: u64,
    pub clusters: u64,
    pub links: u64,
    pub memory_bytes: u64,
    pub error_estimate: f64,
    pub reference: f64,
    pub passes: u64,
    pub time_s: f64,
    /// Emitted, absorbed by surfaces, absorbed by occluders, escaped.
    pub balance: [f64; 4],
    pub imbalance: f64,
}

/// Clustered hierarchical radiosity (`penumbra solve --hierarchical`).
pub fn solve_hierarchical(
    scene: &Scene,
    max_error: Option<f64>,
    memory_cap: Option<u64>,
    tol: f64,
    progress: Progress,
) -> Result<HierarchicalReport, Error> {
    use penumbra::enclosure::hierarchical::{self, HierarchicalOptions};
    if !(tol > 0.0 && tol.is_finite()) {
        return Err(penumbra::enclosure::radiosity::SolveError::BadTolerance(tol).into());
    }
    let opts = HierarchicalOptions {
        max_error: max_error.unwrap_or(hierarchical::DEFAULT_MAX_ERROR),
        memory_cap: memory_cap.unwrap_or(hierarchical::DEFAULT_MEMORY_CAP),
        tol,
    };
    let h = hierarchical::solve_scene(scene, &opts, progress)?;
    let b = h.balance;
    Ok(HierarchicalReport {
        elements: h.elements as u64,
        clusters: h.clusters as u64,
        links: h.links as u64,
        memory_bytes: h.memory_bytes,
        error_estimate: h.error_estimate,
        reference: h.reference,
        passes: h.passes as u64,
        time_s: h.time_s,
        balance: [
            b.emitted,
            b.absorbed_surfaces,
            b.absorbed_occluders,
            b.escaped,
        ],
        imbalance: b.imbalance(),
        solution: h.solution,
    })
}

/// Write a text file atomically (a temporary file renamed over `path`).
pub fn write_text(path: &Path, text: &str) -> Result<(), Error> {
    Ok(penumbra::fs::write_atomic(path, text.as_bytes())?)
}
