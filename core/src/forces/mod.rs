//! The force pipeline of a step: contacts → forces. This module owns the
//! choice of stage and its dispatch ([`Forces::evaluate`]); its files:
//!
//! - shared by every stage: `records.rs` (each contact's record, the
//!   counts, each body's loads, the [`Path`] options and the
//!   [`Evaluation`] every stage writes), `mechanisms.rs` (the ledger's
//!   mechanisms), `sums.rs` (what a record exerts on each of its bodies,
//!   thread-independent loops), `work_rates.rs` (the ledger booked contact
//!   by contact), `paper_contact.rs` (one contact of the paper's law from
//!   the terms of [`crate::contact`]), `geometry.rs` (the geometry of a
//!   pair or a particle–wall contact, which the composed laws' terms read),
//!   `near_pairs.rs` and `near_walls.rs` (which candidate pairs and which
//!   particle–wall pairs the fast stages test);
//! - the stages, which use only those files and never one another:
//!   `reference.rs` (any law, every contact in two passes), `paper.rs`
//!   (the paper's law over the touching contacts only), [`fused`]
//!   (`hertz_history`, cdt rolling resistance included, in one pass of
//!   SIMD lanes).
//!
//! The reference stage takes two passes, because the static and rolling
//! states (eqs. 5–7) need the tangential load of each contact, i.e. every
//! other force on its bodies:
//!
//! 1. normal forces (eq. 1) of all pair and wall contacts, plus gravity,
//!    gathered per particle ("loads"), and each particle's contact count;
//! 2. tangential forces and moments (eqs. 3–7) from those loads, and the
//!    twisting torques (eq. 2), both of which use the contact counts.
//!
//! Every pass writes each result into its own slot (per pair, per
//! particle–wall contact), then each particle gathers its contributions in
//! a fixed order: the result is bit-identical for any number of threads.
//!
//! The contact law is matched once per evaluation ([`Forces::evaluate`]);
//! the reference passes are generic over it, so each law gets its own
//! monomorphised routine and no pair pays for a dynamic dispatch; a law
//! composed of terms (`contact::TermsLaw`) gets one for its combination,
//! which takes the stage in one serial pass (`reference::evaluate_one_pass`,
//! the same bits: its terms read no loads; without records it books the
//! ledger from its contacts' work rates) at every thread count. Two
//! faster stages apply where they can: for the paper's law,
//! `forces/paper.rs` (the same passes over the touching contacts only, on
//! one thread; the same bits); for `hertz_history`, and a
//! composed law that is it (`TermsLaw::as_hertz_history`),
//! [`crate::forces::fused`] (one pass, SIMD lanes; the same numbers to
//! round-off; without records it books the ledger from its work rates,
//! `work_rates.rs`). The
//! peer-compatible law (`hertz_history`, SPEC §M9) is explicit: its second
//! pass needs no loads, only each contact's spring history, which is kept
//! in `World::pair_history` (ξ; the pairs' `pair_moment` stay zero, and the
//! fused stage keeps none) and
//! `wall_history` (`[ξ, 0]`), world frame, and
//! advanced by ξ += v_t τ with τ the time drifted since the previous
//! evaluation (dt per Verlet step; not at the priming evaluation, as
//! LIGGGHTS does not at set-up).
//!
//! Ledger of `hertz_history`: normal and tangential damping are booked as
//! `normal_damping`, the cdt torque as `rolling`, the spring force as
//! `static_friction` while it sticks and as `sliding` at the Coulomb cap.
//! The spring's stored energy ½k_t|ξ|² is not part of the elastic energy
//! (which is the Hertz energy of the normal force only): it sits in
//! `static_friction`, which is therefore not a dissipation but the net
//! work absorbed by the springs (stored + lost when they slip or when k_t
//! changes with h). Every force is booked, so the closure is unchanged.

pub mod fused;
mod geometry;
mod mechanisms;
mod near_pairs;
mod near_walls;
mod paper;
mod paper_contact;
mod records;
mod reference;
mod sums;
mod work_rates;

use crate::contact::terms::{NormalTerm, RollingTerm, TangentialTerm, Terms};
use crate::contact::{ContactLaw, HertzHistory, LawVisitor};
use crate::error::Result;
use crate::world::World;

pub use mechanisms::{DAMPING, MECHANISMS, ROLLING, SLIDING, STATIC, TWIST};
pub use records::{instability, BodyScratch, ContactResult, Evaluation, Path, StateCounts};

/// The force pipeline's state between steps: what the last evaluation
/// wrote ([`Evaluation`], which `Forces` dereferences to) and each fast
/// stage's own scratch, which only that stage reads.
#[derive(Debug, Default, Clone)]
pub struct Forces {
    pub evaluation: Evaluation,
    /// Scratch of the fused `hertz_history` stage.
    pub fused: fused::Scratch,
    /// Scratch of the compact stage of the paper's law.
    paper: paper::Scratch,
    /// Scratch of the composed laws' one pass.
    one_pass: reference::OnePass,
}

impl std::ops::Deref for Forces {
    type Target = Evaluation;
    fn deref(&self) -> &Evaluation {
        &self.evaluation
    }
}

impl std::ops::DerefMut for Forces {
    fn deref_mut(&mut self) -> &mut Evaluation {
        &mut self.evaluation
    }
}

impl Forces {
    /// Computes forces and torques on all particles at the current
    /// positions and velocities. `kick` is the duration of the velocity
    /// update that will use these forces (the stick constraints aim to stop
    /// residual slip over it).
    pub fn evaluate(&mut self, world: &mut World, kick: f64) -> Result<()> {
        self.evaluation.work_rates = None;
        self.evaluation.kicked = 0.0;
        match world.law {
            ContactLaw::OquendoMunoz2008(law) if paper::applies(&self.evaluation) => {
                paper::evaluate(&mut self.evaluation, &mut self.paper, world, kick, &law)
            }
            ContactLaw::OquendoMunoz2008(law) => reference::evaluate(&mut self.evaluation, world, kick, law),
            ContactLaw::HertzHistory(law) => self.hertz_history(world, kick, &law),
            // A composed law that is `hertz_history` takes its stages.
            ContactLaw::Terms(law) => match law.as_hertz_history() {
                Some(h) => self.hertz_history(world, kick, &h),
                None => law.visit(Reference {
                    ev: &mut self.evaluation,
                    one_pass: &mut self.one_pass,
                    world,
                    kick,
                }),
            },
        }
    }

    /// `hertz_history`: the fused stage where it applies, else the
    /// reference stage of its terms.
    fn hertz_history(&mut self, world: &mut World, kick: f64, law: &HertzHistory) -> Result<()> {
        if !fused::applies(&self.evaluation, law) {
            return reference::evaluate(&mut self.evaluation, world, kick, law.terms());
        }
        fused::evaluate(&mut self.evaluation, &mut self.fused, world, law)?;
        // Without the records the stage booked the ledger's work rates
        // contact by contact ([`Evaluation::work_rates`]).
        if world.ledger_enabled && self.path.records {
            reference::book_history_ledger(&mut self.evaluation, world);
        }
        Ok(())
    }
}

/// The reference stage of a composed law, for its combination.
struct Reference<'a> {
    ev: &'a mut Evaluation,
    one_pass: &'a mut reference::OnePass,
    world: &'a mut World,
    kick: f64,
}

impl LawVisitor for Reference<'_> {
    type Output = Result<()>;
    fn visit<N: NormalTerm, T: TangentialTerm, R: RollingTerm>(self, law: Terms<N, T, R>) -> Result<()> {
        // Its terms read no body loads: one serial pass gives the two
        // passes' bits, faster than the two passes on two threads.
        if self.ev.path.fast {
            reference::evaluate_one_pass(self.ev, self.one_pass, self.world, self.kick, law)
        } else {
            reference::evaluate(self.ev, self.world, self.kick, law)
        }
    }
}
