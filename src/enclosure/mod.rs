//! Enclosures: every view factor between a scene's surfaces ([`matrix`]), the radiosity
//! on them ([`radiosity`]), and the formats both are written in ([`output`]).

pub mod hierarchical;
pub mod matrix;
pub mod output;
pub mod radiosity;
