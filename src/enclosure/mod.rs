//! Enclosures: every view factor between a scene's surfaces ([`matrix`]), the radiosity
//! on them ([`radiosity`]), their temperatures and heat fluxes ([`thermal`]), and the
//! formats all are written in ([`output`]).

pub mod hierarchical;
pub mod matrix;
pub mod output;
pub mod radiosity;
pub mod thermal;

/// The default cap, in bytes, on what a dense computation over K surfaces holds (its
/// K x K matrices and the sweep's working memory): 16 GiB. The command line's
/// `--memory-cap` and the Python binding's `memory_cap` start from it; a computation
/// whose need (`matrix::memory_need`, `thermal::memory_need`) is over the cap is refused
/// before any work.
pub const DENSE_MEMORY_CAP: u64 = 16 << 30;

/// Refuses, before any work, a dense computation of `k` surfaces that needs `need` bytes
/// over `cap` (None: [`DENSE_MEMORY_CAP`]): one rule for every front end, which names
/// the computation (`what`, e.g. "thermal solve") and ends the message with its own
/// `advice` (its option's spelling).
#[doc(hidden)]
pub fn check_memory_cap(
    what: &str,
    k: usize,
    need: u64,
    cap: Option<u64>,
    advice: &str,
) -> Result<(), String> {
    let cap = cap.unwrap_or(DENSE_MEMORY_CAP);
    if need > cap {
        return Err(format!(
            "the {what} of {k} surfaces needs at least {need} bytes, over the memory cap of {cap} bytes{advice}"
        ));
    }
    Ok(())
}
