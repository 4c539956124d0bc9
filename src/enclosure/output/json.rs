//! JSON: one object per result, on one line (serde_json writes floats so that they
//! read back to the same value, and escapes names).

use super::{Format, HierarchicalReport, MatrixReport, SolutionReport};
use crate::enclosure::matrix::DEFAULT_MAX_ERROR;

/// One JSON object followed by a line break.
#[derive(Clone, Copy, Debug, Default)]
pub struct Json;

fn line(v: serde_json::Value) -> Vec<u8> {
    format!("{v}\n").into_bytes()
}

impl Format<MatrixReport<'_>> for Json {
    /// `names`, `lengths`, `F` and `error_estimate` (rows from surface i), `row_sums`,
    /// `reciprocity_defect`, `directions`, `exact` (whether the exact sweep computed it),
    /// `method` (asked: `auto`, `exact` or `sampled`), `max_error`, `time_s`.
    fn render(&self, r: &MatrixReport) -> Vec<u8> {
        let m = r.matrix;
        let k = m.k();
        let rows =
            |v: &[f64]| -> Vec<Vec<f64>> { v.chunks(k.max(1)).map(<[f64]>::to_vec).collect() };
        line(serde_json::json!({
            "names": m.names,
            "lengths": m.lengths,
            "F": rows(&m.f),
            "error_estimate": rows(&m.error_estimate),
            "row_sums": (0..k).map(|i| m.row_sum(i)).collect::<Vec<_>>(),
            "reciprocity_defect": m.reciprocity_defect(),
            "directions": m.directions,
            "exact": m.exact,
            "method": format!("{:?}", r.options.method).to_lowercase(),
            "max_error": r.options.max_error.unwrap_or(DEFAULT_MAX_ERROR),
            "time_s": m.time_s,
        }))
    }
}

impl Format<SolutionReport<'_>> for Json {
    /// `names`, `lengths`, `emission`, `reflectance`, `radiosity`, `irradiance`,
    /// `residual`, `iterations`, `emitted`, `absorbed`, `lost`, `counted_twice` and the
    /// view factors' largest error estimate.
    fn render(&self, r: &SolutionReport) -> Vec<u8> {
        let mut v = solution_fields(r.solution);
        v["view_factor_max_error_estimate"] = r.matrix.max_error_estimate().into();
        line(v)
    }
}

impl Format<HierarchicalReport<'_>> for Json {
    /// What a dense solution reports (without the view factors' error), then
    /// `elements`, `clusters`, `links`, `links_by_visibility` (`tables`, `rays`,
    /// `exact`, `clear`), `memory_bytes`, `bake_s`, `time_s`, `error_estimate` (relative to
    /// `reference`), `passes` and the energy `balance`.
    fn render(&self, r: &HierarchicalReport) -> Vec<u8> {
        let h = r.result;
        let sol = &h.solution;
        let b = &h.balance;
        let mut v = solution_fields(sol);
        let more = serde_json::json!({
            "elements": h.elements,
            "clusters": h.clusters,
            "links": h.links,
            "links_by_visibility": {
                "tables": h.links_by_visibility[0],
                "rays": h.links_by_visibility[1],
                "exact": h.links_by_visibility[2],
                "clear": h.links_by_visibility[3],
            },
            "memory_bytes": h.memory_bytes,
            "bake_s": h.bake_s,
            "time_s": h.time_s,
            "error_estimate": h.error_estimate,
            "reference": h.reference,
            "passes": h.passes,
            "balance": {
                "emitted": b.emitted,
                "absorbed_surfaces": b.absorbed_surfaces,
                "absorbed_occluders": b.absorbed_occluders,
                "backs": b.backs,
                "escaped": b.escaped,
                "counted_twice": b.counted_twice,
                "imbalance": b.imbalance(),
                "allowance": b.allowance,
            },
        });
        if let (Some(o), serde_json::Value::Object(m)) = (v.as_object_mut(), more) {
            o.extend(m);
        }
        line(v)
    }
}

/// The fields every radiosity solution reports, dense or hierarchical.
fn solution_fields(sol: &crate::enclosure::radiosity::Solution) -> serde_json::Value {
    serde_json::json!({
        "names": sol.names,
        "lengths": sol.lengths,
        "emission": sol.emission,
        "reflectance": sol.reflectance,
        "radiosity": sol.radiosity,
        "irradiance": sol.irradiance,
        "residual": sol.residual,
        "iterations": sol.iterations,
        "emitted": sol.emitted(),
        "absorbed": sol.absorbed(),
        "lost": sol.lost,
        "counted_twice": sol.counted_twice,
    })
}
