//! Reading scene files from disk: [`Scene::load`] reads either kind of scene file
//! (`.scene` or View2D's `.vs2`), the door every command reads scenes by; its error is
//! [`LoadError`].

use super::error::SceneError;
use super::lines;
use super::model::Scene;
use super::parse::{parse, Limits};
use super::vs2;
use std::path::Path;

/// Why a scene file could not be loaded: it could not be read, it is a malformed
/// scene, or a View2D file that does not convert. Each message names the file (and,
/// for a malformed one, `FILE:LINE:COLUMN`).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LoadError {
    /// The scene file is malformed; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A View2D file cannot be converted; the message carries `FILE:LINE:COLUMN`.
    #[error(transparent)]
    Import(#[from] vs2::ImportError),
    /// The file could not be read (missing, unreadable, a directory).
    #[error(transparent)]
    Io(#[from] crate::fs::Error),
}

/// Read and parse a `.scene` file.
fn load_scene_file(path: &Path) -> Result<Scene, LoadError> {
    let bytes = lines::read_capped::<SceneError>(
        path,
        Limits::DEFAULT.max_file_bytes,
        Limits::DEFAULT.max_line_bytes,
        false,
    )?;
    Ok(parse(&bytes, &path.display().to_string())?)
}

impl Scene {
    /// Load a scene from a `.scene` file or a View2D `.vs2` file: by extension (`vs2` or
    /// `scene`, any case), else by content ([`vs2::looks_like_vs2`]). A View2D file's
    /// scene is the one its converted text parses to (its hash is that text's), so
    /// loading the `.vs2` or the output of `penumbra import` gives the same scene.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, LoadError> {
        let path = path.as_ref();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("vs2") => Ok(vs2::convert_file(path)?.1),
            Some("scene") => load_scene_file(path),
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
}
