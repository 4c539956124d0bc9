//! Deterministic scene generators.
