//! The scene file (normative spec: `formats/scene.md`).

use crate::geometry::Segment;

/// One segment of a scene with its transmittance `t` in [0, 1] (0 = opaque).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneSegment {
    pub seg: Segment,
    pub t: f64,
}

impl SceneSegment {
    pub fn opaque(seg: Segment) -> Self {
        SceneSegment { seg, t: 0.0 }
    }
}

#[derive(Clone, Debug)]
pub struct Scene {
    pub segments: Vec<SceneSegment>,
    /// blake3 of the scene file's bytes, exactly as read.
    pub hash: [u8; 32],
}

impl Scene {
    /// A scene built in memory (no file): its hash is that of its canonical text.
    pub fn from_segments(segments: Vec<SceneSegment>) -> Self {
        let text = to_text(&segments);
        Scene { segments, hash: *blake3::hash(text.as_bytes()).as_bytes() }
    }
}

/// The canonical text of a list of segments (round-trips exactly: `{:?}` of an f64
/// prints the shortest decimal that parses back to the same value).
pub fn to_text(segments: &[SceneSegment]) -> String {
    let mut s = String::new();
    for g in segments {
        let (a, b) = (g.seg.a, g.seg.b);
        if g.t == 0.0 {
            s.push_str(&format!("{:?} {:?} {:?} {:?}\n", a.x, a.y, b.x, b.y));
        } else {
            s.push_str(&format!("{:?} {:?} {:?} {:?} {:?}\n", a.x, a.y, b.x, b.y, g.t));
        }
    }
    s
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    #[error("{file}:{line}:{column}: {what}")]
    Syntax { file: String, line: usize, column: usize, what: String },
}

/// Parse scene bytes; `file` names the source in error messages.
pub fn parse(bytes: &[u8], file: &str) -> Result<Scene, SceneError> {
    let _ = (bytes, file);
    todo!("scene parser: see formats/scene.md")
}

/// Read and parse a scene file.
pub fn load(path: &std::path::Path) -> crate::Result<Scene> {
    let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
    Ok(parse(&bytes, &path.display().to_string())?)
}
