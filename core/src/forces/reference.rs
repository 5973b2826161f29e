//! The reference stage: every pair and every particle–wall contact in two
//! passes, for any law ([`StageLaw`]), with the per-contact records always
//! written ([`evaluate`]). The other stages give its numbers faster where
//! they apply; for a law whose tangential terms read no body loads (the
//! composed laws) [`evaluate_one_pass`] gives its bits in one serial pass.

use crate::contact::geometry::Geometry;
use crate::contact::hertz_mindlin_liggghts::HertzHistoryTerms;
use crate::contact::oquendo_munoz_2008::OquendoMunoz2008;
use crate::contact::terms::{Contact, NormalForce, NormalTerm, RollingTerm, TangentialTerm, Terms};
use crate::contact::ContactState;
use crate::error::Result;
use crate::particles::Vec3;
use crate::world::World;

use super::geometry;
use super::mechanisms::{bucket, DAMPING, MECHANISMS, ROLLING, TWIST};
use super::near_walls::NearWalls;
use super::paper_contact::{pair_inputs, pair_normal, solve, wall_inputs, wall_normal, write};
use super::records::{BodyScratch, BodyTerms, ContactResult, Evaluation, Reductions, StateCounts, Taken, PARALLEL_MIN};
use super::sums::{book, each, each_chunk, normal_load, onto_plane, tangential_contribution};
use super::work_rates::{push_rows, Accel, ContactWorks, Rows, WORK_LANES};

/// The reference stage: [`crate::forces::Forces::evaluate`] for one law,
/// monomorphised, every pair and wall contact in two passes.
pub(super) fn evaluate<L: StageLaw>(ev: &mut Evaluation, world: &mut World, kick: f64, law: L) -> Result<()> {
    let friction = law.has_friction();
    ev.has_torque = law.has_torque();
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
    ev.pair.resize(npairs, ContactResult::default());
    ev.wall.resize(n * nw, ContactResult::default());
    ev.body.resize(n, BodyScratch::default());
    let ledger = world.ledger_enabled;
    if ledger {
        ev.mech_force.resize(n, [Vec3::zeros(); MECHANISMS]);
        ev.mech_torque.resize(n, [Vec3::zeros(); MECHANISMS]);
    }
    let parallel = n >= PARALLEL_MIN;

    // Pass 1: normal forces (eq. 1), then loads and contact counts.
    {
        let w: &World = world;
        each(&mut ev.pair, parallel, |k, out| {
            let [i, j] = w.neighbours.pairs[k];
            *out = law.pair_normal(w, i as usize, j as usize);
        });
        each_chunk(&mut ev.wall, nw, parallel, |i, ws| {
            for (wi, out) in ws.iter_mut().enumerate() {
                *out = law.wall_normal(w, i, wi);
            }
        });
        let (pair, wall) = (&ev.pair, &ev.wall);
        each(&mut ev.body, parallel, |i, b| {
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
            each(&mut ev.pair, parallel, |k, out| warm(&[ph[k], pm[k]], out));
            each(&mut ev.wall, parallel, |k, out| warm(&wh[k], out));
            let w: &World = world;
            let (pair, wall) = (&ev.pair, &ev.wall);
            each(&mut ev.body, parallel, |i, b| {
                let (f, t) = tangential_sum::<L>(w, pair, wall, i, false, None);
                b.warm_force = b.load_force + f;
                b.warm_torque = t;
            });
        }
        if L::WARM_START {
            let p = &world.particles;
            each(&mut ev.body, parallel, |i, b| b.derive(p.mass[i], p.inertia[i]));
        }
        let w: &World = world;
        let body = &ev.body;
        let states = &world.pair_state;
        let (ph, pm, wh) = (&world.pair_history, &world.pair_moment, &world.wall_history);
        // Time drifted since the last evaluation, for history laws (ξ is
        // advanced like a position, by the drifts: dt per Verlet step,
        // the drifts between stages for PEFRL, whose stages would
        // otherwise each add v_t dt, four per step); 0 at the priming
        // evaluation.
        let advance = if ev.evaluations > 0 { ev.drifted } else { 0.0 };
        let cx = Tangential { body, kick, advance };
        each(&mut ev.pair, parallel, |k, out| {
            if out.touching() {
                let [i, j] = w.neighbours.pairs[k];
                let kept = Kept {
                    state: states[k],
                    history: &[ph[k], pm[k]],
                };
                law.pair_tangential(w, i as usize, j as usize, out, kept, &cx);
            }
        });
        let wstates = &world.wall_state;
        each_chunk(&mut ev.wall, nw, parallel, |i, ws| {
            for (wi, out) in ws.iter_mut().enumerate() {
                if out.touching() {
                    let c = i * nw + wi;
                    let kept = Kept {
                        state: wstates[c],
                        history: &wh[c],
                    };
                    law.wall_tangential(w, i, wi, out, kept, &cx);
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
    for (((r, s), h), m) in ev
        .pair
        .iter()
        .zip(world.pair_state.iter_mut())
        .zip(world.pair_history.iter_mut())
        .zip(world.pair_moment.iter_mut())
    {
        (*s, [*h, *m]) = keep(r);
    }
    for ((r, s), h) in ev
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
        let (pair, wall, body) = (&ev.pair, &ev.wall, &ev.body);
        if ledger {
            let (mf, mt) = mechanisms::<L>(w, pair, wall, parallel);
            (ev.mech_force, ev.mech_torque) = (mf, mt);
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
    ev.wall_mech.clear();
    ev.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
    ev.wall_total.clear();
    ev.wall_total.resize(nw, Vec3::zeros());
    for wall in world.walls.iter_mut() {
        wall.force = Vec3::zeros();
        wall.normal_load = 0.0;
    }
    let mut counts = StateCounts::default();
    let mut energy = 0.0;
    let mut worst = (0.0f64, usize::MAX);
    for (k, r) in ev.pair.iter().enumerate() {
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
            let r = &ev.wall[i * nw + wi];
            if r.touching() {
                energy += r.energy;
                counts.add(world.wall_state[i * nw + wi]);
                counts.wall += 1;
                let f = r.force();
                world.walls[wi].force -= f;
                world.walls[wi].normal_load += r.elastic + r.damping;
                ev.wall_total[wi] += f;
                wall_mechanisms::<L>(&mut ev.wall_mech[wi], r, world.wall_state[i * nw + wi]);
                let ov = r.overlap / world.particles.radius[i];
                if ov > worst.0 {
                    worst = (ov, i);
                }
            }
        }
    }
    ev.finish(world, energy, counts, worst)
}

/// [`evaluate`] in one serial pass, for a law whose tangential terms read no
/// body loads (`!L::WARM_START`): each candidate pair in pair order, then
/// each particle's walls, every contact's terms computed as it is found
/// touching. Each body's sums get the contributions in the order the two
/// passes add them (its load m g, its pairs' normal forces in pair order,
/// its walls'; its tangential sums: its pairs, its walls; the incidence
/// lists are in pair order), and the reductions run in the same order: the
/// same forces, torques, states, histories and records, bit for bit
/// (`tests/composed_laws.rs`), without the passes over the records.
/// The records are written only with `ev.path.records` (then all of them,
/// as [`evaluate`] does, and the ledger booked per body, the same bits);
/// without them each wall is tested only against the particles that can
/// touch it (`forces::near_walls`), its touching contacts then taken in
/// the same (particle, wall) order, and the ledger is booked from the
/// contacts' work rates ([`HandOn`]; the same to round-off).
pub(super) fn evaluate_one_pass<L: StageLaw>(
    ev: &mut Evaluation,
    scratch: &mut OnePass,
    world: &mut World,
    kick: f64,
    law: L,
) -> Result<()> {
    assert!(
        !L::WARM_START,
        "a warm-started law needs every load before its tangential terms"
    );
    ev.has_torque = law.has_torque();
    let tangential_pass = law.has_tangential_pass();
    let n = world.particles.len();
    let nw = world.walls.len();
    world.refresh_neighbours();
    world.keep_pair_moments();
    let npairs = world.neighbours.pairs.len();
    if world.wall_state.len() != n * nw {
        world.wall_state = vec![ContactState::Open; n * nw];
        world.wall_history = vec![[Vec3::zeros(); 2]; n * nw];
    }
    let records = ev.path.records;
    ev.pair.resize(npairs, ContactResult::default());
    ev.wall.resize(n * nw, ContactResult::default());
    // With the records each body books its contacts by mechanism, as the
    // two passes; without, the contacts are handed on for the work rates
    // (`forces::WorkRates`), as the other stages hand on theirs.
    let ledger = world.ledger_enabled;
    let (by_body, hand_on) = (ledger && records, ledger && !records);
    let (mut mech_f, mut mech_t) = (std::mem::take(&mut ev.mech_force), std::mem::take(&mut ev.mech_torque));
    for m in [&mut mech_f, &mut mech_t] {
        m.clear();
        if by_body {
            m.resize(n, [Vec3::zeros(); MECHANISMS]);
        }
    }
    for w in &mut scratch.works {
        w.clear();
    }
    let advance = if ev.evaluations > 0 { ev.drifted } else { 0.0 };
    // The composed laws' tangential terms read no body loads.
    let cx = Tangential {
        body: &[],
        kick,
        advance,
    };
    let mut taken = Taken::take(world);
    let (ps, ph, pm) = (&mut taken.pair_state, &mut taken.pair_history, &mut taken.pair_moment);
    let (ws, wh) = (&mut taken.wall_state, &mut taken.wall_history);
    // The sums are the world's and the scratch's vectors, refilled.
    let mut force = std::mem::take(&mut world.particles.force);
    let mut torque = std::mem::take(&mut world.particles.torque);
    for v in [&mut force, &mut torque] {
        v.clear();
        v.resize(n, Vec3::zeros());
    }
    let load = &mut scratch.load;
    load.clear();
    load.extend(world.particles.mass.iter().map(|m| *m * world.gravity));
    let mut red = Reductions::new(nw);
    let w: &World = world;
    let p = &w.particles;
    // A touching contact's share of body a's sums.
    let mut add = |a: usize, r: &ContactResult, sign: f64, lever: f64| {
        load[a] += normal_load(r, sign);
        let c = tangential_contribution(r, sign, lever, true);
        force[a] += c.0;
        torque[a] += c.1 + c.2;
        if by_body {
            mechanisms_of::<L>(&mut mech_f[a], &mut mech_t[a], r, sign, lever, r.state, c);
        }
    };
    let (hand, [works_pairs, works_walls]) = (&mut scratch.hand, &mut scratch.works);
    for (k, &[i, j]) in w.neighbours.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let mut r = law.pair_normal(w, i, j);
        if r.touching() {
            if tangential_pass {
                let kept = Kept {
                    state: ps[k],
                    history: &[ph[k], pm[k]],
                };
                law.pair_tangential(w, i, j, &mut r, kept, &cx);
            }
            add(i, &r, 1.0, r.lever_i);
            add(j, &r, -1.0, r.lever_j);
            if hand_on {
                let bodies = ([i as u32, j as u32], p.velocity[i] - p.velocity[j]);
                hand.push(works_pairs, &r, bodies, [p.angular_velocity[i], p.angular_velocity[j]]);
            }
            ps[k] = r.state;
            [ph[k], pm[k]] = L::history(&r);
            red.pair(r.energy, r.state, r.overlap / p.radius[i].min(p.radius[j]), i);
        } else if ps[k] != ContactState::Open {
            ps[k] = ContactState::Open;
            (ph[k], pm[k]) = (Vec3::zeros(), Vec3::zeros());
        }
        if records {
            ev.pair[k] = r;
        }
    }
    hand.flush(works_pairs);
    ev.wall_mech.clear();
    ev.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
    ev.wall_total.clear();
    ev.wall_total.resize(nw, Vec3::zeros());
    // A particle–wall contact with its normal terms `r`: where it touches,
    // its tangential terms, its share of its particle's sums, its state,
    // history and reductions; else its state opens.
    let mut settle = |c: usize, mut r: ContactResult| {
        let (i, wi) = (c / nw, c % nw);
        if r.touching() {
            if tangential_pass {
                let kept = Kept {
                    state: ws[c],
                    history: &wh[c],
                };
                law.wall_tangential(w, i, wi, &mut r, kept, &cx);
            }
            add(i, &r, 1.0, r.lever_i);
            if hand_on {
                let bodies = ([i as u32, 0], p.velocity[i] - w.walls[wi].velocity);
                hand.push(works_walls, &r, bodies, [p.angular_velocity[i], Vec3::zeros()]);
            }
            ws[c] = r.state;
            wh[c] = L::history(&r);
            red.wall(&r, i, p.radius[i], wi, &mut ev.wall_total[wi]);
            wall_mechanisms::<L>(&mut ev.wall_mech[wi], &r, r.state);
        } else if ws[c] != ContactState::Open {
            ws[c] = ContactState::Open;
            wh[c] = [Vec3::zeros(); 2];
        }
        r
    };
    if records {
        for i in 0..n {
            for wi in 0..nw {
                let c = i * nw + wi;
                ev.wall[c] = settle(c, law.wall_normal(w, i, wi));
            }
        }
    } else {
        scratch.near_walls.refresh(w);
        let touched = &mut scratch.walls;
        touched.clear();
        for (i, wi) in scratch.near_walls.each() {
            let c = i * nw + wi;
            let r = law.wall_normal(w, i, wi);
            if r.touching() {
                touched.push(c as u32);
            } else {
                settle(c, r);
            }
        }
        touched.sort_unstable();
        // The touching contacts' normal terms again, in (particle, wall)
        // order: a few hundred a step, cheaper than keeping and sorting
        // their records.
        for &c in touched.iter() {
            let c = c as usize;
            settle(c, law.wall_normal(w, c / nw, c % nw));
        }
    }
    scratch.hand.flush(&mut scratch.works[1]);
    for (f, l) in force.iter_mut().zip(&scratch.load) {
        *f = l + *f;
    }
    (ev.mech_force, ev.mech_torque) = (mech_f, mech_t);
    world.particles.force = force;
    world.particles.torque = torque;
    if hand_on {
        // The work rates of the contacts handed on, pairs then walls.
        let [pairs, walls] = &scratch.works;
        ev.book_serial_rates(world, &mut scratch.accel, [pairs, walls], [law.has_torque(), false]);
    }
    taken.restore(world, red.on_walls);
    ev.finish(world, red.energy, red.counts, red.worst)
}

/// Scratch of [`evaluate_one_pass`] (reused every evaluation): the
/// particles that can touch each wall before the next neighbour build, the
/// touching particle–wall contacts (`particle * walls + wall`), each body's
/// normal load, and with the energy ledger kept between records the
/// contacts handed on (pairs, walls) and the bodies' accelerations.
#[derive(Debug, Clone, Default)]
pub struct OnePass {
    near_walls: NearWalls,
    walls: Vec<u32>,
    load: Vec<Vec3>,
    hand: HandOn,
    works: [ContactWorks; 2],
    accel: Vec<Accel>,
}

/// Up to [`WORK_LANES`] touching contacts of [`evaluate_one_pass`], a row
/// per quantity as a stage's lanes hold them, handed on as one chunk
/// ([`push_rows`]) when full: the normal and tangential damping as
/// damping, the rest of the tangential force in its state's mechanism
/// ([`bucket`]) and the rolling moment as rolling, as
/// [`mechanisms_of`] books them for a history law; no twist.
#[derive(Debug, Clone, Default)]
struct HandOn {
    m: usize,
    normal: [[f64; WORK_LANES]; 3],
    damping: [f64; WORK_LANES],
    tangential_damping: [[f64; WORK_LANES]; 3],
    spring: [[f64; WORK_LANES]; 3],
    couple: [[f64; WORK_LANES]; 3],
    twist: [[f64; WORK_LANES]; 3],
    mech: [u8; WORK_LANES],
    lever: [[f64; WORK_LANES]; 2],
    bodies: [[u32; WORK_LANES]; 2],
    vrel: [[f64; WORK_LANES]; 3],
    omega: [[[f64; WORK_LANES]; 3]; 2],
}

impl HandOn {
    /// Contact `r` of bodies `ij` (j 0 for a wall) with v_i − v_j (or the
    /// wall's velocity) `vrel` and the spins `omega` (zero for a wall) into
    /// the next lane; a full chunk onto `works`.
    fn push(&mut self, works: &mut ContactWorks, r: &ContactResult, (ij, vrel): ([u32; 2], Vec3), omega: [Vec3; 2]) {
        let l = self.m;
        let put = |row: &mut [[f64; WORK_LANES]; 3], v: Vec3| (row[0][l], row[1][l], row[2][l]) = (v.x, v.y, v.z);
        put(&mut self.normal, r.normal);
        self.damping[l] = r.damping;
        put(&mut self.tangential_damping, r.tangential_damping);
        put(&mut self.spring, r.tangential - r.tangential_damping);
        put(&mut self.couple, r.moment);
        put(&mut self.vrel, vrel);
        for s in 0..2 {
            put(&mut self.omega[s], omega[s]);
            self.bodies[s][l] = ij[s];
        }
        (self.lever[0][l], self.lever[1][l]) = (r.lever_i, r.lever_j);
        self.mech[l] = bucket(r.state) as u8;
        self.m += 1;
        if self.m == WORK_LANES {
            self.flush(works);
        }
    }

    /// The contacts held onto `works` as one chunk (nothing if none).
    fn flush(&mut self, works: &mut ContactWorks) {
        if self.m == 0 {
            return;
        }
        let rows = Rows {
            m: self.m,
            normal: &self.normal,
            damping: &self.damping,
            tangential_damping: Some(&self.tangential_damping),
            spring: &self.spring,
            couple: &self.couple,
            twist: &self.twist,
            mech: self.mech,
            couple_mech: [ROLLING as u8; WORK_LANES],
            lever: [&self.lever[0], &self.lever[1]],
            bodies: [&self.bodies[0], &self.bodies[1]],
            vrel: &self.vrel,
            omega: [&self.omega[0], &self.omega[1]],
        };
        push_rows(works, &rows);
        self.m = 0;
    }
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
        let c = tangential_contribution(r, sign, lever, twist);
        f += c.0;
        t += c.1 + c.2;
        if let Some((mf, mt)) = mech.as_deref_mut() {
            mechanisms_of::<L>(mf, mt, r, sign, lever, state, c);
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

/// One touching contact's share of its body's sums by mechanism (`sign`,
/// `lever` and `contribution` = [`tangential_contribution`] on that
/// body): for a history law, normal and tangential damping apart, the
/// spring in its state's mechanism and the moment (cdt or SDS torque) as
/// rolling; for the paper's law, [`book`].
#[inline(always)]
fn mechanisms_of<L: StageLaw>(
    mf: &mut [Vec3; MECHANISMS],
    mt: &mut [Vec3; MECHANISMS],
    r: &ContactResult,
    sign: f64,
    lever: f64,
    state: ContactState,
    (ft, tq, tw): (Vec3, Vec3, Vec3),
) {
    if L::HISTORY {
        mf[DAMPING] += sign * r.damping * r.normal;
        mt[TWIST] += tw;
        // Tangential damping apart; the moment is the rolling torque.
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

/// The ledger's sums of the `hertz_history` law after the fused stage
/// ([`super::fused`], with its per-contact records on): each particle's
/// and each wall's force and torque by mechanism, from the records, as
/// the reference stage books them.
pub(super) fn book_history_ledger(ev: &mut Evaluation, world: &mut World) {
    world.neighbours.make_incidence(world.particles.len());
    let world: &World = world;
    let parallel = world.particles.len() >= PARALLEL_MIN && rayon::current_num_threads() > 1;
    let (mf, mt) = mechanisms::<HertzHistoryTerms>(world, &ev.pair, &ev.wall, parallel);
    (ev.mech_force, ev.mech_torque) = (mf, mt);
    let nw = world.walls.len();
    ev.wall_mech.clear();
    ev.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
    ev.wall_total.clear();
    ev.wall_total.resize(nw, Vec3::zeros());
    for (c, r) in ev.wall.iter().enumerate() {
        if r.touching() {
            let wi = c % nw;
            ev.wall_total[wi] += r.force();
            wall_mechanisms::<HertzHistoryTerms>(&mut ev.wall_mech[wi], r, world.wall_state[c]);
        }
    }
}

/// Per-evaluation context of the tangential pass.
pub(super) struct Tangential<'a> {
    /// Loads of each body (warm-started laws).
    body: &'a [BodyScratch],
    /// Duration of the kick that will use these forces, s.
    kick: f64,
    /// Time since the last evaluation (history laws), s.
    advance: f64,
}

/// What the world kept of a touching contact from the last evaluation:
/// its state and its history (tangential force and moment, or ξ).
#[derive(Clone, Copy)]
pub(super) struct Kept<'a> {
    state: ContactState,
    history: &'a [Vec3; 2],
}

/// What the force stage needs of a contact law. Implemented per law so
/// that [`Forces::evaluate`] matches once and runs a routine monomorphised
/// for it.
pub(super) trait StageLaw: Copy + Send + Sync {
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
    fn pair_tangential(&self, w: &World, i: usize, j: usize, out: &mut ContactResult, kept: Kept, cx: &Tangential);
    fn wall_tangential(&self, w: &World, i: usize, wi: usize, out: &mut ContactResult, kept: Kept, cx: &Tangential);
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
    fn pair_tangential(&self, w: &World, i: usize, j: usize, out: &mut ContactResult, kept: Kept, cx: &Tangential) {
        let previous = kept.state;
        let c = pair_inputs(w, i, j, out, previous, cx.body);
        let (twist, t) = solve(self, &c, cx.kick);
        write(self, out, &twist, &t);
    }
    #[inline]
    fn wall_tangential(&self, w: &World, i: usize, wi: usize, out: &mut ContactResult, kept: Kept, cx: &Tangential) {
        let previous = kept.state;
        let c = wall_inputs(w, i, wi, out, previous, cx.body);
        let (twist, t) = solve(self, &c, cx.kick);
        write(self, out, &twist, &t);
    }
    #[inline]
    fn history(r: &ContactResult) -> [Vec3; 2] {
        [r.tangential, r.moment]
    }
}

impl<N: NormalTerm, T: TangentialTerm, R: RollingTerm> StageLaw for Terms<N, T, R> {
    const WARM_START: bool = false;
    const HISTORY: bool = true;
    #[inline]
    fn has_friction(&self) -> bool {
        self.tangential.active()
    }
    #[inline]
    fn has_tangential_pass(&self) -> bool {
        self.tangential.active() || self.rolling.active()
    }
    #[inline]
    fn has_torque(&self) -> bool {
        self.tangential.active() || self.rolling.active()
    }
    #[inline]
    fn pair_normal(&self, w: &World, i: usize, j: usize) -> ContactResult {
        geometry::pair(w, i, j).map_or_else(open, |g| terms_normal(self, &g))
    }
    #[inline]
    fn wall_normal(&self, w: &World, i: usize, wi: usize) -> ContactResult {
        geometry::wall(w, i, wi).map_or_else(open, |g| terms_normal(self, &g))
    }
    #[inline]
    fn pair_tangential(&self, w: &World, i: usize, j: usize, out: &mut ContactResult, kept: Kept, cx: &Tangential) {
        let g = geometry::pair_at(w, i, j, out.normal, out.overlap);
        terms_tangential(self, &g, out, kept, cx);
    }
    #[inline]
    fn wall_tangential(&self, w: &World, i: usize, wi: usize, out: &mut ContactResult, kept: Kept, cx: &Tangential) {
        let g = geometry::wall_at(w, i, wi, out.normal, out.overlap);
        terms_tangential(self, &g, out, kept, cx);
    }
    #[inline]
    fn history(r: &ContactResult) -> [Vec3; 2] {
        [r.history, r.rolling_history]
    }
}

/// The record of a contact that does not touch.
fn open() -> ContactResult {
    ContactResult {
        overlap: -1.0,
        ..Default::default()
    }
}

/// A touching contact's record after the normal term of a composed law.
#[inline(always)]
fn terms_normal<N: NormalTerm, T: TangentialTerm, R: RollingTerm>(law: &Terms<N, T, R>, g: &Geometry) -> ContactResult {
    let c = law.normal_part(g);
    ContactResult {
        normal: g.normal,
        overlap: g.overlap,
        elastic: c.normal.elastic,
        damping: c.normal.damping,
        energy: c.energy,
        lever_i: c.levers[0],
        lever_j: c.levers[1],
        state: ContactState::Sliding,
        ..Default::default()
    }
}

/// The tangential and rolling terms of a composed law into a touching
/// contact's record (its normal part from [`terms_normal`]).
#[inline(always)]
fn terms_tangential<N: NormalTerm, T: TangentialTerm, R: RollingTerm>(
    law: &Terms<N, T, R>,
    g: &Geometry,
    out: &mut ContactResult,
    kept: Kept,
    cx: &Tangential,
) {
    let c = Contact {
        normal: NormalForce {
            elastic: out.elastic,
            damping: out.damping,
        },
        energy: out.energy,
        levers: [out.lever_i, out.lever_j],
    };
    let (spring, rolling) = law.tangential_part(g, &c, kept.history, cx.advance);
    out.tangential = spring.force;
    out.tangential_damping = spring.damping;
    out.history = spring.history;
    out.moment = rolling.torque;
    out.rolling_history = rolling.history;
    out.state = if spring.sliding {
        ContactState::Sliding
    } else {
        ContactState::Static
    };
}
