//! The mechanisms of the energy ledger (§O): the index of each in the
//! per-body and per-wall accumulators the stages fill, and the mechanism
//! that takes a contact's tangential work in each state.

use crate::contact::ContactState;

/// Mechanisms of the ledger, in the order of the accumulators.
pub const DAMPING: usize = 0;
pub const STATIC: usize = 1;
pub const ROLLING: usize = 2;
pub const SLIDING: usize = 3;
pub const TWIST: usize = 4;
pub const MECHANISMS: usize = 5;

/// Ledger bucket of the tangential terms of a contact in state `s` (a
/// table, not a branch: see `StateCounts::add`).
#[inline]
pub(crate) fn bucket(s: ContactState) -> usize {
    const OF_STATE: [usize; 4] = [SLIDING, STATIC, ROLLING, SLIDING];
    OF_STATE[s as usize]
}
