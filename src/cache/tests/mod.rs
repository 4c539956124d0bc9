//! Tests of the cache that need its internals (the synthetic caches of
//! `cache::synthetic`); the public surface and the format's positive rules are tested
//! in tests/api/cache_format.rs and tests/api/bake_stream.rs.

mod format;
mod hostile;
