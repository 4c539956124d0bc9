//! A bake ready to run, and its two passes.

use super::density;
use super::params::{BakeError, BakeParams};
use super::store::{MemoryStore, ThetaStore};
use super::table::NO_ROW;
use super::tables::{self, RowPath, ThetaOut};
use super::{Baked, Hierarchy};
use crate::scene::Scene;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// Where [`BakePlan::run`] hands the finished table rows, a block at a time.
pub(crate) type TableSink<'a, E> = dyn FnMut(&[f32]) -> Result<(), E> + 'a;

/// A bake ready to run: parameters and scene checked, hierarchy built, table rows
/// numbered. [`BakePlan::write`] then runs it, computing the tables and
/// streaming them to the file a block of rows at a time, in row order, instead of
/// holding them.
pub struct BakePlan {
    /// The parameters of the bake.
    pub params: BakeParams,
    /// blake3 of the scene's bytes, as in [`Baked::scene_hash`].
    pub scene_hash: [u8; 32],
    /// The cluster tree, with the scene's segments in leaf order.
    pub hierarchy: Hierarchy,
    /// `table_row[node]`: row of the node in the tables, [`NO_ROW`] for leaves.
    pub(crate) table_row: Vec<u32>,
    levels: Vec<std::ops::Range<usize>>,
    n_rows: usize,
    path: RowPath,
    block_bytes: usize,
}

/// Input and output bytes of the second pass held at once (per block of rows), before
/// the block goes to the sink: large enough that the serial read and write between
/// blocks is a small part of the pass, small against the bake.
const BLOCK_BYTES: usize = 32 << 20;

impl BakePlan {
    /// Check `params` and `scene`, and build the hierarchy.
    pub fn new(scene: &Scene, params: &BakeParams) -> Result<BakePlan, BakeError> {
        params.validate()?;
        check_segments(scene)?;
        let hierarchy = Hierarchy::build(&scene.segments, &params.hierarchy_params());
        BakePlan::from_hierarchy(hierarchy, scene.hash, params, RowPath::Direct)
    }

    /// A plan for an already built hierarchy, with a chosen row path (the tests compare
    /// both). `scene_hash` is stored as is; the hierarchy's layout is checked, not its
    /// segments (the cache writer checks those).
    pub(crate) fn from_hierarchy(
        hierarchy: Hierarchy,
        scene_hash: [u8; 32],
        params: &BakeParams,
        path: RowPath,
    ) -> Result<BakePlan, BakeError> {
        params.validate()?;
        let levels = tables::levels(&hierarchy).map_err(BakeError::Hierarchy)?;
        let mut table_row = vec![NO_ROW; hierarchy.nodes.len()];
        let mut n_rows = 0usize;
        for (n, nd) in hierarchy.nodes.iter().enumerate() {
            if !nd.is_leaf() {
                table_row[n] = n_rows as u32;
                n_rows += 1;
            }
        }
        let n_theta = params.n_theta as u64;
        let cells = 1u64 << params.k;
        let per = params.table_bytes_per_cluster();
        // Tables, plus the per-θ stats and rows kept for the second pass (in memory
        // or in a file: the bound is the same either way).
        let need = (n_rows as u64).saturating_mul(per + n_theta * (3 + cells) * 4);
        if need > BakeParams::MAX_BAKE_BYTES {
            return Err(BakeError::TooLarge {
                need,
                clusters: n_rows,
                per,
                limit: BakeParams::MAX_BAKE_BYTES,
            });
        }
        Ok(BakePlan {
            params: *params,
            scene_hash,
            hierarchy,
            table_row,
            levels,
            n_rows,
            path,
            block_bytes: BLOCK_BYTES,
        })
    }

    /// Hold about `bytes` of second-pass input and output at once instead of the
    /// default 32 MiB (at least one row is always held). For tests: the tables do not
    /// depend on it, which small blocks check at every block boundary.
    #[cfg(test)]
    pub(crate) fn with_block_bytes(mut self, bytes: usize) -> BakePlan {
        self.block_bytes = bytes;
        self
    }

    /// Table rows: one per internal node.
    pub fn table_rows(&self) -> usize {
        self.n_rows
    }

    /// `f32` values of one table row: `kinds × n_theta`.
    pub fn row_len(&self) -> usize {
        self.params.table_kinds() * self.params.n_theta as usize
    }

    pub(crate) fn cells(&self) -> usize {
        1usize << self.params.k
    }

    /// The store for this plan's per-θ results in `file`, from byte `base` on.
    #[cfg(unix)]
    pub(crate) fn file_store<'a>(
        &self,
        file: &'a std::fs::File,
        base: u64,
    ) -> super::FileStore<'a> {
        super::FileStore::new(
            file,
            base,
            self.params.n_theta as usize,
            self.table_rows(),
            self.cells(),
        )
    }

    /// Bytes the per-θ results of this plan take while it runs (past the end of the
    /// cache's temporary file when streamed by [`BakePlan::write`]).
    pub fn store_bytes(&self) -> u64 {
        self.params.n_theta as u64 * (self.n_rows * (3 + self.cells()) * 4) as u64
    }

    /// Run both passes: the first leaves its results in `store`, the second reads them
    /// back a block of rows at a time and calls `sink` with the finished table rows of
    /// each block, in row order (layout of [`Baked::tables`]). The values are the same
    /// whatever the store, the block size and the thread count.
    pub(crate) fn run<S: ThetaStore>(
        &self,
        store: &S,
        progress: &(dyn Fn(u64, u64) + Sync),
        sink: &mut TableSink<'_, S::Error>,
    ) -> Result<(), S::Error> {
        let total = (self.params.n_theta as usize + self.n_rows) as u64;
        let done = AtomicU64::new(0);
        let tick = |by: u64| {
            let d = done.fetch_add(by, Ordering::Relaxed) + by;
            progress(d, total);
        };
        progress(0, total);
        self.theta_samples_pass(store, &tick)?;
        self.row_pass(store, &tick, sink)
    }

    /// The first pass: every θ sample in parallel, each result put in `store`.
    fn theta_samples_pass<S: ThetaStore>(
        &self,
        store: &S,
        tick: &(dyn Fn(u64) + Sync),
    ) -> Result<(), S::Error> {
        let pass = tables::PassParams {
            n_theta: self.params.n_theta as usize,
            #[cfg(test)]
            n_r: self.params.n_r as usize,
            k: self.params.k,
            fixed: density::Fixed::for_scene(&self.hierarchy.segments, self.params.density_cap),
            path: self.path,
        };
        (0..pass.n_theta)
            .into_par_iter()
            // One scratch per rayon split, reused across its θ samples: results never
            // depend on which scratch a θ gets (each pass clears what it uses).
            .try_for_each_init(tables::Scratch::default, |scratch, i| {
                // Called before the work too: a caller may unwind from its callback to
                // abandon the bake (the Python binding's Ctrl-C), and no queued θ then runs.
                tick(0);
                let out: ThetaOut = tables::theta_pass(
                    &self.hierarchy,
                    &self.levels,
                    &self.table_row,
                    self.n_rows,
                    i,
                    &pass,
                    scratch,
                );
                store.put(i, out)?;
                tick(1);
                Ok(())
            })
    }

    /// The second pass: R1 and the final layout of every row, a block of rows at a
    /// time read back from `store`, each block handed to `sink`.
    fn row_pass<S: ThetaStore>(
        &self,
        store: &S,
        tick: &(dyn Fn(u64) + Sync),
        sink: &mut TableSink<'_, S::Error>,
    ) -> Result<(), S::Error> {
        let hierarchy = &self.hierarchy;
        let n_rows = self.n_rows;
        let cells = self.cells();
        // Rows of internal nodes in node order: `internal[row]` is the node.
        let internal: Vec<usize> = (0..hierarchy.nodes.len())
            .filter(|&n| self.table_row[n] != NO_ROW)
            .collect();
        let row_len = self.row_len();
        let per_row = (row_len + self.params.n_theta as usize * (3 + cells)) * 4;
        let block_rows = (self.block_bytes / per_row.max(1)).clamp(1, n_rows.max(1));
        // Progress is reported per chunk of rows, not per row, to keep the callback cheap.
        let chunk_rows = (n_rows / 256).clamp(1, block_rows);
        let mut out = Vec::new();
        for first_row in (0..n_rows).step_by(block_rows) {
            let end_row = (first_row + block_rows).min(n_rows);
            let inputs = store.get(first_row..end_row)?;
            out.clear();
            out.resize((end_row - first_row) * row_len, 0.0f32);
            out.par_chunks_mut(row_len * chunk_rows)
                .enumerate()
                .for_each(|(c, chunk)| {
                    tick(0);
                    for (j, row_chunk) in chunk.chunks_mut(row_len).enumerate() {
                        let local = c * chunk_rows + j;
                        let node = internal[first_row + local];
                        let half_diagonal = 0.5 * hierarchy.nodes[node].bbox.size().length();
                        tables::assemble_row(
                            row_chunk,
                            local,
                            &inputs,
                            half_diagonal,
                            self.params.r1_scales as usize,
                            cells,
                        );
                    }
                    tick((chunk.len() / row_len) as u64);
                });
            drop(inputs);
            sink(&out)?;
        }
        Ok(())
    }

    /// Both passes in memory: the [`Baked`] value with all its tables, `progress`
    /// hearing one unit per θ sample of the first pass, then one per table row of the
    /// second ([`Scene::bake`] without progress; [`BakePlan::write`] streams the cache
    /// to its file instead).
    pub fn bake(self, progress: crate::progress::Progress) -> Result<Baked, BakeError> {
        self.bake_in_memory(&|done, total| progress.report(done, total))
    }

    /// [`BakePlan::bake`] with the callback itself.
    pub(crate) fn bake_in_memory(
        self,
        progress: &(dyn Fn(u64, u64) + Sync),
    ) -> Result<Baked, BakeError> {
        let store = MemoryStore::new(self.params.n_theta as usize, self.cells());
        let mut tables_out = Vec::with_capacity(self.n_rows * self.row_len());
        let result = self.run(&store, progress, &mut |block| {
            tables_out.extend_from_slice(block);
            Ok(())
        });
        match result {
            Ok(()) => {}
            Err(never) => match never {},
        }
        Ok(Baked {
            params: self.params,
            scene_hash: self.scene_hash,
            hierarchy: self.hierarchy,
            table_row: self.table_row,
            tables: tables_out,
        })
    }
}

fn check_segments(scene: &Scene) -> Result<(), BakeError> {
    if u32::try_from(scene.segments.len()).is_err() {
        return Err(BakeError::TooManySegments(scene.segments.len()));
    }
    for (index, s) in scene.segments.iter().enumerate() {
        let (a, b) = (s.seg.a, s.seg.b);
        let what = if !(a.is_finite() && b.is_finite()) {
            Some(format!(
                "coordinates ({}, {}) - ({}, {}) must be finite numbers",
                a.x, a.y, b.x, b.y
            ))
        } else if a == b {
            Some(format!(
                "its two ends are the same point ({}, {}): a segment needs a length",
                a.x, a.y
            ))
        } else if !(s.t >= 0.0 && s.t <= 1.0) {
            Some(format!(
                "transmittance {} must be in [0, 1] (0 = opaque)",
                s.t
            ))
        } else {
            None
        };
        if let Some(what) = what {
            return Err(BakeError::Segment { index, what });
        }
    }
    // Box diagonals must be finite numbers (they set every cluster's grid).
    let mut bbox = crate::geometry::Aabb::EMPTY;
    for (index, s) in scene.segments.iter().enumerate() {
        bbox = bbox.union(&crate::geometry::Aabb::from_segment(&s.seg));
        if !bbox.size().length().is_finite() {
            return Err(BakeError::Segment {
                index,
                what: "its coordinates make the scene so large that distances overflow: rescale the scene".into(),
            });
        }
    }
    Ok(())
}
