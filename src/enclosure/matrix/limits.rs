//! How large a matrix penumbra computes: it holds F, its estimate and the sums of its
//! passes as dense K × K arrays, so a scene of 10^5 surfaces would need some 10^12
//! bytes. It is refused up front, with the figure, rather than aborted by a failed
//! allocation.

use super::MatrixError;

/// The most surfaces (after `combine=` on the sampled path) a matrix is computed for:
/// about 19 GB of dense arrays at [`WORKING_BYTES_PER_ENTRY`].
pub const MAX_SURFACES: usize = 16384;

/// Bytes of the dense arrays the computation holds per entry of the K × K matrix:
/// F and its estimate (16), the three sums of the sampled path's total and of each
/// chunk in flight (24 each), each worker's sweep scratch (20); about 70 on two
/// threads, as measured (1.09 GB at K = 4000).
pub const WORKING_BYTES_PER_ENTRY: u64 = 70;

/// Refuse `k` surfaces above [`MAX_SURFACES`], saying what a dense matrix would take.
pub(super) fn check_dense(k: usize) -> Result<(), MatrixError> {
    if k <= MAX_SURFACES {
        return Ok(());
    }
    let entries = (k as u64).saturating_mul(k as u64);
    Err(MatrixError::TooManySurfaces {
        surfaces: k,
        f_bytes: entries.saturating_mul(8),
        working_bytes: entries.saturating_mul(WORKING_BYTES_PER_ENTRY),
        limit: MAX_SURFACES,
    })
}

/// `bytes` in GB (10^9), for messages.
pub(super) fn gb(bytes: &u64) -> String {
    format!("{:.1} GB", *bytes as f64 / 1e9)
}

/// Seconds as a short duration for messages: `42 s`, `7.5 min`, `3.2 h`.
pub(super) fn duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 3600.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}
