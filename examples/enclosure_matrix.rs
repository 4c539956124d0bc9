//! Every view factor of an enclosure at once, then the radiosity on its surfaces.
//!
//!     cargo run --release --example enclosure_matrix [SCENE]
//!
//! SCENE defaults to the bundled `scenes/room.scene`: a room in section with a lamp, a
//! floor, a ceiling, walls, a window and furniture, every surface named with its
//! emission and reflectance (formats/scene.md, version 2).

use penumbra::enclosure::matrix::{self, MatrixOptions, Method};
use penumbra::enclosure::output::{Csv, Format};
use penumbra::enclosure::radiosity::{self, SolveOptions};
use penumbra::Scene;
use std::io::Write;

// Any error of the library converts with `?` (each is a `std::error::Error`); a program
// that keeps one type can use `penumbra::Result` and the umbrella `penumbra::Error`.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/room.scene".into());
    let scene = Scene::load(&path)?;

    // The sampled path to 1e-5 per entry, or the exact sweep where it costs less.
    let opts = MatrixOptions {
        max_error: Some(1e-5),
        method: Method::Auto,
        ..Default::default()
    };
    let m = matrix::compute_scene(&scene, &opts)?;
    let k = m.k();
    println!(
        "{path}: {k} surfaces ({}), largest error estimate {:.1e}, worst reciprocity defect {:.1e}",
        if m.exact {
            "exact sweep"
        } else {
            "sampled directions"
        },
        m.max_error_estimate(),
        m.reciprocity_defect()
    );
    // Each row sums to the share of what leaves the surface that reaches another one
    // (1 in a closed enclosure; less where light escapes or occluders absorb).
    for i in 0..k {
        println!("  {:<12} row sum {:.6}", m.names[i], m.row_sum(i));
    }

    // Diffuse radiosity B = E + ρ F B on the surfaces.
    let sol = radiosity::solve_scene(&scene, &m, &SolveOptions::default())?;
    println!(
        "emitted {:.6}, absorbed by the surfaces {:.6}",
        sol.emitted(),
        sol.absorbed()
    );
    let csv = Csv.render(&sol);
    std::io::stdout()
        .write_all(&csv)
        .map_err(|e| penumbra::Error::io("standard output", e))?;
    Ok(())
}
