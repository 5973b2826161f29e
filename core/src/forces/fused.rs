//! Fused force stage for `hertz_history` (SPEC §M9) — the fast path of
//! [`crate::forces::Forces::evaluate`] for the peer-compatible law.
//!
//! The reference stage ([`crate::forces`]) is written for the paper's law,
//! whose static/rolling states need each body's total load before any
//! tangential force can be chosen: it makes five passes over a 200-byte
//! [`ContactResult`] per candidate pair. `hertz_history` needs none of that
//! (its tangential force depends on the contact alone), so here each pair
//! is visited once: overlap, Hertz normal force, Cundall–Strack spring with
//! its history, and the forces are accumulated straight into the bodies.
//!
//! Same physics, same numbers to round-off: the law is the one of
//! [`crate::contact::hertz_mindlin_liggghts`] (LIGGGHTS `model hertz
//! tangential history`), with the algebra arranged for speed —
//! n̂ = d·(1/|d|); one √(m* √(R*h)) serves γ_n and γ_t through constants
//! of each material pair (γ_n = c_n √(m* a), c_n = −2√(5/6)β√(2E*); γ_t =
//! c_t √(m* a), c_t = −2√(5/6)β√(8G*)); the Coulomb test compares squares;
//! each body sums its total force (not the normal and tangential parts
//! apart). The results agree with the reference stage to round-off, not
//! bit for bit (`tests/fused_force_stage.rs` compares one evaluation from
//! the same states, and short trajectories).
//!
//! Each row of candidate pairs (pairs are sorted by i) is first reduced to
//! its touching pairs without a branch on the distance test (a candidate's
//! index is written, and the cursor advances by the test's outcome), then
//! the touching ones are computed eight at a time in SIMD lanes
//! (`forces/fused/lanes.rs`): the distance test is unpredictable, and a
//! mispredicted branch costs as much as a third of a contact.
//!
//! Walls: each wall keeps the particles that can touch it before the next
//! neighbour build (`forces::near_walls`); those are tested without a branch and
//! the touching ones computed in lanes too ([`lanes::Lanes::for_walls`]),
//! each added to its particle's total in wall order, as one at a time.
//!
//! Threads: the rows are cut in two halves of about equal work
//! (`split_rows`, `passes`). Each half's pairs
//! are scattered straight into sums of their own (the first half's into
//! arrays over all bodies, the second half's into arrays over its bodies
//! only), in pair order; a body's total is then its first-half sum (from
//! m g), plus its second-half sum, plus its walls. One thread runs the
//! halves one after the other, two side by side: the same additions, so the
//! results are bit-identical for any thread count. Serial reductions
//! (energy, counts, worst overlap, wall forces) run in the same order in
//! both. No per-pair slots are written and nothing is gathered back: a
//! slot a pair gathered back per body costs more than a second thread gains.
//!
//! Rolling resistance (cdt, `lanes::cdt`) is a torque more in each lane.
//! `Forces::pair` /
//! `Forces::wall` (full per-contact records, for observers) are written
//! only while `Forces::path.records` is set (default: always); the energy
//! ledger's per-mechanism sums are then booked from them as the reference
//! stage books them (`reference::book_history_ledger`). Without the records,
//! the lanes hand on each touching contact's damping and
//! spring forces for the ledger (`forces::WorkChunk`, sixteen contacts a
//! chunk, as the lanes computed them) and their power at the evaluation's
//! velocities; once the totals are known, one pass over the chunks sums
//! the rate of change of that power under the evaluated forces, and the
//! kicks book each mechanism's work from the two sums
//! (`forces::WorkRates`): the trajectory is the same to the bit, the
//! ledger the same to round-off (tests/fused_force_stage.rs).

use super::mechanisms::{DAMPING, MECHANISMS, ROLLING, SLIDING, STATIC};
use super::near_pairs::NearPlan;
use super::near_walls::NearWalls;
use super::records::{ContactResult, Evaluation};
use super::work_rates::{accelerations, Accel, ContactWorks, WorkRates, WORK_LANES};

use crate::contact::hertz_mindlin_liggghts::{liggghts_shear_modulus, HertzHistory};
use crate::contact::ContactState;
use crate::error::Result;
use crate::particles::Vec3;
use crate::world::World;
use context::{lane_state, Bodies, Cx, NearList, NearLists, PairLaw, Slot, Sum4, Sums, Tally, Touch};
use context::{open, PairArrays, Totals, WallArrays, WallSlot, WallTouch, WallTouched};
use lanes::LP;

/// Below this many particles the stage runs on one thread.
const PARALLEL_MIN: usize = 2048;

/// Scratch of the fused stage (reused every evaluation).
#[derive(Debug, Clone)]
pub struct Scratch {
    /// Per body: sum of the pairs whose i is in the first half (m g first
    /// for a body of the first half), N.
    force: Vec<Sum4>,
    /// Per body: torque sum of the same pairs, N m.
    torque: Vec<Sum4>,
    /// First pair of each particle as i (pairs are sorted by i), n + 1 entries.
    row: Vec<u32>,
    /// Neighbour builds the `row` index was made for.
    row_builds: u64,
    /// The first row of the second half: the rows' estimated work split
    /// in two ([`split_rows`]).
    half: usize,
    /// One past the largest body the first half's pairs reach (at least
    /// `half`): the first-half sums of bodies from there on stay zero.
    reach_a: usize,
    /// Neighbour builds whose pairs [`check_pairs`] has checked.
    checked_builds: u64,
    /// The touching candidates of the current row (first half, second half).
    touching: Vec<u32>,
    touching_b: Vec<u32>,
    /// Per body of the second half: the sums of its pairs whose i is in the
    /// second half (the first half's pairs go to `force`, `torque`).
    force_b: Vec<Sum4>,
    torque_b: Vec<Sum4>,
    /// Per particle–wall contact: what the serial wall reduction needs
    /// (written with the records on).
    wall: Vec<WallSlot>,
    /// The walls' pass's touching contacts (first half, second
    /// half), what the serial wall reduction needs.
    wall_touched: WallTouched,
    wall_touched_b: WallTouched,
    /// Per wall: the particles that can touch it before the next neighbour
    /// build.
    near_walls: NearWalls,
    /// The pair pass's near candidates (first half, second half).
    near_a: NearList,
    near_b: NearList,
    /// When the near lists hold (`forces::near_pairs`).
    near: NearPlan,
    /// With the energy ledger on: the pairs' `forces::ContactWorks` of
    /// each half, and each body's accelerations (a, α) under the evaluated
    /// forces, from which the evaluation's work rates are summed.
    work: [ContactWorks; 2],
    accel: Vec<Accel>,
    /// Law constants of each ordered pair of materials, row-major.
    laws: Vec<PairLaw>,
    /// The law and material count `laws` was made for.
    laws_for: Option<(HertzHistory, usize)>,
}

impl Scratch {
    /// The near lists' margin in use, in units of the narrowest (1, 2 or 4):
    /// it widens while lists are outrun within a few evaluations and
    /// narrows while they last.
    pub fn near_scale(&self) -> u32 {
        self.near.scale()
    }
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch {
            force: Vec::new(),
            torque: Vec::new(),
            row: Vec::new(),
            row_builds: u64::MAX,
            half: 0,
            reach_a: 0,
            checked_builds: u64::MAX,
            touching: Vec::new(),
            touching_b: Vec::new(),
            force_b: Vec::new(),
            torque_b: Vec::new(),
            wall: Vec::new(),
            wall_touched: WallTouched::default(),
            wall_touched_b: WallTouched::default(),
            near_walls: NearWalls::default(),
            near_a: NearList::default(),
            near_b: NearList::default(),
            near: NearPlan::default(),
            work: Default::default(),
            accel: Vec::new(),
            laws: Vec::new(),
            laws_for: None,
        }
    }
}

/// Whether the fused stage computes this world's forces.
pub(super) fn applies(forces: &Evaluation, _law: &HertzHistory) -> bool {
    forces.path.fast
}

/// Unchecked element access: every index the passes use is below the
/// common length of the slices (checked once per neighbour build, see
/// [`check_pairs`]).
macro_rules! at {
    ($s:expr, $i:expr) => {
        // SAFETY: see the macro's doc: indices are checked against the length.
        unsafe { *$s.get_unchecked($i) }
    };
}

mod context;
mod lanes;

/// The fused stage: forces and torques of all particles, states and
/// histories of all contacts, and the reductions of [`Forces`].
pub(super) fn evaluate(
    forces: &mut Evaluation,
    scratch: &mut Scratch,
    world: &mut World,
    law: &HertzHistory,
) -> Result<()> {
    // With the records the ledger's mechanisms are booked from them
    // (`reference::book_history_ledger`); without, the lanes hand each
    // touching contact's on (`forces::WorkChunk`), from which the
    // evaluation's work rates are summed (`Forces::work_rates`).
    if forces.path.records {
        evaluate_with::<true>(forces, scratch, world, law)
    } else {
        evaluate_with::<false>(forces, scratch, world, law)
    }
}

/// Where [`passes`] cuts the rows in two: the first row of the second
/// part, chosen so that each part has about half the work, as estimated
/// from the contacts that touched at the last evaluation (their states
/// follow their pairs through a neighbour build), weighted by what each
/// costs (a wall contact about 2.4 touching pairs, a touching pair about
/// ten candidates or bodies). The bottom of a bed, the low indices of a
/// lattice fill, has the floor's contacts and more pairs a body, and early
/// in a fall it is the only part that touches: a cut at n/2 would give the
/// first part most of the work, and the other thread would wait that out.
/// The cut depends on the state alone, never on the threads:
/// one thread and two run the same additions. Below PARALLEL_MIN one
/// thread runs both parts whatever the cut, which stays at n/2 there (the
/// additions of before).
///
/// `ps` has one state a pair of `row` (`check_pairs`), `ws` nw a body.
fn split_rows(row: &[u32], ps: &[ContactState], ws: &[ContactState], nw: usize) -> usize {
    let n = row.len() - 1;
    if n < PARALLEL_MIN {
        return n / 2;
    }
    const BODY: u64 = 1;
    const CANDIDATE: u64 = 1;
    const PAIR: u64 = 10;
    const WALL: u64 = 24;
    let touching = |s: &[ContactState]| s.iter().filter(|&&c| c != ContactState::Open).count() as u64;
    let work = |i: usize| {
        let (k0, k1) = (row[i] as usize, row[i + 1] as usize);
        BODY + CANDIDATE * (k1 - k0) as u64 + PAIR * touching(&ps[k0..k1]) + WALL * touching(&ws[i * nw..(i + 1) * nw])
    };
    // Σ work(i) over all rows, from the whole arrays at once.
    let total = BODY * n as u64 + CANDIDATE * row[n] as u64 + PAIR * touching(ps) + WALL * touching(ws);
    let mut done = 0;
    for i in 0..n {
        // Row i goes to the first part while that leaves it at most half.
        let next = done + work(i);
        if 2 * next > total {
            // The nearer of the two cuts around the midpoint; both parts
            // keep a body.
            let cut = if 2 * next - total < total - 2 * done { i + 1 } else { i };
            return cut.clamp(1, n - 1);
        }
        done = next;
    }
    n - 1
}

/// The unchecked accesses of the passes rely on this: every pair is (i, j)
/// with i < j < N, and the per-pair state and history have one entry a pair.
fn check_pairs(world: &World) {
    let n = world.particles.len();
    let p = &world.particles;
    assert!(
        [
            p.velocity.len(),
            p.angular_velocity.len(),
            p.radius.len(),
            p.mass.len(),
            p.material.len()
        ]
        .iter()
        .all(|&l| l == n),
        "particle fields of unequal lengths"
    );
    assert!(
        world
            .neighbours
            .pairs
            .iter()
            .all(|q| q[0] < q[1] && (q[1] as usize) < n),
        "pair index out of range"
    );
    assert_eq!(world.pair_state.len(), world.neighbours.pairs.len());
    assert_eq!(world.pair_history.len(), world.neighbours.pairs.len());
    let nm = world.materials.len();
    assert!(
        p.material.iter().all(|&m| (m as usize) < nm) && world.walls.iter().all(|w| (w.material as usize) < nm),
        "material index out of range"
    );
}

fn evaluate_with<const FULL: bool>(
    forces: &mut Evaluation,
    scratch: &mut Scratch,
    world: &mut World,
    law: &HertzHistory,
) -> Result<()> {
    forces.has_torque = law.has_friction() || law.has_rolling();
    let n = world.particles.len();
    let nw = world.walls.len();
    // The near lists (see [`rows_pass`]): only without the records, whose
    // open pairs are all written.
    let (use_list, margin) = scratch.near.refresh(world, !FULL);
    let npairs = world.neighbours.pairs.len();
    if scratch.checked_builds != world.neighbours.builds {
        check_pairs(world);
        scratch.checked_builds = world.neighbours.builds;
    }
    // The law has no moments: the stage keeps none (24 bytes a candidate
    // pair; a stage that reads them starts from zero ones, as this one
    // would leave them).
    if !world.pair_moment.is_empty() {
        world.pair_moment = Vec::new();
    }
    if world.wall_state.len() != n * nw {
        world.wall_state = vec![ContactState::Open; n * nw];
        world.wall_history = vec![[Vec3::zeros(); 2]; n * nw];
    }
    let s = scratch;
    let nm = world.materials.len();
    if s.laws_for != Some((*law, nm)) {
        s.laws = (0..nm * nm)
            .map(|k| {
                let (a, b) = (&world.materials[k / nm], &world.materials[k % nm]);
                let g = liggghts_shear_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
                PairLaw::new(law, world.effective_modulus[k], g)
            })
            .collect();
        s.laws_for = Some((*law, nm));
    }
    let mut pair_records = std::mem::take(&mut forces.pair);
    let mut wall_records = std::mem::take(&mut forces.wall);
    if FULL {
        pair_records.resize(npairs, ContactResult::default());
        wall_records.resize(n * nw, ContactResult::default());
    }
    // State, history and force outputs are taken out of the world so that
    // the passes can read the rest of it.
    let mut ps = std::mem::take(&mut world.pair_state);
    let mut ph = std::mem::take(&mut world.pair_history);
    let mut ws = std::mem::take(&mut world.wall_state);
    let mut wh = std::mem::take(&mut world.wall_history);
    let mut force = std::mem::take(&mut world.particles.force);
    let mut torque = std::mem::take(&mut world.particles.torque);
    force.resize(n, Vec3::zeros());
    torque.resize(n, Vec3::zeros());
    let parallel = n >= PARALLEL_MIN && rayon::current_num_threads() > 1;
    let advance = if forces.evaluations > 0 { forces.drifted } else { 0.0 };
    // The ledger contact by contact, from the lanes.
    let ledger = !FULL && world.ledger_enabled;
    let consts = |mu: f64, mu_r: f64| lanes::Consts {
        advance,
        friction: mu > 0.0,
        limit: law.limit_force,
        mu,
        ledger,
        mu_r,
    };
    s.near_walls.refresh(world);
    let w: &World = world;
    let cx = Cx {
        world: w,
        p: Bodies {
            position: &w.particles.position,
            velocity: &w.particles.velocity,
            angular_velocity: &w.particles.angular_velocity,
            radius: &w.particles.radius,
            mass: &w.particles.mass,
            material: &w.particles.material,
        },
        laws: &s.laws,
        nm,
        pairs: consts(law.mu, law.mu_r),
        walls: consts(law.mu_wall, law.mu_r_wall),
        near: NearLists { use_list, margin },
        wall_near: &s.near_walls.lists,
        wall_near_any: &s.near_walls.any,
        one_size: one_size(&w.particles.radius, &w.particles.mass),
    };
    let pairs = &w.neighbours.pairs[..];
    // The slots are written only with the records on (the walls' pass
    // lists its contacts in `wall_touched`): 48 bytes a particle and wall
    // that a run at N = 10^6 need not hold.
    if FULL {
        s.wall.resize(n * nw, WallSlot::default());
    } else {
        s.wall = Vec::new();
    }

    // First pair of each particle as i.
    if s.row_builds != w.neighbours.builds || s.row.len() != n + 1 {
        s.row.clear();
        s.row.resize(n + 1, 0);
        for p in pairs {
            s.row[p[0] as usize + 1] += 1;
        }
        let longest = s.row.iter().copied().max().unwrap_or(0) as usize;
        for a in 0..n {
            s.row[a + 1] += s.row[a];
        }
        let half = split_rows(&s.row, &ps[..npairs], &ws[..n * nw], nw);
        // The pair pass lists one row at a time, the walls' pass the half's
        // particles.
        s.touching.clear();
        s.touching.resize(longest.max(half), 0);
        s.touching_b.clear();
        s.touching_b.resize(longest.max(n - half), 0);
        s.reach_a = pairs[..s.row[half] as usize]
            .iter()
            .map(|p| p[1] as usize + 1)
            .max()
            .unwrap_or(0)
            .max(half);
        s.half = half;
        s.row_builds = w.neighbours.builds;
    }
    let (mut tally, wall_sums) = passes::<FULL>(
        &cx,
        &mut PassOut {
            force: &mut s.force,
            torque: &mut s.torque,
            force_b: &mut s.force_b,
            torque_b: &mut s.torque_b,
            row: &s.row,
            half: s.half,
            reach_a: s.reach_a,
            touching: &mut s.touching,
            touching_b: &mut s.touching_b,
            near_a: &mut s.near_a,
            near_b: &mut s.near_b,
            ps: &mut ps,
            ph: &mut ph,
            ws: &mut ws,
            wh: &mut wh,
            wall: &mut s.wall,
            wall_touched: &mut s.wall_touched,
            wall_touched_b: &mut s.wall_touched_b,
            pair_records: &mut pair_records,
            wall_records: &mut wall_records,
            force_out: &mut force,
            torque_out: &mut torque,
            work: &mut s.work,
        },
        parallel,
    );
    if FULL {
        // The lists' record of which candidates touched is now stale.
        s.near.forget();
    } else if !use_list {
        // The passes listed the near candidates afresh.
        s.near.listed(w, margin);
    }

    forces.wall_mech.clear();
    forces.wall_total.clear();
    for wall in world.walls.iter_mut() {
        wall.force = Vec3::zeros();
        wall.normal_load = 0.0;
    }
    for part in &wall_sums {
        part.add_to(&mut tally, &mut world.walls);
    }
    if ledger {
        // The work rates of the contacts handed on, in the order of the
        // parts (no per-body sums), and each wall's total force on the
        // particles.
        let p = &world.particles;
        accelerations(&mut s.accel, &force, &torque, &p.mass, &p.inertia, parallel);
        forces.work_rates = Some(WorkRates::of(
            [&s.work[0], &s.work[1]],
            [&s.wall_touched.work, &s.wall_touched_b.work],
            &s.accel,
            [law.mu_r > 0.0, law.mu_r_wall > 0.0],
            [false; 2],
            parallel,
        ));
        forces.mech_force.clear();
        forces.mech_torque.clear();
        forces.wall_total.extend(world.walls.iter().map(|w| -w.force));
        // Each wall's force by mechanism, for a change of its velocity
        // before the kicks (`Evaluation::wall_velocity`).
        forces.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
        for part in [&s.wall_touched.work, &s.wall_touched_b.work] {
            part.add_wall_forces(&mut forces.wall_mech);
        }
        forces.wall_velocity.clear();
        forces.wall_velocity.extend(world.walls.iter().map(|w| w.velocity));
    }
    world.pair_state = ps;
    world.pair_history = ph;
    world.wall_state = ws;
    world.wall_history = wh;
    world.particles.force = force;
    world.particles.torque = torque;
    forces.pair = pair_records;
    forces.wall = wall_records;
    forces.finish(world, tally.energy, tally.counts, tally.worst)
}

/// What the passes write.
struct PassOut<'a> {
    force: &'a mut Vec<Sum4>,
    torque: &'a mut Vec<Sum4>,
    force_b: &'a mut Vec<Sum4>,
    torque_b: &'a mut Vec<Sum4>,
    row: &'a [u32],
    half: usize,
    reach_a: usize,
    touching: &'a mut [u32],
    touching_b: &'a mut [u32],
    near_a: &'a mut NearList,
    near_b: &'a mut NearList,
    ps: &'a mut [ContactState],
    ph: &'a mut [Vec3],
    ws: &'a mut [ContactState],
    wh: &'a mut [[Vec3; 2]],
    wall: &'a mut [WallSlot],
    wall_touched: &'a mut WallTouched,
    wall_touched_b: &'a mut WallTouched,
    pair_records: &'a mut [ContactResult],
    wall_records: &'a mut [ContactResult],
    force_out: &'a mut [Vec3],
    torque_out: &'a mut [Vec3],
    /// The pairs' ledger, A's and B's (`forces::ContactWorks`), with the
    /// ledger on.
    work: &'a mut [ContactWorks; 2],
}

/// Particle i's wall contacts (its row `w` of the wall arrays): adds them
/// to its totals `(f, t)`, returned, and writes their slots, states,
/// histories (and records with `FULL`).
#[inline(always)]
fn walls_of<const FULL: bool>(cx: &Cx, i: usize, w: WallArrays, (mut f, mut t): (Vec3, Vec3)) -> (Vec3, Vec3) {
    let WallArrays {
        state: ws,
        history: wh,
        slot: wslot,
        record: rec,
    } = w;
    let nw = ws.len();
    let r = at!(cx.p.radius, i);
    for wi in 0..nw {
        match cx.wall(i, wi, &wh[wi][0]) {
            Some(c) => {
                let fi = c.force();
                f += fi;
                t += c.torques(cx.walls.mu_r > 0.0)[0];
                wslot[wi] = WallSlot {
                    force: fi,
                    normal_load: c.elastic + c.damping,
                    energy: c.energy,
                    overlap_ratio: c.overlap / r,
                };
                ws[wi] = c.state;
                wh[wi] = [c.history, Vec3::zeros()];
                if FULL {
                    rec[wi] = c.record();
                }
            }
            None => {
                if ws[wi] != ContactState::Open {
                    ws[wi] = ContactState::Open;
                    wh[wi] = [Vec3::zeros(); 2];
                }
                if FULL {
                    rec[wi] = open();
                }
            }
        }
    }
    (f, t)
}

/// One touching pair's slot and its tally.
#[inline(always)]
fn pair_slot(c: &Touch, i: usize, ri: f64, rj: f64, rolling: bool, tally: &mut Tally) -> Slot {
    tally.add(c.state, c.overlap / ri.min(rj), i, c.energy);
    let [torque_i, torque_j] = c.torques(rolling);
    Slot {
        force: c.force(),
        torque_i,
        torque_j,
    }
}

/// The radius and mass every body has, if all have the same (bit for bit):
/// one sweep over both, in blocks without an early exit inside (they then
/// compile to vector compares).
fn one_size(radius: &[f64], mass: &[f64]) -> Option<(f64, f64)> {
    let (&r, &m) = (radius.first()?, mass.first()?);
    let same = |x: &[f64], v: f64| {
        x.chunks(64)
            .all(|b| b.iter().fold(true, |all, y| all & (y.to_bits() == v.to_bits())))
    };
    (same(radius, r) && same(mass, m)).then_some((r, m))
}

/// Up to [`LP`] touching pairs waiting to be computed together.
struct Batch {
    lanes: lanes::Lanes<LP>,
    /// Pair index (local to the pass's arrays), i and j of each lane.
    k: [u32; LP],
    i: [u32; LP],
    j: [u32; LP],
    m: usize,
    /// One material: the lanes' law constants, set once, stay.
    one_law: bool,
}

/// Lanes for a pass's batches (of particle–wall contacts with `wall`):
/// with one material its law constants, and with one size the radii and
/// masses, set once (they stay). Returns them and whether the law is set.
#[inline(always)]
fn batch_lanes(cx: &Cx, wall: bool) -> (lanes::Lanes<LP>, bool) {
    let mut lanes = if wall {
        lanes::Lanes::for_walls()
    } else {
        Default::default()
    };
    let single = cx.single_law();
    let one_law = single.is_some();
    if let Some(law) = single {
        lanes.law = law;
    }
    if let Some((r, m)) = cx.one_size {
        lanes.set_one_size(r, m);
    }
    (lanes, one_law)
}

impl Batch {
    fn new(cx: &Cx) -> Self {
        let (lanes, one_law) = batch_lanes(cx, false);
        Batch {
            lanes,
            k: [0; LP],
            i: [0; LP],
            j: [0; LP],
            m: 0,
            one_law,
        }
    }

    /// Gathers pair (i, j) into the next lane.
    #[inline(always)]
    fn push(&mut self, cx: &Cx, k: usize, i: usize, j: usize, xi: Vec3, hist: &Vec3) {
        let (l, b, p) = (self.m, &mut self.lanes, &cx.p);
        let put = |a: &mut [[f64; LP]; 3], v: Vec3| {
            a[0][l] = v.x;
            a[1][l] = v.y;
            a[2][l] = v.z;
        };
        put(&mut b.d, xi - at!(p.position, j));
        put(&mut b.vrel, at!(p.velocity, i) - at!(p.velocity, j));
        // Without friction the law reads no spring ([`lanes::core_trial`]),
        // and without rolling resistance either no spin: none gathered.
        if cx.pairs.friction || cx.pairs.mu_r > 0.0 {
            put(&mut b.wi, at!(p.angular_velocity, i));
            put(&mut b.wj, at!(p.angular_velocity, j));
        }
        if cx.pairs.friction {
            put(&mut b.hist, *hist);
        }
        if !b.one_size {
            b.ri[l] = at!(p.radius, i);
            b.rj[l] = at!(p.radius, j);
            b.mi[l] = at!(p.mass, i);
            b.mj[l] = at!(p.mass, j);
        }
        self.k[l] = k as u32;
        self.i[l] = i as u32;
        self.j[l] = j as u32;
        self.m += 1;
    }

    /// Computes the batch (lanes past `m` copy lane 0); each pair, in order,
    /// is tallied, its state and history written to `ps`, `ph`, and its
    /// contribution added to `sums`.
    #[inline(always)]
    fn flush(&mut self, cx: &Cx, tally: &mut Tally, ps: &mut [ContactState], ph: &mut [Vec3], sums: &mut Sums) {
        let m = self.m;
        if m == 0 {
            return;
        }
        if !self.one_law {
            let p = &cx.p;
            for l in 0..m {
                let (i, j) = (self.i[l] as usize, self.j[l] as usize);
                let law = cx.law_of(at!(p.material, i) as usize, at!(p.material, j) as usize);
                for (q, x) in law.into_iter().enumerate() {
                    self.lanes.law[q][l] = x;
                }
            }
        }
        self.lanes.pad(m);
        // Inlined: [`rows_pass`] compiles it at the CPU's width.
        lanes::run_lanes(&mut self.lanes, &cx.pairs);
        emit(cx, &self.lanes, (m, &self.k, &self.i, &self.j), tally, ps, ph, sums);
        self.m = 0;
    }
}

/// Hands on the first `m` lanes of a computed batch `b` (pairs `k`, bodies
/// `i`, `j`), in order: their states counted ([`Tally::count_lanes`]) and
/// tallied, each pair's state and history written to `ps`, `ph` at its
/// index `k[l]`, and its contribution added to `sums`. (A free function:
/// as a method of the batch, reading `m` and the indices from it, the
/// ledger's loops did not compile to SIMD code.)
#[inline(always)]
fn emit(
    cx: &Cx,
    b: &lanes::Lanes<LP>,
    (m, k, i, j): (usize, &[u32; LP], &[u32; LP], &[u32; LP]),
    tally: &mut Tally,
    ps: &mut [ContactState],
    ph: &mut [Vec3],
    sums: &mut Sums,
) {
    let friction = cx.pairs.friction;
    tally.count_lanes(friction, &b.sticks[..m]);
    // The lanes past m repeat lane 0, a valid contact.
    let may_exceed = tally.any_may_exceed(&b.overlap, &b.ri, &b.rj);
    let g = |a: &[[f64; LP]; 3], l: usize| Vec3::new(a[0][l], a[1][l], a[2][l]);
    #[cfg(target_arch = "x86_64")]
    let avx = crate::simd::width() >= 1;
    #[cfg(not(target_arch = "x86_64"))]
    let avx = false;
    if avx {
        // SAFETY: the CPU has AVX2, hence AVX; the pairs are the part's.
        #[cfg(target_arch = "x86_64")]
        unsafe {
            sums.add_lanes_avx(b, m, i, j, friction || cx.pairs.mu_r > 0.0);
        }
    }
    for l in 0..m {
        let state = lane_state(friction, b.sticks[l]);
        let (kl, il) = (k[l] as usize, i[l] as usize);
        if may_exceed {
            tally.overlap(b.overlap[l], b.ri[l], b.rj[l], il);
        }
        tally.energy += b.energy[l];
        if !avx {
            let slot = Slot {
                force: g(&b.force, l),
                torque_i: g(&b.torque_i, l),
                torque_j: g(&b.torque_j, l),
            };
            sums.add(il, j[l] as usize, &slot);
        }
        ps[kl] = state;
        ph[kl] = g(&b.history, l);
    }
    if let Some(work) = sums.work.as_deref_mut() {
        ledger_of_lanes(work, &b.ledger, (m, i, j), &b.sticks, cx.pairs.mu_r > 0.0);
    }
}

/// The first `m` lanes of a computed batch onto `work` as one
/// [`WorkChunk`] (its lanes past `m` zero), and their powers to its sums,
/// in order (`i`, `j`: their bodies); the couples (the cdt torques) only
/// with `rolling` (without, the rates do not read them).
#[inline(always)]
fn ledger_of_lanes(
    work: &mut ContactWorks,
    b: &lanes::Ledger<LP>,
    (m, i, j): (usize, &[u32; LP], &[u32; LP]),
    sticks: &[bool; LP],
    rolling: bool,
) {
    const _: () = assert!(LP == WORK_LANES);
    for l in 0..LP {
        let (on, stick) = (l < m, sticks[l]);
        let (d, s, r) = (b.power_damping[l], b.power_spring[l], b.power_rolling[l]);
        work.power[DAMPING][l] += if on { d } else { 0.0 };
        work.power[STATIC][l] += if on && stick { s } else { 0.0 };
        work.power[SLIDING][l] += if on && !stick { s } else { 0.0 };
        work.power[ROLLING][l] += if on { r } else { 0.0 };
    }
    // Written in place (a chunk is a kilobyte), every field but the twist
    // (this law has none: the rates do not read it).
    let c = work.next();
    (c.normal, c.lever_i, c.lever_j) = (b.normal, b.lever_i, b.lever_j);
    (c.i, c.j) = (*i, *j);
    c.spring_mech = sticks.map(|s| if s { STATIC } else { SLIDING } as u8);
    c.couple_mech = [ROLLING as u8; LP];
    // Lanes past m zero (a select, not a shorter loop: the loop compiles to
    // SIMD code); their normals and levers, lane 0's, are finite.
    for q in 0..3 {
        for l in 0..LP {
            let on = l < m;
            c.damping[q][l] = if on { b.damping[q][l] } else { 0.0 };
            c.spring[q][l] = if on { b.spring[q][l] } else { 0.0 };
        }
    }
    if rolling {
        for q in 0..3 {
            for l in 0..LP {
                c.couple[q][l] = if l < m { b.rolling[q][l] } else { 0.0 };
            }
        }
    }
}

/// Up to [`LP`] touching particle–wall contacts waiting to be
/// computed together (with `FULL` the walls are computed one at a time by
/// [`walls_of`]).
struct WallBatch {
    /// [`lanes::Lanes::for_walls`].
    lanes: lanes::Lanes<LP>,
    /// Particle, and index of the contact in the part's wall arrays.
    i: [u32; LP],
    c: [u32; LP],
    m: usize,
    /// One material: the lanes' law constants, set once, stay.
    one_law: bool,
}

impl WallBatch {
    fn new(cx: &Cx) -> Self {
        let (lanes, one_law) = batch_lanes(cx, true);
        WallBatch {
            lanes,
            i: [0; LP],
            c: [0; LP],
            m: 0,
            one_law,
        }
    }

    /// Particle i's contact with wall `wi` (normal `n`, overlap `h`) into
    /// the next lane; `c` indexes the contact in the part's wall arrays.
    #[inline(always)]
    fn push(&mut self, cx: &Cx, i: usize, (wi, c): (usize, usize), (n, h): (Vec3, f64), hist: &Vec3) {
        let (l, b, p) = (self.m, &mut self.lanes, &cx.p);
        let wall = &cx.world.walls[wi];
        let put = |a: &mut [[f64; LP]; 3], v: Vec3| {
            a[0][l] = v.x;
            a[1][l] = v.y;
            a[2][l] = v.z;
        };
        put(&mut b.d, n);
        put(&mut b.vrel, at!(p.velocity, i) - wall.velocity);
        // As the pairs' (`Batch::push`).
        if cx.walls.friction || cx.walls.mu_r > 0.0 {
            put(&mut b.wi, at!(p.angular_velocity, i));
        }
        if cx.walls.friction {
            put(&mut b.hist, *hist);
        }
        b.overlap[l] = h;
        if !b.one_size {
            b.ri[l] = at!(p.radius, i);
            b.mi[l] = at!(p.mass, i);
        }
        if !self.one_law {
            let law = cx.law_of(at!(p.material, i) as usize, wall.material as usize);
            for (q, x) in law.into_iter().enumerate() {
                b.law[q][l] = x;
            }
        }
        self.i[l] = i as u32;
        self.c[l] = c as u32;
        self.m += 1;
    }

    /// Computes the batch (lanes past `m` copy lane 0: contacts with wall
    /// `wi`) and, in order, adds each contact to its particle's totals
    /// (indexed from particle `a0`), writes its state and history, and
    /// appends it to `touched`.
    #[inline(always)]
    fn flush(
        &mut self,
        cx: &Cx,
        (a0, wi): (usize, usize),
        totals: &mut Totals,
        w: &mut WallArrays,
        touched: &mut WallTouched,
    ) {
        let (fo, to, ws, wh) = (&mut *totals.force, &mut *totals.torque, &mut *w.state, &mut *w.history);
        let m = self.m;
        if m == 0 {
            return;
        }
        let b = &mut self.lanes;
        b.pad(m);
        // Inlined: [`walls_pass`] compiles it at the CPU's width.
        lanes::run_lanes(b, &cx.walls);
        let g = |a: &[[f64; LP]; 3], l: usize| Vec3::new(a[0][l], a[1][l], a[2][l]);
        for l in 0..m {
            let (q, c) = (self.i[l] as usize - a0, self.c[l] as usize);
            let force = g(&b.force, l);
            fo[q] += force;
            to[q] += g(&b.torque_i, l);
            touched.list.push(WallTouch {
                i: self.i[l],
                wall: wi as u32,
                sticks: b.sticks[l],
                slot: WallSlot {
                    force,
                    normal_load: b.normal_load[l],
                    energy: b.energy[l],
                    overlap_ratio: b.overlap[l] / b.ri[l],
                },
            });
            ws[c] = if b.sticks[l] {
                ContactState::Static
            } else {
                ContactState::Sliding
            };
            wh[c] = [g(&b.history, l), Vec3::zeros()];
        }
        if cx.walls.ledger {
            let wall = [wi as u32; LP];
            ledger_of_lanes(
                &mut touched.work,
                &b.ledger,
                (m, &self.i, &wall),
                &b.sticks,
                cx.walls.mu_r > 0.0,
            );
        }
        self.m = 0;
    }
}

/// How many touching wall contacts ahead [`walls_lanes`] asks for a
/// contact's history ([`crate::simd::prefetch`]). Those entries of the
/// (particle, wall) arrays are far apart (about one particle in eight
/// touches a wall), so each would be a cache miss when its turn came;
/// eight ahead is far enough for the load to overlap the batches before it.
const WALL_AHEAD: usize = 8;

/// The walls of a part's bodies `a0..` (their wall arrays `w`), one after
/// the other, each touching contact computed in lanes and added to its
/// particle's `totals` at the batch's flush: the same additions, in the
/// same order, as [`walls_of`] one contact at a time. The touching
/// contacts are appended to `touched`, a run a wall. `list` is the part's
/// scratch (room for its bodies).
#[inline(always)]
fn walls_lanes(
    cx: &Cx,
    a0: usize,
    totals: &mut Totals,
    w: &mut WallArrays,
    touched: &mut WallTouched,
    list: &mut [u32],
) {
    let nw = cx.world.walls.len();
    // Made at the first touching contact (a batch is some kilobytes to
    // set up: a part with none, or a lone particle in flight, pays nothing).
    let mut batch = None;
    for wi in 0..nw {
        let (m, opened) = cx.wall_scan(wi, a0, w.state, nw, list);
        let end = list.len() - 1;
        for r in 0..opened {
            let c = list[end - r] as usize * nw + wi;
            w.state[c] = ContactState::Open;
            w.history[c] = [Vec3::zeros(); 2];
        }
        if m == 0 {
            continue;
        }
        let batch = batch.get_or_insert_with(|| WallBatch::new(cx));
        let start = touched.list.len();
        for (t, &q) in list[..m].iter().enumerate() {
            // The contacts' history, WALL_AHEAD contacts on: the (particle,
            // wall) array is read here at scattered entries.
            if let Some(&qa) = list[..m].get(t + WALL_AHEAD) {
                crate::simd::prefetch(w.history, qa as usize * nw + wi);
            }
            let q = q as usize;
            let c = q * nw + wi;
            if let Some(geometry) = cx.wall_geometry(a0 + q, wi) {
                batch.push(cx, a0 + q, (wi, c), geometry, &w.history[c][0]);
                if batch.m == LP {
                    batch.flush(cx, (a0, wi), totals, w, touched);
                }
            }
        }
        batch.flush(cx, (a0, wi), totals, w, touched);
        touched.runs.push((start, touched.list.len()));
    }
}

crate::simd::simd_versions! {
    /// [`walls_lanes`] compiled for the CPU's widest SIMD width: the wall
    /// lanes' law inlined into it, so that its inputs and results can stay
    /// in registers (the lanes, one dispatch a batch before, went through
    /// memory).
    fn walls_pass, walls_pass_versions(
        cx: &Cx,
        a0: usize,
        totals: &mut Totals,
        w: &mut WallArrays,
        touched: &mut WallTouched,
        list: &mut [u32],
    ) = walls_lanes;
}

/// A part's rows `i0..i1` of the candidate pairs (`row[i]..row[i + 1]`
/// are particle i's), the first of them pair `kb`.
#[derive(Clone, Copy)]
struct Rows<'a> {
    i0: usize,
    i1: usize,
    row: &'a [u32],
    kb: usize,
}

impl Rows<'_> {
    /// The rows' candidate pairs, from pair `kb` on.
    fn pairs<'w>(&self, cx: &Cx<'w>) -> &'w [[u32; 2]] {
        &cx.world.neighbours.pairs[self.kb..self.row[self.i1] as usize]
    }

    /// Particle i's row, indexed from pair `kb`.
    #[inline(always)]
    fn of(&self, i: usize) -> (usize, usize) {
        (self.row[i] as usize - self.kb, self.row[i + 1] as usize - self.kb)
    }
}

/// Pass 1 over `rows`: each touching pair's contribution, in pair order, to
/// `sums`; its state and history (and record with `FULL`) into `arrays`.
/// Returns the tally. With `FULL` one pair at a time with its record,
/// else [`rows_pass`].
#[inline(always)]
fn pairs_pass<const FULL: bool>(
    cx: &Cx,
    rows: Rows,
    arrays: &mut PairArrays,
    touching: &mut [u32],
    near: &mut NearList,
    sums: &mut Sums,
) -> Tally {
    let pairs = rows.pairs(cx);
    let radius = cx.p.radius;
    let mut tally = Tally::new();
    if !FULL {
        rows_pass(
            cx,
            &rows,
            (arrays.state, arrays.history),
            touching,
            near,
            &mut tally,
            sums,
        );
        return tally;
    }
    for i in rows.i0..rows.i1 {
        let m = cx.touching_of_row::<FULL, false>(i, rows.of(i), pairs, arrays, touching, near);
        let xi = at!(cx.p.position, i);
        for q in 0..m {
            let k = at!(touching, q) as usize;
            let j = at!(pairs, k)[1] as usize;
            // One at a time, with the full record (same bits as a lane).
            let c = cx.pair(i, j, xi - at!(cx.p.position, j), &arrays.history[k]);
            let sl = pair_slot(&c, i, at!(radius, i), at!(radius, j), cx.pairs.mu_r > 0.0, &mut tally);
            sums.add(i, j, &sl);
            arrays.state[k] = c.state;
            arrays.history[k] = c.history;
            arrays.record[k] = c.record();
        }
    }
    tally
}

/// The portable pair pass over `rows`: the touching pairs gathered into
/// batches of [`LP`] lanes ([`Batch`]), computed and handed on in pair
/// order, their states and histories written to `(ps, ph)` (the part's
/// [`PairArrays`] as plain slices, not read through a struct in the
/// loops: more instructions a pair).
///
/// The candidates tested are those of each row in turn, or, with
/// `cx.near.use_list`, only the part's near candidates that the last pass
/// over the rows listed in `near` (gap below `cx.near.margin`, as the last
/// such pass listed them): a pair not listed cannot touch while no
/// particle has moved half the margin since (checked by the caller), and
/// its state is open (that pass reset it), so both find the same touching
/// pairs in the same order: the same bits. In the settled bed nearly every
/// listed candidate touches, so the list's test is a branch that predicts.
#[inline(always)]
fn rows_lanes(
    cx: &Cx,
    rows: &Rows,
    (ps, ph): (&mut [ContactState], &mut [Vec3]),
    touching: &mut [u32],
    near: &mut NearList,
    tally: &mut Tally,
    sums: &mut Sums,
) {
    let (p, pairs) = (&cx.p, rows.pairs(cx));
    // No candidate: no batch to set up (some kilobytes; a lone particle
    // pays nothing).
    if cx.near.use_list && near.len == 0 {
        return;
    }
    if !cx.near.use_list && pairs.is_empty() {
        near.len = 0;
        return;
    }
    let mut batch = Batch::new(cx);
    if cx.near.use_list {
        let NearList {
            pairs: np,
            k: nk,
            was,
            len,
        } = near;
        for ((&[i, j], &k), was) in np.iter().zip(&*nk).zip(was.iter_mut()).take(*len) {
            let (i, j, k) = (i as usize, j as usize, k as usize);
            let xi = at!(p.position, i);
            let d = xi - at!(p.position, j);
            let reach = at!(p.radius, i) + at!(p.radius, j);
            let touches = d.norm_squared() < reach * reach;
            if touches {
                batch.push(cx, k, i, j, xi, &ph[k]);
                if batch.m == LP {
                    batch.flush(cx, tally, ps, ph, sums);
                }
            } else if *was != 0 {
                // Opened since the last evaluation: an open pair's history
                // is zero.
                ps[k] = ContactState::Open;
                ph[k] = Vec3::zeros();
            }
            *was = touches as u8;
        }
    } else {
        // Room for every candidate of the part.
        if near.k.len() < pairs.len() {
            near.pairs.resize(pairs.len(), [0; 2]);
            near.k.resize(pairs.len(), 0);
            near.was.resize(pairs.len(), 0);
        }
        near.len = 0;
        for i in rows.i0..rows.i1 {
            let arrays = &mut PairArrays {
                state: ps,
                history: ph,
                record: &mut [],
            };
            let m = cx.touching_of_row::<false, true>(i, rows.of(i), pairs, arrays, touching, near);
            let xi = at!(p.position, i);
            for q in 0..m {
                let k = at!(touching, q) as usize;
                let j = at!(pairs, k)[1] as usize;
                batch.push(cx, k, i, j, xi, &ph[k]);
                if batch.m == LP {
                    batch.flush(cx, tally, ps, ph, sums);
                }
            }
        }
    }
    batch.flush(cx, tally, ps, ph, sums);
}

crate::simd::simd_versions! {
    /// [`rows_lanes`] compiled for the CPU's widest SIMD width, the lanes'
    /// law inlined into it (as the walls' [`walls_pass`]).
    fn rows_pass, rows_versions(
        cx: &Cx,
        rows: &Rows,
        arrays: (&mut [ContactState], &mut [Vec3]),
        touching: &mut [u32],
        near: &mut NearList,
        tally: &mut Tally,
        sums: &mut Sums,
    ) = rows_lanes;
}

/// The first `len` of an array kept only with the records (`FULL`), else
/// none.
fn kept<const FULL: bool, T>(v: &mut [T], len: usize) -> &mut [T] {
    if FULL {
        &mut v[..len]
    } else {
        &mut []
    }
}

/// The passes, on one thread or two with the same bits. The rows are cut
/// at `half` (made by [`split_rows`] at each neighbour build) into two
/// parts, A (rows of i < half) and B:
///
/// - pass 1, A: each pair of A scattered into `force`/`torque` (bodies of A
///   start at m g and 0, bodies of B at 0 — they receive only A's pairs
///   with j ≥ half); B, at the same time on a second thread: each pair of
///   B into `force_b`/`torque_b` (bodies of B only, from 0);
/// - pass 2, by halves: a body of A totals `force` + its walls; a body of B
///   totals (m g + `force`) + `force_b` + its walls. Each part runs its
///   pass 2 right after its pass 1 (one join a step, not two). B's bodies
///   from `reach_a` on receive none of A's pairs: B totals them first,
///   then waits until A's pass 1 has finished writing `force` (a flag) to
///   total those below `reach_a`, which receive A's pairs with j ≥ half;
/// - then each part lists its bodies' touching wall contacts
///   ([`wall_sums`]).
///
/// Each sum runs in pair order within its part, so one thread (A then B)
/// and two (A beside B) perform the same additions. Returns the pairs'
/// tally, A's then B's, and the two parts' wall contacts.
fn passes<const FULL: bool>(cx: &Cx, o: &mut PassOut, parallel: bool) -> (Tally, [WallSums; 2]) {
    let w = cx.world;
    let n = w.particles.len();
    let nw = w.walls.len();
    let half = o.half;
    let (fa, ta, fb, tb) = (&mut *o.force, &mut *o.torque, &mut *o.force_b, &mut *o.torque_b);
    // Sized here, filled by each part (its sums' only writer) on its thread.
    fa.resize(n, Sum4::default());
    ta.resize(n, Sum4::default());
    fb.resize(n - half, Sum4::default());
    tb.resize(n - half, Sum4::default());
    // A's sums cover the bodies its pairs reach (`reach_a`: A's own and the
    // first few of B's, its pairs' j) and B's totals read B's bodies'
    // entries once A's pairs are done (`a_done`), through this pointer.
    let sums_a = SharedSums {
        force: fa.as_mut_ptr(),
        torque: ta.as_mut_ptr(),
    };
    let a_done = std::sync::atomic::AtomicBool::new(false);
    let mass = &w.particles.mass[..];
    let npairs = w.neighbours.pairs.len();
    let row = &o.row[..n + 1];
    let reach_a = o.reach_a;
    assert!(half <= reach_a && reach_a <= n);
    let kh = row[half] as usize;
    let (pairs_a, pairs_b) = PairArrays {
        state: &mut o.ps[..npairs],
        history: &mut o.ph[..npairs],
        record: kept::<FULL, _>(o.pair_records, npairs),
    }
    .split_at(kh);
    let (touch_a, touch_b) = (&mut *o.touching, &mut *o.touching_b);
    let (near_a, near_b) = (&mut *o.near_a, &mut *o.near_b);
    let mut walls = WallArrays {
        state: &mut o.ws[..n * nw],
        history: &mut o.wh[..n * nw],
        slot: kept::<FULL, _>(o.wall, n * nw),
        record: kept::<FULL, _>(o.wall_records, n * nw),
    };
    let (walls_a, walls_b) = walls.split_at(half * nw);
    let (wt_a, wt_b) = (&mut *o.wall_touched, &mut *o.wall_touched_b);
    let [work_a, work_b] = &mut *o.work;
    work_a.clear();
    work_b.clear();
    let ledger = cx.pairs.ledger;
    let mut out = Totals {
        force: &mut o.force_out[..n],
        torque: &mut o.torque_out[..n],
    };
    let (out_a, out_b) = out.split_at(half);
    // Pass 2 of a part: totals and walls of its bodies a0.. (`fb`, `tb`:
    // B's sums, empty for A).
    let totals = |a0: usize,
                  out: &mut Totals,
                  walls: &mut WallArrays,
                  list: &mut [u32],
                  touched: &mut WallTouched,
                  fb: &[Sum4],
                  tb: &[Sum4]| {
        for q in 0..out.force.len() {
            let i = a0 + q;
            // A's pairs reach no body from `reach_a` on: its sums there are
            // zero (and were not written).
            let (fai, tai) = if i < reach_a {
                // SAFETY: i < reach_a ≤ n, the length of A's sums, which A
                // has finished writing (this is A after its pairs, or B after
                // `a_done`).
                unsafe { sums_a.at(i) }
            } else {
                (Vec3::zeros(), Vec3::zeros())
            };
            let (mut f, mut t) = if i < half {
                (fai, tai)
            } else {
                (
                    (mass[i] * w.gravity + fai) + fb[i - half].vec(),
                    tai + tb[i - half].vec(),
                )
            };
            if FULL && nw > 0 {
                (f, t) = walls_of::<FULL>(cx, i, walls.row(q * nw, nw), (f, t));
            }
            out.force[q] = f;
            out.torque[q] = t;
        }
        if FULL {
            return;
        }
        walls_pass(cx, a0, out, walls, touched, list);
    };
    // A part's wall contacts for the serial reduction: in its slots where
    // the records are on, else in its list.
    let reduce = |a0: usize, walls: &WallArrays, touched: &WallTouched| {
        if FULL {
            wall_sums(cx, a0, walls.state, walls.slot)
        } else {
            wall_sums_listed(touched)
        }
    };
    let (totals, a_done) = (&totals, &a_done);
    let part_a = move || {
        let (mut pairs_a, mut walls_a, mut out_a) = (pairs_a, walls_a, out_a);
        let tally = {
            // SAFETY: the pointers span A's n ≥ reach_a sums; nothing else
            // reads them before `a_done`, and these slices end before it is
            // set.
            let (fa, ta) = unsafe { sums_a.slices(reach_a) };
            for (f, m) in fa.iter_mut().zip(&mass[..half]) {
                *f = Sum4::of(*m * w.gravity);
            }
            fa[half..].fill(Sum4::default());
            ta.fill(Sum4::default());
            let rows = Rows {
                i0: 0,
                i1: half,
                row,
                kb: 0,
            };
            pairs_pass::<FULL>(
                cx,
                rows,
                &mut pairs_a,
                touch_a,
                near_a,
                &mut Sums {
                    force: fa,
                    torque: ta,
                    base: 0,
                    work: ledger.then_some(work_a),
                },
            )
        };
        a_done.store(true, std::sync::atomic::Ordering::Release);
        wt_a.list.clear();
        wt_a.runs.clear();
        wt_a.work.clear();
        totals(0, &mut out_a, &mut walls_a, touch_a, wt_a, &[], &[]);
        (tally, reduce(0, &walls_a, wt_a))
    };
    let part_b = move || {
        let (mut pairs_b, mut walls_b, mut out_b) = (pairs_b, walls_b, out_b);
        fb.fill(Sum4::default());
        tb.fill(Sum4::default());
        let rows = Rows {
            i0: half,
            i1: n,
            row,
            kb: kh,
        };
        let tally = pairs_pass::<FULL>(
            cx,
            rows,
            &mut pairs_b,
            touch_b,
            near_b,
            &mut Sums {
                force: fb,
                torque: tb,
                base: half,
                work: ledger.then_some(work_b),
            },
        );
        // B's totals of the bodies A's pairs reach need A's sums of them
        // (on one thread A has run): the others' first, while A may still
        // be at its pairs. Each body's total is its own, so the order of
        // bodies does not change a bit.
        let near = reach_a - half;
        let (mut out_near, mut out_far) = out_b.split_at(near);
        let (mut walls_near, mut walls_far) = walls_b.split_at(near * nw);
        wt_b.list.clear();
        wt_b.runs.clear();
        wt_b.work.clear();
        totals(reach_a, &mut out_far, &mut walls_far, touch_b, wt_b, fb, tb);
        while !a_done.load(std::sync::atomic::Ordering::Acquire) {
            std::hint::spin_loop();
        }
        totals(half, &mut out_near, &mut walls_near, touch_b, wt_b, fb, tb);
        (tally, reduce(half, &walls_b, wt_b))
    };
    let ((tally_a, walls_a), (tally_b, walls_b)) = if parallel {
        rayon::join(part_a, part_b)
    } else {
        (part_a(), part_b())
    };
    (tally_a.then(tally_b), [walls_a, walls_b])
}

/// A part's touching wall contacts, gathered on its thread in (particle,
/// wall) order, for [`WallSums::add_to`].
struct WallSums {
    /// Their counts and worst overlap (the energy is in `touching`).
    tally: Tally,
    /// Each one's wall, elastic energy (J), force on the particle (N) and
    /// normal load (N).
    touching: Vec<(usize, f64, Vec3, f64)>,
}

impl WallSums {
    /// Adds the part's contacts to the running `tally` (the pairs', then
    /// the parts' in order) and to the walls' force and load, one contact
    /// at a time in (particle, wall) order: the additions of one serial
    /// loop over all the wall contacts, so the same bits. What is left
    /// serial is a sweep over a short list; finding the touching contacts
    /// among the near-wall particles' slots ran on the parts' threads.
    fn add_to(&self, tally: &mut Tally, walls: &mut [crate::walls::Wall]) {
        // Counts and worst overlap as `Tally::then` merges them (the
        // part's energy is zero: its energies are added below, in order).
        *tally = tally.then(self.tally);
        for &(wi, energy, force, load) in &self.touching {
            tally.energy += energy;
            walls[wi].force -= force;
            walls[wi].normal_load += load;
        }
    }
}

/// The wall contacts of the part's bodies a0.. (`ws`, `wsl`: their
/// entries, nw a body), on the part's thread: only particles near a wall
/// can touch one (`forces::near_walls`).
fn wall_sums(cx: &Cx, a0: usize, ws: &[ContactState], wsl: &[WallSlot]) -> WallSums {
    let nw = cx.world.walls.len();
    let mut sums = WallSums {
        tally: Tally::new(),
        touching: Vec::new(),
    };
    if nw == 0 {
        return sums;
    }
    let len = ws.len() / nw;
    let any = cx.wall_near_any;
    let any = &any[any.partition_point(|&i| (i as usize) < a0)..any.partition_point(|&i| (i as usize) < a0 + len)];
    let t = &mut sums.tally;
    for &i in any {
        let q = i as usize - a0;
        for wi in 0..nw {
            let c = q * nw + wi;
            let state = ws[c];
            if state == ContactState::Open {
                continue;
            }
            let r = &wsl[c];
            sums.touching.push((wi, r.energy, r.force, r.normal_load));
            t.counts.add(state);
            t.counts.wall += 1;
            if r.overlap_ratio > t.worst.0 {
                t.worst = (r.overlap_ratio, i as usize);
            }
        }
    }
    sums
}

/// [`wall_sums`] from a part's listed contacts ([`WallTouched`]): its
/// runs, one a wall and a call of [`walls_lanes`], each in particle order,
/// merged into (particle, wall) order, the order in which [`wall_sums`]
/// meets the same contacts in the slots (so [`WallSums::add_to`] makes
/// the same additions: the same bits).
fn wall_sums_listed(touched: &WallTouched) -> WallSums {
    let mut sums = WallSums {
        tally: Tally::new(),
        touching: Vec::with_capacity(touched.list.len()),
    };
    let t = &mut sums.tally;
    let list = &touched.list;
    let mut heads: Vec<(usize, usize)> = touched.runs.iter().copied().filter(|(a, b)| a < b).collect();
    let key = |c: &WallTouch| (c.i, c.wall);
    while !heads.is_empty() {
        // The run whose next contact comes first (a handful of runs: the
        // walls, twice for a part that totals its bodies in two calls).
        let mut r = 0;
        for s in 1..heads.len() {
            if key(&list[heads[s].0]) < key(&list[heads[r].0]) {
                r = s;
            }
        }
        let c = &list[heads[r].0];
        heads[r].0 += 1;
        if heads[r].0 == heads[r].1 {
            heads.swap_remove(r);
        }
        let s = &c.slot;
        sums.touching.push((c.wall as usize, s.energy, s.force, s.normal_load));
        t.counts.add(if c.sticks {
            ContactState::Static
        } else {
            ContactState::Sliding
        });
        t.counts.wall += 1;
        if s.overlap_ratio > t.worst.0 {
            t.worst = (s.overlap_ratio, c.i as usize);
        }
    }
    sums
}

/// A's force and torque sums, shared between the two parts of
/// [`passes`] (written by A, then read by B's totals after A's flag).
#[derive(Clone, Copy)]
struct SharedSums {
    force: *mut Sum4,
    torque: *mut Sum4,
}

impl SharedSums {
    /// Body i's sums.
    ///
    /// # Safety
    /// i is below the sums' length, and no one writes them meanwhile.
    #[inline(always)]
    unsafe fn at(&self, i: usize) -> (Vec3, Vec3) {
        ((*self.force.add(i)).vec(), (*self.torque.add(i)).vec())
    }

    /// The sums as slices of length `n`, for their writer.
    ///
    /// # Safety
    /// `n` is their length, and no one else reads or writes them meanwhile.
    #[allow(clippy::mut_from_ref)]
    unsafe fn slices<'a>(&self, n: usize) -> (&'a mut [Sum4], &'a mut [Sum4]) {
        (
            std::slice::from_raw_parts_mut(self.force, n),
            std::slice::from_raw_parts_mut(self.torque, n),
        )
    }
}

// SAFETY: the parts' accesses are ordered by the `a_done` flag (see `passes`).
unsafe impl Send for SharedSums {}
unsafe impl Sync for SharedSums {}

#[cfg(test)]
mod tests {
    use super::*;

    /// One size only where every radius and every mass are the same bits;
    /// a body that differs anywhere, in either, past a block of 64 too,
    /// takes the batches back to one radius and mass a lane.
    #[test]
    fn one_size_only_where_every_body_has_the_same_radius_and_mass() {
        let (r, m) = (1e-3, 1.05e-5);
        let (radius, mass) = (vec![r; 200], vec![m; 200]);
        assert_eq!(one_size(&radius, &mass), Some((r, m)));
        for at in [0, 63, 64, 199] {
            let mut other = radius.clone();
            other[at] = r * (1.0 + f64::EPSILON);
            assert_eq!(one_size(&other, &mass), None, "radius {at}");
            let mut other = mass.clone();
            other[at] = 2.0 * m;
            assert_eq!(one_size(&radius, &other), None, "mass {at}");
        }
        assert_eq!(one_size(&[], &[]), None);
        assert_eq!(one_size(&[r], &[m]), Some((r, m)));
    }

    /// The listed wall contacts come out in (particle, wall) order whatever
    /// the order of their runs (part B lists its far bodies first), with
    /// the counts and the first of equal worst overlaps.
    #[test]
    fn listed_wall_contacts_are_reduced_in_particle_then_wall_order() {
        let c = |i: u32, wall: u32, sticks: bool, ratio: f64| WallTouch {
            i,
            wall,
            sticks,
            slot: WallSlot {
                force: Vec3::new(i as f64, wall as f64, 0.0),
                normal_load: 1.0,
                energy: (10 * i + wall) as f64,
                overlap_ratio: ratio,
            },
        };
        // Far bodies 7, 9 (walls 0 and 1), then near bodies 2, 5.
        let touched = WallTouched {
            list: vec![
                c(7, 0, true, 0.01),
                c(9, 0, false, 0.03),
                c(7, 1, false, 0.02),
                c(2, 0, true, 0.03),
                c(5, 0, true, 0.0),
                c(5, 1, false, 0.01),
            ],
            runs: vec![(0, 2), (2, 3), (3, 3), (3, 5), (5, 6)],
            work: Default::default(),
        };
        let sums = wall_sums_listed(&touched);
        let order: Vec<(usize, f64)> = sums.touching.iter().map(|t| (t.0, t.1)).collect();
        assert_eq!(
            order,
            vec![(0, 20.0), (0, 50.0), (1, 51.0), (0, 70.0), (1, 71.0), (0, 90.0)]
        );
        let n = sums.tally.counts;
        assert_eq!((n.wall, n.static_, n.sliding), (6, 3, 3));
        assert_eq!(sums.tally.worst, (0.03, 2));
    }
}
