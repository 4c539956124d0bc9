//! What covers a stretch of line: the prefix state that every sweep in ρ carries from
//! one interval end to the next (docs/design.md §2.3), and the one rule that turns it
//! into the integrand's value there.
//!
//! Walking the ends of a direction in ρ-order, each end opens or closes its owner: the
//! ρ-range of S1' or of S2' (inside both is the beam), an opaque piece, or a
//! semi-transparent one of density `d = −ln t`. The state after an end is the sum of
//! what every end so far added, so it can be kept by adding and subtracting deltas,
//! which is how the kinetic sweep updates it at a swap and how the burial sweep moves a
//! hidden end's share onto its host.

use crate::geometry::tolerance::MIN_DENSITY;

/// What an interval end belongs to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum EndOwner {
    /// The ρ-range of S1': inside it and S2''s is the beam.
    S1,
    /// The ρ-range of S2'.
    S2,
    /// An opaque piece (or an approximated box whose τ̄ is 0).
    Opaque,
    /// A semi-transparent piece of density `−ln t` (0 for a box that lets all through).
    Density(f64),
}

impl EndOwner {
    /// The owner of a piece or box of transmittance `exp(−density)` (∞: opaque).
    pub(super) fn of_density(density: f64) -> EndOwner {
        if density == f64::INFINITY {
            EndOwner::Opaque
        } else {
            EndOwner::Density(density)
        }
    }

    /// An end of S1' or S2'.
    pub(super) fn is_beam(self) -> bool {
        matches!(self, EndOwner::S1 | EndOwner::S2)
    }
}

/// The state just after an end (or, as a delta, what one end adds to it).
///
/// `block` counts what keeps the line dark there: one for each of S1' and S2' whose
/// ρ-range it is outside, one for each opaque interval open. So the stretch is lit
/// exactly where `block` is 0, one integer for the three conditions of the rule
/// (inside both ranges, under nothing opaque), which the sweeps keep by adding deltas
/// of −1, 0 or +1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Coverage {
    /// Ranges of S1', S2' the line is outside, plus opaque intervals open (≥ 0).
    pub(super) block: i32,
    /// Summed density of the semi-transparent intervals open.
    pub(super) density: f64,
}

impl Coverage {
    /// Nothing: the delta of an end that changes nothing.
    pub(super) const ZERO: Coverage = Coverage {
        block: 0,
        density: 0.0,
    };

    /// Below every end of a direction: outside both S1''s and S2''s ranges.
    pub(super) const OUTSIDE: Coverage = Coverage {
        block: 2,
        density: 0.0,
    };

    /// Inside the beam with nothing in the way: where a sweep restricted to the beam
    /// (one direction's evaluation) starts.
    pub(super) const CLEAR_BEAM: Coverage = Coverage::ZERO;

    /// What an end of `owner` adds just after it: entering S1''s or S2''s range takes
    /// one from `block`, entering an opaque interval adds one, entering a
    /// semi-transparent one adds its density; leaving does the opposite.
    #[inline]
    pub(super) fn delta(owner: EndOwner, opens: bool) -> Coverage {
        let s = if opens { 1 } else { -1 };
        match owner {
            EndOwner::S1 | EndOwner::S2 => Coverage {
                block: -s,
                density: 0.0,
            },
            EndOwner::Opaque => Coverage {
                block: s,
                density: 0.0,
            },
            EndOwner::Density(x) => Coverage {
                block: 0,
                density: s as f64 * x,
            },
        }
    }

    #[inline]
    pub(super) fn add(self, o: Coverage) -> Coverage {
        Coverage {
            block: self.block + o.block,
            density: self.density + o.density,
        }
    }

    #[inline]
    pub(super) fn sub(self, o: Coverage) -> Coverage {
        Coverage {
            block: self.block - o.block,
            density: self.density - o.density,
        }
    }

    /// The transmittance there: 0 outside the beam or under an opaque interval, else
    /// `exp(−density)` (1 below [`MIN_DENSITY`], where the sum of densities that
    /// opened and closed again is rounding, not a medium).
    #[inline]
    pub(super) fn transmittance(&self) -> f64 {
        if self.block != 0 {
            0.0
        } else if self.density > MIN_DENSITY {
            (-self.density).exp()
        } else {
            1.0
        }
    }

    /// Is the line through two adjacent ends free, the one below with delta `lower`
    /// and the one above with delta `upper`, `self` being the state between them: in
    /// the beam (or on its edge, at an end of S1' or S2') and crossing nothing opaque
    /// but the two ends' own pieces? The line lies on both ends, so the piece an end
    /// opens (`lower`) or closes (`upper`) does not block it, and neither does the range
    /// of S1' or S2' that the lower end leaves or the upper one enters: those are the
    /// positive part of `lower` and the negative part of `upper` in `block`.
    #[inline]
    pub(super) fn is_free_between(self, lower: Coverage, upper: Coverage) -> bool {
        self.block - lower.block.max(0) + upper.block.min(0) == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transmittance_is_zero_outside_the_beam_or_under_an_opaque_interval() {
        let open = |o| Coverage::delta(o, true);
        let inside = Coverage::OUTSIDE
            .add(open(EndOwner::S1))
            .add(open(EndOwner::S2));
        assert_eq!(inside, Coverage::CLEAR_BEAM);
        assert_eq!(inside.transmittance(), 1.0);
        assert_eq!(
            Coverage::OUTSIDE.add(open(EndOwner::S1)).transmittance(),
            0.0
        );
        assert_eq!(inside.add(open(EndOwner::Opaque)).transmittance(), 0.0);
        let half = inside.add(open(EndOwner::Density(2f64.ln())));
        assert!((half.transmittance() - 0.5).abs() < 1e-15);
        // Opened and closed again: back to the clear beam, whatever the rounding.
        let closed = half.add(Coverage::delta(EndOwner::Density(2f64.ln()), false));
        assert_eq!(closed.transmittance(), 1.0);
        assert_eq!(closed.sub(inside), Coverage::ZERO);
    }

    /// The free-line rule against its definition (in the beam or on its edge, and no
    /// opaque interval but the two ends' own), over every pair of end kinds.
    #[test]
    fn a_line_is_free_where_only_the_two_ends_own_pieces_and_ranges_would_block_it() {
        let kinds = [
            EndOwner::S1,
            EndOwner::S2,
            EndOwner::Opaque,
            EndOwner::Density(0.5),
        ];
        for outside1 in 0..2 {
            for outside2 in 0..2 {
                for opaque in 0..3 {
                    let state = Coverage {
                        block: outside1 + outside2 + opaque,
                        density: 0.0,
                    };
                    for (lo, hi) in kinds
                        .iter()
                        .flat_map(|a| kinds.iter().map(move |b| (*a, *b)))
                    {
                        for (lo_opens, hi_opens) in
                            [(true, true), (true, false), (false, true), (false, false)]
                        {
                            // A range has one end that opens it and one that closes
                            // it: two ends of it are adjacent only as opener, closer.
                            if lo == hi && lo.is_beam() && (!lo_opens || hi_opens) {
                                continue;
                            }
                            // What the definition forgives: the lower end's piece if it
                            // opens it, the upper end's if it closes it, and S1''s or
                            // S2''s range where the line is on its edge.
                            let mut forgiven_opaque = 0;
                            let mut on = [false; 2];
                            for (k, opens_gap) in [(lo, lo_opens), (hi, !hi_opens)] {
                                match k {
                                    EndOwner::Opaque if opens_gap => forgiven_opaque += 1,
                                    EndOwner::S1 => on[0] = true,
                                    EndOwner::S2 => on[1] = true,
                                    _ => {}
                                }
                            }
                            // Only consistent states: an end's own piece is open in the
                            // gap it covers, and a range an end leaves is left.
                            if forgiven_opaque > opaque {
                                continue;
                            }
                            let consistent = |k: EndOwner, opens_gap: bool, idx: usize| {
                                let out = [outside1, outside2][idx];
                                // Lower end of S1 opening: inside after it; closing:
                                // outside. Upper end opening: outside before it.
                                !matches!((k, idx), (EndOwner::S1, 0) | (EndOwner::S2, 1))
                                    || (out == 0) == opens_gap
                            };
                            let ok = [
                                (lo, lo_opens, 0),
                                (lo, lo_opens, 1),
                                (hi, !hi_opens, 0),
                                (hi, !hi_opens, 1),
                            ]
                            .iter()
                            .all(|&(k, g, i)| consistent(k, g, i));
                            if !ok {
                                continue;
                            }
                            let want = opaque == forgiven_opaque
                                && (outside1 == 0 || on[0])
                                && (outside2 == 0 || on[1]);
                            let got = state.is_free_between(
                                Coverage::delta(lo, lo_opens),
                                Coverage::delta(hi, hi_opens),
                            );
                            assert_eq!(got, want, "{state:?} {lo:?} {lo_opens} {hi:?} {hi_opens}");
                        }
                    }
                }
            }
        }
    }
}
