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
//! bodies; two more passes walk the lists only: the warm start with its
//! sums into the bodies, then the tangential terms (eqs. 2–7) with the
//! state and history, the final sums and the reductions. The tangential
//! terms of any contact need every body's warm-started loads (eq. 7), so
//! those two cannot be one; each body's final sums need only its own
//! contacts' results, so they are added as each contact is solved. The
//! tangential terms of [`LANES`] contacts at a time are one [`Batch`]: their
//! inputs gathered from the bodies ([`crate::forces::pair_inputs`]), then
//! eqs. 2–7 ([`crate::forces::solve`], branch-free) on all lanes at once in
//! SIMD code, then each contact's results and sums in order.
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
//! them) are the reference's: a touching contact's is rewritten every
//! evaluation, an open one's only when it opens or after a neighbour
//! rebuild (otherwise it is still the open record written before). One
//! exception, open either way: where a pair's overlap rounds to exactly 0
//! (not touching, but not the early-out open record either), its record
//! can hold overlap 0 or −1 where the reference's holds the other, until
//! the pair touches or the pairs are rebuilt; observers read touching
//! records only.
//!
//! Used when the energy ledger is off (its per-mechanism sums stay in the
//! reference stage) and the reference stage would run serially (fewer than
//! [`crate::forces::PARALLEL_MIN`] particles, or one thread).

use crate::contact::normal_torque::Twist;
use crate::contact::oquendo_munoz_2008::OquendoMunoz2008;
use crate::contact::oquendo_munoz_2008::{TangentialInput, TangentialPart};
use crate::contact::static_friction::TangentialCompliance;
use crate::contact::ContactState;
use crate::error::Result;
use crate::forces::{
    bucket, normal_load, onto_plane, pair_inputs, pair_normal, solve, tangential_contribution, wall_inputs,
    wall_normal, write, BodyScratch, BodyTerms, ContactInputs, ContactResult, Forces, StateCounts, DAMPING, MECHANISMS,
    PARALLEL_MIN,
};
use crate::particles::Vec3;
use crate::simd::simd_versions;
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
    /// The tangential pass's batch of contacts.
    batch: Box<Batch>,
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
    world.refresh_neighbours();
    world.keep_pair_moments();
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
    let mut pm = std::mem::take(&mut world.pair_moment);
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
                ph[k] = Vec3::zeros();
                pm[k] = Vec3::zeros();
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

    // Warm start: each touching contact takes its previous tangential force
    // and moment (turned into its tangent plane) and adds them to its
    // bodies' loads, which the tangential terms of every contact need (eq. 7).
    let pairs = &w.neighbours.pairs;
    let (sum_f, sum_t) = (&mut s.force, &mut s.torque);
    if tangential_pass {
        if friction {
            clear(sum_f, sum_t, n);
            for &k in &s.pairs {
                let k = k as usize;
                let r = &mut pair[k];
                r.tangential = onto_plane(&ph[k], &r.normal);
                r.moment = onto_plane(&pm[k], &r.normal);
                let [i, j] = pairs[k];
                add(sum_f, sum_t, i as usize, r, 1.0, r.lever_i, false);
                add(sum_f, sum_t, j as usize, r, -1.0, r.lever_j, false);
            }
            for &c in &s.walls {
                let c = c as usize;
                let r = &mut wall[c];
                r.tangential = onto_plane(&wh[c][0], &r.normal);
                r.moment = onto_plane(&wh[c][1], &r.normal);
                add(sum_f, sum_t, c / nw, r, 1.0, r.lever_i, false);
            }
            for (b, (f, t)) in body.iter_mut().zip(sum_f.iter().zip(sum_t.iter())) {
                b.warm_force = b.load_force + f;
                b.warm_torque = *t;
            }
        }
        for (i, b) in body.iter_mut().enumerate() {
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
    // Σ −F and Σ |F^n| per wall, from zero as the reference's `Wall::force`
    // and `normal_load`.
    let mut on_walls = vec![(Vec3::zeros(), 0.0); nw];
    let mut counts = StateCounts::default();
    let mut energy = 0.0;
    let mut worst = (0.0f64, usize::MAX);
    let batch = &mut s.batch;
    for chunk in s.pairs.chunks(LANES) {
        if tangential_pass {
            for (l, &k) in chunk.iter().enumerate() {
                let [i, j] = pairs[k as usize];
                let k = k as usize;
                batch.set(l, &pair_inputs(w, i as usize, j as usize, &pair[k], ps[k], body));
            }
            run(batch, law, kick);
        }
        for (l, &k) in chunk.iter().enumerate() {
            let k = k as usize;
            let r = &mut pair[k];
            let [i, j] = pairs[k];
            let (i, j) = (i as usize, j as usize);
            if tangential_pass {
                let (twist, t) = batch.result(l);
                write(law, r, &twist, &t);
            }
            ps[k] = r.state;
            (ph[k], pm[k]) = (r.tangential, r.moment);
            add(sum_f, sum_t, i, r, 1.0, r.lever_i, true);
            add(sum_f, sum_t, j, r, -1.0, r.lever_j, true);
            energy += r.energy;
            counts.add(r.state);
            let rmin = p.radius[i].min(p.radius[j]);
            if r.overlap / rmin > worst.0 {
                worst = (r.overlap / rmin, i);
            }
        }
    }
    for chunk in s.walls.chunks(LANES) {
        if tangential_pass {
            for (l, &c) in chunk.iter().enumerate() {
                let c = c as usize;
                batch.set(l, &wall_inputs(w, c / nw, c % nw, &wall[c], ws[c], body));
            }
            run(batch, law, kick);
        }
        for (l, &c) in chunk.iter().enumerate() {
            let c = c as usize;
            let r = &mut wall[c];
            let (i, wi) = (c / nw, c % nw);
            if tangential_pass {
                let (twist, t) = batch.result(l);
                write(law, r, &twist, &t);
            }
            ws[c] = r.state;
            wh[c] = [r.tangential, r.moment];
            add(sum_f, sum_t, i, r, 1.0, r.lever_i, true);
            energy += r.energy;
            counts.add(r.state);
            counts.wall += 1;
            let f = r.force();
            on_walls[wi].0 -= f;
            on_walls[wi].1 += r.elastic + r.damping;
            forces.wall_total[wi] += f;
            let m = &mut forces.wall_mech[wi];
            m[DAMPING] += r.damping * r.normal;
            m[bucket(r.state)] += r.tangential;
            let ov = r.overlap / p.radius[i];
            if ov > worst.0 {
                worst = (ov, i);
            }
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
    for (wall, (f, load)) in world.walls.iter_mut().zip(on_walls) {
        wall.force = f;
        wall.normal_load = load;
    }
    world.pair_state = ps;
    world.pair_history = ph;
    world.pair_moment = pm;
    world.wall_state = ws;
    world.wall_history = wh;
    forces.paper.records_at = Some(forces.evaluations + 1);
    forces.finish(world, energy, counts, worst)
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

/// Contacts per batch of the tangential pass: two to eight registers a row
/// at the CPU's width, so that the chains of square roots and divisions of
/// eqs. 2–7 of several contacts overlap.
const LANES: usize = 16;

/// Eqs. 2–7 of up to [`LANES`] contacts, one row per quantity
/// ([`ContactInputs`] in, [`solve`]'s result out), so that [`run`]'s loop
/// over them compiles to SIMD code: each lane performs the same IEEE
/// operations in the same order as [`solve`] on one contact (no fused
/// multiply–add), hence the same bits at every width.
#[derive(Debug, Clone, Default)]
pub(crate) struct Batch {
    reduced_mass: [[f64; LANES]; 2],
    overlap: [f64; LANES],
    reduced_radius: [[f64; LANES]; 2],
    spin: [[f64; LANES]; 3],
    split_inverse_inertia: [f64; LANES],
    slip_rate: [[f64; LANES]; 3],
    roll: [[f64; LANES]; 3],
    roll_rate: [[f64; LANES]; 3],
    normal: [[f64; LANES]; 3],
    normal_force: [f64; LANES],
    slip: [[f64; LANES]; 3],
    warm_force: [[f64; LANES]; 3],
    warm_moment: [[f64; LANES]; 3],
    roll_lever: [[f64; LANES]; 2],
    k_force: [f64; LANES],
    k_moment: [f64; LANES],
    coupling: [f64; LANES],
    previous: [ContactState; LANES],
    // Results.
    twist: [[f64; LANES]; 3],
    twist_capped: [bool; LANES],
    force: [[f64; LANES]; 3],
    moment: [[f64; LANES]; 3],
    state: [ContactState; LANES],
}

#[inline(always)]
fn put(row: &mut [[f64; LANES]; 3], l: usize, v: &Vec3) {
    (row[0][l], row[1][l], row[2][l]) = (v.x, v.y, v.z);
}

#[inline(always)]
fn get(row: &[[f64; LANES]; 3], l: usize) -> Vec3 {
    Vec3::new(row[0][l], row[1][l], row[2][l])
}

impl Batch {
    /// Puts one contact's inputs in lane `l`.
    #[inline(always)]
    fn set(&mut self, l: usize, c: &ContactInputs) {
        (self.reduced_mass[0][l], self.reduced_mass[1][l]) = (c.reduced_mass[0], c.reduced_mass[1]);
        self.overlap[l] = c.overlap;
        (self.reduced_radius[0][l], self.reduced_radius[1][l]) = (c.reduced_radius[0], c.reduced_radius[1]);
        (self.roll_lever[0][l], self.roll_lever[1][l]) = (c.roll_lever[0], c.roll_lever[1]);
        put(&mut self.spin, l, &c.spin);
        self.split_inverse_inertia[l] = c.split_inverse_inertia;
        put(&mut self.slip_rate, l, &c.slip_rate);
        put(&mut self.roll, l, &c.roll);
        put(&mut self.roll_rate, l, &c.roll_rate);
        let t = &c.t;
        put(&mut self.normal, l, &t.normal);
        self.normal_force[l] = t.normal_force;
        put(&mut self.slip, l, &t.slip);
        put(&mut self.warm_force, l, &t.warm_force);
        put(&mut self.warm_moment, l, &t.warm_moment);
        self.k_force[l] = t.compliance.k_force;
        self.k_moment[l] = t.compliance.k_moment;
        self.coupling[l] = t.compliance.coupling;
        self.previous[l] = t.previous;
    }

    /// The inputs in lane `l`.
    #[inline(always)]
    fn inputs(&self, l: usize) -> ContactInputs {
        ContactInputs {
            reduced_mass: [self.reduced_mass[0][l], self.reduced_mass[1][l]],
            overlap: self.overlap[l],
            reduced_radius: [self.reduced_radius[0][l], self.reduced_radius[1][l]],
            roll_lever: [self.roll_lever[0][l], self.roll_lever[1][l]],
            spin: get(&self.spin, l),
            split_inverse_inertia: self.split_inverse_inertia[l],
            slip_rate: get(&self.slip_rate, l),
            roll: get(&self.roll, l),
            roll_rate: get(&self.roll_rate, l),
            t: TangentialInput {
                normal: get(&self.normal, l),
                normal_force: self.normal_force[l],
                slip: get(&self.slip, l),
                b_slip: Vec3::zeros(),
                b_roll: Vec3::zeros(),
                warm_force: get(&self.warm_force, l),
                warm_moment: get(&self.warm_moment, l),
                roll_lever: 0.0,
                compliance: TangentialCompliance {
                    k_force: self.k_force[l],
                    k_moment: self.k_moment[l],
                    coupling: self.coupling[l],
                },
                previous: self.previous[l],
            },
        }
    }

    /// [`solve`]'s result in lane `l`.
    #[inline(always)]
    fn result(&self, l: usize) -> (Twist, TangentialPart) {
        (
            Twist {
                torque: get(&self.twist, l),
                capped: self.twist_capped[l],
            },
            TangentialPart {
                force: get(&self.force, l),
                moment: get(&self.moment, l),
                state: self.state[l],
            },
        )
    }
}

/// [`solve`] on every lane of the batch (lanes past the contacts set in
/// it compute on stale inputs, and their results are not read).
#[inline(always)]
fn run_plain(b: &mut Batch, law: &OquendoMunoz2008, kick: f64) {
    for l in 0..LANES {
        let (twist, t) = solve(law, &b.inputs(l), kick);
        put(&mut b.twist, l, &twist.torque);
        b.twist_capped[l] = twist.capped;
        put(&mut b.force, l, &t.force);
        put(&mut b.moment, l, &t.moment);
        b.state[l] = t.state;
    }
}

simd_versions! {
    /// [`run_plain`] compiled for the CPU's widest SIMD.
    fn run, run_versions(b: &mut Batch, law: &OquendoMunoz2008, kick: f64) = run_plain;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Every SIMD width of the batch gives, lane by lane, the bits of
    /// [`solve`] on that contact alone: static, rolling and sliding
    /// contacts, a contact with no load, one with no slip, twist capped
    /// and not.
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
        let mut inputs = Vec::new();
        for l in 0..LANES {
            let n = Vec3::new(u(1.0), u(1.0), u(1.0)).normalize();
            let tangential = |v: Vec3| v - v.dot(&n) * n;
            let scale = [1e-12, 1e-6, 1e-3, 1.0][l % 4];
            let c = ContactInputs {
                reduced_mass: [1e-5 * 2e-5, 3e-5],
                overlap: 1e-6 * (1.0 + u(0.5)),
                reduced_radius: [1e-6, 2e-3],
                roll_lever: [0.9e-6, 1.9e-3],
                spin: Vec3::new(u(50.0), u(50.0), u(50.0)) * scale,
                split_inverse_inertia: [7.5e11, 1e14, 1e10][l % 3],
                slip_rate: tangential(Vec3::new(u(1.0), u(1.0), u(1.0))),
                roll: tangential(Vec3::new(u(10.0), u(10.0), u(10.0))) * scale,
                roll_rate: tangential(Vec3::new(u(1e3), u(1e3), u(1e3))),
                t: TangentialInput {
                    normal: n,
                    normal_force: if l == 5 { 0.0 } else { 0.01 * (1.0 + u(0.9)) },
                    slip: if l == 6 {
                        Vec3::zeros()
                    } else {
                        tangential(Vec3::new(u(1e-3), u(1e-3), u(1e-3))) * scale
                    },
                    b_slip: Vec3::zeros(),
                    b_roll: Vec3::zeros(),
                    warm_force: tangential(Vec3::new(u(3e-3), u(3e-3), u(3e-3))),
                    warm_moment: tangential(Vec3::new(u(1e-7), u(1e-7), u(1e-7))),
                    roll_lever: 0.0,
                    compliance: TangentialCompliance::new(
                        2.0 / 1e-5,
                        2.0 / 4e-12,
                        0.9e-3,
                        1.0 / 2e-5,
                        1.0 / 8e-12,
                        1.0e-3,
                    ),
                    previous: [
                        ContactState::Open,
                        ContactState::Static,
                        ContactState::Rolling,
                        ContactState::Sliding,
                    ][l % 4],
                },
            };
            inputs.push(c);
        }
        let expected: Vec<_> = inputs.iter().map(|c| solve(&law, c, kick)).collect();
        let states: std::collections::BTreeSet<u8> = expected.iter().map(|(_, t)| t.state as u8).collect();
        assert!(
            states.len() >= 3,
            "the case must reach static, rolling and sliding: {states:?}"
        );
        assert!(expected.iter().any(|(tw, _)| tw.capped) && expected.iter().any(|(tw, _)| !tw.capped));
        let bits = |v: &Vec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        for version in run_versions::all() {
            let mut b = Box::<Batch>::default();
            for (l, c) in inputs.iter().enumerate() {
                b.set(l, c);
            }
            version(&mut b, &law, kick);
            for (l, (tw, t)) in expected.iter().enumerate() {
                let (tw_b, t_b) = b.result(l);
                assert_eq!(bits(&tw.torque), bits(&tw_b.torque), "lane {l}");
                assert_eq!(tw.capped, tw_b.capped, "lane {l}");
                assert_eq!(bits(&t.force), bits(&t_b.force), "lane {l}");
                assert_eq!(bits(&t.moment), bits(&t_b.moment), "lane {l}");
                assert_eq!(t.state, t_b.state, "lane {l}");
            }
        }
    }
}
