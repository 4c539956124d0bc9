//! The net radiation method on a view-factor matrix, in the well-conditioned form of
//! docs/design.md §12: unknowns are the radiosities' deviations from a reference
//! emissive power, in units of `σ T_s⁴` (T_s the problem's hottest temperature).

use super::lu::{Dot2, Lu};
use super::{
    Condition, ThermalError, ThermalSolution, MAX_TEMPERATURE, MIN_SCALE_TEMPERATURE,
    STEFAN_BOLTZMANN,
};
use crate::enclosure::matrix::Matrix;

/// Where what leaves the surfaces without reaching one goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surroundings {
    /// A closed enclosure: every row of F sums to 1 but for rounding, which is kept out
    /// of the fluxes (it is sent to a sink at the reference temperature, so it changes
    /// nothing to first order).
    Closed,
    /// A black body at this temperature (kelvin) receives what leaves the surfaces
    /// without reaching one and sends `σ T⁴` back.
    At(f64),
}

/// The thermal problem on a matrix's rows.
#[derive(Clone, Debug, PartialEq)]
pub struct ThermalInput {
    /// `ρ_i` in [0, 1): the emissivity is `1 − ρ_i`.
    pub reflectance: Vec<f64>,
    /// Each row's temperature or net flux.
    pub conditions: Vec<Condition>,
    /// The surroundings.
    pub surroundings: Surroundings,
    /// Sentences carried into [`ThermalSolution::notes`].
    pub notes: Vec<String>,
}

/// A view factor at or below this does not tie a surface of given flux to another
/// (for [`ThermalError::Unanchored`]): rounding, not a view.
const ANCHOR: f64 = 1e-12;
/// Rounds of iterative refinement after the first solve.
const REFINEMENTS: usize = 3;
/// The unit roundoff of binary64.
const U: f64 = f64::EPSILON / 2.0;

/// The problem in scaled units, row by row.
struct Scaled {
    /// `d_i`: ρ_i for a row of given temperature, 1 for a row of given flux.
    d: Vec<f64>,
    /// `ε_i = 1 − ρ_i`.
    eps: Vec<f64>,
    /// For a row of given temperature, `(T_i⁴ − T_r⁴) / T_s⁴`; else 0.
    de: Vec<f64>,
    /// For a row of given flux, `q_i / (σ T_s⁴)`; else 0.
    qs: Vec<f64>,
    /// `1 − Σ_j F_ij`.
    leak: Vec<f64>,
    /// `(T_sur⁴ − T_r⁴) / T_s⁴`; 0 for a closed enclosure (its sink is at the reference).
    de_sur: f64,
    /// The right-hand side.
    rhs: Vec<f64>,
}

/// `(a⁴ − b⁴) / s⁴` without forming the difference of two fourth powers:
/// `(a − b)(a + b)(a² + b²)`, each factor scaled by `s` (so nothing overflows for
/// temperatures up to 1e70 K and scales down to 1e-70 K).
pub(super) fn diff4(a: f64, b: f64, s: f64) -> f64 {
    let (x, y) = (a / s, b / s);
    ((a - b) / s) * ((a + b) / s) * (x * x + y * y)
}

/// The temperature whose scaled emissive power is `e_r + de`, from the reference `t_r`
/// (kelvin; `e_r = (t_r / t_s)⁴`): `T_r (1 + de/e_r)^¼`, computed as `T_r + T_r
/// expm1(ln1p(de/e_r)/4)` so that a temperature close to the reference keeps its
/// digits (while `e_r` is a normal number: a subnormal one would carry too few digits
/// to divide by, and is negligible beside `de` anyway). `None` when the emissive power
/// is negative.
pub(super) fn temperature_of(de: f64, t_r: f64, e_r: f64, t_s: f64) -> Option<f64> {
    if e_r >= f64::MIN_POSITIVE {
        let x = de / e_r;
        if !(x >= -1.0) {
            return None;
        }
        Some(t_r + t_r * (x.ln_1p() / 4.0).exp_m1())
    } else if e_r + de >= 0.0 {
        Some(t_s * (e_r + de).sqrt().sqrt())
    } else {
        None
    }
}

/// Check the inputs; the scale temperature `T_s` (0 when every temperature and flux is
/// 0).
fn checked_scale(m: &Matrix, input: &ThermalInput) -> Result<f64, ThermalError> {
    let k = m.k();
    for (what, got) in [
        ("reflectance", input.reflectance.len()),
        ("conditions", input.conditions.len()),
        ("lengths", m.lengths.len()),
    ] {
        if got != k {
            return Err(ThermalError::Shape { what, got, want: k });
        }
    }
    for (what, got) in [
        ("view factors", m.f.len()),
        ("error estimates", m.error_estimate.len()),
    ] {
        if got != k * k {
            return Err(ThermalError::Shape {
                what,
                got,
                want: k * k,
            });
        }
    }
    if k == 0 {
        return Err(ThermalError::NoSurfaces);
    }
    let name = |i: usize| m.names.get(i).cloned().unwrap_or_default();
    let mut t_s = 0.0f64;
    for i in 0..k {
        let r = input.reflectance[i];
        if !(0.0..1.0).contains(&r) {
            return Err(ThermalError::Reflectance {
                index: i,
                name: name(i),
                value: r,
            });
        }
        let l = m.lengths[i];
        if !(l > 0.0 && l.is_finite()) {
            return Err(ThermalError::BadLength {
                index: i,
                name: name(i),
                value: l,
            });
        }
        let c = input.conditions[i];
        if let Some(range) = c.out_of_range() {
            return Err(ThermalError::Condition {
                index: i,
                name: name(i),
                key: c.key(),
                value: c.value(),
                range,
            });
        }
        t_s = t_s.max(match c {
            Condition::Temperature(t) => t,
            Condition::Flux(q) => (q.abs() / STEFAN_BOLTZMANN).sqrt().sqrt(),
        });
    }
    if let Surroundings::At(t) = input.surroundings {
        if !(0.0..=MAX_TEMPERATURE).contains(&t) {
            return Err(ThermalError::Surroundings(t));
        }
        t_s = t_s.max(t);
    }
    for (x, (f, e)) in m.f.iter().zip(&m.error_estimate).enumerate() {
        if !(f.is_finite() && *e >= 0.0 && e.is_finite()) {
            return Err(ThermalError::BadViewFactor {
                row: x / k,
                col: x % k,
                value: *f,
            });
        }
    }
    if t_s > 0.0 && t_s < MIN_SCALE_TEMPERATURE {
        return Err(ThermalError::TooCold(t_s));
    }
    Ok(t_s)
}

/// `1 − Σ_j F_ij` per row, compensated.
fn leaks(m: &Matrix) -> Vec<f64> {
    let k = m.k();
    (0..k)
        .map(|i| {
            let mut d = Dot2::default();
            d.add(1.0, 1.0);
            for f in &m.f[i * k..(i + 1) * k] {
                d.add(*f, -1.0);
            }
            d.value()
        })
        .collect()
}

/// Refuse surfaces of given flux whose radiosity nothing fixes: those that see (by
/// more than [`ANCHOR`]) neither a surface of given temperature, nor the surroundings,
/// nor, through others like them, one that does. Their block of `I − F` is singular.
fn check_anchored(m: &Matrix, input: &ThermalInput, leak: &[f64]) -> Result<(), ThermalError> {
    let k = m.k();
    let open = matches!(input.surroundings, Surroundings::At(_));
    let mut anchored: Vec<bool> = (0..k)
        .map(|i| {
            matches!(input.conditions[i], Condition::Temperature(_)) || (open && leak[i] > ANCHOR)
        })
        .collect();
    let mut queue: Vec<usize> = (0..k).filter(|&i| anchored[i]).collect();
    while let Some(j) = queue.pop() {
        for (i, a) in anchored.iter_mut().enumerate() {
            if !*a && m.f[i * k + j] > ANCHOR {
                *a = true;
                queue.push(i);
            }
        }
    }
    let loose: Vec<usize> = (0..k).filter(|&i| !anchored[i]).collect();
    if loose.is_empty() {
        return Ok(());
    }
    if !input
        .conditions
        .iter()
        .any(|c| matches!(c, Condition::Temperature(_)))
    {
        return Err(ThermalError::NoTemperature { closed: !open });
    }
    let mut names: Vec<&str> = loose.iter().take(5).map(|&i| m.names[i].as_str()).collect();
    if loose.len() > 5 {
        names.push("...");
    }
    Err(ThermalError::Unanchored {
        count: loose.len(),
        names: names.join(", "),
    })
}

/// The reference temperature: the lower median of the given temperatures (the
/// surroundings' when none is given). Any value in their range would do; a middle one
/// keeps the deviations small, and a median does not depend on the surfaces' order.
fn reference(input: &ThermalInput) -> f64 {
    let mut given: Vec<f64> = input
        .conditions
        .iter()
        .filter_map(|c| match c {
            Condition::Temperature(t) => Some(*t),
            Condition::Flux(_) => None,
        })
        .collect();
    given.sort_by(f64::total_cmp);
    if !given.is_empty() {
        return given[(given.len() - 1) / 2];
    }
    match input.surroundings {
        Surroundings::At(t) => t,
        Surroundings::Closed => 0.0,
    }
}

fn scaled(m: &Matrix, input: &ThermalInput, t_s: f64, t_r: f64, leak: Vec<f64>) -> Scaled {
    let k = m.k();
    let u4 = t_s.powi(4);
    let de_sur = match input.surroundings {
        Surroundings::At(t) => diff4(t, t_r, t_s),
        Surroundings::Closed => 0.0,
    };
    let mut s = Scaled {
        d: vec![0.0; k],
        eps: vec![0.0; k],
        de: vec![0.0; k],
        qs: vec![0.0; k],
        leak,
        de_sur,
        rhs: vec![0.0; k],
    };
    for i in 0..k {
        let rho = input.reflectance[i];
        let eps = 1.0 - rho;
        s.eps[i] = eps;
        match input.conditions[i] {
            Condition::Temperature(t) => {
                s.d[i] = rho;
                s.de[i] = diff4(t, t_r, t_s);
                s.rhs[i] = eps * s.de[i] + rho * s.leak[i] * de_sur;
            }
            Condition::Flux(q) => {
                s.d[i] = 1.0;
                // |q| / σ <= T_s⁴: the quotient is at most 1 and never overflows.
                s.qs[i] = q / STEFAN_BOLTZMANN / u4;
                s.rhs[i] = s.qs[i] + s.leak[i] * de_sur;
            }
        }
    }
    s
}

/// `rhs_i − x_i + d_i Σ_j F_ij x_j` per row, compensated.
fn residuals(m: &Matrix, s: &Scaled, x: &[f64]) -> Vec<f64> {
    let k = m.k();
    (0..k)
        .map(|i| {
            let mut r = Dot2::default();
            r.add(s.rhs[i], 1.0);
            r.add(x[i], -1.0);
            for (f, xj) in m.f[i * k..(i + 1) * k].iter().zip(x) {
                r.add(s.d[i] * f, *xj);
            }
            r.value()
        })
        .collect()
}

/// Solve the thermal problem on `m`'s rows (docs/design.md §12). Refuses, naming the
/// surface, what has no solution or no unique one, and checks the energy balance
/// against what the matrix's reciprocity and the solve's residual allow.
pub fn solve(m: &Matrix, input: &ThermalInput) -> Result<ThermalSolution, ThermalError> {
    let t_s = checked_scale(m, input)?;
    let k = m.k();
    let leak = leaks(m);
    check_anchored(m, input, &leak)?;
    let t_r = reference(input);
    if t_s == 0.0 {
        return Ok(all_zero(m, input));
    }
    let s = scaled(m, input, t_s, t_r, leak);
    let a: Vec<f64> = (0..k * k)
        .map(|x| {
            let (i, j) = (x / k, x % k);
            f64::from(u8::from(i == j)) - s.d[i] * m.f[x]
        })
        .collect();
    let lu = Lu::factor(a, k);
    let mut x = lu.solve(&s.rhs);
    let mut res = vec![0.0; k];
    for round in 0..=REFINEMENTS {
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return Err(ThermalError::Singular {
                index: i,
                name: m.names[i].clone(),
            });
        }
        res = residuals(m, &s, &x);
        if round == REFINEMENTS || res.iter().all(|r| *r == 0.0) {
            break;
        }
        for (xi, dx) in x.iter_mut().zip(lu.solve(&res)) {
            *xi += dx;
        }
    }
    finish(m, input, &s, &lu, &x, &res, t_s, t_r)
}

/// Every temperature and flux 0: the answer is 0 everywhere, exactly.
fn all_zero(m: &Matrix, input: &ThermalInput) -> ThermalSolution {
    let k = m.k();
    let z = vec![0.0; k];
    ThermalSolution {
        names: m.names.clone(),
        lengths: m.lengths.clone(),
        emissivity: input.reflectance.iter().map(|r| 1.0 - r).collect(),
        conditions: input.conditions.clone(),
        temperature: z.clone(),
        flux: z.clone(),
        radiosity: z.clone(),
        irradiation: z.clone(),
        temperature_error: z.clone(),
        flux_error: z.clone(),
        radiosity_error: z.clone(),
        irradiation_error: z,
        surroundings: match input.surroundings {
            Surroundings::At(t) => Some(t),
            Surroundings::Closed => None,
        },
        reference_temperature: 0.0,
        net: 0.0,
        to_surroundings: 0.0,
        imbalance: 0.0,
        imbalance_allowed: 0.0,
        view_factors_exact: m.exact,
        view_factor_max_error: m.max_error_estimate(),
        notes: input.notes.clone(),
    }
}

/// Fluxes, temperatures, their error estimates and the energy balance from the
/// scaled radiosity deviations `x` (with residuals `res`).
#[allow(clippy::too_many_arguments)]
fn finish(
    m: &Matrix,
    input: &ThermalInput,
    s: &Scaled,
    lu: &Lu,
    x: &[f64],
    res: &[f64],
    t_s: f64,
    t_r: f64,
) -> Result<ThermalSolution, ThermalError> {
    let k = m.k();
    // Radiosities measured from the surroundings' emissive power (from the reference's
    // for a closed enclosure): what a change of F_ij moves, `δF_ij (x_j − de_sur)`.
    let y: Vec<f64> = x.iter().map(|v| v - s.de_sur).collect();
    let g = irradiation(m, s, x);
    let (dx, dg) = propagated_errors(m, s, lu, x, &y, &g, res);
    let u4 = t_s.powi(4);
    let unit = STEFAN_BOLTZMANN * u4;
    let e_r = (t_r / t_s).powi(4);
    let mut sol = all_zero(m, input);
    sol.reference_temperature = t_r;
    let mut qs = vec![0.0; k];
    for i in 0..k {
        sol.radiosity[i] = unit * (e_r + x[i]);
        sol.irradiation[i] = unit * (e_r + g[i]);
        sol.radiosity_error[i] = unit * (dx[i] + 2.0 * U * (e_r + x[i]).abs());
        sol.irradiation_error[i] = unit * (dg[i] + 2.0 * U * (e_r + g[i]).abs());
        match input.conditions[i] {
            Condition::Temperature(t) => {
                qs[i] = s.eps[i] * (s.de[i] - g[i]);
                sol.temperature[i] = t;
                sol.flux[i] = unit * qs[i];
                sol.flux_error[i] = unit * (s.eps[i] * dg[i] + 4.0 * U * qs[i].abs());
            }
            Condition::Flux(q) => {
                qs[i] = s.qs[i];
                sol.flux[i] = q;
                // E_b = G + q/ε: the surface emits what it receives plus what it loses.
                let deb = g[i] + s.qs[i] / s.eps[i];
                let unreachable = || ThermalError::Unreachable {
                    index: i,
                    name: m.names[i].clone(),
                    flux: q,
                    emissive_power: unit * (e_r + deb),
                };
                let t = match temperature_of(deb, t_r, e_r, t_s) {
                    Some(t) => t,
                    // Below 0 within the error estimate: the surface is at 0 K.
                    None if e_r + deb >= -(dg[i] + 4.0 * U * deb.abs()) => 0.0,
                    None => return Err(unreachable()),
                };
                let lo = temperature_of((deb - dg[i]).max(-e_r), t_r, e_r, t_s).unwrap_or(0.0);
                let hi = temperature_of(deb + dg[i], t_r, e_r, t_s).unwrap_or(t);
                sol.temperature[i] = t;
                sol.temperature_error[i] = (hi - t).max(t - lo).max(0.0) + 4.0 * U * t;
            }
        }
    }
    refuse_non_finite(m, &sol)?;
    balance(m, s, x, &g, &y, &qs, res, &mut sol, unit)?;
    Ok(sol)
}

/// The irradiations `G = F x + leak · de_sur` (scaled), each row summed compensated.
fn irradiation(m: &Matrix, s: &Scaled, x: &[f64]) -> Vec<f64> {
    let k = m.k();
    let f = |i: usize| &m.f[i * k..(i + 1) * k];
    (0..k)
        .map(|i| {
            let mut d = Dot2::default();
            for (fij, xj) in f(i).iter().zip(x) {
                d.add(*fij, *xj);
            }
            d.add(s.leak[i], s.de_sur);
            d.value()
        })
        .collect()
}

/// The error estimates `(δx, δG)` of the radiosities and irradiations: what the view
/// factors' error estimates, the residuals `res` and the rounding move them by.
fn propagated_errors(
    m: &Matrix,
    s: &Scaled,
    lu: &Lu,
    x: &[f64],
    y: &[f64],
    g: &[f64],
    res: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let k = m.k();
    let f = |i: usize| &m.f[i * k..(i + 1) * k];
    let e = |i: usize| &m.error_estimate[i * k..(i + 1) * k];
    // First-order propagation: A δx = D δF y, and A⁻¹ >= 0 (A = I − D F with D F >= 0
    // of spectral radius below 1: an M-matrix), so |δx| <= A⁻¹ w with w the worst case
    // of the right side, the residual and the rounding of the rows.
    let spread: Vec<f64> = (0..k)
        .map(|i| e(i).iter().zip(y).map(|(eij, yj)| eij * yj.abs()).sum())
        .collect();
    let row_size: Vec<f64> = (0..k)
        .map(|i| f(i).iter().zip(x).map(|(fij, xj)| fij * xj.abs()).sum())
        .collect();
    let w: Vec<f64> = (0..k)
        .map(|i| {
            s.d[i] * spread[i]
                + res[i].abs()
                + 4.0 * U * (s.rhs[i].abs() + x[i].abs() + s.d[i] * row_size[i])
        })
        .collect();
    let dx: Vec<f64> = lu.solve(&w).iter().map(|v| v.abs()).collect();
    let dg: Vec<f64> = (0..k)
        .map(|i| {
            let through: f64 = f(i).iter().zip(&dx).map(|(fij, d)| fij * d).sum();
            spread[i] + through + 4.0 * U * (row_size[i] + g[i].abs())
        })
        .collect();
    (dx, dg)
}

/// Refuses a solution that holds a NaN or an infinity.
fn refuse_non_finite(m: &Matrix, sol: &ThermalSolution) -> Result<(), ThermalError> {
    let k = m.k();
    // `Ok` never holds a NaN or an infinity: a system so ill-conditioned that a value
    // overflows is refused like a singular one.
    let broken = (0..k).find(|&i| {
        ![
            sol.temperature[i],
            sol.flux[i],
            sol.radiosity[i],
            sol.irradiation[i],
        ]
        .iter()
        .all(|v| v.is_finite())
    });
    if let Some(i) = broken {
        return Err(ThermalError::Singular {
            index: i,
            name: m.names[i].clone(),
        });
    }
    Ok(())
}

/// The energy balance (docs/design.md §12): `Σ a q − Σ a ℓ y` equals, in exact
/// arithmetic, `Σ_j y_j Σ_i (a_j F_ji − a_i F_ij) + Σ_i a_i res_i` (a = A / ΣA, ℓ the
/// rows' leaks), so anything beyond those two terms and the sums' rounding is refused.
#[allow(clippy::too_many_arguments)]
fn balance(
    m: &Matrix,
    s: &Scaled,
    x: &[f64],
    g: &[f64],
    y: &[f64],
    qs: &[f64],
    res: &[f64],
    sol: &mut ThermalSolution,
    unit: f64,
) -> Result<(), ThermalError> {
    let k = m.k();
    let total: f64 = m.lengths.iter().sum();
    let a: Vec<f64> = m.lengths.iter().map(|l| l / total).collect();
    let (mut net, mut env) = (Dot2::default(), Dot2::default());
    let mut scale = 0.0;
    let mut allowed = 0.0;
    for i in 0..k {
        net.add(a[i], qs[i]);
        env.add(a[i] * s.leak[i], y[i]);
        scale += a[i] * qs[i].abs();
        allowed += a[i]
            * (res[i].abs()
                + 8.0 * U * (x[i].abs() + g[i].abs() + qs[i].abs() + (s.leak[i] * y[i]).abs()));
    }
    for j in 0..k {
        let mut defect = 0.0;
        for i in 0..k {
            let (p, q) = (a[j] * m.f[j * k + i], a[i] * m.f[i * k + j]);
            defect += (p - q).abs() + 2.0 * U * (p + q).abs();
        }
        allowed += y[j].abs() * defect;
    }
    let (net, env) = (net.value(), env.value());
    let scale = scale + env.abs();
    let gap = net - env;
    let (imbalance, relative_allowed) = if scale > 0.0 {
        (gap / scale, allowed / scale)
    } else {
        (gap, allowed)
    };
    sol.imbalance = imbalance;
    sol.imbalance_allowed = relative_allowed;
    if !(gap.abs() <= allowed * (1.0 + 1e-6)) {
        return Err(ThermalError::Unbalanced {
            imbalance,
            allowed: relative_allowed,
        });
    }
    sol.net = unit * (total * net);
    sol.to_surroundings = unit * (total * env);
    if !sol.net.is_finite() || !sol.to_surroundings.is_finite() {
        return Err(ThermalError::TotalOverflow);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two black plates that see only each other, at 400 K and 300 K.
    fn plates() -> (Matrix, ThermalInput) {
        let m = Matrix {
            names: vec!["a".into(), "b".into()],
            lengths: vec![1.0, 1.0],
            f: vec![0.0, 1.0, 1.0, 0.0],
            error_estimate: vec![0.0; 4],
            exact: true,
            directions: 0,
            time_s: 0.0,
        };
        let input = ThermalInput {
            reflectance: vec![0.0, 0.0],
            conditions: vec![Condition::Temperature(400.0), Condition::Temperature(300.0)],
            surroundings: Surroundings::Closed,
            notes: vec![],
        };
        (m, input)
    }

    #[test]
    fn a_balance_that_the_matrix_and_the_residual_do_not_explain_is_refused() {
        let (m, input) = plates();
        let t_s = checked_scale(&m, &input).unwrap();
        let t_r = reference(&input);
        let s = scaled(&m, &input, t_s, t_r, leaks(&m));
        let x = s.rhs.clone(); // black surfaces: J is their emissive power
        let res = residuals(&m, &s, &x);
        let g: Vec<f64> = vec![x[1], x[0]];
        let y = x.clone();
        let qs: Vec<f64> = (0..2).map(|i| s.de[i] - g[i]).collect();
        let mut sol = all_zero(&m, &input);
        assert_eq!(
            balance(&m, &s, &x, &g, &y, &qs, &res, &mut sol, 1.0),
            Ok(())
        );
        assert!(sol.imbalance.abs() <= sol.imbalance_allowed);
        // One flux off by a millionth: energy appears from nowhere.
        let tampered = [qs[0] * (1.0 + 1e-6), qs[1]];
        assert!(matches!(
            balance(&m, &s, &x, &g, &y, &tampered, &res, &mut sol, 1.0),
            Err(ThermalError::Unbalanced { .. })
        ));
    }
}
