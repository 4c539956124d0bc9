//! Diffuse grey radiosity on the surfaces of a scene: `B = E + ρ F B`.
//!
//! `B_i` is the radiosity (flux leaving the front of surface i per unit length), `E_i`
//! its emission, `ρ_i` its reflectance, `F` the view-factor matrix of
//! [`crate::enclosure::matrix`]. With every `ρ_i < 1` and rows of F summing to at most 1, the
//! iteration map is a contraction in the max norm, so Gauss–Seidel converges from any
//! start; it is used instead of a direct solve because it needs no extra K × K memory
//! and reaches the tolerance in a few dozen sweeps for ordinary reflectances.

use crate::geometry::{Aabb, Segment};
use crate::enclosure::matrix::{surface_groups, Matrix};
use crate::scene::Scene;
use std::fmt::Write as _;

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

/// Colour of `x` in [0, 1] on a dark-blue → orange → light-yellow ramp (readable on
/// white, monotone in lightness so that it survives grey printing).
pub fn colour(x: f64) -> (u8, u8, u8) {
    const STOPS: [(f64, [f64; 3]); 4] = [
        (0.0, [20.0, 30.0, 110.0]),
        (0.4, [150.0, 40.0, 120.0]),
        (0.75, [240.0, 120.0, 30.0]),
        (1.0, [250.0, 230.0, 120.0]),
    ];
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut w = 1;
    while w < STOPS.len() - 1 && x > STOPS[w].0 {
        w += 1;
    }
    let (x0, c0) = STOPS[w - 1];
    let (x1, c1) = STOPS[w];
    let t = (x - x0) / (x1 - x0);
    let ch = |i: usize| (c0[i] + (c1[i] - c0[i]) * t).round() as u8;
    (ch(0), ch(1), ch(2))
}

/// An SVG picture: occluders in grey (lighter as t grows), surfaces as thick lines
/// coloured by radiosity on [`colour`]'s ramp from 0 to the largest B of a surface that
/// does not emit (emitters above it take the top colour), with a tick on each
/// surface's front, and the colour scale with its two end values at the bottom.
/// Deterministic: same inputs, same bytes.
pub fn svg(scene: &Scene, sol: &Solution) -> String {
    let groups = surface_groups(scene);
    let mut bb = Aabb::EMPTY;
    for s in &scene.segments {
        bb = bb.grow_point(s.seg.a).grow_point(s.seg.b);
    }
    let size = bb.size();
    let span = size.x.max(size.y).max(f64::MIN_POSITIVE);
    let width = 800.0;
    let margin = 20.0;
    let scale = (width - 2.0 * margin) / span;
    let draw_h = size.y * scale;
    let bar_h = 50.0;
    let height = draw_h + 2.0 * margin + bar_h;
    let px = |p: crate::DVec2| {
        (
            margin + (p.x - bb.min.x) * scale,
            margin + (bb.max.y - p.y) * scale,
        )
    };
    // A lamp is often 100x brighter than what it lights: scale the colours to the
    // brightest surface that does not emit, and draw emitters above it at the top.
    let reflected = sol
        .radiosity
        .iter()
        .zip(&sol.emission)
        .filter(|(_, &e)| e == 0.0)
        .map(|(&b, _)| b)
        .fold(0.0, f64::max);
    let all = sol.radiosity.iter().cloned().fold(0.0, f64::max);
    let bmax = if reflected > 0.0 { reflected } else { all };
    let capped = bmax < all;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" \
         viewBox=\"0 0 {width:.0} {height:.0}\">"
    );
    let _ = writeln!(o, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let mut is_surface = vec![None; scene.segments.len()];
    for (i, s) in scene.surfaces.iter().enumerate() {
        if let Some(x) = is_surface.get_mut(s.segment) {
            *x = groups.get(i).copied();
        }
    }
    let line = |o: &mut String, s: &Segment, colour: (u8, u8, u8), w: f64| {
        let (x0, y0) = px(s.a);
        let (x1, y1) = px(s.b);
        let _ = writeln!(
            o,
            "<line x1=\"{x0:.2}\" y1=\"{y0:.2}\" x2=\"{x1:.2}\" y2=\"{y1:.2}\" \
             stroke=\"rgb({},{},{})\" stroke-width=\"{w}\" stroke-linecap=\"round\"/>",
            colour.0, colour.1, colour.2
        );
    };
    for (i, s) in scene.segments.iter().enumerate() {
        if is_surface[i].is_none() {
            let g = (80.0 + 150.0 * s.t.clamp(0.0, 1.0)).round() as u8;
            line(&mut o, &s.seg, (g, g, g), 1.0);
        }
    }
    for (i, s) in scene.segments.iter().enumerate() {
        let Some(g) = is_surface[i] else { continue };
        let b = sol.radiosity.get(g).copied().unwrap_or(0.0);
        let c = colour(if bmax > 0.0 { (b / bmax).min(1.0) } else { 0.0 });
        line(&mut o, &s.seg, c, 5.0);
        // A short tick on the front side, in pixels (the y axis is flipped).
        let mid = s.seg.midpoint();
        let (mx, my) = px(mid);
        let n = s.seg.normal();
        let _ = writeln!(
            o,
            "<line x1=\"{mx:.2}\" y1=\"{my:.2}\" x2=\"{:.2}\" y2=\"{:.2}\" stroke=\"rgb({},{},{})\" \
             stroke-width=\"2\"/>",
            mx + 8.0 * n.x,
            my - 8.0 * n.y,
            c.0,
            c.1,
            c.2
        );
    }
    let note = if capped {
        format!(" (emitters, up to {all:.6e}, drawn at the top)")
    } else {
        String::new()
    };
    // The colour scale: 0 on the left, max B on the right.
    let y0 = draw_h + 2.0 * margin;
    let steps = 64;
    let bw = (width - 2.0 * margin) / steps as f64;
    for s in 0..steps {
        let c = colour((s as f64 + 0.5) / steps as f64);
        let _ = writeln!(
            o,
            "<rect x=\"{:.2}\" y=\"{y0:.2}\" width=\"{:.2}\" height=\"16\" fill=\"rgb({},{},{})\"/>",
            margin + s as f64 * bw,
            bw + 0.5,
            c.0,
            c.1,
            c.2
        );
    }
    let _ = writeln!(
        o,
        "<text x=\"{margin:.0}\" y=\"{:.2}\" font-size=\"12\" font-family=\"sans-serif\">B = 0</text>",
        y0 + 32.0
    );
    let _ = writeln!(
        o,
        "<text x=\"{:.0}\" y=\"{:.2}\" font-size=\"12\" font-family=\"sans-serif\" \
         text-anchor=\"end\">B = {bmax:.6e}{note}</text>",
        width - margin,
        y0 + 32.0
    );
    o.push_str("</svg>\n");
    o
}
