//! What a caller hears while a long computation runs (a bake, a batch of queries, a
//! matrix, a hierarchical solve): [`Progress`], given in the computation's options.

/// A callback told `(done, total)` now and then, from worker threads, while a long
/// computation runs; the default tells no one. The units of `done` and `total` are the
/// computation's own (θ samples and table rows of a bake, answers of a batch, chunks of
/// directions of a matrix); a computation in passes counts each pass from 0 again.
///
/// It never changes a result: two options that differ only in their progress compare
/// equal.
#[derive(Clone, Copy, Default)]
pub struct Progress<'a>(Option<&'a (dyn Fn(u64, u64) + Sync)>);

impl<'a> Progress<'a> {
    /// Tell `report(done, total)`.
    pub fn new(report: &'a (dyn Fn(u64, u64) + Sync)) -> Self {
        Progress(Some(report))
    }

    /// Tell the callback, if there is one.
    pub fn report(&self, done: u64, total: u64) {
        if let Some(f) = self.0 {
            f(done, total);
        }
    }
}

impl<'a, F: Fn(u64, u64) + Sync> From<&'a F> for Progress<'a> {
    fn from(report: &'a F) -> Self {
        Progress(Some(report))
    }
}

impl std::fmt::Debug for Progress<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Progress(..)"
        } else {
            "Progress(none)"
        })
    }
}

impl PartialEq for Progress<'_> {
    /// Always equal: progress is not part of what is computed.
    fn eq(&self, _: &Self) -> bool {
        true
    }
}
