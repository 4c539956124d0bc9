//! Diffuse grey radiosity on the surfaces of a scene: `B = E + ρ F B`.
//!
//! `B_i` is the radiosity (flux leaving the front of surface i per unit length), `E_i`
//! its emission, `ρ_i` its reflectance, `F` the view-factor matrix of
//! [`crate::enclosure::matrix`]. With every `ρ_i < 1` and rows of F summing to at most 1, the
//! iteration map is a contraction in the max norm, so Gauss–Seidel converges from any
//! start; it is used instead of a direct solve because it needs no extra K × K memory
//! and reaches the tolerance in a few dozen sweeps for ordinary reflectances.

use crate::enclosure::matrix::{surface_groups, Matrix};
use crate::scene::Scene;

/// How to iterate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    /// Stop when `max_i |B_i − E_i − ρ_i (F B)_i| <= tol · max_i B_i`.
    pub tol: f64,
    /// Give up after this many Gauss–Seidel sweeps.
    pub max_iterations: usize,
}

/// Default relative tolerance of the residual.
pub const DEFAULT_TOL: f64 = 1e-10;

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            tol: DEFAULT_TOL,
            max_iterations: 100_000,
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
    /// Gauss–Seidel sweeps done.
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
    #[error("surface {index} ({name}): reflectance {value} must be in [0, 1)")]
    Reflectance {
        /// 0-based index of the surface: its matrix row ([`solve`]) or in
        /// `Scene::surfaces` ([`solve_scene`]).
        index: usize,
        /// The surface's name.
        name: String,
        /// The reflectance given.
        value: f64,
    },

    /// Emission must be a finite number >= 0.
    #[error("surface {index} ({name}): emission {value} must be a finite number >= 0")]
    Emission {
        /// 0-based index of the surface: its matrix row ([`solve`]) or in
        /// `Scene::surfaces` ([`solve_scene`]).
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

    /// The tolerance must be a positive finite number, e.g. 1e-10.
    #[error("tolerance {0} must be a positive finite number (e.g. 1e-10)")]
    BadTolerance(f64),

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
        "no convergence after {iterations} iterations (residual {residual:e}, wanted {wanted:e})"
    )]
    NotConverged {
        /// Sweeps done ([`SolveOptions::max_iterations`]).
        iterations: usize,
        /// `max_i |B_i − E_i − ρ_i H_i|` at the end.
        residual: f64,
        /// The residual asked for: `tol · max_i B_i`.
        wanted: f64,
    },
}

/// Solve `B = E + ρ F B` on the surfaces of `m`.
pub fn solve(
    m: &Matrix,
    emission: &[f64],
    reflectance: &[f64],
    opts: &SolveOptions,
) -> Result<Solution, SolveError> {
    let k = m.k();
    for (what, got) in [
        ("emission", emission.len()),
        ("reflectance", reflectance.len()),
    ] {
        if got != k {
            return Err(SolveError::Shape { what, got, want: k });
        }
    }
    if !(opts.tol > 0.0 && opts.tol.is_finite()) {
        return Err(SolveError::BadTolerance(opts.tol));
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
    let mut b: Vec<f64> = emission.to_vec();
    let residual_of = |b: &[f64]| {
        let mut r = 0.0f64;
        for i in 0..k {
            let h: f64 = (0..k).map(|j| m.f[i * k + j] * b[j]).sum();
            r = r.max((b[i] - emission[i] - reflectance[i] * h).abs());
        }
        r
    };
    let mut iterations = 0;
    let mut residual = residual_of(&b);
    loop {
        let scale = b.iter().cloned().fold(0.0, f64::max);
        if residual <= opts.tol * scale {
            break;
        }
        if iterations >= opts.max_iterations {
            return Err(SolveError::NotConverged {
                iterations,
                residual,
                wanted: opts.tol * scale,
            });
        }
        for i in 0..k {
            let h: f64 = (0..k).map(|j| m.f[i * k + j] * b[j]).sum();
            b[i] = emission[i] + reflectance[i] * h;
        }
        iterations += 1;
        residual = residual_of(&b);
    }
    let irradiance = (0..k)
        .map(|i| (0..k).map(|j| m.f[i * k + j] * b[j]).sum())
        .collect();
    Ok(Solution {
        names: m.names.clone(),
        lengths: m.lengths.clone(),
        emission: emission.to_vec(),
        reflectance: reflectance.to_vec(),
        radiosity: b,
        irradiance,
        residual,
        iterations,
    })
}

/// Solve on a scene's surfaces with `m = matrix::compute_scene(scene, ..)`. A combined
/// surface takes the length-weighted means of its members' emission and reflectance.
pub fn solve_scene(scene: &Scene, m: &Matrix, opts: &SolveOptions) -> Result<Solution, SolveError> {
    let groups = surface_groups(scene);
    let g = m.k();
    let mut e = vec![0.0; g];
    let mut r = vec![0.0; g];
    let mut len = vec![0.0; g];
    // Check members first, so that the message names the surface of the file.
    for (i, s) in scene.surfaces.iter().enumerate() {
        if !(s.reflectance >= 0.0 && s.reflectance < 1.0) {
            return Err(SolveError::Reflectance {
                index: i,
                name: s.name.clone(),
                value: s.reflectance,
            });
        }
        if !(s.emission >= 0.0 && s.emission.is_finite()) {
            return Err(SolveError::Emission {
                index: i,
                name: s.name.clone(),
                value: s.emission,
            });
        }
        let Some(grp) = groups.get(i).copied().filter(|&x| x < g) else {
            return Err(SolveError::Shape {
                what: "surface groups",
                got: groups.len(),
                want: g,
            });
        };
        let l = scene
            .segments
            .get(s.segment)
            .map_or(0.0, |x| x.seg.length());
        e[grp] += l * s.emission;
        r[grp] += l * s.reflectance;
        len[grp] += l;
    }
    for x in 0..g {
        if len[x] > 0.0 {
            e[x] /= len[x];
            r[x] /= len[x];
        }
    }
    solve(m, &e, &r, opts)
}
