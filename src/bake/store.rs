//! Where the first pass of a bake leaves its per-θ results for the second.

use super::tables::ThetaOut;

/// Where the first pass leaves its per-θ results until the second pass reads them back,
/// a block of table rows at a time. Those results are larger than the tables (a 10^6
/// segment cloud: 500 MB against 410 MB), and the second pass needs every θ of a row
/// before it can finish that row, so a bake that must not hold them in memory puts them
/// in a file ([`FileStore`]).
pub(crate) trait ThetaStore: Sync {
    /// What a failed `put` or `get` reports (I/O for a file).
    type Error: Send;
    /// Keep the results of θ sample `theta` (called once per sample, from any thread).
    fn put(&self, theta: usize, out: ThetaOut) -> Result<(), Self::Error>;
    /// The results of every θ sample, in θ order, for the table rows `rows` only.
    fn get(&self, rows: std::ops::Range<usize>) -> Result<Vec<ThetaOut>, Self::Error>;
}

/// [`ThetaStore`] in memory.
pub(crate) struct MemoryStore {
    slots: std::sync::Mutex<Vec<Option<ThetaOut>>>,
    cells: usize,
}

impl MemoryStore {
    /// Room for `n_theta` samples of rows of `cells` filtered values.
    pub(crate) fn new(n_theta: usize, cells: usize) -> Self {
        MemoryStore {
            slots: std::sync::Mutex::new((0..n_theta).map(|_| None).collect()),
            cells,
        }
    }
}

impl ThetaStore for MemoryStore {
    type Error = std::convert::Infallible;
    fn put(&self, theta: usize, out: ThetaOut) -> Result<(), Self::Error> {
        // A poisoned lock only means another θ pass panicked; the data is still whole.
        let mut slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(slot) = slots.get_mut(theta) {
            *slot = Some(out);
        }
        Ok(())
    }
    fn get(&self, rows: std::ops::Range<usize>) -> Result<Vec<ThetaOut>, Self::Error> {
        let slots = self.slots.lock().unwrap_or_else(|e| e.into_inner());
        let c = self.cells;
        let cell_range = rows.start.saturating_mul(c)..rows.end.saturating_mul(c);
        // A sample not yet stored, or rows beyond those stored, read as zeros: `run`
        // never asks for either, and a caller's mistake must not panic.
        Ok(slots
            .iter()
            .map(|s| {
                let stats = s.as_ref().and_then(|t| t.stats.get(rows.clone()));
                let cells = s.as_ref().and_then(|t| t.rows.get(cell_range.clone()));
                ThetaOut {
                    stats: stats.map_or_else(|| vec![[0.0; 3]; rows.len()], <[_]>::to_vec),
                    rows: cells.map_or_else(|| vec![0.0; cell_range.len()], <[_]>::to_vec),
                }
            })
            .collect())
    }
}

/// [`ThetaStore`] in a file, from byte `base` on: θ sample `i` is one block of
/// `n_rows × (3 + cells)` little-endian `f32` (the stats of every row, then the
/// filtered rows), at `base + i × block`. Positional reads and writes, so the θ passes
/// write in any order without a lock and the bytes do not depend on that order.
#[cfg(unix)]
pub(crate) struct FileStore<'a> {
    file: &'a std::fs::File,
    base: u64,
    n_theta: usize,
    n_rows: usize,
    cells: usize,
}

#[cfg(unix)]
impl<'a> FileStore<'a> {
    /// The store for `n_rows` table rows of `n_theta` values, with `cells` density
    /// cells a row, in `file` from byte `base` on ([`super::BakePlan::file_store`]).
    pub(crate) fn new(
        file: &'a std::fs::File,
        base: u64,
        n_theta: usize,
        n_rows: usize,
        cells: usize,
    ) -> Self {
        FileStore {
            file,
            base,
            n_theta,
            n_rows,
            cells,
        }
    }
    fn block(&self) -> u64 {
        (self.n_rows * (3 + self.cells) * 4) as u64
    }
}

#[cfg(unix)]
impl ThetaStore for FileStore<'_> {
    type Error = std::io::Error;
    fn put(&self, theta: usize, out: ThetaOut) -> Result<(), Self::Error> {
        use std::os::unix::fs::FileExt;
        let mut bytes = Vec::with_capacity(self.block() as usize);
        for v in out.stats.iter().flatten().chain(&out.rows) {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
        self.file
            .write_all_at(&bytes, self.base + theta as u64 * self.block())
    }
    fn get(&self, rows: std::ops::Range<usize>) -> Result<Vec<ThetaOut>, Self::Error> {
        use std::os::unix::fs::FileExt;
        let (c, m) = (self.cells, rows.len());
        let mut buf = vec![0u8; m * c.max(3) * 4];
        let f32s = |b: &[u8]| -> Vec<f32> {
            b.chunks_exact(4)
                .map(|q| f32::from_le_bytes([q[0], q[1], q[2], q[3]]))
                .collect()
        };
        (0..self.n_theta)
            .map(|i| {
                let at = self.base + i as u64 * self.block();
                let stats_buf = &mut buf[..m * 12];
                self.file
                    .read_exact_at(stats_buf, at + rows.start as u64 * 12)?;
                let flat = f32s(stats_buf);
                let stats = flat.chunks_exact(3).map(|s| [s[0], s[1], s[2]]).collect();
                let rows_buf = &mut buf[..m * c * 4];
                self.file.read_exact_at(
                    rows_buf,
                    at + self.n_rows as u64 * 12 + (rows.start * c * 4) as u64,
                )?;
                Ok(ThetaOut {
                    stats,
                    rows: f32s(rows_buf),
                })
            })
            .collect()
    }
}
