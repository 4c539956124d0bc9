//! The canonical text of a scene (S-WRITE): what [`Scene::to_text`] gives and every
//! in-memory scene is hashed by.

use super::model::{Scene, SceneSegment, Surface};
use super::thermal::Thermal;
use std::collections::HashMap;

/// The version line the canonical writer puts first in a version 2 file.
pub(crate) const VERSION_LINE: &str = "#penumbra-scene 2";

impl Scene {
    /// A scene built in memory (no file): its hash is that of its canonical text.
    pub fn from_segments(segments: Vec<SceneSegment>) -> Self {
        let text = to_text(&segments);
        Scene {
            segments,
            surfaces: Vec::new(),
            enclosure: false,
            thermal: Default::default(),
            hash: *blake3::hash(text.as_bytes()).as_bytes(),
        }
    }

    /// The canonical text of the scene (S-WRITE): version 1 text when it has no surface
    /// and is not an enclosure, version 2 otherwise. Parsing it gives the same segments,
    /// surfaces, enclosure flag and thermal conditions, bit for bit.
    pub fn to_text(&self) -> String {
        thermal_scene_text(
            &self.segments,
            &self.surfaces,
            self.enclosure,
            &self.thermal,
        )
    }
}

/// The canonical text of a list of segments (round-trips exactly: `{:?}` of an f64
/// prints the shortest decimal that parses back to the same value). Version 1 text: no
/// surfaces; see [`Scene::to_text`] for scenes with surfaces.
pub fn to_text(segments: &[SceneSegment]) -> String {
    scene_text(segments, &[], false)
}

/// The canonical text of segments with surfaces (S-WRITE). Without surfaces or
/// enclosure it is exactly [`to_text`]'s version 1 text, so that the hash of an
/// in-memory occluder scene does not depend on which writer made it.
pub(crate) fn scene_text(
    segments: &[SceneSegment],
    surfaces: &[Surface],
    enclosure: bool,
) -> String {
    thermal_scene_text(segments, surfaces, enclosure, &Thermal::default())
}

/// [`scene_text`] with the thermal conditions and the surroundings (S-THERMAL): a
/// surface's `T=` or `q=` after its reflectance, `surroundings=` after the enclosure
/// directive.
pub(crate) fn thermal_scene_text(
    segments: &[SceneSegment],
    surfaces: &[Surface],
    enclosure: bool,
    thermal: &Thermal,
) -> String {
    let mut s = String::new();
    let v2 = !surfaces.is_empty() || enclosure || thermal.surroundings.is_some();
    if v2 {
        s.push_str(VERSION_LINE);
        s.push('\n');
        if enclosure {
            s.push_str("enclosure=1\n");
        }
        if let Some(t) = thermal.surroundings {
            s.push_str(&format!("surroundings={t:?}\n"));
        }
    }

    // Each segment's surface, with its index (for its thermal condition).
    let mut by_segment: HashMap<usize, (usize, &Surface)> = HashMap::new();
    for (k, surface) in surfaces.iter().enumerate() {
        by_segment.entry(surface.segment).or_insert((k, surface));
    }
    for (i, g) in segments.iter().enumerate() {
        let (a, b) = (g.seg.a, g.seg.b);
        s.push_str(&format!("{:?} {:?} {:?} {:?}", a.x, a.y, b.x, b.y));
        if g.t != 0.0 {
            s.push_str(&format!(" {:?}", g.t));
        }
        if let Some(&(k, f)) = by_segment.get(&i) {
            s.push_str(" name=");
            s.push_str(&f.name);
            if f.emission != 0.0 {
                s.push_str(&format!(" emission={:?}", f.emission));
            }
            if f.reflectance != 0.0 {
                s.push_str(&format!(" reflectance={:?}", f.reflectance));
            }
            if let Some(c) = thermal.condition(k) {
                s.push_str(&format!(" {}={:?}", c.key(), c.value()));
            }
            if let Some(target) = f.combine.and_then(|k| surfaces.get(k)) {
                s.push_str(" combine=");
                s.push_str(&target.name);
            }
        }
        s.push('\n');
    }
    s
}
