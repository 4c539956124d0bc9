//! The scene model: segments with their transmittance, the surfaces among them, and
//! the bounds every scene segment keeps.

use super::thermal::Thermal;
use crate::geometry::Segment;
use std::fmt;

/// Most segments in one scene (2^26; the hierarchy indexes segments with u32).
pub const MAX_SEGMENTS: usize = 1 << 26;
/// Largest coordinate magnitude accepted: differences, squared lengths and cross
/// products of coordinates then stay finite in f64 (2e150 squared is 4e300).
pub const MAX_ABS_COORDINATE: f64 = 1e150;
/// Longest surface name, in bytes (S-NAME).
pub(crate) const MAX_NAME_BYTES: usize = 256;
/// The file name that errors of [`Scene::from_parts`] carry.
pub(crate) const IN_MEMORY: &str = "<in-memory scene>";

/// One segment of a scene with its transmittance `t` in [0, 1] (0 = opaque).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneSegment {
    /// The segment, in scene units.
    pub seg: Segment,
    /// Transmittance in [0, 1]: 0 is opaque, 1 lets all light through.
    pub t: f64,
}

impl SceneSegment {
    /// An opaque scene segment (`t = 0`).
    pub fn opaque(seg: Segment) -> Self {
        SceneSegment { seg, t: 0.0 }
    }
}

/// Why a segment cannot be a scene segment: the one rule of validity that the scene
/// reader, the View2D reader and every other door for segments share.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentFault {
    /// A coordinate is infinite or NaN.
    NotFinite,
    /// A coordinate's magnitude exceeds [`MAX_ABS_COORDINATE`].
    CoordinateTooLarge,
    /// The transmittance is outside [0, 1] (or NaN).
    Transmittance,
    /// Both ends are the same point.
    ZeroLength,
}

impl fmt::Display for SegmentFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SegmentFault::NotFinite => write!(f, "a coordinate is not finite"),
            SegmentFault::CoordinateTooLarge => write!(
                f,
                "a coordinate is beyond the coordinate limit of ±{MAX_ABS_COORDINATE:e}"
            ),
            SegmentFault::Transmittance => write!(f, "the transmittance is outside [0, 1]"),
            SegmentFault::ZeroLength => write!(f, "zero-length segment"),
        }
    }
}

/// The geometric part of [`SceneSegment::check`]: finite coordinates within
/// [`MAX_ABS_COORDINATE`], then a non-zero length.
pub(crate) fn check_segment(seg: &Segment) -> Result<(), SegmentFault> {
    let coordinates = [seg.a.x, seg.a.y, seg.b.x, seg.b.y];
    if !coordinates.iter().all(|v| v.is_finite()) {
        return Err(SegmentFault::NotFinite);
    }
    if coordinates.iter().any(|v| v.abs() > MAX_ABS_COORDINATE) {
        return Err(SegmentFault::CoordinateTooLarge);
    }
    if seg.a == seg.b {
        return Err(SegmentFault::ZeroLength);
    }
    Ok(())
}

impl SceneSegment {
    /// Whether the segment can be in a scene, and if not the first rule it breaks, in
    /// the order a scene line is checked: its coordinates, its transmittance, its length.
    pub fn check(&self) -> Result<(), SegmentFault> {
        let geometry = check_segment(&self.seg);
        if let Err(fault) = geometry {
            if fault != SegmentFault::ZeroLength {
                return Err(fault);
            }
        }
        if !(0.0..=1.0).contains(&self.t) {
            return Err(SegmentFault::Transmittance);
        }
        geometry
    }
}

/// A named surface of an enclosure: a scene segment whose front side emits and
/// receives. Every surface also occludes the others (it stays in `Scene::segments`).
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Index of the surface's segment in `Scene::segments`.
    pub segment: usize,
    /// The surface's name (unique in a scene; surfaces without `name=` get one).
    pub name: String,
    /// Emitted flux per unit length, `E >= 0`.
    pub emission: f64,
    /// Diffuse reflectance, `0 <= R < 1`.
    pub reflectance: f64,
    /// Index (into `Scene::surfaces`) of an earlier surface into which this one is
    /// combined: the two are reported as one surface.
    pub combine: Option<usize>,
}

impl Surface {
    /// The name a surface without `name=` gets: `surface` and its 1-based number among
    /// the scene's surfaces (S-NAME).
    pub fn default_name(number: usize) -> String {
        format!("surface{number}")
    }

    /// Whether the surface, number `index` of `scene.surfaces`, can be solved on, and if
    /// not the first rule it breaks: the rules of formats/scene.md §8 that a scene read
    /// from a file always keeps, checked again for a scene built from its public fields
    /// (its segment is in the scene and opaque, `0 <= ρ < 1`, `E >= 0` finite, `E × L`
    /// finite, `combine` names an earlier surface that is not itself combined). Whether
    /// its segment's coordinates are valid is [`SceneSegment::check`]'s question.
    pub fn check(&self, index: usize, scene: &Scene) -> Result<(), SurfaceFault> {
        let Some(seg) = scene.segments.get(self.segment) else {
            return Err(SurfaceFault::NoSegment {
                segment: self.segment,
                segments: scene.segments.len(),
            });
        };
        if seg.t != 0.0 {
            return Err(SurfaceFault::NotOpaque(seg.t));
        }
        if !(self.reflectance >= 0.0 && self.reflectance < 1.0) {
            return Err(SurfaceFault::Reflectance(self.reflectance));
        }
        if !(self.emission >= 0.0 && self.emission.is_finite()) {
            return Err(SurfaceFault::Emission(self.emission));
        }
        let length = seg.seg.length();
        if !(length * self.emission).is_finite() {
            return Err(SurfaceFault::FluxOverflow {
                emission: self.emission,
                length,
            });
        }
        if let Some(into) = self.combine {
            match scene.surfaces.get(into) {
                Some(target) if into < index => {
                    if let Some(root) = target.combine {
                        return Err(SurfaceFault::CombineChain { into, root });
                    }
                }
                _ => {
                    return Err(SurfaceFault::Combine {
                        into,
                        surfaces: scene.surfaces.len(),
                    })
                }
            }
        }
        Ok(())
    }
}

/// Why a surface cannot be solved on ([`Surface::check`]). Indices are 0-based; the
/// messages number surfaces and segments from 1, as the file's default names do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SurfaceFault {
    /// `segment` is not an index of the scene's `segments`.
    NoSegment {
        /// The index given.
        segment: usize,
        /// How many segments the scene has.
        segments: usize,
    },
    /// The surface's segment lets light through (S-OPAQUE): a surface is opaque.
    NotOpaque(f64),
    /// The reflectance is outside [0, 1).
    Reflectance(f64),
    /// The emission is negative, infinite or NaN.
    Emission(f64),
    /// `emission × length` overflows f64 (S-FLUX).
    FluxOverflow {
        /// The emission.
        emission: f64,
        /// The segment's length.
        length: f64,
    },
    /// `combine` is not the index of an earlier surface (S-COMBINE).
    Combine {
        /// The index given.
        into: usize,
        /// How many surfaces the scene has.
        surfaces: usize,
    },
    /// `combine` names a surface that is itself combined into a third (S-COMBINE).
    CombineChain {
        /// The index given.
        into: usize,
        /// The surface it is combined into, which to name instead.
        root: usize,
    },
}

impl fmt::Display for SurfaceFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            SurfaceFault::NoSegment { segment, segments } => write!(
                f,
                "its segment index {segment} is not in the scene (it has {segments} segments, indexed from 0)"
            ),
            SurfaceFault::NotOpaque(t) => {
                write!(f, "its segment has transmittance {t}; a surface must be opaque (t = 0)")
            }
            SurfaceFault::Reflectance(r) => write!(f, "reflectance {r} must be in [0, 1)"),
            SurfaceFault::Emission(e) => write!(f, "emission {e} must be a finite number >= 0"),
            SurfaceFault::FluxOverflow { emission, length } => write!(
                f,
                "emission {emission:e} × length {length:e} overflows f64; scale the emission or the lengths down"
            ),
            SurfaceFault::Combine { into, surfaces } => write!(
                f,
                "combine index {into} is not an earlier surface (the scene has {surfaces} surfaces, indexed from 0)"
            ),
            SurfaceFault::CombineChain { into, root } => write!(
                f,
                "combined into surface {}, which is itself combined into surface {}: combine into surface {} instead",
                into + 1,
                root + 1,
                root + 1
            ),
        }
    }
}

/// A parsed scene: its segments, the surfaces among them, and the hash of its file.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Every segment in file order, occluders and surfaces alike.
    pub segments: Vec<SceneSegment>,
    /// The segments that are surfaces, in file order (empty for a plain occluder scene).
    pub surfaces: Vec<Surface>,
    /// The surfaces form a closed enclosure (row sums of F are 1 in exact arithmetic).
    pub enclosure: bool,
    /// The surfaces' thermal conditions and the surroundings' temperature, as the file
    /// gave them (formats/scene.md §11; empty for a file without them).
    pub thermal: Thermal,
    /// blake3 of the scene file's bytes, exactly as read.
    pub hash: [u8; 32],
}
