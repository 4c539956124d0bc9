//! Exact form factors (DESIGN.md §2).
