//! Every call from the binding into `penumbra::enclosure::thermal` (temperatures and
//! heat fluxes by the net radiation method).

use super::{matrix_options, MatrixSpec, Progress, Scene};
use crate::errors::{Error, Kind};
use penumbra::enclosure::matrix;
use penumbra::enclosure::thermal::{self, ThermalOptions};

pub use penumbra::enclosure::thermal::{Condition, ThermalSolution, STEFAN_BOLTZMANN};

/// A thermal problem as the binding receives it: conditions by surface name, the
/// condition of every other surface, the surroundings' temperature.
pub struct HeatSpec {
    pub matrix: MatrixSpec,
    pub conditions: Vec<(String, Condition)>,
    pub rest: Option<Condition>,
    pub surroundings: Option<f64>,
    /// Bytes the solve may hold (None: `penumbra::enclosure::DENSE_MEMORY_CAP`).
    pub memory_cap: Option<u64>,
    pub threads: usize,
}

/// Temperatures and fluxes on the scene's surfaces (`penumbra heat`): the options are
/// checked before the (possibly long) matrix, and the memory the solve needs before
/// either.
pub fn heat(scene: &Scene, spec: &HeatSpec, progress: Progress) -> Result<ThermalSolution, Error> {
    let k = scene.surfaces.len();
    penumbra::enclosure::check_memory_cap(
        "thermal solve",
        k,
        thermal::memory_need(k, spec.threads),
        spec.memory_cap,
        " (raise memory_cap, or combine surfaces into fewer)",
    )
    .map_err(|e| Error::new(Kind::Heat, e))?;
    let opts = ThermalOptions {
        matrix: matrix_options(&spec.matrix, progress),
        conditions: spec.conditions.clone(),
        rest: spec.rest,
        surroundings: spec.surroundings,
    };
    thermal::check_options(scene, &opts)?;
    let m = matrix::compute_scene(scene, &opts.matrix)?;
    Ok(thermal::solve_scene(scene, &m, &opts)?)
}
