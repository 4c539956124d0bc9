//! Exact visibility between two segments: the request's geometry, the occluder pieces,
//! the kinetic sweep and per-direction evaluation (docs/design.md §5.2).

pub mod exact;
pub mod perdir;
