//! Compact force stage of the paper's law (Oquendo & Muñoz 2008, eqs. 1–7)
//! — the fast path of [`crate::forces::Forces::evaluate`] for
//! `oquendo_munoz_2008` on one thread.
//!
//! The reference stage ([`crate::forces`]) makes each of its passes over
//! every candidate pair and particle–wall pair, and gathers each body's sums
//! through its incidence list, testing every candidate for contact again at
//! each gather. Only the touching ones contribute: here the normal pass
//! (eq. 1) visits every candidate once, keeps the touching ones in two
//! compact lists (pairs in pair order, particle–wall contacts in
//! particle-then-wall order), and scatters their normal forces into the
//! bodies; every later pass (warm start, warm sums, tangential terms
//! eqs. 2–7, states and histories, final sums, reductions) walks the lists
//! only. The data dependencies are the reference's: the tangential terms of
//! any contact need every body's warm-started loads, so the warm sums, the
//! tangential solve and the final sums stay three passes.
//!
//! Same numbers, not just the same physics: the contact terms are the same
//! functions ([`crate::forces::pair_normal`], [`crate::forces::pair_tangential`]
//! and their wall twins), each body's contributions are the same expressions
//! ([`crate::forces::normal_load`], [`crate::forces::tangential_contribution`])
//! and arrive in the reference's order — m g first, then its pairs in pair
//! order (a scatter in pair order delivers them so: pairs are sorted), then
//! its walls — and the reductions run in the reference's order. Forces,
//! torques, states, histories, records and trajectories are bit-identical
//! to the reference stage (`tests/paper_force_stage.rs`).
//!
//! The per-contact records `Forces::pair` / `Forces::wall` (observers read
//! them) are the reference's: a touching contact's is rewritten every
//! evaluation, an open one's only when it opens or after a neighbour
//! rebuild (otherwise it is still the open record written before).
//!
//! Used when the energy ledger is off (its per-mechanism sums stay in the
//! reference stage) and the reference stage would run serially (fewer than
//! [`crate::forces::PARALLEL_MIN`] particles, or one thread).

use crate::contact::oquendo_munoz_2008::OquendoMunoz2008;
use crate::contact::ContactState;
use crate::error::Result;
use crate::forces::{
    bucket, normal_load, onto_plane, pair_normal, pair_tangential, tangential_contribution, wall_normal,
    wall_tangential, BodyScratch, BodyTerms, ContactResult, Forces, StateCounts, DAMPING, MECHANISMS, PARALLEL_MIN,
};
use crate::particles::Vec3;
use crate::world::World;

/// Scratch of the compact stage (reused every evaluation).
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    /// Touching pairs of this evaluation, in pair order.
    pairs: Vec<u32>,
    /// Touching particle–wall contacts (`particle * walls + wall`), in order.
    walls: Vec<u32>,
    /// Per body: Σ tangential forces of its contacts, N.
    force: Vec<Vec3>,
    /// Per body: Σ torques of its contacts, N m.
    torque: Vec<Vec3>,
    /// `Forces::evaluations` when this stage last wrote the records (then
    /// each open record is still the one it wrote, unless the pairs were
    /// rebuilt since).
    records_at: Option<u64>,
}

/// Whether the compact stage computes this world's forces.
pub fn applies(forces: &Forces, world: &World) -> bool {
    forces.fused.enabled
        && !world.ledger_enabled
        && (world.particles.len() < PARALLEL_MIN || rayon::current_num_threads() == 1)
}

/// The compact stage: forces and torques of all particles, states and
/// histories of all contacts, the records and the reductions of [`Forces`].
/// `kick` as in [`Forces::evaluate`].
pub fn evaluate(forces: &mut Forces, world: &mut World, kick: f64, law: &OquendoMunoz2008) -> Result<()> {
    let friction = law.has_friction();
    let tangential_pass = friction || law.has_twist();
    forces.has_torque = tangential_pass;
    let n = world.particles.len();
    let nw = world.walls.len();
    let builds = world.neighbours.builds;
    crate::fused::refresh_neighbours(world);
    let npairs = world.neighbours.pairs.len();
    let mut all_records = world.neighbours.builds != builds
        || forces.paper.records_at != Some(forces.evaluations)
        || forces.pair.len() != npairs
        || forces.wall.len() != n * nw;
    if world.wall_state.len() != n * nw {
        world.wall_state = vec![ContactState::Open; n * nw];
        world.wall_history = vec![[Vec3::zeros(); 2]; n * nw];
        all_records = true;
    }
    forces.pair.resize(npairs, ContactResult::default());
    forces.wall.resize(n * nw, ContactResult::default());
    let (pair, wall) = (&mut forces.pair[..], &mut forces.wall[..]);
    let s = &mut forces.paper;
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
    let mut ps = std::mem::take(&mut world.pair_state);
    let mut ph = std::mem::take(&mut world.pair_history);
    let mut ws = std::mem::take(&mut world.wall_state);
    let mut wh = std::mem::take(&mut world.wall_history);
    let w: &World = world;
    let p = &w.particles;

    // Normal pass (eq. 1): every candidate; the touching ones are listed and
    // load their bodies, pairs first (in pair order), then walls.
    s.pairs.clear();
    for (k, &[i, j]) in w.neighbours.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let r = pair_normal(w, law, i, j);
        if r.touching() {
            body[i].load_force += normal_load(&r, 1.0);
            body[j].load_force += normal_load(&r, -1.0);
            body[i].count += 1;
            body[j].count += 1;
            pair[k] = r;
            s.pairs.push(k as u32);
        } else {
            if all_records || ps[k] != ContactState::Open {
                pair[k] = r;
            }
            // An open pair's history is already zero.
            if ps[k] != ContactState::Open {
                ps[k] = ContactState::Open;
                ph[k] = [Vec3::zeros(); 2];
            }
        }
    }
    s.walls.clear();
    for (i, b) in body.iter_mut().enumerate() {
        for wi in 0..nw {
            let c = i * nw + wi;
            let r = wall_normal(w, law, i, wi);
            if r.touching() {
                b.load_force += normal_load(&r, 1.0);
                b.count += 1;
                wall[c] = r;
                s.walls.push(c as u32);
            } else {
                if all_records || ws[c] != ContactState::Open {
                    wall[c] = r;
                }
                if ws[c] != ContactState::Open {
                    ws[c] = ContactState::Open;
                    wh[c] = [Vec3::zeros(); 2];
                }
            }
        }
        b.warm_force = b.load_force;
    }

    // Tangential pass (eqs. 2–7), warm-started from each contact's previous
    // force and moment: first every body's warm loads, then each contact.
    if tangential_pass {
        if friction {
            for &k in &s.pairs {
                let (r, h) = (&mut pair[k as usize], &ph[k as usize]);
                r.tangential = onto_plane(&h[0], &r.normal);
                r.moment = onto_plane(&h[1], &r.normal);
            }
            for &c in &s.walls {
                let (r, h) = (&mut wall[c as usize], &wh[c as usize]);
                r.tangential = onto_plane(&h[0], &r.normal);
                r.moment = onto_plane(&h[1], &r.normal);
            }
            sums(w, s, pair, wall, false);
            for (b, (f, t)) in body.iter_mut().zip(s.force.iter().zip(&s.torque)) {
                b.warm_force = b.load_force + f;
                b.warm_torque = *t;
            }
        }
        for (i, b) in body.iter_mut().enumerate() {
            b.derive(p.mass[i], p.inertia[i]);
        }
        for &k in &s.pairs {
            let k = k as usize;
            let [i, j] = w.neighbours.pairs[k];
            pair_tangential(w, law, i as usize, j as usize, &mut pair[k], ps[k], body, kick);
        }
        for &c in &s.walls {
            let c = c as usize;
            wall_tangential(w, law, c / nw, c % nw, &mut wall[c], ws[c], body, kick);
        }
    }

    // States and histories of this evaluation (the open ones are done).
    for &k in &s.pairs {
        let (k, r) = (k as usize, &pair[k as usize]);
        ps[k] = r.state;
        ph[k] = [r.tangential, r.moment];
    }
    for &c in &s.walls {
        let (c, r) = (c as usize, &wall[c as usize]);
        ws[c] = r.state;
        wh[c] = [r.tangential, r.moment];
    }

    // Final sums.
    sums(w, s, pair, wall, true);
    world.pair_state = ps;
    world.pair_history = ph;
    world.wall_state = ws;
    world.wall_history = wh;
    let mut force = std::mem::take(&mut world.particles.force);
    let mut torque = std::mem::take(&mut world.particles.torque);
    force.clear();
    force.extend(body.iter().zip(&s.force).map(|(b, f)| b.load_force + f));
    torque.clear();
    torque.extend_from_slice(&s.torque);
    world.particles.force = force;
    world.particles.torque = torque;

    // Serial reductions in the reference's order: walls, energy, counts, limits.
    forces.wall_mech.clear();
    forces.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
    forces.wall_total.clear();
    forces.wall_total.resize(nw, Vec3::zeros());
    for wall in world.walls.iter_mut() {
        wall.force = Vec3::zeros();
        wall.normal_load = 0.0;
    }
    let mut counts = StateCounts::default();
    let mut energy = 0.0;
    let mut worst = (0.0f64, usize::MAX);
    let mut tally = |s: ContactState| match s {
        ContactState::Static => counts.static_ += 1,
        ContactState::Rolling => counts.rolling += 1,
        ContactState::Sliding => counts.sliding += 1,
        ContactState::Open => {}
    };
    let p = &world.particles;
    for &k in &s.pairs {
        let r = &pair[k as usize];
        energy += r.energy;
        tally(r.state);
        let [i, j] = world.neighbours.pairs[k as usize];
        let rmin = p.radius[i as usize].min(p.radius[j as usize]);
        if r.overlap / rmin > worst.0 {
            worst = (r.overlap / rmin, i as usize);
        }
    }
    for &c in &s.walls {
        let (c, r) = (c as usize, &wall[c as usize]);
        let (i, wi) = (c / nw, c % nw);
        energy += r.energy;
        tally(r.state);
        counts.wall += 1;
        let f = r.force();
        world.walls[wi].force -= f;
        world.walls[wi].normal_load += r.elastic + r.damping;
        forces.wall_total[wi] += f;
        let m = &mut forces.wall_mech[wi];
        m[DAMPING] += r.damping * r.normal;
        m[bucket(r.state)] += r.tangential;
        let ov = r.overlap / p.radius[i];
        if ov > worst.0 {
            worst = (ov, i);
        }
    }
    forces.paper.records_at = Some(forces.evaluations + 1);
    forces.finish(world, energy, counts, worst)
}

/// Σ over each body's touching contacts, in the reference's order, of the
/// tangential forces and the torques (with `twist`, the twisting torques
/// too) now in the records, into `s.force` and `s.torque`.
fn sums(w: &World, s: &mut Scratch, pair: &[ContactResult], wall: &[ContactResult], twist: bool) {
    let n = w.particles.len();
    let nw = w.walls.len();
    let (force, torque) = (&mut s.force, &mut s.torque);
    force.clear();
    force.resize(n, Vec3::zeros());
    torque.clear();
    torque.resize(n, Vec3::zeros());
    for &k in &s.pairs {
        let r = &pair[k as usize];
        let [i, j] = w.neighbours.pairs[k as usize];
        let (i, j) = (i as usize, j as usize);
        let (f, t, tw) = tangential_contribution(r, 1.0, r.lever_i, twist);
        force[i] += f;
        torque[i] += t + tw;
        let (f, t, tw) = tangential_contribution(r, -1.0, r.lever_j, twist);
        force[j] += f;
        torque[j] += t + tw;
    }
    for &c in &s.walls {
        let r = &wall[c as usize];
        let i = c as usize / nw;
        let (f, t, tw) = tangential_contribution(r, 1.0, r.lever_i, twist);
        force[i] += f;
        torque[i] += t + tw;
    }
}
