//! What an evaluation of the forces writes and reads: each contact's
//! record ([`ContactResult`]), the counts of
//! contacts by state, each body's loads ([`BodyScratch`]), the pipeline's
//! options ([`Path`]) and the evaluation's totals ([`Evaluation`]). Every
//! stage of [`crate::forces`] writes these and nothing else of the others.

use crate::contact::ContactState;
use crate::error::{Error, Result};
use crate::particles::Vec3;
use crate::world::World;

use super::mechanisms::MECHANISMS;
use super::work_rates::{accelerations, Accel, ContactWorks, WorkRates};

/// Below this many particles the passes run serially (threads cost more).
pub(crate) const PARALLEL_MIN: usize = 2048;

/// Every contact's state and history, taken out of the world while a
/// stage's passes read the rest of it ([`Self::take`]) and put back with
/// the walls' sums after them ([`Self::restore`]).
pub(crate) struct Taken {
    pub(crate) pair_state: Vec<ContactState>,
    pub(crate) pair_history: Vec<Vec3>,
    pub(crate) pair_moment: Vec<Vec3>,
    pub(crate) wall_state: Vec<ContactState>,
    pub(crate) wall_history: Vec<[Vec3; 2]>,
}

impl Taken {
    pub(crate) fn take(world: &mut World) -> Self {
        Taken {
            pair_state: std::mem::take(&mut world.pair_state),
            pair_history: std::mem::take(&mut world.pair_history),
            pair_moment: std::mem::take(&mut world.pair_moment),
            wall_state: std::mem::take(&mut world.wall_state),
            wall_history: std::mem::take(&mut world.wall_history),
        }
    }

    /// Puts them back, and each wall's force on the particles' total
    /// (−Σ F) and normal load (Σ |F^n|), `on_walls`, in the walls.
    pub(crate) fn restore(self, world: &mut World, on_walls: Vec<(Vec3, f64)>) {
        world.pair_state = self.pair_state;
        world.pair_history = self.pair_history;
        world.pair_moment = self.pair_moment;
        world.wall_state = self.wall_state;
        world.wall_history = self.wall_history;
        for (wall, (f, load)) in world.walls.iter_mut().zip(on_walls) {
            wall.force = f;
            wall.normal_load = load;
        }
    }
}

/// The serial reductions of an evaluation, contact by contact in the
/// reference's order (pairs in pair order, then each particle's walls):
/// the elastic energy, the counts by state, the largest overlap over the
/// smaller radius and its particle, and each wall's force on the
/// particles (−Σ F, from zero as `Wall::force`) and normal load (Σ |F^n|).
pub(crate) struct Reductions {
    pub(crate) energy: f64,
    pub(crate) counts: StateCounts,
    pub(crate) worst: (f64, usize),
    pub(crate) on_walls: Vec<(Vec3, f64)>,
}

impl Reductions {
    pub(crate) fn new(walls: usize) -> Self {
        Reductions {
            energy: 0.0,
            counts: StateCounts::default(),
            worst: (0.0, usize::MAX),
            on_walls: vec![(Vec3::zeros(), 0.0); walls],
        }
    }

    /// A touching pair of particle i: its elastic energy, state and
    /// overlap ratio.
    #[inline(always)]
    pub(crate) fn pair(&mut self, energy: f64, state: ContactState, ratio: f64, i: usize) {
        self.energy += energy;
        self.counts.add(state);
        if ratio > self.worst.0 {
            self.worst = (ratio, i);
        }
    }

    /// Particle i's touching contact `r` with wall `wi`, i of radius
    /// `radius`; its force is added to `total`, its wall's total on the
    /// particles.
    #[inline(always)]
    pub(crate) fn wall(&mut self, r: &ContactResult, i: usize, radius: f64, wi: usize, total: &mut Vec3) {
        self.counts.wall += 1;
        let f = r.force();
        self.on_walls[wi].0 -= f;
        self.on_walls[wi].1 += r.elastic + r.damping;
        *total += f;
        self.pair(r.energy, r.state, r.overlap / radius, i);
    }
}

/// Result of one contact at the last evaluation.
#[derive(Debug, Clone, Copy, Default)]
pub struct ContactResult {
    /// Unit normal from j (or the wall) to i.
    pub normal: Vec3,
    /// Overlap h, m; ≤ 0 means open.
    pub overlap: f64,
    /// Elastic normal force, N.
    pub elastic: f64,
    /// Damping normal force, N.
    pub damping: f64,
    /// Twisting torque on i, N m.
    pub twist: Vec3,
    /// Eq. 2's no-reversal cap set `twist` (the time step does not resolve
    /// the printed law at this contact).
    pub twist_capped: bool,
    /// Elastic energy, J.
    pub energy: f64,
    /// Tangential force on i, N.
    pub tangential: Vec3,
    /// Rolling/static moment on i, N m.
    pub moment: Vec3,
    /// Lever arm of i to the contact point, m: for the paper's law
    /// R_i − s_ij h against a particle (s_ij its share of the overlap,
    /// ½ for like materials), R_i − h against a wall.
    pub lever_i: f64,
    /// Lever arm of j, m (0 for a wall).
    pub lever_j: f64,
    /// State chosen by the tangential pass (Sliding for a frictionless touch).
    pub state: ContactState,
    /// Part of `tangential` that is tangential damping (`hertz_history`), N.
    pub tangential_damping: Vec3,
    /// Spring displacement ξ of the tangential history (`hertz_history`), m.
    pub history: Vec3,
    /// Rolling history of a rolling spring (`rolling_sds_luding_2008`), m.
    pub rolling_history: Vec3,
}

impl ContactResult {
    #[inline]
    pub fn touching(&self) -> bool {
        self.overlap > 0.0
    }
    /// Total force on i, N.
    #[inline]
    pub fn force(&self) -> Vec3 {
        (self.elastic + self.damping) * self.normal + self.tangential
    }
}

/// Counts of contacts by state at the last evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct StateCounts {
    pub static_: usize,
    pub rolling: usize,
    pub sliding: usize,
    /// Of which particle–wall contacts (any state).
    pub wall: usize,
}

impl StateCounts {
    /// Counts one touching contact in state `s` (open contacts are not
    /// counted). Without a branch: a contact's state changes from one
    /// contact to the next as no predictor can guess.
    #[inline]
    pub fn add(&mut self, s: ContactState) {
        self.static_ += (s == ContactState::Static) as usize;
        self.rolling += (s == ContactState::Rolling) as usize;
        self.sliding += (s == ContactState::Sliding) as usize;
    }
    pub fn total(&self) -> usize {
        self.static_ + self.rolling + self.sliding
    }
}

/// Per-particle scratch of the force stage.
#[derive(Debug, Clone, Copy, Default)]
pub struct BodyScratch {
    /// Gravity + normal forces (pass 1), N.
    pub(crate) load_force: Vec3,
    /// Number of touching contacts.
    pub(crate) count: u32,
    /// Load plus the warm-started tangential forces of all contacts, N.
    pub(crate) warm_force: Vec3,
    /// Torque of the warm-started tangential forces and moments, N m.
    pub(crate) warm_torque: Vec3,
    /// What the tangential pass needs of the body, derived once per body
    /// ([`Self::derive`]) rather than at each of its contacts.
    pub(crate) derived: BodyTerms,
}

/// A body's split inverse mass and inertia (mass splitting, eq. 7) and its
/// accelerations under the warm-started loads.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct BodyTerms {
    /// count / m, 1/kg.
    pub(crate) split_inv_mass: f64,
    /// count / I, 1/(kg m²).
    pub(crate) split_inv_inertia: f64,
    /// warm_force / m, m/s².
    pub(crate) accel: Vec3,
    /// warm_torque / I, rad/s².
    pub(crate) alpha: Vec3,
}

impl BodyScratch {
    /// Sets [`Self::derived`] from the count and warm loads (the same
    /// divisions the contacts made, so the same numbers).
    #[inline]
    pub(crate) fn derive(&mut self, mass: f64, inertia: f64) {
        let s = self.count as f64;
        self.derived = BodyTerms {
            split_inv_mass: s / mass,
            split_inv_inertia: s / inertia,
            accel: self.warm_force / mass,
            alpha: self.warm_torque / inertia,
        };
    }
}

/// What an evaluation of the forces writes, and what the next one and the
/// integrator read: the per-contact records, each body's and each wall's
/// sums, the totals, the path's options and the ledger's work. Every stage
/// writes it; [`crate::forces::Forces`] holds it beside the stages' own
/// scratch.
#[derive(Debug, Default, Clone)]
pub struct Evaluation {
    pub pair: Vec<ContactResult>,
    /// `[particle * walls + wall]`.
    pub wall: Vec<ContactResult>,
    /// Per particle, the force of each mechanism (for the ledger), N.
    pub mech_force: Vec<[Vec3; MECHANISMS]>,
    /// Per particle, the torque of each mechanism, N m.
    pub mech_torque: Vec<[Vec3; MECHANISMS]>,
    /// Per wall, the force of each mechanism on the particles, N.
    pub wall_mech: Vec<[Vec3; MECHANISMS]>,
    /// Per wall, the total force on the particles, N.
    pub wall_total: Vec<Vec3>,
    /// Σ elastic energy of all contacts, J.
    pub elastic_energy: f64,
    pub counts: StateCounts,
    /// Largest overlap / smaller radius at the last evaluation, and where.
    pub max_overlap: (f64, usize),
    /// Whether any torque can arise (otherwise rotation is skipped, §P3).
    pub has_torque: bool,
    /// Evaluations so far.
    pub evaluations: u64,
    /// Time drifted since the last evaluation, s (set by
    /// [`crate::integrate::drift`]): history springs advance by it.
    pub drifted: f64,
    /// Which stage computes the forces and what it records: decided by the
    /// driver, read by every stage.
    pub path: Path,
    /// Per-particle scratch (loads, counts, warm loads).
    pub(crate) body: Vec<BodyScratch>,
    /// The ledger's work rates of the evaluation, where the stage books them
    /// contact by contact instead of per body in [`Self::mech_force`] (the
    /// fused and paper stages without records): the kicks book their work from them
    /// ([`crate::integrate::kick`]).
    pub(crate) work_rates: Option<WorkRates>,
    /// With [`Self::work_rates`]: each wall's velocity at the evaluation,
    /// against which its contacts' powers were taken (the kicks book a
    /// change of it since from [`Self::wall_mech`]).
    pub(crate) wall_velocity: Vec<Vec3>,
    /// Time kicked with the current forces since their evaluation, s.
    pub(crate) kicked: f64,
}

/// The force pipeline's options.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Path {
    /// Use the fused stage ([`crate::forces::fused`]) and the paper's law's compact
    /// stage (`forces/paper.rs`) where they apply (default); false
    /// forces the reference stage (for comparisons).
    pub fast: bool,
    /// Write the full per-contact records [`Evaluation::pair`] / [`Evaluation::wall`]
    /// at each evaluation (observers read them; default). A driver that
    /// observes rarely clears it and sets it for the evaluation before it
    /// observes ([`crate::step::Stepper::steps_to_observation`]). The
    /// reference stage writes them always.
    pub records: bool,
}

impl Default for Path {
    fn default() -> Self {
        Path {
            fast: true,
            records: true,
        }
    }
}

impl Evaluation {
    /// The work rates of a serial stage's contacts handed on (`works` =
    /// [the pairs', the walls'], with couples and twisting torques where
    /// `with` = [couples, twist] says), with each wall's velocity at the
    /// evaluation, from the world's evaluated forces (`accel`: the stage's
    /// scratch for the bodies' accelerations).
    pub(super) fn book_serial_rates(
        &mut self,
        world: &World,
        accel: &mut Vec<Accel>,
        works: [&ContactWorks; 2],
        with: [bool; 2],
    ) {
        let p = &world.particles;
        accelerations(accel, &p.force, &p.torque, &p.mass, &p.inertia, false);
        let none = ContactWorks::default();
        self.work_rates = Some(WorkRates::of(
            [works[0], &none],
            [works[1], &none],
            accel,
            [with[0]; 2],
            [with[1]; 2],
            false,
        ));
        self.wall_velocity.clear();
        self.wall_velocity.extend(world.walls.iter().map(|w| w.velocity));
    }

    /// Books an evaluation's totals (elastic energy, state counts, largest
    /// overlap), counts it, restarts the drifted time, and stops the run if
    /// the largest overlap exceeds `limits.max_overlap_fraction` (§S). Shared
    /// by every stage.
    pub(crate) fn finish(
        &mut self,
        world: &World,
        energy: f64,
        counts: StateCounts,
        worst: (f64, usize),
    ) -> Result<()> {
        self.elastic_energy = energy;
        self.counts = counts;
        self.max_overlap = worst;
        self.evaluations += 1;
        self.drifted = 0.0;
        if worst.0 > world.max_overlap_fraction {
            return Err(instability(
                world,
                worst.1,
                format!(
                    "overlap {:.3}% of the radius exceeds the limit {:.3}% (`limits.max_overlap_fraction`)",
                    100.0 * worst.0,
                    100.0 * world.max_overlap_fraction
                ),
            ));
        }
        Ok(())
    }
}

/// The instability error of §S, with a suggested time step, raised while
/// computing step `world.step + 1`.
pub fn instability(world: &World, particle: usize, reason: String) -> Error {
    Error::Instability {
        step: world.step + 1,
        time: world.time,
        particle,
        reason,
        suggested_dt: world.dt / 4.0,
    }
}
