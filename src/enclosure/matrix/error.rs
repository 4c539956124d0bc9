//! Why a matrix cannot be computed.

/// Why a matrix cannot be computed; each message says how to fix the input. Messages
/// number surfaces and occluders from 1, in the order given (the scene format's default
/// names `surfaceN` count the same way); the fields hold 0-based indices.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MatrixError {
    /// The scene has no surface. Mark segments as surfaces in the scene file (`name=`,
    /// `reflectance=`, ...; see formats/scene.md).
    #[error("the scene has no surface: mark at least one segment as a surface")]
    NoSurfaces,

    /// A surface or occluder is not a segment a scene may hold (a coordinate not
    /// finite or beyond the scene format's cap, or zero length). Fix the segment.
    #[error("{what} {} ({name}): {fault}", .index + 1)]
    InvalidSegment {
        /// `surface` or `occluder`.
        what: &'static str,
        /// 0-based index in the list of surfaces, or of occluders (the message counts
        /// from 1).
        index: usize,
        /// The surface's name (empty for an occluder).
        name: String,
        /// The rule of the scene format it breaks.
        fault: crate::scene::SegmentFault,
    },

    /// A surface refers to a segment the scene does not hold. Fix the surface.
    #[error("{what} {} ({name}): {problem}", .index + 1)]
    BadSegment {
        /// `surface` or `occluder`.
        what: &'static str,
        /// 0-based index in the list of surfaces, or of occluders (the message counts
        /// from 1).
        index: usize,
        /// The surface's name (empty for an occluder).
        name: String,
        /// What is wrong with the segment.
        problem: &'static str,
    },

    /// A transmittance outside [0, 1] (or NaN). Use 0 for opaque, 1 for transparent.
    #[error("occluder {}: transmittance {t} is outside [0, 1]", .index + 1)]
    BadTransmittance {
        /// 0-based index in the list of occluders (the message counts from 1).
        index: usize,
        /// The transmittance given.
        t: f64,
    },

    /// `max_error` must be a positive finite number, e.g. 1e-5.
    #[error("max_error {0} must be a positive finite number (e.g. 1e-5)")]
    BadMaxError(f64),

    /// The fast path did not reach `max_error` within `MAX_DIRECTIONS`. Ask for a
    /// larger error, or use the exact option on a small scene.
    #[error(
        "max_error {requested:e} not reached with {directions} directions (worst estimate \
         {reached:e}); ask for a larger --max-error"
    )]
    NotConverged {
        /// The `max_error` asked for.
        requested: f64,
        /// The worst error estimate of any entry at the last pass.
        reached: f64,
        /// θ-samples of the last pass (at most `MAX_DIRECTIONS`).
        directions: usize,
    },

    /// The exact sweep would follow too many swaps, or is predicted to run for more
    /// than [`MAX_EXACT_CPU_S`](super::MAX_EXACT_CPU_S) of one core (crossing clutter:
    /// every crossing is an end, and every pair of ends swaps once). Use the sampled path
    /// with a `max_error` instead.
    #[error(
        "exact mode would follow {0}, beyond the limit of {limit}: use --max-error instead \
         (the sampled path)",
        limit = super::limits::duration(super::MAX_EXACT_CPU_S)
    )]
    ExactTooLarge(super::ExactCost),

    /// Closure was requested on a scene that is not a closed enclosure, or that has
    /// absorbing occluders inside (rows then do not sum to 1). Use reciprocity instead.
    #[error("closure needs a closed enclosure with nothing inside: {0}; use reciprocity instead")]
    ClosureNotApplicable(&'static str),

    /// The scene has more surfaces than a dense K × K matrix may hold
    /// ([`MAX_SURFACES`](super::MAX_SURFACES)). Combine surfaces into fewer unions
    /// (`combine=`, which the sampled path accumulates directly), or split the scene.
    #[error(
        "{surfaces} surfaces: penumbra holds the view-factor matrix dense, and a dense \
         {surfaces} x {surfaces} matrix needs {f_bytes} bytes ({}) for F alone, about {} \
         with the computation's working arrays; the limit is {limit} surfaces: combine= \
         surfaces into fewer unions, or split the scene",
        super::limits::gb(f_bytes),
        super::limits::gb(working_bytes)
    )]
    TooManySurfaces {
        /// Surfaces (after combining, on the sampled path) in the request.
        surfaces: usize,
        /// `8 K²`: the bytes of F alone.
        f_bytes: u64,
        /// The bytes of the computation's dense arrays, about
        /// [`WORKING_BYTES_PER_ENTRY`](super::WORKING_BYTES_PER_ENTRY) per entry.
        working_bytes: u64,
        /// [`MAX_SURFACES`](super::MAX_SURFACES).
        limit: usize,
    },

    /// Closure would rescale a row that is further from 1 than its error estimate allows:
    /// the scene is not the closed enclosure it claims to be (a gap, a surface facing
    /// out, light absorbed by something that is not a surface). Fix the geometry, or
    /// use reciprocity instead.
    #[error(
        "closure: surface {name}'s row sums to {sum}, further from 1 than its error \
         estimate allows ({allowed:e}): the scene is not closed (a gap, or a surface \
         facing out?); fix the geometry or use reciprocity instead"
    )]
    ClosureRowFar {
        /// The surface's name.
        name: String,
        /// Its raw row sum.
        sum: f64,
        /// What its estimate allows ([`Matrix::row_allowance`](super::Matrix::row_allowance)).
        allowed: f64,
    },

    /// Closure cannot scale a row that is 0: the surface sees nothing.
    #[error("closure: surface {0} sees no other surface (its row is 0); check its front side")]
    ClosureZeroRow(String),

    /// A range of directions for a partial matrix outside [0, π) or empty. Give
    /// `0 ≤ lo < hi ≤ π`.
    #[error(
        "theta range [{lo}, {hi}): give 0 <= lo < hi <= pi (3.141592653589793), the \
         half-turn the exact sweep covers"
    )]
    BadThetaRange {
        /// The range's start.
        lo: f64,
        /// The range's end.
        hi: f64,
    },

    /// A partial matrix of another scene (its fingerprint or its surfaces differ).
    #[error(
        "a partial matrix was computed on another scene (its fingerprint differs): add \
         partials only onto the scene they were computed on"
    )]
    PartialOfAnotherScene,

    /// Partials to merge that do not follow each other.
    #[error("partials do not follow each other: one ends at {end}, the next starts at {start}")]
    PartialsNotAdjacent {
        /// Where the first ends.
        end: f64,
        /// Where the second starts.
        start: f64,
    },

    /// The partials' ranges do not cover [0, π) exactly once.
    #[error(
        "the partials' ranges do not cover [0, pi) exactly once: covered up to {at}, the \
         next starts at {next} (a gap, or an overlap if it is lower)"
    )]
    PartialsDoNotPartition {
        /// How far the sorted ranges cover [0, π) without a gap.
        at: f64,
        /// The start of the next range (π when the last one ends short of it).
        next: f64,
    },

    /// A partial matrix file that breaks formats/partial.md.
    #[error("byte {offset}: {problem}")]
    BadPartial {
        /// Byte offset of what is wrong.
        offset: usize,
        /// What is wrong with it.
        problem: String,
    },

    /// A surface too short for the sampled path: the rounding of its coordinates alone
    /// makes an error in its F above `max_error`. The exact sweep (`--exact`, or the
    /// default method, which takes it there) keeps the digits of such a surface.
    #[error(
        "surface {} ({name}) is {length:e} long: the sampled path's rounding at the \
         scene's coordinates alone is about {rounding:e} of its view factors, more than \
         max_error {max_error:e} allows; use --exact (the default method takes it here)",
        .index + 1
    )]
    TooShortToSample {
        /// 0-based index among the surfaces.
        index: usize,
        /// The surface's name.
        name: String,
        /// Its length.
        length: f64,
        /// The rounding of its F on the sampled path.
        rounding: f64,
        /// The `max_error` asked for.
        max_error: f64,
    },
}
