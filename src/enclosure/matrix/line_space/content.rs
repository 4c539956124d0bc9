//! The pieces a slab's lines cross, held in the slab itself while they are few.
//!
//! Every swap rewrites one slab's pieces (drops those ending at the two ends, adds
//! those that now cross it): on 40 walls × 1000 occluders a slab crosses 5.6 pieces on
//! average and 19 at most, so a list of its own on the heap cost a pointer chase per
//! swap and the allocator's calls as it grew (about a sixth of the sweep). Up to
//! [`INLINE`] pieces stay in the slab's record; more spill to a vector.

/// Pieces held in place.
const INLINE: usize = 14;

/// A small list of piece numbers.
#[derive(Clone, Debug, Default)]
pub(super) struct Pieces {
    /// How many of `inline` are used, while `spill` is empty.
    len: u32,
    inline: [u32; INLINE],
    /// All the pieces, once there are more than [`INLINE`].
    spill: Vec<u32>,
}

impl Pieces {
    #[inline]
    pub(super) fn as_slice(&self) -> &[u32] {
        if self.spill.is_empty() {
            &self.inline[..self.len as usize]
        } else {
            &self.spill
        }
    }

    #[inline]
    pub(super) fn as_mut_slice(&mut self) -> &mut [u32] {
        if self.spill.is_empty() {
            &mut self.inline[..self.len as usize]
        } else {
            &mut self.spill
        }
    }

    #[inline]
    pub(super) fn len(&self) -> usize {
        self.as_slice().len()
    }

    #[inline]
    pub(super) fn push(&mut self, c: u32) {
        if self.spill.is_empty() {
            let n = self.len as usize;
            if n < INLINE {
                self.inline[n] = c;
                self.len += 1;
                return;
            }
            self.spill.extend_from_slice(&self.inline);
        }
        self.spill.push(c);
    }

    /// Keep the pieces for which `keep` holds, in their order.
    #[inline]
    pub(super) fn retain(&mut self, mut keep: impl FnMut(u32) -> bool) {
        if self.spill.is_empty() {
            let mut n = 0;
            for i in 0..self.len as usize {
                let c = self.inline[i];
                self.inline[n] = c;
                n += keep(c) as usize;
            }
            self.len = n as u32;
            return;
        }
        self.spill.retain(|&c| keep(c));
        if self.spill.len() <= INLINE {
            self.len = self.spill.len() as u32;
            self.inline[..self.spill.len()].copy_from_slice(&self.spill);
            self.spill.clear();
        }
    }

    /// Replace the pieces by `cs`.
    pub(super) fn set(&mut self, cs: &[u32]) {
        self.len = 0;
        self.spill.clear();
        for &c in cs {
            self.push(c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pushes and retains across the inline limit keep the same list, in the same
    /// order, as a plain vector.
    #[test]
    fn pieces_act_as_a_vector_across_the_inline_limit() {
        let mut p = Pieces::default();
        let mut v: Vec<u32> = Vec::new();
        let mut seed = 7u64;
        for step in 0..5000u32 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (seed >> 33) as u32;
            if r % 3 == 0 {
                let m = 2 + r % 5;
                p.retain(|c| c % m != 0);
                v.retain(|&c| c % m != 0);
            } else {
                p.push(step);
                v.push(step);
            }
            if step % 997 == 0 {
                p.set(&v[..v.len() / 2]);
                v.truncate(v.len() / 2);
            }
            assert_eq!(p.as_slice(), &v[..], "step {step}");
            assert_eq!(p.len(), v.len());
        }
    }
}
