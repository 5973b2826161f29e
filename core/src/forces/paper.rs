//! Compact force stage of the paper's law (Oquendo & Muñoz 2008, eqs. 1–7)
//! — the fast path of [`crate::forces::Forces::evaluate`] for
//! `oquendo_munoz_2008`, on one thread whatever the thread count.
//!
//! The reference stage ([`crate::forces`]) makes each of its passes over
//! every candidate pair and particle–wall pair, and gathers each body's sums
//! through its incidence list, testing every candidate for contact again at
//! each gather. Only the touching ones contribute: here the normal pass
//! tests each candidate once, and only those that can touch: the near
//! candidate pairs (`forces::near_pairs`) and the particles near a wall
//! (`forces::near_walls`; one surely apart is dismissed without a square
//! root, [`crate::walls::Wall::surely_apart`]),
//! and the touching pairs go, [`LANES`] at a time in pair order, through
//! three batches, each a plain loop over lanes that compiles to SIMD code:
//! eq. 1 ([`crate::forces::pair_normal_terms`]) into a [`PairChunk`] and
//! the warm start on the same chunk, both in the normal pass, with their
//! normal loads and warm sums scattered into the bodies; then, once every
//! body is loaded, the tangential terms (eqs. 2–7,
//! `paper_contact::inputs_of` and [`crate::forces::solve`]), with
//! the states, histories, records, final sums and reductions. Only the
//! bodies' data are gathered into a batch; what eq. 1 gave a pair stays in
//! its chunk for the later passes. The tangential terms of any contact need
//! every body's warm-started loads (eq. 7), so the two passes cannot be
//! one; each body's final sums need only its own contacts' results, so they
//! are added as each contact is solved. Particle–wall contacts take their
//! normal pass one at a time, and eqs. 2–7 in the pairs' tangential lanes,
//! [`LANES`] a chunk, the wall as body j (`ContactBodies::wall`: a body of
//! infinite mass and radius that neither turns nor accelerates).
//!
//! Same numbers, not just the same physics: the contact terms are the same
//! functions ([`crate::forces::pair_normal`], [`crate::forces::pair_inputs`],
//! [`crate::forces::solve`] and their wall twins), each body's contributions are the same expressions
//! ([`crate::forces::normal_load`], [`crate::forces::tangential_contribution`])
//! and arrive in the reference's order — m g first, then its pairs in pair
//! order (a scatter in pair order delivers them so: pairs are sorted), then
//! its walls — and the reductions run in the reference's order. Forces,
//! torques, states, histories, records and trajectories are bit-identical
//! to the reference stage (`tests/paper_force_stage.rs`).
//!
//! The per-contact records `Forces::pair` / `Forces::wall` (observers read
//! them) are the reference's. A pair's is written only while
//! `Forces::path.records` is set: a touching pair's every such evaluation,
//! an open one's only when it opens, after a neighbour rebuild or after an
//! evaluation without records (otherwise it is still the open record
//! written before). A particle–wall contact's is written at every
//! evaluation where it touches or opens, with the records or without, so
//! all of them are written again only where the last evaluation was not
//! this stage's. One
//! exception, open either way: where a pair's overlap rounds to exactly 0
//! (not touching, but not the early-out open record either), its record
//! can hold overlap 0 or −1 where the reference's holds the other, until
//! the pair touches or the pairs are rebuilt; observers read touching
//! records only.
//!
//! With the energy ledger on and the records on, each body's per-mechanism
//! sums are booked as its final sums are added, in the same order
//! ([`crate::forces::book`], as the reference's); with the records off,
//! each chunk of pairs and of wall contacts is handed on for the work
//! rates instead (`forces::ContactWorks`, as the fused stage's lanes hand
//! theirs on), and the kicks book the work from them.
//!
//! Used at every thread count (`Path::fast`): on one thread it is several
//! times faster than the reference stage on two (docs/performance.md), and
//! its bits are the reference's, so the thread count changes neither the
//! trajectory nor the speed.

use crate::contact::oquendo_munoz_2008::OquendoMunoz2008;
use crate::contact::ContactState;
use crate::error::Result;
use crate::particles::Vec3;
use crate::simd::simd_versions;
use crate::world::World;

use super::mechanisms::{bucket, DAMPING, MECHANISMS};
use super::near_pairs::NearPlan;
use super::near_walls::NearWalls;
use super::paper_contact::{inputs_of, pair_normal_terms, solve, wall_normal, write, ContactBodies, PairNormalInput};
use super::records::{BodyScratch, BodyTerms, ContactResult, Evaluation, Reductions, Taken};
use super::sums::{book, normal_load, onto_plane, tangential_contribution};
use super::work_rates::{push_rows, Accel, ContactWorks, Rows};

/// Scratch of the compact stage (reused every evaluation).
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// Touching pairs of this evaluation, in pair order, [`LANES`] a
    /// chunk: the first `chunks_used` are this evaluation's.
    chunks: Vec<PairChunk>,
    chunks_used: usize,
    /// Touching particle–wall contacts (`particle * walls + wall`), in order.
    walls: Vec<u32>,
    /// The near candidate pairs (`forces::near_pairs`), in pair order, and
    /// when they hold.
    near_pairs: Vec<u32>,
    near: NearPlan,
    /// This evaluation's touching candidate pairs, and those that opened
    /// since the last one, in pair order (`test_pairs`).
    touching: Vec<u32>,
    opened: Vec<u32>,
    /// Per wall: the particles that can touch it before the next neighbour
    /// build.
    near_walls: NearWalls,
    /// Per body: Σ tangential forces of its contacts, N.
    force: Vec<Vec3>,
    /// Per body: Σ torques of its contacts, N m.
    torque: Vec<Vec3>,
    /// `Forces::evaluations` when this stage last wrote the records (then
    /// each open record is still the one it wrote, unless the pairs were
    /// rebuilt since).
    records_at: Option<u64>,
    /// `Forces::evaluations` when this stage last evaluated (then every
    /// particle–wall record is current).
    walls_at: Option<u64>,
    /// The tangential pass's chunk of particle–wall contacts (body j the
    /// wall).
    wall_chunk: Box<PairChunk>,
    /// The batches of pairs: eq. 1, the warm start, eqs. 2–7.
    normal: Box<NormalLanes>,
    warm: Box<WarmLanes>,
    tangential: Box<TangentialLanes>,
    /// With the energy ledger on and no records: the pairs' and the walls'
    /// contacts handed on (`forces::ContactWorks`), and each body's
    /// accelerations under the evaluated forces.
    work: [ContactWorks; 2],
    accel: Vec<Accel>,
}

/// Whether the compact stage computes this world's forces.
pub(super) fn applies(forces: &Evaluation) -> bool {
    forces.path.fast
}

/// The compact stage: forces and torques of all particles, states and
/// histories of all contacts, the records and the reductions of [`Forces`].
/// `kick` as in [`Forces::evaluate`].
pub(super) fn evaluate(
    forces: &mut Evaluation,
    scratch: &mut Scratch,
    world: &mut World,
    kick: f64,
    law: &OquendoMunoz2008,
) -> Result<()> {
    let friction = law.has_friction();
    let tangential_pass = friction || law.has_twist();
    forces.has_torque = tangential_pass;
    let n = world.particles.len();
    let nw = world.walls.len();
    // Without `path.records` no pair record is written; the next evaluation
    // with records then writes every one. The particle–wall records are
    // kept by every evaluation of this stage: a touching contact's is
    // written, and an open one's where it opened; so only after another
    // stage's evaluation (or none) are they all written again.
    let records = forces.path.records;
    let mut resized = forces.wall.len() != n * nw;
    if world.wall_state.len() != n * nw {
        world.wall_state = vec![ContactState::Open; n * nw];
        world.wall_history = vec![[Vec3::zeros(); 2]; n * nw];
        resized = true;
    }
    let stale =
        resized || scratch.records_at != Some(forces.evaluations) || forces.pair.len() != world.neighbours.pairs.len();
    // Only the near candidates (`forces::near_pairs`), but all of them where
    // every open pair's record is to be written (a neighbour build ends the
    // lists too).
    let builds = world.neighbours.builds;
    let (use_list, margin) = scratch.near.refresh(world, !(records && stale));
    world.keep_pair_moments();
    let npairs = world.neighbours.pairs.len();
    let all_records = stale || world.neighbours.builds != builds;
    let all_walls = records && (resized || scratch.walls_at != Some(forces.evaluations));
    forces.pair.resize(npairs, ContactResult::default());
    forces.wall.resize(n * nw, ContactResult::default());
    // With the records each body books its contacts by mechanism, as the
    // reference stage; without, the contacts are handed on for the work
    // rates (`forces::WorkRates`).
    let ledger = world.ledger_enabled;
    let by_body = ledger && records;
    let hand_on = ledger && !records;
    for m in [&mut forces.mech_force, &mut forces.mech_torque] {
        m.clear();
        if by_body {
            m.resize(n, [Vec3::zeros(); MECHANISMS]);
        }
    }
    for w in &mut scratch.work {
        w.clear();
    }
    let (mech_f, mech_t) = (&mut forces.mech_force[..], &mut forces.mech_torque[..]);
    let (pair, wall) = (&mut forces.pair[..], &mut forces.wall[..]);
    let s = &mut *scratch;
    let body = &mut forces.body;
    body.clear();
    body.extend(world.particles.mass.iter().map(|m| {
        let f = *m * world.gravity;
        BodyScratch {
            load_force: f,
            count: 0,
            warm_force: f,
            warm_torque: Vec3::zeros(),
            derived: BodyTerms::default(),
        }
    }));
    // States and histories are taken out of the world so that the passes
    // can read the rest of it.
    let mut taken = Taken::take(world);
    let (ps, ph, pm) = (&mut taken.pair_state, &mut taken.pair_history, &mut taken.pair_moment);
    let (ws, wh) = (&mut taken.wall_state, &mut taken.wall_history);
    let w: &World = world;
    let p = &w.particles;

    // Normal pass (eq. 1) and warm start: every candidate; the touching ones
    // are listed and load their bodies, pairs first (in pair order), then
    // walls. Each touching contact takes its previous tangential force and
    // moment (turned into its tangent plane) and adds them to its bodies'
    // warm loads, which the tangential terms of every contact need (eq. 7).
    clear(&mut s.force, &mut s.torque, n);
    s.chunks_used = 0;
    let pairs = &w.neighbours.pairs[..];
    // The candidates' touch test (that of `pair_normal`) first, apart: the
    // touching pairs and the ones that opened since the last evaluation
    // listed without a branch on the test, whose outcome no predictor
    // guesses.
    let mut near = std::mem::take(&mut s.near_pairs);
    let (mut touching, mut opened) = (std::mem::take(&mut s.touching), std::mem::take(&mut s.opened));
    if use_list {
        test_pairs::<false>(p, pairs, ps, (&mut near, margin), &mut touching, &mut opened);
    } else {
        test_pairs::<true>(p, pairs, ps, (&mut near, margin), &mut touching, &mut opened);
        s.near.listed(w, margin);
    }
    let open_record = || ContactResult {
        overlap: -1.0,
        ..Default::default()
    };
    if records && all_records {
        // Every candidate's; the touching ones' are written again by the
        // tangential pass.
        if use_list {
            near.iter().for_each(|&k| pair[k as usize] = open_record());
        } else {
            pair.iter_mut().for_each(|r| *r = open_record());
        }
    }
    for &k in &opened {
        let k = k as usize;
        if records {
            pair[k] = open_record();
        }
        // An open pair's history is zero.
        ps[k] = ContactState::Open;
        ph[k] = Vec3::zeros();
        pm[k] = Vec3::zeros();
    }
    // Eq. 1 of the touching pairs in batches.
    let mut m = 0;
    for &k in &touching {
        let k = k as usize;
        let [i, j] = pairs[k];
        let (iu, ju) = (i as usize, j as usize);
        let d = p.position[iu] - p.position[ju];
        let reach = p.radius[iu] + p.radius[ju];
        let dist2 = d.norm_squared();
        s.normal
            .set(m, &PairNormalInput::of(w, iu, ju, d, dist2, reach), k as u32, [i, j]);
        if friction {
            put(&mut s.warm.force_before, m, &ph[k]);
            put(&mut s.warm.moment_before, m, &pm[k]);
        }
        m += 1;
        if m == LANES {
            normal_loads(s, law, m, body, friction);
            m = 0;
        }
    }
    (s.near_pairs, s.touching, s.opened) = (near, touching, opened);
    normal_loads(s, law, m, body, friction);
    // Walls: each wall against only the particles that can touch it
    // (`forces::near_walls`; every other contact is open, and its state and
    // record already are), but every particle where each open record must
    // be written. A body adds its walls in wall order either way, and the
    // touching contacts are then sorted (particle, then wall), the order of
    // the later passes and reductions.
    s.near_walls.refresh(w);
    let (sum_f, sum_t) = (&mut s.force, &mut s.torque);
    s.walls.clear();
    let touched = &mut s.walls;
    let mut wall_of = |i: usize, wi: usize, b: &mut BodyScratch| {
        let c = i * nw + wi;
        let apart = w.walls[wi].surely_apart(&p.position[i], p.radius[i]);
        if apart && ws[c] == ContactState::Open && !all_walls {
            // Open and still open: nothing to write.
            return;
        }
        let r = if apart {
            ContactResult {
                overlap: -1.0,
                ..Default::default()
            }
        } else {
            wall_normal(w, law, i, wi)
        };
        if r.touching() {
            b.load_force += normal_load(&r, 1.0);
            b.count += 1;
            wall[c] = r;
            if friction {
                let r = &mut wall[c];
                r.tangential = onto_plane(&wh[c][0], &r.normal);
                r.moment = onto_plane(&wh[c][1], &r.normal);
                add(sum_f, sum_t, i, r, 1.0, r.lever_i, false);
            }
            touched.push(c as u32);
        } else if ws[c] != ContactState::Open {
            ws[c] = ContactState::Open;
            wh[c] = [Vec3::zeros(); 2];
            wall[c] = r;
        } else if all_walls {
            wall[c] = r;
        }
    };
    if all_walls {
        for (i, b) in body.iter_mut().enumerate() {
            for wi in 0..nw {
                wall_of(i, wi, b);
            }
        }
    } else {
        for (i, wi) in s.near_walls.each() {
            wall_of(i, wi, &mut body[i]);
        }
        touched.sort_unstable();
    }
    for (i, b) in body.iter_mut().enumerate() {
        // Every contact of body i has loaded it by now: pairs before walls.
        if friction {
            b.warm_force = b.load_force + sum_f[i];
            b.warm_torque = sum_t[i];
        } else {
            b.warm_force = b.load_force;
        }
        // Only a body's contacts read its derived terms: one with none
        // skips the divisions.
        if tangential_pass && b.count > 0 {
            b.derive(p.mass[i], p.inertia[i]);
        }
    }

    // Each touching contact: tangential terms (eqs. 2–7), state and history,
    // its share of its bodies' final sums, and the reductions (energy,
    // counts, largest overlap, walls), pairs in pair order, then walls.
    let body: &[BodyScratch] = body;
    clear(sum_f, sum_t, n);
    forces.wall_mech.clear();
    forces.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
    forces.wall_total.clear();
    forces.wall_total.resize(nw, Vec3::zeros());
    let mut red = Reductions::new(nw);
    let lanes = &mut s.tangential;
    let [work_pairs, work_walls] = &mut s.work;
    for chunk in &s.chunks[..s.chunks_used] {
        for l in 0..chunk.len {
            let [i, j] = chunk.bodies(l);
            lanes.set_pair(l, (&w.particles, body), [i, j], ps[chunk.pair[l] as usize]);
        }
        run_tangential(lanes, chunk, law, kick);
        if hand_on {
            push_rows(work_pairs, &lanes.works(chunk));
        }
        for l in 0..chunk.len {
            let k = chunk.pair[l] as usize;
            let [i, j] = chunk.bodies(l);
            add_lane(&lanes.body_force, &lanes.body_torque, l, sum_f, sum_t, [i, j]);
            if records {
                let r = lanes.record(l, chunk);
                if by_body {
                    for (a, sign, lever) in [(i, 1.0, r.lever_i), (j, -1.0, r.lever_j)] {
                        let c = tangential_contribution(&r, sign, lever, true);
                        book(&mut mech_f[a], &mut mech_t[a], &r, sign, r.state, c);
                    }
                }
                pair[k] = r;
            }
            // The record's state, force, moment and energy.
            let state = lanes.state[l];
            ps[k] = state;
            (ph[k], pm[k]) = (get(&lanes.tangential, l), get(&lanes.moment, l));
            red.pair(chunk.energy[l], state, chunk.overlap_ratio[l], i);
        }
    }
    // Walls through the pairs' lanes, body j the wall.
    let chunk = &mut *s.wall_chunk;
    for cs in s.walls.chunks(LANES) {
        chunk.len = cs.len();
        for (l, &c) in cs.iter().enumerate() {
            let c = c as usize;
            let i = c / nw;
            chunk.set(l, &wall[c], c as u32, [i as u32, 0]);
            lanes.set(l, &ContactBodies::wall(w, i, c % nw, body), ws[c]);
        }
        run_tangential(lanes, chunk, law, kick);
        if hand_on {
            push_rows(work_walls, &lanes.works(chunk));
        }
        for (l, &c) in cs.iter().enumerate() {
            let c = c as usize;
            let (i, wi) = (c / nw, c % nw);
            let r = lanes.record(l, chunk);
            ws[c] = r.state;
            wh[c] = [r.tangential, r.moment];
            sum_f[i] += get(&lanes.body_force[0], l);
            sum_t[i] += get(&lanes.body_torque[0], l);
            if by_body {
                let c = tangential_contribution(&r, 1.0, r.lever_i, true);
                book(&mut mech_f[i], &mut mech_t[i], &r, 1.0, r.state, c);
            }
            red.wall(&r, i, p.radius[i], wi, &mut forces.wall_total[wi]);
            let m = &mut forces.wall_mech[wi];
            m[DAMPING] += r.damping * r.normal;
            m[bucket(r.state)] += r.tangential;
            wall[c] = r;
        }
    }
    let mut force = std::mem::take(&mut world.particles.force);
    let mut torque = std::mem::take(&mut world.particles.torque);
    force.clear();
    force.extend(body.iter().zip(sum_f.iter()).map(|(b, f)| b.load_force + f));
    torque.clear();
    torque.extend_from_slice(sum_t);
    world.particles.force = force;
    world.particles.torque = torque;
    if hand_on {
        let [pairs, walls] = &scratch.work;
        forces.book_serial_rates(world, &mut scratch.accel, [pairs, walls], [friction, law.has_twist()]);
    }
    taken.restore(world, red.on_walls);
    scratch.records_at = records.then_some(forces.evaluations + 1);
    scratch.walls_at = Some(forces.evaluations + 1);
    forces.finish(world, red.energy, red.counts, red.worst)
}

/// The touch test of `pair_normal` on the candidate pairs: the near ones
/// (`near.0`), or with `ALL` every pair, which also lists in `near.0` the
/// pairs whose gap is below the margin `near.1` (`forces::near_pairs`).
/// Into `touching` the touching pairs, into `opened` those not touching
/// whose state `ps` is not open, in pair order: each candidate's index
/// written at both lists' ends and the ends advanced by the test, without
/// a branch on it.
fn test_pairs<const ALL: bool>(
    p: &crate::particles::Particles,
    pairs: &[[u32; 2]],
    ps: &[ContactState],
    (near, margin): (&mut Vec<u32>, f64),
    touching: &mut Vec<u32>,
    opened: &mut Vec<u32>,
) {
    let count = if ALL { pairs.len() } else { near.len() };
    for v in [&mut *touching, &mut *opened] {
        v.clear();
        v.resize(count + 1, 0);
    }
    if ALL {
        near.clear();
        near.resize(count + 1, 0);
    }
    let (mut m, mut o, mut nl) = (0, 0, 0);
    for q in 0..count {
        let k = if ALL { q } else { near[q] as usize };
        let [i, j] = pairs[k];
        let (i, j) = (i as usize, j as usize);
        let d = p.position[i] - p.position[j];
        let reach = p.radius[i] + p.radius[j];
        let dist2 = d.norm_squared();
        let touches = dist2 < reach * reach;
        (touching[m], opened[o]) = (k as u32, k as u32);
        m += touches as usize;
        o += (!touches & (ps[k] != ContactState::Open)) as usize;
        if ALL {
            let wide = reach + margin;
            near[nl] = k as u32;
            nl += (dist2 < wide * wide) as usize;
        }
    }
    touching.truncate(m);
    opened.truncate(o);
    if ALL {
        near.truncate(nl);
    }
}

/// Zeroes the per-body sums.
fn clear(force: &mut Vec<Vec3>, torque: &mut Vec<Vec3>, n: usize) {
    force.clear();
    force.resize(n, Vec3::zeros());
    torque.clear();
    torque.resize(n, Vec3::zeros());
}

/// Adds a touching contact's tangential terms on body `a` (`sign` and
/// `lever` as in [`tangential_contribution`]) to its sums.
#[inline(always)]
fn add(force: &mut [Vec3], torque: &mut [Vec3], a: usize, r: &ContactResult, sign: f64, lever: f64, twist: bool) {
    let (f, t, tw) = tangential_contribution(r, sign, lever, twist);
    force[a] += f;
    torque[a] += t + tw;
}

/// Contacts per batch: two to eight registers a row at the CPU's width, so
/// that the chains of square roots and divisions of several contacts
/// overlap.
const LANES: usize = 16;

#[inline(always)]
fn put(row: &mut [[f64; LANES]; 3], l: usize, v: &Vec3) {
    (row[0][l], row[1][l], row[2][l]) = (v.x, v.y, v.z);
}

#[inline(always)]
fn get(row: &[[f64; LANES]; 3], l: usize) -> Vec3 {
    Vec3::new(row[0][l], row[1][l], row[2][l])
}

/// Eq. 1 of the first `m` pairs set in `s.normal` into the next chunk, and
/// their normal forces and counts into their bodies' loads, in pair order;
/// with `friction`, their warm start (from `s.warm`) too, its contributions
/// into the bodies' tangential sums `s.force`, `s.torque`.
fn normal_loads(s: &mut Scratch, law: &OquendoMunoz2008, m: usize, body: &mut [BodyScratch], friction: bool) {
    if m == 0 {
        return;
    }
    if s.chunks.len() == s.chunks_used {
        s.chunks.push(PairChunk::default());
    }
    let chunk = &mut s.chunks[s.chunks_used];
    s.chunks_used += 1;
    chunk.len = m;
    run_normal(&mut s.normal, chunk, law);
    if friction {
        run_warm(&mut s.warm, chunk);
    }
    for l in 0..m {
        let [i, j] = chunk.bodies(l);
        let r = chunk.record(l);
        body[i].load_force += normal_load(&r, 1.0);
        body[j].load_force += normal_load(&r, -1.0);
        body[i].count += 1;
        body[j].count += 1;
        if friction {
            add_lane(
                &s.warm.body_force,
                &s.warm.body_torque,
                l,
                &mut s.force,
                &mut s.torque,
                [i, j],
            );
        }
    }
}

type Row = [f64; LANES];
type Rows3 = [[f64; LANES]; 3];

/// Adds lane `l`'s contributions (`force`, `torque` rows of bodies i, j)
/// to the two bodies' sums, i first.
#[inline(always)]
fn add_lane(
    force: &[Rows3; 2],
    torque: &[Rows3; 2],
    l: usize,
    sum_f: &mut [Vec3],
    sum_t: &mut [Vec3],
    bodies: [usize; 2],
) {
    for (s, a) in bodies.into_iter().enumerate() {
        sum_f[a] += get(&force[s], l);
        sum_t[a] += get(&torque[s], l);
    }
}

/// Up to [`LANES`] touching pairs of one evaluation, in pair order (or
/// particle–wall contacts, body j the wall: index 0, lever 0): what eq. 1
/// gave them and their warm start, one row per quantity, read by the later
/// passes in place.
#[derive(Debug, Clone, Default)]
pub(crate) struct PairChunk {
    len: usize,
    /// Pair index (or particle–wall contact `particle * walls + wall`),
    /// and its bodies i, j.
    pair: [u32; LANES],
    body: [[u32; LANES]; 2],
    normal: Rows3,
    overlap: Row,
    elastic: Row,
    damping: Row,
    energy: Row,
    lever: [Row; 2],
    /// h / min(R_i, R_j).
    overlap_ratio: Row,
    /// The warm-started tangential force and moment (zero without friction).
    warm_force: Rows3,
    warm_moment: Rows3,
}

impl PairChunk {
    /// Puts a touching contact's record of the normal pass (its warm start
    /// included) in lane `l`, its index and bodies beside it.
    #[inline(always)]
    fn set(&mut self, l: usize, r: &ContactResult, contact: u32, bodies: [u32; 2]) {
        put(&mut self.normal, l, &r.normal);
        (self.overlap[l], self.elastic[l], self.damping[l], self.energy[l]) =
            (r.overlap, r.elastic, r.damping, r.energy);
        (self.lever[0][l], self.lever[1][l]) = (r.lever_i, r.lever_j);
        put(&mut self.warm_force, l, &r.tangential);
        put(&mut self.warm_moment, l, &r.moment);
        self.pair[l] = contact;
        (self.body[0][l], self.body[1][l]) = (bodies[0], bodies[1]);
    }

    #[inline(always)]
    fn bodies(&self, l: usize) -> [usize; 2] {
        [self.body[0][l] as usize, self.body[1][l] as usize]
    }

    /// The record of lane `l` before its tangential terms.
    #[inline(always)]
    fn record(&self, l: usize) -> ContactResult {
        ContactResult {
            normal: get(&self.normal, l),
            overlap: self.overlap[l],
            elastic: self.elastic[l],
            damping: self.damping[l],
            energy: self.energy[l],
            tangential: get(&self.warm_force, l),
            moment: get(&self.warm_moment, l),
            lever_i: self.lever[0][l],
            lever_j: self.lever[1][l],
            state: ContactState::Sliding,
            ..Default::default()
        }
    }
}

/// The inputs of eq. 1 of up to [`LANES`] touching pairs, one row per
/// quantity ([`PairNormalInput`]).
#[derive(Debug, Clone, Default)]
pub(crate) struct NormalLanes {
    d: Rows3,
    dist2: Row,
    reach: Row,
    radius: [Row; 2],
    mass: [Row; 2],
    e_star: Row,
    share: [Row; 2],
    dv: Rows3,
    pair: [u32; LANES],
    body: [[u32; LANES]; 2],
}

impl NormalLanes {
    #[inline(always)]
    fn set(&mut self, l: usize, c: &PairNormalInput, pair: u32, bodies: [u32; 2]) {
        put(&mut self.d, l, &c.d);
        (self.dist2[l], self.reach[l], self.e_star[l]) = (c.dist2, c.reach, c.e_star);
        for s in 0..2 {
            (self.radius[s][l], self.mass[s][l], self.share[s][l]) = (c.radius[s], c.mass[s], c.share[s]);
            self.body[s][l] = bodies[s];
        }
        put(&mut self.dv, l, &c.dv);
        self.pair[l] = pair;
    }

    #[inline(always)]
    fn input(&self, l: usize) -> PairNormalInput {
        PairNormalInput {
            d: get(&self.d, l),
            dist2: self.dist2[l],
            reach: self.reach[l],
            radius: [self.radius[0][l], self.radius[1][l]],
            mass: [self.mass[0][l], self.mass[1][l]],
            e_star: self.e_star[l],
            share: [self.share[0][l], self.share[1][l]],
            dv: get(&self.dv, l),
        }
    }
}

/// [`pair_normal_terms`] on every lane (lanes past the pairs set compute on
/// stale inputs, and are not read).
#[inline(always)]
fn run_normal_plain(b: &mut NormalLanes, c: &mut PairChunk, law: &OquendoMunoz2008) {
    for l in 0..LANES {
        let r = pair_normal_terms(law, &b.input(l));
        put(&mut c.normal, l, &r.normal);
        (c.overlap[l], c.elastic[l], c.damping[l], c.energy[l]) = (r.overlap, r.elastic, r.damping, r.energy);
        (c.lever[0][l], c.lever[1][l]) = (r.lever_i, r.lever_j);
        c.overlap_ratio[l] = r.overlap / b.radius[0][l].min(b.radius[1][l]);
        put(&mut c.warm_force, l, &Vec3::zeros());
        put(&mut c.warm_moment, l, &Vec3::zeros());
    }
    c.pair = b.pair;
    c.body = b.body;
}

simd_versions! {
    /// [`run_normal_plain`] compiled for the CPU's widest SIMD.
    fn run_normal, normal_versions(b: &mut NormalLanes, c: &mut PairChunk, law: &OquendoMunoz2008) = run_normal_plain;
}

/// The warm start of up to [`LANES`] touching pairs: their previous
/// tangential force and moment in, turned into the new tangent plane (into
/// the chunk) and their contributions to the two bodies' sums out.
#[derive(Debug, Clone, Default)]
pub(crate) struct WarmLanes {
    force_before: Rows3,
    moment_before: Rows3,
    // Results.
    body_force: [Rows3; 2],
    body_torque: [Rows3; 2],
}

#[inline(always)]
fn run_warm_plain(b: &mut WarmLanes, c: &mut PairChunk) {
    for l in 0..LANES {
        let normal = get(&c.normal, l);
        let r = ContactResult {
            normal,
            tangential: onto_plane(&get(&b.force_before, l), &normal),
            moment: onto_plane(&get(&b.moment_before, l), &normal),
            ..Default::default()
        };
        put(&mut c.warm_force, l, &r.tangential);
        put(&mut c.warm_moment, l, &r.moment);
        for (s, sign) in [1.0, -1.0].into_iter().enumerate() {
            let (f, t, tw) = tangential_contribution(&r, sign, c.lever[s][l], false);
            put(&mut b.body_force[s], l, &f);
            put(&mut b.body_torque[s], l, &(t + tw));
        }
    }
}

simd_versions! {
    /// [`run_warm_plain`] compiled for the CPU's widest SIMD.
    fn run_warm, warm_versions(b: &mut WarmLanes, c: &mut PairChunk) = run_warm_plain;
}

/// Eqs. 2–7 of up to [`LANES`] touching contacts, all pairs or all
/// particle–wall contacts: their bodies ([`ContactBodies`]; for a wall, j
/// is the wall) and previous states in (the rest from their chunk), the
/// tangential terms and the contributions to the two bodies' final sums
/// out.
#[derive(Debug, Clone, Default)]
pub(crate) struct TangentialLanes {
    omega: [Rows3; 2],
    dv: Rows3,
    mass: [Row; 2],
    radius: [Row; 2],
    split_inv_mass: [Row; 2],
    split_inv_inertia: [Row; 2],
    accel: [Rows3; 2],
    alpha: [Rows3; 2],
    wall: [bool; LANES],
    previous: [ContactState; LANES],
    // Results.
    twist: Rows3,
    twist_capped: [bool; LANES],
    tangential: Rows3,
    moment: Rows3,
    state: [ContactState; LANES],
    body_force: [Rows3; 2],
    body_torque: [Rows3; 2],
}

impl TangentialLanes {
    #[inline(always)]
    fn set(&mut self, l: usize, b: &ContactBodies, previous: ContactState) {
        for s in 0..2 {
            put(&mut self.omega[s], l, &b.omega[s]);
            (self.mass[s][l], self.radius[s][l]) = (b.mass[s], b.radius[s]);
            let t = &b.terms[s];
            (self.split_inv_mass[s][l], self.split_inv_inertia[s][l]) = (t.split_inv_mass, t.split_inv_inertia);
            put(&mut self.accel[s], l, &t.accel);
            put(&mut self.alpha[s], l, &t.alpha);
        }
        put(&mut self.dv, l, &b.dv);
        self.wall[l] = b.wall;
        self.previous[l] = previous;
    }

    /// [`Self::set`] of pair (i, j), written straight from the particles
    /// and their loads `body` (the same numbers as
    /// [`ContactBodies::pair`]'s, with no copy of them in between).
    #[inline(always)]
    fn set_pair(
        &mut self,
        l: usize,
        (p, body): (&crate::particles::Particles, &[BodyScratch]),
        ij: [usize; 2],
        previous: ContactState,
    ) {
        for (s, a) in ij.into_iter().enumerate() {
            put(&mut self.omega[s], l, &p.angular_velocity[a]);
            (self.mass[s][l], self.radius[s][l]) = (p.mass[a], p.radius[a]);
            let t = &body[a].derived;
            (self.split_inv_mass[s][l], self.split_inv_inertia[s][l]) = (t.split_inv_mass, t.split_inv_inertia);
            put(&mut self.accel[s], l, &t.accel);
            put(&mut self.alpha[s], l, &t.alpha);
        }
        put(&mut self.dv, l, &(p.velocity[ij[0]] - p.velocity[ij[1]]));
        self.wall[l] = false;
        self.previous[l] = previous;
    }

    /// The bodies of lane `l`.
    #[inline(always)]
    fn bodies(&self, l: usize) -> ContactBodies {
        let terms = |s: usize| BodyTerms {
            split_inv_mass: self.split_inv_mass[s][l],
            split_inv_inertia: self.split_inv_inertia[s][l],
            accel: get(&self.accel[s], l),
            alpha: get(&self.alpha[s], l),
        };
        ContactBodies {
            omega: [get(&self.omega[0], l), get(&self.omega[1], l)],
            dv: get(&self.dv, l),
            mass: [self.mass[0][l], self.mass[1][l]],
            radius: [self.radius[0][l], self.radius[1][l]],
            terms: [terms(0), terms(1)],
            wall: self.wall[l],
        }
    }

    /// The chunk's contacts for the ledger's work rates: the normal
    /// damping, the tangential force and rolling-friction moment in the
    /// mechanism of each contact's state ([`bucket`]), as the per-body
    /// booking ([`book`]), and the twist.
    #[inline(always)]
    fn works<'a>(&'a self, c: &'a PairChunk) -> Rows<'a> {
        let mech = self.state.map(|s| bucket(s) as u8);
        Rows {
            m: c.len,
            normal: &c.normal,
            damping: &c.damping,
            tangential_damping: None,
            spring: &self.tangential,
            couple: &self.moment,
            twist: &self.twist,
            mech,
            couple_mech: mech,
            lever: [&c.lever[0], &c.lever[1]],
            bodies: [&c.body[0], &c.body[1]],
            vrel: &self.dv,
            omega: [&self.omega[0], &self.omega[1]],
        }
    }

    /// The full record of lane `l` (as [`write`] completes it).
    #[inline(always)]
    fn record(&self, l: usize, c: &PairChunk) -> ContactResult {
        ContactResult {
            twist: get(&self.twist, l),
            twist_capped: self.twist_capped[l],
            tangential: get(&self.tangential, l),
            moment: get(&self.moment, l),
            state: self.state[l],
            ..c.record(l)
        }
    }
}

/// [`inputs_of`], [`solve`], [`write`] and each body's
/// [`tangential_contribution`] on every lane.
#[inline(always)]
fn run_tangential_plain(b: &mut TangentialLanes, c: &PairChunk, law: &OquendoMunoz2008, kick: f64) {
    for l in 0..LANES {
        let mut r = c.record(l);
        let (twist, t) = solve(law, &inputs_of(&b.bodies(l), &r, b.previous[l]), kick);
        write(law, &mut r, &twist, &t);
        put(&mut b.twist, l, &r.twist);
        b.twist_capped[l] = r.twist_capped;
        put(&mut b.tangential, l, &r.tangential);
        put(&mut b.moment, l, &r.moment);
        b.state[l] = r.state;
        for (s, (sign, lever)) in [(1.0, r.lever_i), (-1.0, r.lever_j)].into_iter().enumerate() {
            let (f, tq, tw) = tangential_contribution(&r, sign, lever, true);
            put(&mut b.body_force[s], l, &f);
            put(&mut b.body_torque[s], l, &(tq + tw));
        }
    }
}

simd_versions! {
    /// [`run_tangential_plain`] compiled for the CPU's widest SIMD.
    fn run_tangential, tangential_versions(b: &mut TangentialLanes, c: &PairChunk, law: &OquendoMunoz2008, kick: f64) = run_tangential_plain;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Lane `l`'s previous state: open, static, rolling, sliding in turn.
    fn cycled_state(l: usize) -> ContactState {
        [
            ContactState::Open,
            ContactState::Static,
            ContactState::Rolling,
            ContactState::Sliding,
        ][l % 4]
    }

    /// Every SIMD width of the tangential lanes gives, lane by lane, the
    /// bits of [`solve`] on that contact alone, particle–wall contacts
    /// (body j the wall) and pairs alike: static, rolling and sliding
    /// contacts, a contact with no load, one with no slip, twist capped and
    /// not.
    #[test]
    fn each_width_gives_the_bits_of_one_contact_at_a_time() {
        let law = OquendoMunoz2008 {
            gamma_n: 3e6,
            mu_k: 0.3,
            mu_s: 0.4,
            tan_theta_r: 0.05,
            normal_torque: true,
            torsional_friction: true,
            clamp: true,
        };
        let kick = 5e-6;
        let mut rng = SplitMix64::new(7);
        let mut u = |scale: f64| scale * (2.0 * rng.uniform() - 1.0);
        let mut chunk = PairChunk {
            len: LANES,
            ..Default::default()
        };
        let mut lanes = Box::<TangentialLanes>::default();
        let mut expected = Vec::new();
        for l in 0..LANES {
            let wall = l % 2 == 0;
            let n = Vec3::new(u(1.0), u(1.0), u(1.0)).normalize();
            let tangential = |v: Vec3| v - v.dot(&n) * n;
            let scale = [1e-12, 1e-6, 1e-3, 1.0][(l / 2) % 4];
            let (elastic, damping) = if l == 5 {
                (0.0, 0.0)
            } else {
                (0.01 * (1.0 + u(0.9)), 1e-3 * u(1.0))
            };
            let record = ContactResult {
                normal: n,
                overlap: 1e-6 * (1.0 + u(0.5)),
                elastic,
                damping,
                tangential: tangential(Vec3::new(u(3e-3), u(3e-3), u(3e-3))),
                moment: tangential(Vec3::new(u(1e-7), u(1e-7), u(1e-7))),
                lever_i: 0.9e-3,
                lever_j: if wall { 0.0 } else { 1.0e-3 },
                ..Default::default()
            };
            let terms = |u: &mut dyn FnMut(f64) -> f64| BodyTerms {
                split_inv_mass: [2.0 / 1e-5, 1.0 / 2e-5][l % 2] * (1.0 + u(0.5)),
                split_inv_inertia: [7.5e11, 1e14, 1e10][l % 3] * (1.0 + u(0.5)),
                accel: Vec3::new(u(50.0), u(50.0), u(50.0)) * scale,
                alpha: Vec3::new(u(1e5), u(1e5), u(1e5)) * scale,
            };
            let still = l == 6;
            let omega = |u: &mut dyn FnMut(f64) -> f64| {
                if still {
                    Vec3::zeros()
                } else {
                    Vec3::new(u(3e3), u(3e3), u(3e3)) * scale
                }
            };
            let bodies = ContactBodies {
                omega: [omega(&mut u), if wall { Vec3::zeros() } else { omega(&mut u) }],
                dv: if still {
                    Vec3::zeros()
                } else {
                    Vec3::new(u(0.3), u(0.3), u(0.3)) * scale
                },
                mass: [1e-5, if wall { 0.0 } else { 2e-5 }],
                radius: [1e-3, if wall { 0.0 } else { 1.1e-3 }],
                terms: [terms(&mut u), if wall { BodyTerms::default() } else { terms(&mut u) }],
                wall,
            };
            let previous = cycled_state(l);
            chunk.set(l, &record, l as u32, [l as u32, if wall { 0 } else { l as u32 + 1 }]);
            lanes.set(l, &bodies, previous);
            let mut r = chunk.record(l);
            let (twist, t) = solve(&law, &inputs_of(&bodies, &r, previous), kick);
            write(&law, &mut r, &twist, &t);
            expected.push(r);
        }
        let states: std::collections::BTreeSet<u8> = expected.iter().map(|r| r.state as u8).collect();
        assert!(
            states.len() >= 3,
            "the case must reach static, rolling and sliding: {states:?}"
        );
        assert!(expected.iter().any(|r| r.twist_capped) && expected.iter().any(|r| !r.twist_capped));
        for version in tangential_versions::all() {
            let mut b = lanes.clone();
            version(&mut b, &chunk, &law, kick);
            for (l, r) in expected.iter().enumerate() {
                // `{:?}` round-trips every f64 and tells −0 from 0.
                assert_eq!(format!("{:?}", b.record(l, &chunk)), format!("{r:?}"), "lane {l}");
            }
        }
    }

    /// Every SIMD width of the pair batches (eq. 1, the warm start, eqs.
    /// 2–7) gives the plain loop's bits, lane by lane (printed with `{:?}`,
    /// which round-trips every f64 and tells −0 from 0), on pairs in every
    /// state with unequal bodies.
    #[test]
    fn pair_batches_give_the_same_bits_at_every_width() {
        let law = OquendoMunoz2008 {
            gamma_n: 3e6,
            mu_k: 0.3,
            mu_s: 0.4,
            tan_theta_r: 0.05,
            normal_torque: true,
            torsional_friction: false,
            clamp: true,
        };
        let mut rng = SplitMix64::new(11);
        let mut u = |scale: f64| scale * (2.0 * rng.uniform() - 1.0);
        let mut normal = Box::<NormalLanes>::default();
        let mut warm = Box::<WarmLanes>::default();
        let mut tangential = Box::<TangentialLanes>::default();
        for l in 0..LANES {
            // Overlaps of about a micrometre; the motions from rest to fast.
            let scale = [1e-12, 1e-6, 1e-3, 1.0][(l / 4) % 4];
            let radius = [1e-3 * (1.0 + u(0.2)), 1.1e-3 * (1.0 + u(0.2))];
            let d = Vec3::new(u(1.0), u(1.0), u(1.0)).normalize() * (radius[0] + radius[1] - 2e-6 * (1.0 + u(0.5)));
            let c = PairNormalInput {
                d,
                dist2: d.norm_squared(),
                reach: radius[0] + radius[1],
                radius,
                mass: [1e-5 * (1.0 + u(0.5)), 2e-5 * (1.0 + u(0.5))],
                e_star: 1.1e8,
                share: [0.4, 0.6],
                dv: Vec3::new(u(0.3), u(0.3), u(0.3)) * scale,
            };
            normal.set(l, &c, l as u32, [l as u32, l as u32 + 1]);
            put(&mut warm.force_before, l, &Vec3::new(u(1e-3), u(1e-3), u(1e-3)));
            put(&mut warm.moment_before, l, &Vec3::new(u(1e-7), u(1e-7), u(1e-7)));
            let terms = |u: &mut dyn FnMut(f64) -> f64| BodyTerms {
                split_inv_mass: 3e5 * (1.0 + u(0.5)),
                split_inv_inertia: 7e11 * (1.0 + u(0.5)),
                accel: Vec3::new(u(50.0), u(50.0), u(50.0)) * scale,
                alpha: Vec3::new(u(1e5), u(1e5), u(1e5)) * scale,
            };
            let bodies = ContactBodies {
                omega: [
                    Vec3::new(u(3e3), u(3e3), u(3e3)) * scale,
                    Vec3::new(u(3e3), u(3e3), u(3e3)) * scale,
                ],
                dv: c.dv,
                mass: c.mass,
                radius,
                terms: [terms(&mut u), terms(&mut u)],
                wall: false,
            };
            let previous = cycled_state(l);
            tangential.set(l, &bodies, previous);
        }
        let run_all = |n: fn(&mut NormalLanes, &mut PairChunk, &OquendoMunoz2008),
                       w: fn(&mut WarmLanes, &mut PairChunk),
                       t: fn(&mut TangentialLanes, &PairChunk, &OquendoMunoz2008, f64)| {
            let (mut nb, mut wb, mut tb) = (normal.clone(), warm.clone(), tangential.clone());
            let mut c = PairChunk::default();
            n(&mut nb, &mut c, &law);
            w(&mut wb, &mut c);
            t(&mut tb, &c, &law, 5e-6);
            format!("{c:?} {wb:?} {tb:?}")
        };
        let plain = run_all(run_normal_plain, run_warm_plain, run_tangential_plain);
        let mut t = tangential.clone();
        let mut c = PairChunk::default();
        run_normal_plain(&mut normal.clone(), &mut c, &law);
        run_warm_plain(&mut warm.clone(), &mut c);
        run_tangential_plain(&mut t, &c, &law, 5e-6);
        let states: std::collections::BTreeSet<u8> = t.state.iter().map(|s| *s as u8).collect();
        assert!(
            states.len() >= 3,
            "the case must reach static, rolling and sliding: {states:?}"
        );
        let versions = normal_versions::all()
            .into_iter()
            .zip(warm_versions::all())
            .zip(tangential_versions::all());
        for ((n, w), t) in versions {
            assert_eq!(run_all(n, w, t), plain);
        }
    }
}
