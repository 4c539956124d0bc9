//! Enclosures: every view factor between a scene's surfaces, and the radiosity on them.

pub mod matrix;
pub mod radiosity;
