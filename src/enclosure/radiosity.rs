//! Diffuse grey radiosity on the surfaces of a scene: `B = E + ρ F B`.
//!
//! `B_i` is the radiosity (flux leaving the front of surface i per unit length), `E_i`
//! its emission, `ρ_i` its reflectance, `F` the view-factor matrix of
//! [`crate::enclosure::matrix`]. With every `ρ_i < 1` and rows of F summing to at most 1, the
//! iteration map is a contraction in the max norm with rate `q = max_i ρ_i Σ_j |F_ij|`.
//!
//! Up to `DIRECT_MAX` surfaces the system `(I − ρF) B = E` is solved directly (Gaussian
//! elimination with partial pivoting, then refinement on a compensated residual): as ρ → 1
//! an iteration needs ~1/(1 − ρ) sweeps and a small residual says little. Above, Gauss–Seidel
//! stops on the error bound `‖B − B*‖ <= residual / (1 − q)`, not on the residual. Either
//! way the answer is refused unless the energy balance of the model closes within the
//! tolerance, `|Σ A_i (B_i − E_i − ρ_i H_i)| <= tol Σ A_i E_i`, and every B and H is finite.

use crate::enclosure::matrix::{surface_groups, Matrix};
use crate::scene::{Scene, SegmentFault, Surface, SurfaceFault};

/// How to iterate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Accept when the error bound `max_i |B_i − E_i − ρ_i (F B)_i| / (1 − q)` is at most
    /// `tol · max_i B_i` and the energy balance closes within `tol` of the emitted flux.
    pub tol: f64,
    /// Give up after this many Gauss–Seidel sweeps (above `direct_max` surfaces).
    pub max_iterations: usize,
    /// Solve directly up to this many surfaces (`DIRECT_MAX` by default), iterate above.
    pub direct_max: usize,
}

/// Default relative tolerance of the residual.
pub const DEFAULT_TOL: f64 = 1e-10;

/// The smallest tolerance either solve accepts: f64's rounding, `2^-52`. The balance
/// is summed in compensated arithmetic, so it can close that tightly; tighter, no
/// answer could be checked ([`SolveError::ToleranceBelowRounding`]).
pub const MIN_TOL: f64 = f64::EPSILON;

/// The tolerance's own check, before any work: positive, finite, not below rounding.
pub(crate) fn check_tol(tol: f64) -> Result<(), SolveError> {
    if !(tol > 0.0 && tol.is_finite()) {
        return Err(SolveError::BadTolerance(tol));
    }
    if tol < MIN_TOL {
        return Err(SolveError::ToleranceBelowRounding(tol));
    }
    Ok(())
}

/// The scene's own check, before any work, shared by both solves: every segment valid
/// ([`crate::scene::SceneSegment::check`]), every surface valid ([`Surface::check`]),
/// no segment twice a surface. A scene read from a file always passes; one built from
/// its public fields may not.
pub(crate) fn check_scene(scene: &Scene) -> Result<(), SolveError> {
    for (index, s) in scene.segments.iter().enumerate() {
        s.check()
            .map_err(|fault| SolveError::Segment { index, fault })?;
    }
    let mut first_on = vec![usize::MAX; scene.segments.len()];
    for (index, s) in scene.surfaces.iter().enumerate() {
        s.check(index, scene)
            .map_err(|fault| surface_error(index, s, fault))?;
        let first = &mut first_on[s.segment];
        if *first != usize::MAX {
            return Err(SolveError::SharedSegment {
                index,
                name: s.name.clone(),
                segment: s.segment,
                first: *first,
            });
        }
        *first = index;
    }
    Ok(())
}

/// The error of surface `index` for `fault`, with the variants the solves always had.
fn surface_error(index: usize, s: &Surface, fault: SurfaceFault) -> SolveError {
    let name = s.name.clone();
    match fault {
        SurfaceFault::Reflectance(value) => SolveError::Reflectance { index, name, value },
        SurfaceFault::Emission(value) => SolveError::Emission { index, name, value },
        SurfaceFault::FluxOverflow { emission, length } => SolveError::FluxOverflow {
            index,
            name,
            emission,
            length,
        },
        fault => SolveError::Surface { index, name, fault },
    }
}

/// Up to this many surfaces the system is solved directly (O(K³) work, K² memory).
pub(crate) const DIRECT_MAX: usize = 2000;

impl SolveOptions {
    /// The options' own check, before any work (the solve repeats it): the tolerance
    /// positive, finite and not below [`MIN_TOL`]. A caller that computes the matrix
    /// first checks here so that a bad tolerance is refused before the long part.
    pub fn check(&self) -> Result<(), SolveError> {
        check_tol(self.tol)
    }
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tol: DEFAULT_TOL,
            max_iterations: 100_000,
            direct_max: DIRECT_MAX,
        }
    }
}

/// The solution on every (combined) surface.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// Surface names, as in the matrix.
    pub names: Vec<String>,
    /// Surface lengths `A_i`, in scene units.
    pub lengths: Vec<f64>,
    /// `E_i`: emitted flux per unit length.
    pub emission: Vec<f64>,
    /// `ρ_i`: diffuse reflectance, in [0, 1).
    pub reflectance: Vec<f64>,
    /// `B_i`.
    pub radiosity: Vec<f64>,
    /// `H_i = Σ_j F_ij B_j`: flux arriving per unit length.
    pub irradiance: Vec<f64>,
    /// `max_i |B_i − E_i − ρ_i H_i|` at the end.
    pub residual: f64,
    /// `residual / (1 − q)`, `q = max_i ρ_i Σ_j |F_ij|`: a bound on `max_i |B_i − B*_i|`
    /// (infinite when q >= 1, where no such bound holds).
    pub error_bound: f64,
    /// `Σ A_i (B_i − E_i − ρ_i H_i) / Σ A_i E_i`, in compensated arithmetic: the share of
    /// the emitted flux the solution leaves unaccounted for (leaving flux minus emitted and
    /// reflected flux). At most `tol` in absolute value in every `Ok` solution.
    pub imbalance: f64,
    /// Flux that leaves the surfaces and reaches no surface's front: taken by
    /// occluders or by the backs of surfaces, or escaped through the scene's openings.
    /// Dense: `Σ A_i B_i (1 − Σ_j F_ij)` over the rows that sum to at most 1.
    pub lost: f64,
    /// Flux received twice, where surfaces lying on one another face the same way and
    /// each sees its front half-space (formats/scene.md S-OVERLAP). Dense:
    /// `Σ A_i B_i (Σ_j F_ij − 1)` over the rows that sum to more than 1. With them the
    /// summary adds up: `emitted = absorbed + lost − counted_twice`, to the imbalance
    /// and the matrix's error.
    pub counted_twice: f64,
    /// Gauss–Seidel sweeps done (0 for a direct solve).
    pub iterations: usize,
}

impl Solution {
    /// `Σ A_i E_i`: total emitted flux.
    pub fn emitted(&self) -> f64 {
        self.lengths
            .iter()
            .zip(&self.emission)
            .map(|(a, e)| a * e)
            .sum()
    }
    /// `Σ A_i (1 − ρ_i) H_i`: total flux absorbed by the surfaces (the rest is absorbed
    /// by occluders or escapes through openings).
    pub fn absorbed(&self) -> f64 {
        (0..self.names.len())
            .map(|i| self.lengths[i] * (1.0 - self.reflectance[i]) * self.irradiance[i])
            .sum()
    }
}

/// Why the system cannot be solved; each message names the surface and how to fix it.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SolveError {
    /// The reflectance must be in [0, 1): at 1 a closed enclosure conserves light
    /// forever and the system is singular. Lower it (e.g. 0.99).
    #[error("surface {} ({name}): reflectance {value} must be in [0, 1)", index + 1)]
    Reflectance {
        /// 0-based index of the surface: its matrix row ([`solve`]) or in
        /// `Scene::surfaces` ([`solve_scene`]); the message numbers it from 1, as
        /// the file's default names `surfaceN` do.
        index: usize,
        /// The surface's name.
        name: String,
        /// The reflectance given.
        value: f64,
    },

    /// Emission must be a finite number >= 0.
    #[error("surface {} ({name}): emission {value} must be a finite number >= 0", index + 1)]
    Emission {
        /// 0-based index of the surface: its matrix row ([`solve`]) or in
        /// `Scene::surfaces` ([`solve_scene`]); the message numbers it from 1, as
        /// the file's default names `surfaceN` do.
        index: usize,
        /// The surface's name.
        name: String,
        /// The emission given.
        value: f64,
    },

    /// No surface emits: the only solution is B = 0 (and with reflectance 1 in a closed
    /// enclosure the system is singular). Give some surface `emission=` > 0.
    #[error("no surface emits (every emission is 0): give at least one surface an emission > 0")]
    NoEmitter,

    /// A surface's emitted flux, emission × length, overflows f64. Scale the scene's
    /// lengths or the emission down.
    #[error("surface {} ({name}): emission {emission:e} × length {length:e} overflows f64; scale the emission or the lengths down", index + 1)]
    FluxOverflow {
        /// 0-based index of the surface in `Scene::surfaces` (numbered from 1 in the message).
        index: usize,
        /// The surface's name.
        name: String,
        /// The emission given.
        emission: f64,
        /// The surface's length.
        length: f64,
    },

    /// A radiosity or irradiance overflows f64 (or is not a number): emission too large
    /// for the reflectances. Scale the emission down.
    #[error("surface {} ({name}): the {what} overflows f64 (emission {emission:e}, reflectance {reflectance}); scale the emissions down", index + 1)]
    Overflow {
        /// 0-based index of the surface: its matrix row (numbered from 1 in the message).
        index: usize,
        /// The surface's name.
        name: String,
        /// `radiosity` or `irradiance`.
        what: &'static str,
        /// The surface's emission.
        emission: f64,
        /// The surface's reflectance.
        reflectance: f64,
    },

    /// A view factor is not a finite number in [0, 1] (NaN, infinite, negative or above
    /// 1 by more than its error estimate): the matrix is broken.
    #[error("view factor from surface {} to surface {} is {value}, not a finite number in [0, 1]", row + 1, col + 1)]
    BadViewFactor {
        /// 0-based row (emitter; numbered from 1 in the message).
        row: usize,
        /// 0-based column (receiver; numbered from 1 in the message).
        col: usize,
        /// The value.
        value: f64,
    },

    /// The solution does not balance the energy within the tolerance: reflectances too
    /// close to 1 for f64 at this tolerance, or a matrix whose rows sum to more than 1.
    /// Loosen the tolerance or lower the reflectances.
    #[error("energy balance does not close: {imbalance:e} of the emitted flux unaccounted for, tolerance {tol:e} (error bound {error_bound:e} on radiosities up to {max_radiosity:e})")]
    Unbalanced {
        /// `Solution::imbalance`.
        imbalance: f64,
        /// The tolerance asked for.
        tol: f64,
        /// `Solution::error_bound`.
        error_bound: f64,
        /// `max_i B_i`.
        max_radiosity: f64,
    },

    /// The tolerance must be a positive finite number, e.g. 1e-10.
    #[error("tolerance {0} must be a positive finite number (e.g. 1e-10)")]
    BadTolerance(f64),

    /// The tolerance is below the rounding of f64 ([`MIN_TOL`]): no balance or
    /// residual can be checked that tightly, so the solve would run and then refuse.
    #[error("tolerance {0:e} is below the rounding of f64 (the smallest that can be checked is {MIN_TOL:e}); use 1e-15 or more")]
    ToleranceBelowRounding(f64),

    /// A segment of the scene is not valid (a scene built from its public fields
    /// rather than read from a file).
    #[error("segment {} of the scene: {fault}", index + 1)]
    Segment {
        /// 0-based index in `Scene::segments` (numbered from 1 in the message).
        index: usize,
        /// What is wrong.
        fault: SegmentFault,
    },

    /// A surface of the scene breaks a rule of the scene format (see
    /// [`Surface::check`]) other than those with their own variant.
    #[error("surface {} ({name}): {fault}", index + 1)]
    Surface {
        /// 0-based index in `Scene::surfaces` (numbered from 1 in the message).
        index: usize,
        /// The surface's name.
        name: String,
        /// What is wrong.
        fault: SurfaceFault,
    },

    /// Two surfaces name one segment: each segment is at most one surface (a
    /// two-sided plate is two segments, one each way).
    #[error("surface {} ({name}) is on segment {}, which surface {} already is: each segment is at most one surface", index + 1, segment + 1, first + 1)]
    SharedSegment {
        /// 0-based index of the second surface.
        index: usize,
        /// Its name.
        name: String,
        /// The segment (0-based).
        segment: usize,
        /// 0-based index of the first surface on it.
        first: usize,
    },

    /// A length of the matrix is not a positive finite number.
    #[error("surface {} ({name}): length {value} must be a positive finite number", index + 1)]
    BadLength {
        /// 0-based index of the surface (numbered from 1 in the message).
        index: usize,
        /// The surface's name.
        name: String,
        /// The length given.
        value: f64,
    },

    /// The inputs do not fit the matrix (one emission and reflectance per surface).
    #[error("{what}: {got} values for {want} surfaces")]
    Shape {
        /// What has the wrong count: `emission`, `reflectance` or `surface groups`.
        what: &'static str,
        /// Number of values given.
        got: usize,
        /// Number of surfaces of the matrix.
        want: usize,
    },

    /// The iteration did not reach the tolerance (reflectances very close to 1, or a
    /// matrix whose rows sum to more than 1). Loosen the tolerance or lower reflectances.
    #[error(
        "no convergence after {iterations} iterations (error bound {bound:e}, wanted {wanted:e})"
    )]
    NotConverged {
        /// Sweeps done ([`SolveOptions::max_iterations`]).
        iterations: usize,
        /// `residual / (1 − q)` at the end.
        bound: f64,
        /// The bound asked for: `tol · max_i B_i`.
        wanted: f64,
    },
}

/// Refuses inputs `solve` cannot answer: shapes that differ from the matrix's, a bad
/// tolerance, length, emission or reflectance, no emitter, and a view factor that is
/// not finite or strays from [0, 1] by more than its own error estimate.
fn check_inputs(
    m: &Matrix,
    emission: &[f64],
    reflectance: &[f64],
    opts: &SolveOptions,
) -> Result<(), SolveError> {
    let k = m.k();
    for (what, got) in [
        ("emission", emission.len()),
        ("reflectance", reflectance.len()),
        ("lengths", m.lengths.len()),
    ] {
        if got != k {
            return Err(SolveError::Shape { what, got, want: k });
        }
    }
    if m.f.len() != k * k {
        return Err(SolveError::Shape {
            what: "view factors (K × K)",
            got: m.f.len(),
            want: k * k,
        });
    }
    check_tol(opts.tol)?;
    for (i, &l) in m.lengths.iter().enumerate() {
        if !(l > 0.0 && l.is_finite()) {
            return Err(SolveError::BadLength {
                index: i,
                name: m.names[i].clone(),
                value: l,
            });
        }
    }
    for i in 0..k {
        let name = || m.names[i].clone();
        if !(emission[i] >= 0.0 && emission[i].is_finite()) {
            return Err(SolveError::Emission {
                index: i,
                name: name(),
                value: emission[i],
            });
        }
        if !(reflectance[i] >= 0.0 && reflectance[i] < 1.0) {
            return Err(SolveError::Reflectance {
                index: i,
                name: name(),
                value: reflectance[i],
            });
        }
    }
    if emission.iter().all(|&e| e == 0.0) {
        return Err(SolveError::NoEmitter);
    }
    // An entry may stray from [0, 1] by its own error estimate (the sampled path's
    // differences), never further.
    let slack = |x: usize| {
        1e-12
            + m.error_estimate
                .get(x)
                .filter(|e| e.is_finite())
                .map_or(0.0, |e| e.abs())
    };
    if let Some(x) = (0..m.f.len())
        .find(|&x| !(m.f[x].is_finite() && m.f[x] >= -slack(x) && m.f[x] <= 1.0 + slack(x)))
    {
        return Err(SolveError::BadViewFactor {
            row: x / k,
            col: x % k,
            value: m.f[x],
        });
    }
    Ok(())
}

/// What the balance leaves unaccounted for, relative to the emitted flux: the
/// length-weighted residuals, each sum compensated. `Err(i)` names the surface with
/// the largest emitted flux when their sum overflows.
fn imbalance_of(m: &Matrix, emission: &[f64], res: &[f64]) -> Result<f64, usize> {
    let k = m.k();
    let (mut unaccounted, mut emitted) = (Dot2::default(), Dot2::default());
    for i in 0..k {
        unaccounted.add(m.lengths[i], -res[i]);
        emitted.add(m.lengths[i], emission[i]);
    }
    if !emitted.value().is_finite() {
        // Each A_i E_i is finite (solve_scene checks), their sum is not: name the largest.
        let i = (0..k)
            .max_by(|&x, &y| (m.lengths[x] * emission[x]).total_cmp(&(m.lengths[y] * emission[y])))
            .unwrap_or(0);
        return Err(i);
    }
    Ok(unaccounted.value() / emitted.value())
}

/// The flux that rows summing below 1 lose (occluders, escape) and that rows summing
/// above 1 count twice (surfaces lying on one another).
fn lost_and_counted_twice(m: &Matrix, b: &[f64]) -> (f64, f64) {
    let k = m.k();
    let (mut lost, mut counted_twice) = (0.0, 0.0);
    for (i, bi) in b.iter().enumerate() {
        let row: f64 = m.f[i * k..(i + 1) * k].iter().sum();
        let leaving = m.lengths[i] * bi;
        // Within rounding and the entries' errors of 1, a row closes: what it lacks
        // or has over is lost, not counted twice.
        let slack = 1e-9
            + m.error_estimate
                .get(i * k..(i + 1) * k)
                .map_or(0.0, |e| e.iter().filter(|x| x.is_finite()).sum::<f64>());
        if row <= 1.0 + slack {
            lost += leaving * (1.0 - row);
        } else {
            counted_twice += leaving * (row - 1.0);
        }
    }
    (lost, counted_twice)
}

/// Solve `B = E + ρ F B` on the surfaces of `m`.
///
/// Refuses (with an error naming the surface or the entry) a non-finite view factor, a
/// radiosity or irradiance that overflows, and a solution whose error bound exceeds
/// `tol · max B` or whose energy balance does not close within `tol` of the emitted flux:
/// `Ok` is never a NaN, an infinity or an unbalanced answer.
pub fn solve(
    m: &Matrix,
    emission: &[f64],
    reflectance: &[f64],
    opts: &SolveOptions,
) -> Result<Solution, SolveError> {
    check_inputs(m, emission, reflectance, opts)?;
    let k = m.k();
    // The contraction rate of B -> E + ρ F B in the max norm.
    let q = (0..k)
        .map(|i| reflectance[i] * (0..k).map(|j| m.f[i * k + j].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let bound_of = |r: f64| {
        if q < 1.0 {
            r / (1.0 - q)
        } else {
            f64::INFINITY
        }
    };
    let direct_solve = k <= opts.direct_max;
    let (b, iterations) = if direct_solve {
        (direct(m, emission, reflectance), 0)
    } else {
        gauss_seidel(m, emission, reflectance, opts, &bound_of)?
    };
    let overflow = |i: usize, what| SolveError::Overflow {
        index: i,
        name: m.names[i].clone(),
        what,
        emission: emission[i],
        reflectance: reflectance[i],
    };
    if let Some(i) = b.iter().position(|x| !x.is_finite()) {
        return Err(overflow(i, "radiosity"));
    }
    let irradiance: Vec<f64> = (0..k)
        .map(|i| (0..k).map(|j| m.f[i * k + j] * b[j]).sum())
        .collect();
    if let Some(i) = irradiance.iter().position(|x| !x.is_finite()) {
        return Err(overflow(i, "irradiance"));
    }
    let res = residuals(m, emission, reflectance, &b);
    let residual = res.iter().fold(0.0f64, |r, x| r.max(x.abs()));
    let imbalance =
        imbalance_of(m, emission, &res).map_err(|i| overflow(i, "total emitted flux"))?;
    let (lost, counted_twice) = lost_and_counted_twice(m, &b);
    let sol = Solution {
        names: m.names.clone(),
        lengths: m.lengths.clone(),
        emission: emission.to_vec(),
        reflectance: reflectance.to_vec(),
        radiosity: b,
        irradiance,
        residual,
        error_bound: bound_of(residual),
        imbalance,
        lost,
        counted_twice,
        iterations,
    };
    let max_b = sol.radiosity.iter().cloned().fold(0.0, f64::max);
    // A direct solve is accepted on its balance: its residual is of the rounding of B
    // itself (ε max B), which the bound over 1 − q magnifies far beyond B's true error.
    let bounded = direct_solve || sol.error_bound <= opts.tol * max_b;
    if !(imbalance.abs() <= opts.tol) || !bounded {
        return Err(SolveError::Unbalanced {
            imbalance,
            tol: opts.tol,
            error_bound: sol.error_bound,
            max_radiosity: max_b,
        });
    }
    Ok(sol)
}

/// `E_i + ρ_i (F B)_i − B_i` for every i, each as one compensated dot product (error of
/// about ε of the result plus ε² of the terms): the refinement of the direct solve needs
/// residuals far below ε max B when ρ is close to 1.
fn residuals(m: &Matrix, emission: &[f64], reflectance: &[f64], b: &[f64]) -> Vec<f64> {
    let k = m.k();
    (0..k)
        .map(|i| {
            let mut d = Dot2::default();
            d.add(emission[i], 1.0);
            d.add(b[i], -1.0);
            for (f, bj) in m.f[i * k..(i + 1) * k].iter().zip(b) {
                d.add(reflectance[i] * f, *bj);
            }
            d.value()
        })
        .collect()
}

/// Compensated dot product (Ogita, Rump and Oishi's Dot2): as if in twice the precision.
#[derive(Default)]
struct Dot2 {
    s: f64,
    c: f64,
}

impl Dot2 {
    fn add(&mut self, x: f64, y: f64) {
        let p = x * y;
        let e = x.mul_add(y, -p);
        let t = self.s + p;
        let z = t - self.s;
        let err = (self.s - (t - z)) + (p - z);
        self.s = t;
        self.c += err + e;
    }
    fn value(&self) -> f64 {
        self.s + self.c
    }
}

/// `(I − ρF) B = E` by Gaussian elimination with partial pivoting, then two rounds of
/// refinement on compensated residuals.
fn direct(m: &Matrix, emission: &[f64], reflectance: &[f64]) -> Vec<f64> {
    let k = m.k();
    let mut a: Vec<f64> = (0..k * k)
        .map(|x| {
            let (i, j) = (x / k, x % k);
            let d = if i == j { 1.0 } else { 0.0 };
            d - reflectance[i] * m.f[x]
        })
        .collect();
    let mut perm: Vec<usize> = (0..k).collect();
    for c in 0..k {
        let p = (c..k)
            .max_by(|&x, &y| a[x * k + c].abs().total_cmp(&a[y * k + c].abs()))
            .unwrap_or(c);
        if p != c {
            for j in 0..k {
                a.swap(p * k + j, c * k + j);
            }
            perm.swap(p, c);
        }
        let piv = a[c * k + c];
        if piv == 0.0 {
            continue; // singular: the balance check refuses the result
        }
        for i in c + 1..k {
            let l = a[i * k + c] / piv;
            a[i * k + c] = l;
            if l != 0.0 {
                for j in c + 1..k {
                    a[i * k + j] -= l * a[c * k + j];
                }
            }
        }
    }
    let lu_solve = |rhs: &[f64]| {
        let mut y: Vec<f64> = perm.iter().map(|&p| rhs[p]).collect();
        for i in 0..k {
            for j in 0..i {
                y[i] -= a[i * k + j] * y[j];
            }
        }
        for i in (0..k).rev() {
            for j in i + 1..k {
                y[i] -= a[i * k + j] * y[j];
            }
            y[i] /= a[i * k + i];
        }
        y
    };
    let mut b = lu_solve(emission);
    for _ in 0..2 {
        if b.iter().any(|x| !x.is_finite()) {
            break;
        }
        let r = residuals(m, emission, reflectance, &b);
        let d = lu_solve(&r);
        for (x, dx) in b.iter_mut().zip(d) {
            *x += dx;
        }
    }
    b
}

/// Gauss–Seidel from B = E until the error bound is at most `tol · max B`.
fn gauss_seidel(
    m: &Matrix,
    emission: &[f64],
    reflectance: &[f64],
    opts: &SolveOptions,
    bound_of: &dyn Fn(f64) -> f64,
) -> Result<(Vec<f64>, usize), SolveError> {
    let k = m.k();
    let mut b: Vec<f64> = emission.to_vec();
    let emitted: f64 = (0..k).map(|i| m.lengths[i] * emission[i]).sum();
    // The largest residual, and the residuals' length-weighted sum (what the energy
    // balance checks: where the emitters are small against the surfaces, a bound on
    // the largest residual does not close it).
    let residual_of = |b: &[f64]| {
        let (mut r, mut sum) = (0.0f64, 0.0);
        for i in 0..k {
            let h: f64 = (0..k).map(|j| m.f[i * k + j] * b[j]).sum();
            let x = b[i] - emission[i] - reflectance[i] * h;
            r = r.max(x.abs());
            sum += m.lengths[i] * x;
        }
        (r, sum)
    };
    let mut iterations = 0;
    loop {
        let (largest, sum) = residual_of(&b);
        let bound = bound_of(largest);
        let scale = b.iter().cloned().fold(0.0, f64::max);
        let balanced = sum.abs() <= 0.5 * opts.tol * emitted;
        if (bound <= opts.tol * scale && balanced) || b.iter().any(|x| !x.is_finite()) {
            return Ok((b, iterations));
        }
        if iterations >= opts.max_iterations {
            return Err(SolveError::NotConverged {
                iterations,
                bound,
                wanted: opts.tol * scale,
            });
        }
        for i in 0..k {
            let h: f64 = (0..k).map(|j| m.f[i * k + j] * b[j]).sum();
            b[i] = emission[i] + reflectance[i] * h;
        }
        iterations += 1;
    }
}

/// The unknowns of a scene's radiosity: one per surface, and one per union of surfaces
/// combined with `combine=` (formats/scene.md, S-COMBINE), whose members share one
/// radiosity. Both solves solve this one model (docs/design.md §11): a union is one
/// surface of the enclosure, as its row and column of the matrix say (the union's row
/// is the length-weighted mean of its members' rows, which is the view factor of a
/// surface that leaves one radiosity over all of its length).
pub(crate) struct Unions {
    /// Per surface: its union (numbered from 0 in order of first member).
    pub group: Vec<usize>,
    /// Per union: the summed length, and the length-weighted means of emission and
    /// reflectance (exactly the members' value when they all have the same one).
    pub len: Vec<f64>,
    pub e: Vec<f64>,
    pub rho: Vec<f64>,
}

impl Unions {
    /// The unions of a scene that passed [`check_scene`].
    pub(crate) fn of(scene: &Scene) -> Unions {
        let group = surface_groups(scene);
        let g = group.iter().map(|&x| x + 1).max().unwrap_or(0);
        let (mut e, mut rho, mut len) = (vec![0.0; g], vec![0.0; g], vec![0.0; g]);
        // Per union: `Some(Some(v))` while every member so far has the value v.
        let mut same_e: Vec<Option<Option<f64>>> = vec![Some(None); g];
        let mut same_r: Vec<Option<Option<f64>>> = vec![Some(None); g];
        for (s, &u) in scene.surfaces.iter().zip(&group) {
            let l = scene.segments[s.segment].seg.length();
            e[u] += l * s.emission;
            rho[u] += l * s.reflectance;
            len[u] += l;
            // All members equal so far: the mean is that value, exactly (a
            // length-weighted mean of equal values rounds, 0.8 to 0.8000000000000002).
            same_e[u] = match same_e[u] {
                Some(None) => Some(Some(s.emission)),
                Some(Some(v)) if v == s.emission => Some(Some(v)),
                _ => None,
            };
            same_r[u] = match same_r[u] {
                Some(None) => Some(Some(s.reflectance)),
                Some(Some(v)) if v == s.reflectance => Some(Some(v)),
                _ => None,
            };
        }
        for u in 0..g {
            if len[u] > 0.0 {
                e[u] /= len[u];
                rho[u] /= len[u];
            }
            if let Some(Some(v)) = same_e[u] {
                e[u] = v;
            }
            if let Some(Some(v)) = same_r[u] {
                rho[u] = v;
            }
        }
        Unions { group, len, e, rho }
    }

    /// Number of unions (unknowns).
    pub(crate) fn count(&self) -> usize {
        self.len.len()
    }
}

/// Solve on a scene's surfaces with `m = matrix::compute_scene(scene, ..)`. A combined
/// surface is one unknown (`Unions`): its members' emission and reflectance are
/// length-weighted into one. Refuses what [`solve`] refuses, and a scene that does not
/// pass the scene check (segments, surfaces, `combine`).
pub fn solve_scene(scene: &Scene, m: &Matrix, opts: &SolveOptions) -> Result<Solution, SolveError> {
    check_tol(opts.tol)?;
    check_scene(scene)?;
    let unions = Unions::of(scene);
    if unions.count() != m.k() {
        return Err(SolveError::Shape {
            what: "surface groups",
            got: unions.count(),
            want: m.k(),
        });
    }
    solve(m, &unions.e, &unions.rho, opts)
}
