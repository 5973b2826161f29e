//! Which candidate pairs the fast stages test: between two passes over
//! every candidate, only the near ones the last such pass listed, while
//! the particles have not moved far enough for a pair not listed to touch.

use crate::particles::Vec3;
use crate::world::World;

/// The near lists' margin, as a fraction of the neighbour skin. A smaller
/// margin lists fewer candidates that do not touch, but its lists are
/// outrun and made again sooner; 0.05 balances the two in a settled bed
/// and in a fall.
pub(crate) const NEAR_MARGIN: f64 = 0.05;

/// The near lists' next margin, in units of [`NEAR_MARGIN`], after lists
/// made at `scale` were outrun by the particles' motion (not ended by a
/// neighbour build) when they had served `uses` evaluations: doubled (up
/// to 4) when they lasted at most two, halved when they lasted eight or
/// more. A list costs a full pass over the candidates to make, and a
/// wider margin lists more candidates that do not touch, so the wider
/// margin pays only while the narrower one's lists last about two
/// evaluations or less, as they do while the bed is falling fast. The
/// margin changes nothing but which candidates are tested (every touching
/// one is listed at any margin): the same bits.
pub(crate) fn near_scale(scale: u32, uses: u32) -> u32 {
    if uses <= 2 {
        (2 * scale).min(4)
    } else if uses >= 8 {
        (scale / 2).max(1)
    } else {
        scale
    }
}

/// When a stage's near lists hold. A candidate is listed as near where its
/// gap is below the margin (|d|² < (R_i + R_j + margin)²); while no
/// particle has moved more than 0.49 of the margin since (0.5 less a
/// round-off's allowance), one not listed has a gap above zero. The lists
/// hold only from the same neighbour build and margin; the stage keeps the
/// lists themselves, in its own order.
#[derive(Debug, Clone)]
pub(crate) struct NearPlan {
    /// Positions when the lists were made, the neighbour build and the
    /// margin they were made for.
    reference: Vec<Vec3>,
    builds: u64,
    margin: f64,
    /// The margin in units of [`NEAR_MARGIN`] (1, 2 or 4, [`near_scale`]),
    /// and the evaluations the current lists have served (counting the
    /// pass that made them).
    scale: u32,
    uses: u32,
}

impl Default for NearPlan {
    fn default() -> Self {
        NearPlan {
            reference: Vec::new(),
            builds: u64::MAX,
            margin: 0.0,
            scale: 1,
            uses: 0,
        }
    }
}

impl NearPlan {
    /// Brings the world's neighbours up to date (as
    /// [`World::refresh_neighbours`]), and tells whether the stage's lists
    /// still hold (never where `allowed` is false), with their margin; where
    /// they do not, the margin at which to list the near candidates afresh
    /// (then [`Self::listed`]).
    pub(crate) fn refresh(&mut self, world: &mut World, allowed: bool) -> (bool, f64) {
        // Whether a particle has moved past the lists' allowance is tested
        // in the neighbours' sweep over the positions (`moved` is true
        // whenever the neighbours were rebuilt).
        let base = NEAR_MARGIN * world.neighbours.skin;
        let margin = base * self.scale as f64;
        let may_hold = allowed
            && self.builds == world.neighbours.builds
            && self.margin.to_bits() == margin.to_bits()
            && self.reference.len() == world.particles.len();
        let builds = world.neighbours.builds;
        let moved = if may_hold {
            world.refresh_neighbours_or_moved(&self.reference, (0.49 * margin).powi(2))
        } else {
            world.refresh_neighbours();
            true
        };
        if may_hold && !moved {
            self.uses += 1;
            return (true, margin);
        }
        // Lists outrun by the motion alone tell how long lists of this
        // margin last; the new ones are made at the margin that follows.
        if may_hold && world.neighbours.builds == builds {
            self.scale = near_scale(self.scale, self.uses);
        }
        self.uses = 1;
        (false, base * self.scale as f64)
    }

    /// The stage listed the near candidates afresh at `margin`, from the
    /// world's positions now.
    pub(crate) fn listed(&mut self, world: &World, margin: f64) {
        self.reference.clear();
        self.reference.extend_from_slice(&world.particles.position);
        self.builds = world.neighbours.builds;
        self.margin = margin;
    }

    /// The lists no longer hold (the stage did not keep them up).
    pub(crate) fn forget(&mut self) {
        self.builds = u64::MAX;
    }

    /// The margin in use, in units of the narrowest (1, 2 or 4).
    pub(crate) fn scale(&self) -> u32 {
        self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_scale_widens_for_short_lists_and_narrows_for_long_ones() {
        assert_eq!(near_scale(1, 1), 2);
        assert_eq!(near_scale(2, 2), 4);
        assert_eq!(near_scale(4, 1), 4);
        assert_eq!(near_scale(2, 5), 2);
        assert_eq!(near_scale(4, 8), 2);
        assert_eq!(near_scale(1, 30), 1);
    }
}
