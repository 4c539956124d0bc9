//! A View2D input file (NIST's 2D view-factor program, `.vs2`) as a penumbra scene: its
//! surfaces, its scene text, and its view factors.
//!
//!     cargo run --release --example view2d_import [FILE.vs2]
//!
//! FILE defaults to `scenes/vs2/box.vs2`: a unit box of four walls around a plate.

use penumbra::enclosure::matrix::{self, MatrixOptions};
use penumbra::Scene;

// Any error of the library converts with `?` (each is a `std::error::Error`); a program
// that keeps one type can use `penumbra::Result` and the umbrella `penumbra::Error`.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/vs2/box.vs2".into());

    // `Scene::load` reads either kind of scene file: this one by its extension.
    let scene = Scene::load(&path)?;
    println!(
        "{path}: {} segments, {} surfaces{}",
        scene.segments.len(),
        scene.surfaces.len(),
        if scene.enclosure {
            ", a closed enclosure"
        } else {
            ""
        }
    );
    for s in &scene.surfaces {
        println!(
            "  {:<10} segment {:>2}, reflectance {}",
            s.name, s.segment, s.reflectance
        );
    }

    // The scene text the import writes (`penumbra import FILE.vs2`): its comments say
    // how every record was read.
    let (text, _) = penumbra::scene::vs2::convert_file(path.as_ref())?;
    println!("--- scene text ---\n{}--- end ---", text);

    // Its view factors: the walls close the box, so what a row misses (its sum below
    // 1) is what the plate inside takes.
    let m = matrix::compute_scene(&scene, &MatrixOptions::default())?;
    for i in 0..m.k() {
        let row: Vec<String> = (0..m.k()).map(|j| format!("{:.6}", m.get(i, j))).collect();
        println!(
            "  {:<10} {}  (sum {:.9})",
            m.names[i],
            row.join(" "),
            m.row_sum(i)
        );
    }
    Ok(())
}
