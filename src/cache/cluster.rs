//! A cluster of the stored hierarchy as a query sees it: its box, its children, its
//! segments and its θ-tables, each through the checked accessors, so that the query
//! never reads a record field, a table row or a table kind itself.

use std::ops::Range;

use super::error::CacheError;
use super::format::{NodeRecord, SegmentRecord};
use super::reader::Cache;
use crate::bake::table;
use crate::geometry::DVec2;
use crate::scene::SceneSegment;

/// Cluster (node) `index` of a cache, its record checked when it is read.
pub struct Cluster<'a, D: AsRef<[u8]>> {
    cache: &'a Cache<D>,
    record: &'a NodeRecord,
}

// Derived impls would require `D: Copy`; the view only holds references.
impl<D: AsRef<[u8]>> Clone for Cluster<'_, D> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<D: AsRef<[u8]>> Copy for Cluster<'_, D> {}

/// Stored segment `index`, checked ([`SceneSegment::try_from`]).
fn checked(r: &SegmentRecord, index: u64) -> Result<SceneSegment, CacheError> {
    SceneSegment::try_from(r).map_err(|fault| CacheError::DamagedSegment { index, fault })
}

impl<D: AsRef<[u8]>> Cache<D> {
    /// Every stored segment, in stored order, checked as [`Cluster::segments`] checks
    /// them.
    pub(crate) fn scene_segments(
        &self,
    ) -> impl Iterator<Item = Result<SceneSegment, CacheError>> + '_ {
        (0..self.segment_count()).map(|i| checked(self.segment(i as usize)?, i))
    }

    /// Cluster `i` (node `i`, root 0), with every index its record holds checked.
    pub fn cluster(&self, i: usize) -> Result<Cluster<'_, D>, CacheError> {
        Ok(Cluster {
            cache: self,
            record: self.node(i)?,
        })
    }
}

impl<'a, D: AsRef<[u8]>> Cluster<'a, D> {
    /// A leaf: its segments enter a query exactly, and it has no tables.
    pub fn is_leaf(&self) -> bool {
        self.record.is_leaf()
    }

    /// The node indices of its children (none for a leaf), in stored order.
    pub fn children(&self) -> Range<usize> {
        let c = self.record.children();
        c.start as usize..c.end as usize
    }

    /// The corners of its box, world coordinates (the empty box when it holds no
    /// segments).
    pub fn bounds(&self) -> (DVec2, DVec2) {
        (
            DVec2::from_array(self.record.min),
            DVec2::from_array(self.record.max),
        )
    }

    /// The index of its first segment; its segments are the next
    /// [`segments`](Cluster::segments)`().len()`.
    pub fn first_segment(&self) -> u64 {
        self.record.seg_start as u64
    }

    /// The depth of the cluster in the tree (the root is at 0).
    pub fn depth(&self) -> u32 {
        self.record.depth
    }

    /// Its segments (for an internal node, those of its whole subtree), in stored
    /// order, each checked as a scene's segment must be: a damaged record is
    /// [`CacheError::DamagedSegment`], never a silently misread segment.
    pub fn segments(
        &self,
    ) -> Result<impl ExactSizeIterator<Item = Result<SceneSegment, CacheError>> + 'a, CacheError>
    {
        let first = self.first_segment();
        Ok(self
            .cache
            .segments(self.record)?
            .iter()
            .enumerate()
            .map(move |(k, r)| checked(r, first + k as u64)))
    }

    /// τ̄(θ), the mean transmittance over the box's lines: what stands in for the
    /// cluster when it is approximated. An error for a leaf.
    pub fn tau_bar(&self) -> Result<&'a [f32], CacheError> {
        self.cache.node_table(self.record, table::TAU_BAR)
    }

    /// R1(θ) of the filtered density at Δθ scale `scale` (Δθ = 2^scale π / n_theta).
    pub fn r1(&self, scale: usize) -> Result<&'a [f32], CacheError> {
        self.cache
            .node_table(self.record, table::R1_FIRST.saturating_add(scale))
    }

    /// R2(θ) of the filtered density (the paper's criterion Γ).
    pub fn r2_filtered(&self) -> Result<&'a [f32], CacheError> {
        self.cache.node_table(self.record, table::R2_FILTERED)
    }

    /// R2(θ) of the unfiltered density (the worst-case error bound).
    pub fn r2_exact(&self) -> Result<&'a [f32], CacheError> {
        self.cache.node_table(self.record, table::R2_EXACT)
    }
}
