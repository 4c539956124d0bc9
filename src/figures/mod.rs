//! Figures: a scene drawn as SVG, and the paper's ε experiment with its two plots.

pub mod experiment;
pub mod render;
