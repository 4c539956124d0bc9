//! Reading scene files from disk: [`load`] for a `.scene` file, [`load_any`] for either
//! kind of scene file (`.scene` or View2D's `.vs2`), the door the CLI reads scenes by.

use super::error::SceneError;
use super::lines;
use super::model::Scene;
use super::parse::{parse, Limits};
use super::vs2;
use std::path::Path;

/// Read and parse a scene file.
pub fn load(path: &Path) -> crate::Result<Scene> {
    let bytes = lines::read_capped::<SceneError>(
        path,
        Limits::DEFAULT.max_file_bytes,
        Limits::DEFAULT.max_line_bytes,
        false,
    )?;
    Ok(parse(&bytes, &path.display().to_string())?)
}

/// Load a scene from a `.scene` file or a View2D `.vs2` file: by extension (`vs2` or
/// `scene`, any case), else by content ([`vs2::looks_like_vs2`]). A View2D file's scene
/// is the one its converted text parses to (its hash is that text's), so loading the
/// `.vs2` or the output of `penumbra import` gives the same scene.
pub fn load_any(path: &Path) -> crate::Result<Scene> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("vs2") => Ok(vs2::convert_file(path)?.1),
        Some("scene") => load(path),
        _ => {
            let bytes = vs2::read_input(path)?;
            let name = path.display().to_string();
            if vs2::looks_like_vs2(&bytes) {
                Ok(vs2::convert(&bytes, &name)?.1)
            } else {
                Ok(parse(&bytes, &name)?)
            }
        }
    }
}
