//! A scene's thermal problem: the conditions of its surfaces (from the file and the
//! options), the emissivities of its combined surfaces, and which surroundings apply.

use super::system::{solve, Surroundings, ThermalInput};
use super::{Condition, ThermalError, ThermalSolution, MAX_TEMPERATURE};
use crate::enclosure::matrix::{self, enclosure_defects, surface_groups, Matrix, MatrixOptions};
use crate::scene::Scene;
use std::collections::HashMap;

/// How to solve a scene's thermal problem.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ThermalOptions<'a> {
    /// How to compute the view factors (exact, sampled to an error, or the cheaper), and
    /// whom to tell how far they are.
    pub matrix: MatrixOptions<'a>,
    /// Conditions by surface name, replacing the scene's (a View2D file gives none). A
    /// surface combined into another cannot be named: its union's condition is given on
    /// the surface combined into.
    pub conditions: Vec<(String, Condition)>,
    /// The condition of every surface left without one by the scene and `conditions`.
    pub rest: Option<Condition>,
    /// The surroundings' temperature in kelvin, replacing the scene's `surroundings=`
    /// (default 0 K). Not used for a closed enclosure.
    pub surroundings: Option<f64>,
}

/// Temperatures and fluxes on the scene's surfaces: the view factors as
/// `opts.matrix` asks, then [`solve_scene`]. The options' conditions are checked before
/// the (possibly long) matrix.
pub fn heat(scene: &Scene, opts: &ThermalOptions) -> Result<ThermalSolution, ThermalError> {
    check_options(scene, opts)?;
    let m = matrix::compute_scene(scene, &opts.matrix)?;
    solve_scene(scene, &m, opts)
}

/// What [`solve_scene`] would refuse in the scene and the options before any view
/// factor is known: no surfaces, a condition option naming no surface (or a combined
/// one, or one twice), a surface left without a condition, a value out of range.
pub fn check_options(scene: &Scene, opts: &ThermalOptions) -> Result<(), ThermalError> {
    if scene.surfaces.is_empty() {
        return Err(ThermalError::NoSurfaces);
    }
    surface_conditions(scene, opts)?;
    surroundings_temperature(scene, opts)?;
    Ok(())
}

/// Temperatures and fluxes on the scene's surfaces with `m =
/// matrix::compute_scene(scene, ..)`. A combined surface takes the length-weighted mean
/// reflectance of its members (exactly theirs when they all have the same) and the
/// condition of the surface combined into.
pub fn solve_scene(
    scene: &Scene,
    m: &Matrix,
    opts: &ThermalOptions,
) -> Result<ThermalSolution, ThermalError> {
    if scene.surfaces.is_empty() {
        return Err(ThermalError::NoSurfaces);
    }
    let conditions = surface_conditions(scene, opts)?;
    let t_sur = surroundings_temperature(scene, opts)?;
    let groups = surface_groups(scene);
    let g = m.k();
    if groups.len() != scene.surfaces.len() || groups.iter().any(|&x| x >= g) {
        return Err(ThermalError::Shape {
            what: "surface groups",
            got: groups.iter().map(|&x| x + 1).max().unwrap_or(0),
            want: g,
        });
    }
    let mut group_condition: Vec<Option<Condition>> = vec![None; g];
    let mut weighted = vec![0.0; g];
    let mut length = vec![0.0; g];
    // Per group, `Some(Some(v))` while every member so far has reflectance v.
    let mut same: Vec<Option<Option<f64>>> = vec![Some(None); g];
    for (i, s) in scene.surfaces.iter().enumerate() {
        let x = groups[i];
        if !(0.0..1.0).contains(&s.reflectance) {
            return Err(ThermalError::Reflectance {
                index: i,
                name: s.name.clone(),
                value: s.reflectance,
            });
        }
        if group_condition[x].is_none() {
            group_condition[x] = conditions[i];
        }
        let l = scene
            .segments
            .get(s.segment)
            .map_or(0.0, |v| v.seg.length());
        weighted[x] += l * s.reflectance;
        length[x] += l;
        same[x] = match same[x] {
            Some(None) => Some(Some(s.reflectance)),
            Some(Some(v)) if v == s.reflectance => Some(Some(v)),
            _ => None,
        };
    }
    let reflectance: Vec<f64> = (0..g)
        .map(|x| match same[x] {
            Some(Some(v)) => v,
            _ if length[x] > 0.0 => weighted[x] / length[x],
            _ => 0.0,
        })
        .collect();
    let conditions: Vec<Condition> = group_condition
        .into_iter()
        .map(|c| c.unwrap_or(Condition::Flux(0.0)))
        .collect();
    let (surroundings, notes) = model(scene, m, opts, t_sur);
    solve(
        m,
        &ThermalInput {
            reflectance,
            conditions,
            surroundings,
            notes,
        },
    )
}

/// Each surface's condition: its own (the options' or the file's), or for a surface
/// combined into another that one's. Refuses an option naming no surface, a combined
/// surface, or one surface twice, and a surface left without a condition.
fn surface_conditions(
    scene: &Scene,
    opts: &ThermalOptions,
) -> Result<Vec<Option<Condition>>, ThermalError> {
    let n = scene.surfaces.len();
    let index: HashMap<&str, usize> = scene
        .surfaces
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.as_str(), i))
        .collect();
    let mut own: Vec<Option<Condition>> = (0..n).map(|i| scene.thermal.condition(i)).collect();
    let mut from_options = vec![false; n];
    let range = |i: usize, c: Condition| match c.out_of_range() {
        Some(range) => Err(ThermalError::Condition {
            index: i,
            name: scene.surfaces[i].name.clone(),
            key: c.key(),
            value: c.value(),
            range,
        }),
        None => Ok(c),
    };
    for (name, c) in &opts.conditions {
        let Some(&i) = index.get(name.as_str()) else {
            return Err(ThermalError::UnknownSurface(name.clone()));
        };
        if let Some(root) = scene.surfaces[i].combine {
            return Err(ThermalError::CombinedSurface {
                name: name.clone(),
                into: scene
                    .surfaces
                    .get(root)
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
            });
        }
        if std::mem::replace(&mut from_options[i], true) {
            return Err(ThermalError::DuplicateCondition(name.clone()));
        }
        own[i] = Some(range(i, *c)?);
    }
    let mut out = vec![None; n];
    for i in 0..n {
        let root = scene.surfaces[i].combine.filter(|&r| r < i);
        out[i] = match root {
            Some(r) => out[r],
            None => match own[i].or(opts.rest) {
                Some(c) => Some(range(i, c)?),
                None => {
                    return Err(ThermalError::MissingCondition {
                        index: i,
                        name: scene.surfaces[i].name.clone(),
                    })
                }
            },
        };
    }
    Ok(out)
}

/// The options' surroundings, else the scene's, else 0 K; checked.
fn surroundings_temperature(scene: &Scene, opts: &ThermalOptions) -> Result<f64, ThermalError> {
    let t = opts
        .surroundings
        .or(scene.thermal.surroundings)
        .unwrap_or(0.0);
    if !(0.0..=MAX_TEMPERATURE).contains(&t) {
        return Err(ThermalError::Surroundings(t));
    }
    Ok(t)
}

/// Which surroundings the scene has, and the notes that say so: none for a scene
/// marked `enclosure=1` whose occluders let everything through and whose rows close;
/// a black body at `t_sur` otherwise.
fn model(
    scene: &Scene,
    m: &Matrix,
    opts: &ThermalOptions,
    t_sur: f64,
) -> (Surroundings, Vec<String>) {
    let mut notes = Vec::new();
    let emitting = scene.surfaces.iter().filter(|s| s.emission != 0.0).count();
    if emitting > 0 {
        notes.push(format!(
            "emission= of {emitting} surface(s) is not used: a surface's thermal emission is ε σ T⁴"
        ));
    }
    let mut is_surface = vec![false; scene.segments.len()];
    for s in &scene.surfaces {
        if let Some(x) = is_surface.get_mut(s.segment) {
            *x = true;
        }
    }
    let absorbing = scene
        .segments
        .iter()
        .zip(&is_surface)
        .filter(|(g, &s)| !s && g.t < 1.0)
        .count();
    let given = opts.surroundings.is_some() || scene.thermal.surroundings.is_some();
    if scene.enclosure && absorbing == 0 {
        let defects = enclosure_defects(scene, m);
        if defects.is_empty() {
            if given {
                notes.push(
                    "the surroundings' temperature is not used: the scene is a closed \
                     enclosure with nothing absorbing inside"
                        .to_string(),
                );
            }
            return (Surroundings::Closed, notes);
        }
        notes.push(format!(
            "marked enclosure=1, but {} row(s) of the view factors do not close (surface \
             '{}' sums to {}): what leaves through the gaps goes to the surroundings at {t_sur} K",
            defects.len(),
            defects[0].name,
            defects[0].sum
        ));
    }
    if absorbing > 0 {
        notes.push(format!(
            "{absorbing} occluder(s) absorb: they absorb and emit as black bodies (emissivity \
             1 − t) at the surroundings' {t_sur} K; make an occluder a plate of two surfaces \
             to give it a temperature or a flux of its own"
        ));
    }
    (Surroundings::At(t_sur), notes)
}
