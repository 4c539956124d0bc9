//! Enclosures: every view factor between a scene's surfaces ([`matrix`]), the radiosity
//! on them ([`radiosity`]), their temperatures and heat fluxes ([`thermal`]), and the
//! formats all are written in ([`output`]).

pub mod hierarchical;
pub mod matrix;
pub mod output;
pub mod radiosity;
pub mod thermal;
