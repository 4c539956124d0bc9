//! Owned bytes at a 64-byte-aligned address (formats/cache.md C-BUFFER): the records of
//! a cache are used in place, which a `Vec<u8>` cannot promise to allow.

use std::fmt;
use std::path::Path;

use bytemuck::{Pod, Zeroable};

use super::error::CacheError;
use super::format::SECTION_ALIGN;

/// The alignment [`Cache::from_bytes`](crate::Cache::from_bytes) requires of the buffer it is given.
pub const BUFFER_ALIGN: usize = SECTION_ALIGN as usize;

#[repr(C, align(64))]
#[derive(Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
struct Block([u8; 64]);
const _: () = assert!(std::mem::align_of::<Block>() == BUFFER_ALIGN);
const _: () = assert!(std::mem::size_of::<Block>() == BUFFER_ALIGN);

/// Owned bytes at a 64-byte-aligned address, so that a cache held in memory (not
/// mapped) can be read in place. A `Vec<u8>` has no such guarantee.
#[derive(Clone, PartialEq, Eq)]
pub struct AlignedBytes {
    blocks: Vec<Block>,
    len: usize,
}

impl AlignedBytes {
    /// `len` zero bytes.
    pub fn zeroed(len: usize) -> Self {
        AlignedBytes {
            blocks: vec![Block::zeroed(); len.div_ceil(BUFFER_ALIGN)],
            len,
        }
    }

    /// A 64-byte-aligned copy of `bytes`.
    pub fn from_slice(bytes: &[u8]) -> Self {
        let mut out = AlignedBytes::zeroed(bytes.len());
        out.as_mut_slice().copy_from_slice(bytes);
        out
    }

    /// Read a whole file into aligned memory (an alternative to mapping it).
    pub fn read_file(path: impl AsRef<Path>) -> Result<Self, CacheError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| CacheError::io(path, e))?;
        Ok(AlignedBytes::from_slice(&bytes))
    }

    /// Length in bytes (the padding of the last block not counted).
    pub fn len(&self) -> usize {
        self.len
    }

    /// No bytes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The bytes, writable (the alignment stays: the buffer cannot grow or move).
    pub fn as_mut_slice(&mut self) -> &mut [u8] {
        let len = self.len;
        let all: &mut [u8] = bytemuck::cast_slice_mut(&mut self.blocks);
        // `len <= blocks * 64` by construction.
        all.get_mut(..len).unwrap_or_default()
    }
}

impl AsRef<[u8]> for AlignedBytes {
    fn as_ref(&self) -> &[u8] {
        let all: &[u8] = bytemuck::cast_slice(&self.blocks);
        all.get(..self.len).unwrap_or_default()
    }
}

impl std::ops::Deref for AlignedBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.as_ref()
    }
}

impl From<&[u8]> for AlignedBytes {
    fn from(b: &[u8]) -> Self {
        AlignedBytes::from_slice(b)
    }
}

impl fmt::Debug for AlignedBytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "AlignedBytes({} bytes)", self.len)
    }
}
