//! Integration tests of the `penumbra` binary alone: usage, errors, pipes and whole pipelines.
//!
//! One test binary with a module per topic, so that `cargo test` links two integration
//! binaries instead of one per file (each topic's own doc says what it pins).

#[path = "../support/mod.rs"]
mod support;

mod cli_hostile;
mod cli_pipe;
mod cli_query;
mod cli_scene_errors;
mod cli_vs2;
mod hierarchical_cli;
mod matrix_partial;
mod scenes_pipeline;
mod thermal_cli;
