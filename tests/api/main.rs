//! Integration tests of the library's public API (and of the binary where a topic needs both).
//!
//! One test binary with a module per topic, so that `cargo test` links two integration
//! binaries instead of one per file (each topic's own doc says what it pins).

#[path = "../support/mod.rs"]
mod support;

mod bake;
mod bake_stream;
mod building;
mod cache_format;
mod closure;
mod design_doc;
mod exact;
mod exact_grazing;
mod generate;
mod hierarchical;
mod hierarchy;
mod import;
mod matrix;
mod matrix_estimate;
mod matrix_exact;
mod matrix_hardening;
mod matrix_large;
mod matrix_partial;
mod pv_anchors;
mod pv_exact;
mod pv_input;
mod query;
mod query_hostile;
mod radiosity;
mod scene_format;
mod sweep;
mod target;
mod thermal;
mod thermal_hostile;
mod thermal_scene;
mod view2d_files;
mod zero_thickness;
