//! The force stage of a step: contacts → forces.
//!
//! Two passes, because the static and rolling states (eqs. 5–7) need the
//! tangential load of each contact, i.e. every other force on its bodies:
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
//! the passes are generic over it ([`StageLaw`]), so each law gets its own
//! monomorphised routine and no pair pays for a dynamic dispatch. Two
//! faster stages apply where they can: for the paper's law on one thread
//! (or below 2048 particles), [`crate::paper_stage`] (the same passes over
//! the touching contacts only; the same bits); for `hertz_history` without
//! rolling resistance, [`crate::fused`] (one pass, SIMD lanes; the same
//! numbers to round-off; without records it books the ledger from its
//! work rates, [`WorkRates`]). The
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

use rayon::prelude::*;

use crate::contact::hertz_mindlin_liggghts::{liggghts_shear_modulus, HertzHistory, HistoryInput};
use crate::contact::normal_torque::Twist;
use crate::contact::oquendo_munoz_2008::{OquendoMunoz2008, TangentialInput, TangentialPart};
use crate::contact::static_friction::TangentialCompliance;
use crate::contact::{ContactLaw, ContactState};
use crate::error::{Error, Result};
use crate::particles::Vec3;
use crate::world::World;

/// Below this many particles the passes run serially (threads cost more).
pub(crate) const PARALLEL_MIN: usize = 2048;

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

/// Mechanisms of the ledger, in the order of the accumulators.
pub const DAMPING: usize = 0;
pub const STATIC: usize = 1;
pub const ROLLING: usize = 2;
pub const SLIDING: usize = 3;
pub const TWIST: usize = 4;
pub const MECHANISMS: usize = 5;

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
    /// Counts one touching contact in state `s` (open contacts are not counted).
    #[inline]
    pub fn add(&mut self, s: ContactState) {
        match s {
            ContactState::Static => self.static_ += 1,
            ContactState::Rolling => self.rolling += 1,
            ContactState::Sliding => self.sliding += 1,
            ContactState::Open => {}
        }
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

/// Scratch of the force stage (reused every step).
#[derive(Debug, Default, Clone)]
pub struct Forces {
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
    /// Scratch of the fused `hertz_history` stage ([`crate::fused`]).
    pub fused: crate::fused::Scratch,
    /// Per-particle scratch (loads, counts, warm loads).
    pub(crate) body: Vec<BodyScratch>,
    /// Scratch of the compact stage of the paper's law ([`crate::paper_stage`]).
    pub(crate) paper: crate::paper_stage::Scratch,
    /// The ledger's work rates of the evaluation, where the stage books them
    /// contact by contact instead of per body in [`Self::mech_force`] (the
    /// fused stage without records): the kicks book their work from them
    /// ([`crate::integrate::kick`]).
    pub(crate) work_rates: Option<WorkRates>,
    /// Time kicked with the current forces since their evaluation, s.
    pub(crate) kicked: f64,
}

/// Contacts a [`WorkChunk`].
pub(crate) const WORK_LANES: usize = 16;

/// Up to [`WORK_LANES`] touching contacts' dissipative forces for the
/// ledger, as a stage hands them on for the rate of change of their power
/// under the evaluated forces (see [`WorkRates`]), structure of arrays (as
/// the stage's lanes compute them, and as [`WorkRates::of`] reads them, a
/// lane a contact). The torque of a tangential force F on a body is −R' n̂
/// × F (the same sign on both bodies, see [`tangential_contribution`]), so
/// a contact keeps its normal and the two levers. Lanes past the contacts
/// have zero forces. In single precision: the rate's share of a kick's work is
/// of the order of the kick over the contact's duration, and its relative
/// round-off 6e-8 (tests/fused_force_stage.rs bounds the whole ledger's
/// difference from the per-body booking).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(crate) struct WorkChunk {
    /// Normal plus tangential damping force on i, N.
    pub(crate) damping: [[f32; WORK_LANES]; 3],
    /// The rest of the tangential force on i (the spring, or the Coulomb
    /// force when it slides), N.
    pub(crate) spring: [[f32; WORK_LANES]; 3],
    /// The unit normal n̂ from j (or the wall) to i.
    pub(crate) normal: [[f32; WORK_LANES]; 3],
    /// Levers R'_i and R'_j (0 for a wall), m.
    pub(crate) lever_i: [f32; WORK_LANES],
    pub(crate) lever_j: [f32; WORK_LANES],
    /// Body i (a particle) and body j (a particle; unread for a wall).
    pub(crate) i: [u32; WORK_LANES],
    pub(crate) j: [u32; WORK_LANES],
    /// The spring sticks (the ledger's static friction) or slides
    /// (sliding): the laws that hand on chunks have no rolling state.
    pub(crate) sticks: [bool; WORK_LANES],
}

/// What a part of a stage hands on for the ledger: its contacts'
/// [`WorkChunk`]s, and the sums of their powers at the evaluation's
/// velocities, F · (v_i − v_j) − (n̂ × F) · (R'_i ω_i + R'_j ω_j), of
/// damping, of the sticking springs and of the sliding ones, lane by lane
/// of the chunks, W.
#[derive(Debug, Clone, Default)]
pub(crate) struct ContactWorks {
    pub(crate) chunks: Vec<WorkChunk>,
    pub(crate) power: [[f64; WORK_LANES]; 3],
}

impl ContactWorks {
    pub(crate) fn clear(&mut self) {
        self.chunks.clear();
        self.power = [[0.0; WORK_LANES]; 3];
    }
}

/// The ledger's work of an evaluation's forces, by mechanism, booked
/// contact by contact. Over a kick, each body moves at its mean velocity
/// v̄ = v + a (s + ½τ) (v at the evaluation, a = F/m its acceleration
/// under the evaluated forces, s the time kicked since), and spins at
/// ω̄ = ω + α (s + ½τ). A contact's work over the kick is then τ P + τ (s +
/// ½τ) A with P its power at the evaluation's velocities and A = F · (a_i −
/// a_j) − (n̂ × F) · (R'_i α_i + R'_j α_j) = F · (a_i − a_j − (R'_i α_i +
/// R'_j α_j) × n̂) (a wall neither accelerates nor turns): the per-body
/// booking's F_k · v̄ τ, summed contact by contact, so
/// the ledger's closure stays the integrator's error on the conservative
/// forces alone.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct WorkRates {
    /// Σ P of each mechanism, W.
    pub(crate) power: [f64; MECHANISMS],
    /// Σ A of each mechanism, W/s.
    pub(crate) rate: [f64; MECHANISMS],
}

impl WorkRates {
    /// Sums the parts of `pairs` and of `walls` (in order), with
    /// `accel[i]` = (a_i, α_i), the bodies' accelerations under the
    /// evaluated forces.
    pub(crate) fn of<'a>(
        pairs: impl Iterator<Item = &'a ContactWorks>,
        walls: impl Iterator<Item = &'a ContactWorks>,
        accel: &[[[f32; 3]; 2]],
    ) -> Self {
        // Each lane's sums of damping, sticking and sliding springs (in
        // double precision), added up lane by lane at the end.
        let mut acc = [[0.0f64; WORK_LANES]; 3];
        let mut power = [[0.0f64; WORK_LANES]; 3];
        for (works, wall) in pairs.map(|w| (w, false)).chain(walls.map(|w| (w, true))) {
            for (sum, part) in power.iter_mut().flatten().zip(works.power.iter().flatten()) {
                *sum += part;
            }
            chunks_rates(&works.chunks, accel, wall, &mut acc);
        }
        let mut r = WorkRates::default();
        for (q, k) in [DAMPING, STATIC, SLIDING].into_iter().enumerate() {
            r.power[k] = power[q].iter().sum();
            r.rate[k] = acc[q].iter().sum();
        }
        r
    }
}

/// The [`WorkChunk`]s' rates A into each lane's sums `acc` (damping,
/// sticking springs, sliding springs): each chunk's bodies' accelerations
/// gathered a lane at a time, the rest in loops over the lanes that compile
/// to SIMD code (the same operations on each lane at any width, without
/// fused multiply–adds: the same bits).
#[inline(always)]
fn chunks_rates_lanes(chunks: &[WorkChunk], accel: &[[[f32; 3]; 2]], wall: bool, acc: &mut [[f64; WORK_LANES]; 3]) {
    const W: usize = WORK_LANES;
    for c in chunks {
        // a_i − a_j and R'_i α_i + R'_j α_j of each lane.
        let (mut da, mut turn) = ([[0.0f32; W]; 3], [[0.0f32; W]; 3]);
        for l in 0..W {
            let [ai, wi] = accel[c.i[l] as usize];
            let [aj, wj] = if wall { [[0.0; 3]; 2] } else { accel[c.j[l] as usize] };
            for e in 0..3 {
                da[e][l] = ai[e] - aj[e];
                turn[e][l] = c.lever_i[l] * wi[e] + c.lever_j[l] * wj[e];
            }
        }
        for l in 0..W {
            let n = [c.normal[0][l], c.normal[1][l], c.normal[2][l]];
            let t = [turn[0][l], turn[1][l], turn[2][l]];
            // The contact point's relative acceleration, a_i − a_j − turn × n̂.
            let x = [
                da[0][l] - (t[1] * n[2] - t[2] * n[1]),
                da[1][l] - (t[2] * n[0] - t[0] * n[2]),
                da[2][l] - (t[0] * n[1] - t[1] * n[0]),
            ];
            let d = c.damping[0][l] * x[0] + c.damping[1][l] * x[1] + c.damping[2][l] * x[2];
            let s = c.spring[0][l] * x[0] + c.spring[1][l] * x[1] + c.spring[2][l] * x[2];
            let stick = if c.sticks[l] { 1.0 } else { 0.0 };
            acc[0][l] += d as f64;
            acc[1][l] += (s * stick) as f64;
            acc[2][l] += (s * (1.0 - stick)) as f64;
        }
    }
}

crate::simd::simd_versions! {
    /// [`chunks_rates_lanes`] at the CPU's widest SIMD width.
    fn chunks_rates, rates_versions(
        chunks: &[WorkChunk],
        accel: &[[[f32; 3]; 2]],
        wall: bool,
        acc: &mut [[f64; WORK_LANES]; 3],
    ) = chunks_rates_lanes;
}

/// The force pipeline's options.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Path {
    /// Use the fused stage ([`crate::fused`]) and the paper's law's compact
    /// stage ([`crate::paper_stage`]) where they apply (default); false
    /// forces the reference stage (for comparisons).
    pub fast: bool,
    /// Write the full per-contact records [`Forces::pair`] / [`Forces::wall`]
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

/// Runs `f(index, item)` over a slice, in parallel when asked; each call
/// writes only its own item, so the result does not depend on threads.
fn each<T: Send, F: Fn(usize, &mut T) + Sync + Send>(v: &mut [T], parallel: bool, f: F) {
    if parallel {
        v.par_iter_mut().enumerate().for_each(|(k, x)| f(k, x));
    } else {
        v.iter_mut().enumerate().for_each(|(k, x)| f(k, x));
    }
}

/// As [`each`], over consecutive chunks of `size` (a particle's wall contacts).
fn each_chunk<T: Send, F: Fn(usize, &mut [T]) + Sync + Send>(v: &mut [T], size: usize, parallel: bool, f: F) {
    if size == 0 {
        return;
    }
    if parallel {
        v.par_chunks_mut(size).enumerate().for_each(|(k, x)| f(k, x));
    } else {
        v.chunks_mut(size).enumerate().for_each(|(k, x)| f(k, x));
    }
}

/// `v` turned into the plane normal to `n`, keeping its length (history
/// stored in the world frame follows the rotating contact; rapier's
/// tangent warm start does the same).
#[inline]
pub(crate) fn onto_plane(v: &Vec3, n: &Vec3) -> Vec3 {
    let t = v - v.dot(n) * n;
    let (a, b) = (v.norm(), t.norm());
    if b > 0.0 {
        t * (a / b)
    } else {
        Vec3::zeros()
    }
}

impl Forces {
    /// Computes forces and torques on all particles at the current
    /// positions and velocities. `kick` is the duration of the velocity
    /// update that will use these forces (the stick constraints aim to stop
    /// residual slip over it).
    pub fn evaluate(&mut self, world: &mut World, kick: f64) -> Result<()> {
        self.work_rates = None;
        self.kicked = 0.0;
        match world.law {
            ContactLaw::OquendoMunoz2008(law) if crate::paper_stage::applies(self, world) => {
                crate::paper_stage::evaluate(self, world, kick, &law)
            }
            ContactLaw::OquendoMunoz2008(law) => self.evaluate_with(world, kick, law),
            ContactLaw::HertzHistory(law) if crate::fused::applies(self, &law) => {
                crate::fused::evaluate(self, world, &law)?;
                // Without the records the stage booked the ledger's work
                // rates contact by contact ([`Forces::work_rates`]).
                if world.ledger_enabled && self.path.records {
                    self.book_history_ledger(world);
                }
                Ok(())
            }
            ContactLaw::HertzHistory(law) => self.evaluate_with(world, kick, law),
        }
    }

    /// [`Self::evaluate`] for one law, monomorphised.
    fn evaluate_with<L: StageLaw>(&mut self, world: &mut World, kick: f64, law: L) -> Result<()> {
        let friction = law.has_friction();
        self.has_torque = law.has_torque();
        let n = world.particles.len();
        let nw = world.walls.len();
        // Neighbours; contact state and history follow their pairs.
        world.refresh_neighbours();
        world.keep_pair_moments();
        world.neighbours.make_incidence(n);
        let npairs = world.neighbours.pairs.len();
        if world.wall_state.len() != n * nw {
            world.wall_state = vec![ContactState::Open; n * nw];
            world.wall_history = vec![[Vec3::zeros(); 2]; n * nw];
        }
        self.pair.resize(npairs, ContactResult::default());
        self.wall.resize(n * nw, ContactResult::default());
        self.body.resize(n, BodyScratch::default());
        let ledger = world.ledger_enabled;
        if ledger {
            self.mech_force.resize(n, [Vec3::zeros(); MECHANISMS]);
            self.mech_torque.resize(n, [Vec3::zeros(); MECHANISMS]);
        }
        let parallel = n >= PARALLEL_MIN;

        // Pass 1: normal forces (eq. 1), then loads and contact counts.
        {
            let w: &World = world;
            each(&mut self.pair, parallel, |k, out| {
                let [i, j] = w.neighbours.pairs[k];
                *out = law.pair_normal(w, i as usize, j as usize);
            });
            each_chunk(&mut self.wall, nw, parallel, |i, ws| {
                for (wi, out) in ws.iter_mut().enumerate() {
                    *out = law.wall_normal(w, i, wi);
                }
            });
            let (pair, wall) = (&self.pair, &self.wall);
            each(&mut self.body, parallel, |i, b| {
                let mut f = w.particles.mass[i] * w.gravity;
                let mut c = 0u32;
                for (k, side) in w.neighbours.incident_or_empty(i) {
                    let r = &pair[k];
                    if r.touching() {
                        f += normal_load(r, if side == 0 { 1.0 } else { -1.0 });
                        c += 1;
                    }
                }
                for r in wall[i * nw..(i + 1) * nw].iter().filter(|r| r.touching()) {
                    f += normal_load(r, 1.0);
                    c += 1;
                }
                *b = BodyScratch {
                    load_force: f,
                    count: c,
                    warm_force: f,
                    warm_torque: Vec3::zeros(),
                    derived: BodyTerms::default(),
                };
            });
        }

        // Pass 2: tangential forces and moments (eqs. 3–7), warm-started
        // from each contact's previous ones, and twisting torques (eq. 2).
        if law.has_tangential_pass() {
            if L::WARM_START && friction {
                let (ph, pm, wh) = (&world.pair_history, &world.pair_moment, &world.wall_history);
                let warm = |hist: &[Vec3; 2], out: &mut ContactResult| {
                    if out.touching() {
                        out.tangential = onto_plane(&hist[0], &out.normal);
                        out.moment = onto_plane(&hist[1], &out.normal);
                    }
                };
                each(&mut self.pair, parallel, |k, out| warm(&[ph[k], pm[k]], out));
                each(&mut self.wall, parallel, |k, out| warm(&wh[k], out));
                let w: &World = world;
                let (pair, wall) = (&self.pair, &self.wall);
                each(&mut self.body, parallel, |i, b| {
                    let (f, t) = tangential_sum::<L>(w, pair, wall, i, false, None);
                    b.warm_force = b.load_force + f;
                    b.warm_torque = t;
                });
            }
            if L::WARM_START {
                let p = &world.particles;
                each(&mut self.body, parallel, |i, b| b.derive(p.mass[i], p.inertia[i]));
            }
            let w: &World = world;
            let body = &self.body;
            let states = &world.pair_state;
            let (ph, pm, wh) = (&world.pair_history, &world.pair_moment, &world.wall_history);
            // Time drifted since the last evaluation, for history laws (ξ is
            // advanced like a position, by the drifts: dt per Verlet step,
            // the drifts between stages for PEFRL, whose stages would
            // otherwise each add v_t dt, four per step); 0 at the priming
            // evaluation.
            let advance = if self.evaluations > 0 { self.drifted } else { 0.0 };
            let cx = Tangential { body, kick, advance };
            each(&mut self.pair, parallel, |k, out| {
                if out.touching() {
                    let [i, j] = w.neighbours.pairs[k];
                    law.pair_tangential(w, i as usize, j as usize, out, states[k], &[ph[k], pm[k]], &cx);
                }
            });
            let wstates = &world.wall_state;
            each_chunk(&mut self.wall, nw, parallel, |i, ws| {
                for (wi, out) in ws.iter_mut().enumerate() {
                    if out.touching() {
                        let c = i * nw + wi;
                        law.wall_tangential(w, i, wi, out, wstates[c], &wh[c], &cx);
                    }
                }
            });
        }

        // States and histories of this evaluation.
        let keep = |r: &ContactResult| {
            if r.touching() {
                (r.state, L::history(r))
            } else {
                (ContactState::Open, [Vec3::zeros(); 2])
            }
        };
        for (((r, s), h), m) in self
            .pair
            .iter()
            .zip(world.pair_state.iter_mut())
            .zip(world.pair_history.iter_mut())
            .zip(world.pair_moment.iter_mut())
        {
            (*s, [*h, *m]) = keep(r);
        }
        for ((r, s), h) in self
            .wall
            .iter()
            .zip(world.wall_state.iter_mut())
            .zip(world.wall_history.iter_mut())
        {
            (*s, *h) = keep(r);
        }

        // Final gather per particle (force and torque are taken out of the
        // world so that the gather can read the rest of it).
        let mut force_out = std::mem::take(&mut world.particles.force);
        let mut torque_out = std::mem::take(&mut world.particles.torque);
        force_out.resize(n, Vec3::zeros());
        torque_out.resize(n, Vec3::zeros());
        {
            let w: &World = world;
            let (pair, wall, body) = (&self.pair, &self.wall, &self.body);
            if ledger {
                let (mf, mt) = mechanisms::<L>(w, pair, wall, parallel);
                (self.mech_force, self.mech_torque) = (mf, mt);
            }
            let mut ft: Vec<(Vec3, Vec3)> = vec![Default::default(); n];
            each(&mut ft, parallel, |i, x| {
                let (f, t) = tangential_sum::<L>(w, pair, wall, i, true, None);
                *x = (body[i].load_force + f, t);
            });
            for (i, (f, t)) in ft.into_iter().enumerate() {
                force_out[i] = f;
                torque_out[i] = t;
            }
        }
        world.particles.force = force_out;
        world.particles.torque = torque_out;

        // Serial reductions in a fixed order: walls, energy, counts, limits.
        self.wall_mech.clear();
        self.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
        self.wall_total.clear();
        self.wall_total.resize(nw, Vec3::zeros());
        for wall in world.walls.iter_mut() {
            wall.force = Vec3::zeros();
            wall.normal_load = 0.0;
        }
        let mut counts = StateCounts::default();
        let mut energy = 0.0;
        let mut worst = (0.0f64, usize::MAX);
        for (k, r) in self.pair.iter().enumerate() {
            if r.touching() {
                energy += r.energy;
                counts.add(world.pair_state[k]);
                let [i, j] = world.neighbours.pairs[k];
                let rmin = world.particles.radius[i as usize].min(world.particles.radius[j as usize]);
                if r.overlap / rmin > worst.0 {
                    worst = (r.overlap / rmin, i as usize);
                }
            }
        }
        for i in 0..n {
            for wi in 0..nw {
                let r = &self.wall[i * nw + wi];
                if r.touching() {
                    energy += r.energy;
                    counts.add(world.wall_state[i * nw + wi]);
                    counts.wall += 1;
                    let f = r.force();
                    world.walls[wi].force -= f;
                    world.walls[wi].normal_load += r.elastic + r.damping;
                    self.wall_total[wi] += f;
                    wall_mechanisms::<L>(&mut self.wall_mech[wi], r, world.wall_state[i * nw + wi]);
                    let ov = r.overlap / world.particles.radius[i];
                    if ov > worst.0 {
                        worst = (ov, i);
                    }
                }
            }
        }
        self.finish(world, energy, counts, worst)
    }

    /// Books an evaluation's totals (elastic energy, state counts, largest
    /// overlap), counts it, restarts the drifted time, and stops the run if
    /// the largest overlap exceeds `limits.max_overlap_fraction` (§S). Shared
    /// by the reference stage and the fused one ([`crate::fused`]).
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

/// Ledger bucket of the tangential terms of a contact in state `s`.
#[inline]
pub(crate) fn bucket(s: ContactState) -> usize {
    match s {
        ContactState::Static => STATIC,
        ContactState::Rolling => ROLLING,
        _ => SLIDING,
    }
}

/// A touching contact's normal force on its body i (`sign` 1) or j (−1), N.
#[inline(always)]
pub(crate) fn normal_load(r: &ContactResult, sign: f64) -> Vec3 {
    sign * (r.elastic + r.damping) * r.normal
}

/// A touching contact's tangential force, lever torque plus moment, and
/// (with `twist`) twisting torque on its body i (`sign` 1, `lever` R'_i) or
/// j (−1, R'_j). Each body adds `force` to its force and `torque + twist`
/// to its torque, contact by contact in pair order, then walls.
#[inline(always)]
pub(crate) fn tangential_contribution(r: &ContactResult, sign: f64, lever: f64, twist: bool) -> (Vec3, Vec3, Vec3) {
    let ft = sign * r.tangential;
    // Lever torque (contact point − centre) × force: −R'_i n̂ × F^t on i and
    // (R'_j n̂) × (−F^t) = −R'_j n̂ × F^t on j, the same sign on both.
    let tq = -lever * r.normal.cross(&r.tangential) + sign * r.moment;
    let tw = if twist { sign * r.twist } else { Vec3::zeros() };
    (ft, tq, tw)
}

/// Σ over particle i's contacts of the tangential forces and torques (lever
/// torques, moments and, with `twist`, twisting torques) currently in the
/// results; with `mech`, each mechanism's share (including damping) for the
/// ledger instead.
#[inline]
fn tangential_sum<L: StageLaw>(
    w: &World,
    pair: &[ContactResult],
    wall: &[ContactResult],
    i: usize,
    twist: bool,
    mut mech: Option<&mut ([Vec3; MECHANISMS], [Vec3; MECHANISMS])>,
) -> (Vec3, Vec3) {
    let nw = w.walls.len();
    let (mut f, mut t) = (Vec3::zeros(), Vec3::zeros());
    let mut add = |r: &ContactResult, sign: f64, lever: f64, state: ContactState| {
        let (ft, tq, tw) = tangential_contribution(r, sign, lever, twist);
        f += ft;
        t += tq + tw;
        if let Some((mf, mt)) = mech.as_deref_mut() {
            if L::HISTORY {
                mf[DAMPING] += sign * r.damping * r.normal;
                mt[TWIST] += tw;
                // Tangential damping apart; the moment is the cdt torque.
                let fd = sign * r.tangential_damping;
                mf[DAMPING] += fd;
                mt[DAMPING] += -lever * r.normal.cross(&r.tangential_damping);
                mf[bucket(state)] += ft - fd;
                mt[bucket(state)] += -lever * r.normal.cross(&(r.tangential - r.tangential_damping));
                mt[ROLLING] += sign * r.moment;
            } else {
                book(mf, mt, r, sign, state, (ft, tq, tw));
            }
        }
    };
    for (k, side) in w.neighbours.incident_or_empty(i) {
        let r = &pair[k];
        if r.touching() {
            let (sign, lever) = if side == 0 { (1.0, r.lever_i) } else { (-1.0, r.lever_j) };
            add(r, sign, lever, w.pair_state[k]);
        }
    }
    for wi in 0..nw {
        let r = &wall[i * nw + wi];
        if r.touching() {
            add(r, 1.0, r.lever_i, w.wall_state[i * nw + wi]);
        }
    }
    (f, t)
}

/// The ledger's share of one touching contact of the paper's law on one of
/// its bodies (`sign`, and `contribution` = [`tangential_contribution`] on
/// that body): normal damping, the twisting torque, and the tangential
/// force and torque in the mechanism of its state. Each body books its
/// contacts in the order of its sums.
#[inline]
pub(crate) fn book(
    mf: &mut [Vec3; MECHANISMS],
    mt: &mut [Vec3; MECHANISMS],
    r: &ContactResult,
    sign: f64,
    state: ContactState,
    (ft, tq, tw): (Vec3, Vec3, Vec3),
) {
    mf[DAMPING] += sign * r.damping * r.normal;
    mt[TWIST] += tw;
    mf[bucket(state)] += ft;
    mt[bucket(state)] += tq;
}

/// Each particle's force and torque of each mechanism (the ledger's), from
/// the per-contact records and states of an evaluation: [`tangential_sum`]
/// of each particle with its shares.
fn mechanisms<L: StageLaw>(
    w: &World,
    pair: &[ContactResult],
    wall: &[ContactResult],
    parallel: bool,
) -> (Vec<[Vec3; MECHANISMS]>, Vec<[Vec3; MECHANISMS]>) {
    let n = w.particles.len();
    let mut mech: Vec<([Vec3; MECHANISMS], [Vec3; MECHANISMS])> = vec![Default::default(); n];
    each(&mut mech, parallel, |i, m| {
        let _ = tangential_sum::<L>(w, pair, wall, i, true, Some(m));
    });
    mech.into_iter().unzip()
}

/// Adds a touching particle–wall contact's force on the particle, by
/// mechanism, to its wall's sums (the ledger's work of a moving wall).
#[inline]
fn wall_mechanisms<L: StageLaw>(m: &mut [Vec3; MECHANISMS], r: &ContactResult, state: ContactState) {
    m[DAMPING] += r.damping * r.normal;
    if L::HISTORY {
        m[DAMPING] += r.tangential_damping;
        m[bucket(state)] += r.tangential - r.tangential_damping;
    } else {
        m[bucket(state)] += r.tangential;
    }
}

impl Forces {
    /// The ledger's sums of the `hertz_history` law after the fused stage
    /// ([`crate::fused`], with its per-contact records on): each particle's
    /// and each wall's force and torque by mechanism, from the records, as
    /// the reference stage books them.
    fn book_history_ledger(&mut self, world: &mut World) {
        world.neighbours.make_incidence(world.particles.len());
        let world: &World = world;
        let parallel = world.particles.len() >= PARALLEL_MIN && rayon::current_num_threads() > 1;
        let (mf, mt) = mechanisms::<HertzHistory>(world, &self.pair, &self.wall, parallel);
        (self.mech_force, self.mech_torque) = (mf, mt);
        let nw = world.walls.len();
        self.wall_mech.clear();
        self.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
        self.wall_total.clear();
        self.wall_total.resize(nw, Vec3::zeros());
        for (c, r) in self.wall.iter().enumerate() {
            if r.touching() {
                let wi = c % nw;
                self.wall_total[wi] += r.force();
                wall_mechanisms::<HertzHistory>(&mut self.wall_mech[wi], r, world.wall_state[c]);
            }
        }
    }
}

/// Per-evaluation context of the tangential pass.
struct Tangential<'a> {
    /// Loads of each body (warm-started laws).
    body: &'a [BodyScratch],
    /// Duration of the kick that will use these forces, s.
    kick: f64,
    /// Time since the last evaluation (history laws), s.
    advance: f64,
}

/// What the force stage needs of a contact law. Implemented per law so
/// that [`Forces::evaluate`] matches once and runs a routine monomorphised
/// for it.
trait StageLaw: Copy + Send + Sync {
    /// The tangential pass needs each body's warm-started loads (eq. 7).
    const WARM_START: bool;
    /// The law keeps a spring history: tangential damping and the rolling
    /// moment are booked apart in the ledger.
    const HISTORY: bool;
    fn has_friction(&self) -> bool;
    /// Whether the second pass has anything to do.
    fn has_tangential_pass(&self) -> bool;
    /// Whether any torque can arise (otherwise rotation is skipped, §P3).
    fn has_torque(&self) -> bool;
    fn pair_normal(&self, w: &World, i: usize, j: usize) -> ContactResult;
    fn wall_normal(&self, w: &World, i: usize, wi: usize) -> ContactResult;
    #[allow(clippy::too_many_arguments)]
    fn pair_tangential(
        &self,
        w: &World,
        i: usize,
        j: usize,
        out: &mut ContactResult,
        previous: ContactState,
        hist: &[Vec3; 2],
        cx: &Tangential,
    );
    #[allow(clippy::too_many_arguments)]
    fn wall_tangential(
        &self,
        w: &World,
        i: usize,
        wi: usize,
        out: &mut ContactResult,
        previous: ContactState,
        hist: &[Vec3; 2],
        cx: &Tangential,
    );
    /// What the world keeps of a touching contact for the next evaluation.
    fn history(r: &ContactResult) -> [Vec3; 2];
}

impl StageLaw for OquendoMunoz2008 {
    const WARM_START: bool = true;
    const HISTORY: bool = false;
    #[inline]
    fn has_friction(&self) -> bool {
        OquendoMunoz2008::has_friction(self)
    }
    #[inline]
    fn has_tangential_pass(&self) -> bool {
        OquendoMunoz2008::has_friction(self) || self.has_twist()
    }
    #[inline]
    fn has_torque(&self) -> bool {
        OquendoMunoz2008::has_friction(self) || self.has_twist()
    }
    #[inline]
    fn pair_normal(&self, w: &World, i: usize, j: usize) -> ContactResult {
        pair_normal(w, self, i, j)
    }
    #[inline]
    fn wall_normal(&self, w: &World, i: usize, wi: usize) -> ContactResult {
        wall_normal(w, self, i, wi)
    }
    #[inline]
    fn pair_tangential(
        &self,
        w: &World,
        i: usize,
        j: usize,
        out: &mut ContactResult,
        previous: ContactState,
        _hist: &[Vec3; 2],
        cx: &Tangential,
    ) {
        let c = pair_inputs(w, i, j, out, previous, cx.body);
        let (twist, t) = solve(self, &c, cx.kick);
        write(self, out, &twist, &t);
    }
    #[inline]
    fn wall_tangential(
        &self,
        w: &World,
        i: usize,
        wi: usize,
        out: &mut ContactResult,
        previous: ContactState,
        _hist: &[Vec3; 2],
        cx: &Tangential,
    ) {
        let c = wall_inputs(w, i, wi, out, previous, cx.body);
        let (twist, t) = solve(self, &c, cx.kick);
        write(self, out, &twist, &t);
    }
    #[inline]
    fn history(r: &ContactResult) -> [Vec3; 2] {
        [r.tangential, r.moment]
    }
}

impl StageLaw for HertzHistory {
    const WARM_START: bool = false;
    const HISTORY: bool = true;
    #[inline]
    fn has_friction(&self) -> bool {
        HertzHistory::has_friction(self)
    }
    #[inline]
    fn has_tangential_pass(&self) -> bool {
        HertzHistory::has_friction(self) || self.has_rolling()
    }
    #[inline]
    fn has_torque(&self) -> bool {
        HertzHistory::has_friction(self) || self.has_rolling()
    }
    #[inline]
    fn pair_normal(&self, w: &World, i: usize, j: usize) -> ContactResult {
        let p = &w.particles;
        let d = p.position[i] - p.position[j];
        let reach = p.radius[i] + p.radius[j];
        let dist2 = d.norm_squared();
        if dist2 >= reach * reach {
            return ContactResult {
                overlap: -1.0,
                ..Default::default()
            };
        }
        let dist = dist2.sqrt();
        let h = reach - dist;
        let normal = d / dist;
        let r_star = p.radius[i] * p.radius[j] / reach;
        let m_ij = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);
        let vn = (p.velocity[i] - p.velocity[j]).dot(&normal);
        let (f, energy) = self.normal(w.e_star(p.material[i], p.material[j]), r_star, m_ij, h, vn);
        ContactResult {
            normal,
            overlap: h,
            elastic: f.elastic,
            damping: f.damping,
            energy,
            // LIGGGHTS' contact-point lever arms (`cri`, `crj`).
            lever_i: p.radius[i] - 0.5 * h,
            lever_j: p.radius[j] - 0.5 * h,
            state: ContactState::Sliding,
            ..Default::default()
        }
    }
    #[inline]
    fn wall_normal(&self, w: &World, i: usize, wi: usize) -> ContactResult {
        let p = &w.particles;
        let wall = &w.walls[wi];
        let Some(c) = wall.touch(&p.position[i], p.radius[i], 0.0) else {
            return ContactResult {
                overlap: -1.0,
                ..Default::default()
            };
        };
        if c.overlap <= 0.0 {
            return ContactResult {
                overlap: -1.0,
                ..Default::default()
            };
        }
        let vn = (p.velocity[i] - wall.velocity).dot(&c.normal);
        let (f, energy) = self.normal(
            w.e_star(p.material[i], wall.material),
            p.radius[i],
            p.mass[i],
            c.overlap,
            vn,
        );
        ContactResult {
            normal: c.normal,
            overlap: c.overlap,
            elastic: f.elastic,
            damping: f.damping,
            energy,
            lever_i: p.radius[i] - 0.5 * c.overlap,
            lever_j: 0.0,
            state: ContactState::Sliding,
            ..Default::default()
        }
    }
    #[inline]
    fn pair_tangential(
        &self,
        w: &World,
        i: usize,
        j: usize,
        out: &mut ContactResult,
        _previous: ContactState,
        hist: &[Vec3; 2],
        cx: &Tangential,
    ) {
        let p = &w.particles;
        let n = out.normal;
        let (li, lj) = (out.lever_i, out.lever_j);
        let vrel = p.velocity[i] - p.velocity[j];
        let slip = tangent(
            vrel - (li * p.angular_velocity[i] + lj * p.angular_velocity[j]).cross(&n),
            &n,
        );
        let (a, b) = (
            &w.materials[p.material[i] as usize],
            &w.materials[p.material[j] as usize],
        );
        let g = liggghts_shear_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
        let r_star = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
        let t = self.tangential(&HistoryInput {
            normal: n,
            normal_force: out.elastic + out.damping,
            elastic_force: out.elastic,
            history: hist[0],
            slip,
            spin: p.angular_velocity[i] - p.angular_velocity[j],
            advance: cx.advance,
            tangential_stiffness: 8.0 * g * (r_star * out.overlap).sqrt(),
            reduced_mass: p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]),
            reduced_radius: r_star,
            mu: self.mu,
            mu_r: self.mu_r,
        });
        out.tangential = t.force;
        out.tangential_damping = t.damping;
        out.history = t.history;
        out.moment = t.rolling_torque;
        out.state = t.state;
    }
    #[inline]
    fn wall_tangential(
        &self,
        w: &World,
        i: usize,
        wi: usize,
        out: &mut ContactResult,
        _previous: ContactState,
        hist: &[Vec3; 2],
        cx: &Tangential,
    ) {
        let p = &w.particles;
        let wall = &w.walls[wi];
        let n = out.normal;
        let li = out.lever_i;
        let slip = tangent(p.velocity[i] - wall.velocity - li * p.angular_velocity[i].cross(&n), &n);
        let (a, b) = (
            &w.materials[p.material[i] as usize],
            &w.materials[wall.material as usize],
        );
        let g = liggghts_shear_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
        let t = self.tangential(&HistoryInput {
            normal: n,
            normal_force: out.elastic + out.damping,
            elastic_force: out.elastic,
            history: hist[0],
            slip,
            spin: p.angular_velocity[i],
            advance: cx.advance,
            tangential_stiffness: 8.0 * g * (p.radius[i] * out.overlap).sqrt(),
            reduced_mass: p.mass[i],
            reduced_radius: p.radius[i],
            mu: self.mu_wall,
            mu_r: self.mu_r_wall,
        });
        out.tangential = t.force;
        out.tangential_damping = t.damping;
        out.history = t.history;
        out.moment = t.rolling_torque;
        out.state = t.state;
    }
    #[inline]
    fn history(r: &ContactResult) -> [Vec3; 2] {
        [r.history, Vec3::zeros()]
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

/// Eq. 1–2 for pair (i, j).
#[inline]
pub(crate) fn pair_normal(w: &World, law: &OquendoMunoz2008, i: usize, j: usize) -> ContactResult {
    let p = &w.particles;
    let d = p.position[i] - p.position[j];
    let reach = p.radius[i] + p.radius[j];
    let dist2 = d.norm_squared();
    if dist2 >= reach * reach {
        return ContactResult {
            overlap: -1.0,
            ..Default::default()
        };
    }
    pair_normal_terms(law, &PairNormalInput::of(w, i, j, d, dist2, reach))
}

/// What eq. 1 reads of a touching pair (i, j), gathered from its bodies.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PairNormalInput {
    /// x_i − x_j, m, and its square norm, m².
    pub d: Vec3,
    pub dist2: f64,
    /// R_i + R_j, m.
    pub reach: f64,
    /// R_i, R_j, m.
    pub radius: [f64; 2],
    /// m_i, m_j, kg.
    pub mass: [f64; 2],
    /// E* of the pair's materials, Pa.
    pub e_star: f64,
    /// The shares s_ij, s_ji of the overlap taken by i and by j.
    pub share: [f64; 2],
    /// v_i − v_j, m/s.
    pub dv: Vec3,
}

impl PairNormalInput {
    #[inline(always)]
    pub(crate) fn of(w: &World, i: usize, j: usize, d: Vec3, dist2: f64, reach: f64) -> Self {
        let p = &w.particles;
        let (a, b) = (p.material[i], p.material[j]);
        PairNormalInput {
            d,
            dist2,
            reach,
            radius: [p.radius[i], p.radius[j]],
            mass: [p.mass[i], p.mass[j]],
            e_star: w.e_star(a, b),
            share: [w.indentation_share(a, b), w.indentation_share(b, a)],
            dv: p.velocity[i] - p.velocity[j],
        }
    }
}

/// Eq. 1 of a touching pair, and its record's geometry: branch-free, so that
/// a loop of pairs compiles to SIMD code.
#[inline(always)]
pub(crate) fn pair_normal_terms(law: &OquendoMunoz2008, c: &PairNormalInput) -> ContactResult {
    let dist = c.dist2.sqrt();
    let h = c.reach - dist;
    let normal = c.d / dist;
    let [ri, rj] = c.radius;
    let [mi, mj] = c.mass;
    let r_star = ri * rj / c.reach;
    let m_ij = mi * mj / (mi + mj);
    let k = crate::contact::normal_force::hertz_stiffness(c.e_star, r_star);
    let vn = c.dv.dot(&normal);
    let part = law.normal(k, h, m_ij, vn);
    ContactResult {
        normal,
        overlap: h,
        elastic: part.force.elastic,
        damping: part.force.damping,
        energy: part.energy,
        // Each sphere's lever reaches the one contact point (docs/model.md).
        lever_i: ri - c.share[0] * h,
        lever_j: rj - c.share[1] * h,
        state: ContactState::Sliding,
        ..Default::default()
    }
}

/// Eq. 1–2 for particle i against wall `wi`.
#[inline]
pub(crate) fn wall_normal(w: &World, law: &OquendoMunoz2008, i: usize, wi: usize) -> ContactResult {
    let p = &w.particles;
    let wall = &w.walls[wi];
    let Some(c) = wall.touch(&p.position[i], p.radius[i], 0.0) else {
        return ContactResult {
            overlap: -1.0,
            ..Default::default()
        };
    };
    if c.overlap <= 0.0 {
        return ContactResult {
            overlap: -1.0,
            ..Default::default()
        };
    }
    let k = crate::contact::normal_force::hertz_stiffness(w.e_star(p.material[i], wall.material), p.radius[i]);
    let vn = (p.velocity[i] - wall.velocity).dot(&c.normal);
    let part = law.normal(k, c.overlap, p.mass[i], vn);
    ContactResult {
        normal: c.normal,
        overlap: c.overlap,
        elastic: part.force.elastic,
        damping: part.force.damping,
        energy: part.energy,
        lever_i: p.radius[i] - c.overlap,
        lever_j: 0.0,
        state: ContactState::Sliding,
        ..Default::default()
    }
}

#[inline]
fn tangent(v: Vec3, n: &Vec3) -> Vec3 {
    v - v.dot(n) * n
}

/// What eqs. 2–7 need of one touching contact (pair or wall), gathered
/// from its bodies: the twist's terms, and the tangential kinematics before
/// the kick (the rates still to remove are formed in [`solve`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ContactInputs {
    /// m_ij (m_i for a wall), kg, as m_i m_j and m_i + m_j (m_i and 1):
    /// [`solve`] divides, so that the division is one of its SIMD lanes.
    pub reduced_mass: [f64; 2],
    /// h, m.
    pub overlap: f64,
    /// R* (R_i for a wall), m, as R_i R_j and R_i + R_j (R_i and 1).
    pub reduced_radius: [f64; 2],
    /// ω_i − ω_j (ω_i for a wall), rad/s.
    pub spin: Vec3,
    /// k_tw = n_i/I_i + n_j/I_j, 1/(kg m²).
    pub split_inverse_inertia: f64,
    /// Rate of the contact-point slip (`t.slip`) under the warm-started loads, m/s².
    pub slip_rate: Vec3,
    /// Relative roll in the tangent plane, rad/s.
    pub roll: Vec3,
    /// Its rate under the warm-started loads, rad/s².
    pub roll_rate: Vec3,
    /// R'* (R'_i for a wall), m, as R'_i R'_j and R'_i + R'_j (R'_i and 1).
    pub roll_lever: [f64; 2],
    /// The tangential input, `b_slip`, `b_roll` and `roll_lever` still zero.
    pub t: TangentialInput,
}

/// Eqs. 2–7 of one contact: the twisting torque and the tangential part,
/// `kick` the duration of the coming kick. Branch-free (its terms are
/// selects), so that a loop of contacts compiles to SIMD code.
#[inline(always)]
pub(crate) fn solve(law: &OquendoMunoz2008, c: &ContactInputs, kick: f64) -> (Twist, TangentialPart) {
    let twist = law.twist(
        c.reduced_mass[0] / c.reduced_mass[1],
        c.overlap,
        c.reduced_radius[0] / c.reduced_radius[1],
        &c.spin,
        &c.t.normal,
        c.split_inverse_inertia,
        kick,
        c.t.normal_force,
    );
    let t = law.tangential(&TangentialInput {
        b_slip: -c.slip_rate - c.t.slip / kick,
        b_roll: -c.roll_rate - c.roll / kick,
        roll_lever: c.roll_lever[0] / c.roll_lever[1],
        ..c.t
    });
    (twist, t)
}

/// Writes [`solve`]'s result into a contact's record: the tangential part
/// only where the law has friction (else the record keeps its zeros).
#[inline(always)]
pub(crate) fn write(law: &OquendoMunoz2008, out: &mut ContactResult, twist: &Twist, t: &TangentialPart) {
    (out.twist, out.twist_capped) = (twist.torque, twist.capped);
    if law.has_friction() {
        out.tangential = t.force;
        out.moment = t.moment;
        out.state = t.state;
    }
}

/// The inputs of eqs. 2–7 for pair (i, j): `body` holds each particle's
/// loads including the warm-started tangential forces of all its contacts
/// (this one's too), so the stick solution is an increment on this
/// contact's warm start.
#[inline(always)]
pub(crate) fn pair_inputs(
    w: &World,
    i: usize,
    j: usize,
    out: &ContactResult,
    previous: ContactState,
    body: &[BodyScratch],
) -> ContactInputs {
    pair_inputs_of(&PairBodies::of(w, i, j, body), out, previous)
}

/// What eqs. 2–7 read of a pair's two bodies.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PairBodies {
    /// ω_i, ω_j, rad/s.
    pub omega: [Vec3; 2],
    /// v_i − v_j, m/s.
    pub dv: Vec3,
    pub mass: [f64; 2],
    pub radius: [f64; 2],
    pub terms: [BodyTerms; 2],
}

impl PairBodies {
    #[inline(always)]
    pub(crate) fn of(w: &World, i: usize, j: usize, body: &[BodyScratch]) -> Self {
        let p = &w.particles;
        PairBodies {
            omega: [p.angular_velocity[i], p.angular_velocity[j]],
            dv: p.velocity[i] - p.velocity[j],
            mass: [p.mass[i], p.mass[j]],
            radius: [p.radius[i], p.radius[j]],
            terms: [body[i].derived, body[j].derived],
        }
    }
}

/// [`pair_inputs`] from the gathered bodies: branch-free.
#[inline(always)]
pub(crate) fn pair_inputs_of(b: &PairBodies, out: &ContactResult, previous: ContactState) -> ContactInputs {
    let n = out.normal;
    let (li, lj) = (out.lever_i, out.lever_j);
    let [bi, bj] = &b.terms;
    let [omega_i, omega_j] = b.omega;
    let spin = omega_i - omega_j;
    let vrel = b.dv;
    let (ai, aj) = (bi.accel, bj.accel);
    let (alpha_i, alpha_j) = (bi.alpha, bj.alpha);
    let [mi, mj] = b.mass;
    let [ri, rj] = b.radius;
    ContactInputs {
        reduced_mass: [mi * mj, mi + mj],
        overlap: out.overlap,
        reduced_radius: [ri * rj, ri + rj],
        roll_lever: [li * lj, li + lj],
        spin,
        split_inverse_inertia: bi.split_inv_inertia + bj.split_inv_inertia,
        slip_rate: tangent(ai - aj - (li * alpha_i + lj * alpha_j).cross(&n), &n),
        roll: tangent(spin, &n),
        roll_rate: tangent(alpha_i - alpha_j, &n),
        t: TangentialInput {
            normal: n,
            normal_force: out.elastic + out.damping,
            slip: tangent(vrel - (li * omega_i + lj * omega_j).cross(&n), &n),
            b_slip: Vec3::zeros(),
            b_roll: Vec3::zeros(),
            warm_force: out.tangential,
            warm_moment: out.moment,
            roll_lever: 0.0,
            compliance: TangentialCompliance::new(
                bi.split_inv_mass,
                bi.split_inv_inertia,
                li,
                bj.split_inv_mass,
                bj.split_inv_inertia,
                lj,
            ),
            previous,
        },
    }
}

/// The inputs of eqs. 2–7 for particle i against wall `wi` (a body of
/// infinite mass); `body` as in [`pair_inputs`].
#[inline(always)]
pub(crate) fn wall_inputs(
    w: &World,
    i: usize,
    wi: usize,
    out: &ContactResult,
    previous: ContactState,
    body: &[BodyScratch],
) -> ContactInputs {
    let p = &w.particles;
    let n = out.normal;
    let li = out.lever_i;
    let bi = &body[i].derived;
    let vrel = p.velocity[i] - w.walls[wi].velocity;
    let (ai, alpha_i) = (bi.accel, bi.alpha);
    ContactInputs {
        reduced_mass: [p.mass[i], 1.0],
        overlap: out.overlap,
        reduced_radius: [p.radius[i], 1.0],
        roll_lever: [li, 1.0],
        spin: p.angular_velocity[i],
        split_inverse_inertia: bi.split_inv_inertia,
        slip_rate: tangent(ai - li * alpha_i.cross(&n), &n),
        roll: tangent(p.angular_velocity[i], &n),
        roll_rate: tangent(alpha_i, &n),
        t: TangentialInput {
            normal: n,
            normal_force: out.elastic + out.damping,
            slip: tangent(vrel - li * p.angular_velocity[i].cross(&n), &n),
            b_slip: Vec3::zeros(),
            b_roll: Vec3::zeros(),
            warm_force: out.tangential,
            warm_moment: out.moment,
            roll_lever: 0.0,
            compliance: TangentialCompliance::new(bi.split_inv_mass, bi.split_inv_inertia, li, 0.0, 0.0, 0.0),
            previous,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Chunks of made-up contacts among `n` bodies, with accelerations.
    fn chunks(n: usize) -> (Vec<WorkChunk>, Vec<[[f32; 3]; 2]>) {
        let x = |k: usize| ((k * 7919 % 1000) as f32 / 500.0) - 1.0;
        let accel = (0..n)
            .map(|i| {
                [
                    std::array::from_fn(|e| 9.0 * x(6 * i + e)),
                    std::array::from_fn(|e| 50.0 * x(6 * i + 3 + e)),
                ]
            })
            .collect();
        let chunks = (0..5)
            .map(|c| {
                let mut w = WorkChunk::default();
                for l in 0..WORK_LANES {
                    let k = 100 * c + l;
                    for e in 0..3 {
                        w.damping[e][l] = x(k + e);
                        w.spring[e][l] = 0.3 * x(k + 11 + e);
                        w.normal[e][l] = [0.6, 0.0, 0.8][e];
                    }
                    (w.lever_i[l], w.lever_j[l]) = (1e-3, 2e-3);
                    (w.i[l], w.j[l]) = ((k % n) as u32, ((k + 3) % n) as u32);
                    w.sticks[l] = k % 3 != 0;
                }
                w
            })
            .collect();
        (chunks, accel)
    }

    /// Each contact's rate F · (a_i − a_j − (R'_i α_i + R'_j α_j) × n̂) of
    /// the chunks at every SIMD width the CPU has: the same bits, and the
    /// sums of the direct formula in double precision to single precision's
    /// round-off.
    #[test]
    fn work_rates_are_the_contacts_rates_at_every_width() {
        let (chunks, accel) = chunks(40);
        let mut direct = [0.0f64; 3];
        for c in &chunks {
            for l in 0..WORK_LANES {
                let v = |a: [f32; 3]| Vec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
                let [ai, wi] = accel[c.i[l] as usize].map(v);
                let [aj, wj] = accel[c.j[l] as usize].map(v);
                let n = Vec3::new(c.normal[0][l] as f64, c.normal[1][l] as f64, c.normal[2][l] as f64);
                let turn = c.lever_i[l] as f64 * wi + c.lever_j[l] as f64 * wj;
                let x = ai - aj - turn.cross(&n);
                let f = |r: &[[f32; WORK_LANES]; 3]| Vec3::new(r[0][l] as f64, r[1][l] as f64, r[2][l] as f64);
                direct[0] += f(&c.damping).dot(&x);
                direct[if c.sticks[l] { 1 } else { 2 }] += f(&c.spring).dot(&x);
            }
        }
        let mut first = None;
        for run in rates_versions::all() {
            let mut acc = [[0.0; WORK_LANES]; 3];
            run(&chunks, &accel, false, &mut acc);
            let bits = acc.map(|r| r.map(f64::to_bits));
            assert_eq!(*first.get_or_insert(bits), bits, "every width the same bits");
            for q in 0..3 {
                let sum: f64 = acc[q].iter().sum();
                assert!(
                    (sum - direct[q]).abs() <= 1e-5 * direct[q].abs().max(1.0),
                    "{q}: {sum} against {}",
                    direct[q]
                );
            }
        }
        assert!(direct.iter().all(|d| d.abs() > 1e-3), "{direct:?}");
    }
}
