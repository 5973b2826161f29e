//! The force stage of a step: contacts → forces.
//!
//! Two passes, because the static and rolling states (eqs. 5–7) need the
//! tangential load of each contact, i.e. every other force on its bodies:
//!
//! 1. normal forces (eq. 1) and twisting torques (eq. 2) of all pair and
//!    wall contacts, plus gravity, gathered per particle ("loads");
//! 2. tangential forces and moments (eqs. 3–7) from those loads.
//!
//! Every pass writes each result into its own slot (per pair, per
//! particle–wall contact), then each particle gathers its contributions in
//! a fixed order: the result is bit-identical for any number of threads.

use rayon::prelude::*;

use crate::contact::oquendo_munoz_2008::{OquendoMunoz2008, TangentialInput};
use crate::contact::static_friction::TangentialCompliance;
use crate::contact::{ContactLaw, ContactState};
use crate::error::{Error, Result};
use crate::particles::Vec3;
use crate::world::World;

/// Below this many particles the passes run serially (threads cost more).
const PARALLEL_MIN: usize = 2048;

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
    /// Elastic energy, J.
    pub energy: f64,
    /// Tangential force on i, N.
    pub tangential: Vec3,
    /// Rolling/static moment on i, N m.
    pub moment: Vec3,
    /// R'_i = R_i − h, m.
    pub lever_i: f64,
    /// R'_j = R_j − h, m (0 for a wall).
    pub lever_j: f64,
    /// State chosen by the tangential pass (Sliding for a frictionless touch).
    pub state: ContactState,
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
    pub fn total(&self) -> usize {
        self.static_ + self.rolling + self.sliding
    }
}

/// Scratch of the force stage (reused every step).
#[derive(Debug, Default, Clone)]
pub struct Forces {
    pub pair: Vec<ContactResult>,
    /// `[particle * walls + wall]`.
    pub wall: Vec<ContactResult>,
    load_force: Vec<Vec3>,
    load_torque: Vec<Vec3>,
    count: Vec<u32>,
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
}

impl Forces {
    /// Computes forces and torques on all particles at the current
    /// positions and velocities. `kick` is the duration of the velocity
    /// update that will use these forces (the stick constraints aim to stop
    /// residual slip over it).
    pub fn evaluate(&mut self, world: &mut World, kick: f64) -> Result<()> {
        let ContactLaw::OquendoMunoz2008(law) = world.law;
        self.has_torque = law.has_friction() || (law.normal_torque && law.gamma_n != 0.0);
        let n = world.particles.len();
        let nw = world.walls.len();
        // Neighbours.
        if n >= 2 && world.neighbours.needs_rebuild(&world.particles.position) {
            let map = world
                .neighbours
                .rebuild(&world.particles.position, &world.particles.radius);
            let old = std::mem::take(&mut world.pair_state);
            world.pair_state = map
                .iter()
                .map(|m| m.map_or(ContactState::Open, |k| old[k as usize]))
                .collect();
        }
        let npairs = world.neighbours.pairs.len();
        if world.wall_state.len() != n * nw {
            world.wall_state = vec![ContactState::Open; n * nw];
        }
        self.pair.resize(npairs, ContactResult::default());
        self.wall.resize(n * nw, ContactResult::default());
        self.load_force.resize(n, Vec3::zeros());
        self.load_torque.resize(n, Vec3::zeros());
        self.count.resize(n, 0);
        let ledger = world.ledger_enabled;
        if ledger {
            self.mech_force.resize(n, [Vec3::zeros(); MECHANISMS]);
            self.mech_torque.resize(n, [Vec3::zeros(); MECHANISMS]);
        }
        let parallel = n >= PARALLEL_MIN;
        let w: &World = world;

        // Pass 1: normal forces of pairs.
        let pass1_pair = |k: usize, out: &mut ContactResult| {
            let [i, j] = w.neighbours.pairs[k];
            *out = pair_normal(w, &law, i as usize, j as usize);
        };
        if parallel {
            self.pair
                .par_iter_mut()
                .enumerate()
                .for_each(|(k, out)| pass1_pair(k, out));
        } else {
            self.pair
                .iter_mut()
                .enumerate()
                .for_each(|(k, out)| pass1_pair(k, out));
        }
        // Pass 1: wall normal forces and per-particle loads.
        {
            let pair = &self.pair;
            let pass1_particle = |i: usize,
                                  lf: &mut Vec3,
                                  lt: &mut Vec3,
                                  cnt: &mut u32,
                                  walls: &mut [ContactResult]| {
                let p = &w.particles;
                let mut f = p.mass[i] * w.gravity;
                let mut t = Vec3::zeros();
                let mut c = 0u32;
                for (k, side) in w.neighbours.incident_or_empty(i) {
                    let r = &pair[k];
                    if r.touching() {
                        let sign = if side == 0 { 1.0 } else { -1.0 };
                        f += sign * (r.elastic + r.damping) * r.normal;
                        t += sign * r.twist;
                        c += 1;
                    }
                }
                for (wi, out) in walls.iter_mut().enumerate() {
                    *out = wall_normal(w, &law, i, wi);
                    if out.touching() {
                        f += (out.elastic + out.damping) * out.normal;
                        t += out.twist;
                        c += 1;
                    }
                }
                *lf = f;
                *lt = t;
                *cnt = c;
            };
            let walls_chunks = self.wall.chunks_mut(nw.max(1));
            if parallel && nw > 0 {
                self.load_force
                    .par_iter_mut()
                    .zip(self.load_torque.par_iter_mut())
                    .zip(self.count.par_iter_mut())
                    .zip(self.wall.par_chunks_mut(nw))
                    .enumerate()
                    .for_each(|(i, (((lf, lt), c), ws))| pass1_particle(i, lf, lt, c, ws));
            } else if nw > 0 {
                for (i, (((lf, lt), c), ws)) in self
                    .load_force
                    .iter_mut()
                    .zip(self.load_torque.iter_mut())
                    .zip(self.count.iter_mut())
                    .zip(walls_chunks)
                    .enumerate()
                {
                    pass1_particle(i, lf, lt, c, ws);
                }
            } else {
                let mut empty: [ContactResult; 0] = [];
                for (i, ((lf, lt), c)) in self
                    .load_force
                    .iter_mut()
                    .zip(self.load_torque.iter_mut())
                    .zip(self.count.iter_mut())
                    .enumerate()
                {
                    pass1_particle(i, lf, lt, c, &mut empty);
                }
            }
        }

        // Pass 2: tangential forces.
        if law.has_friction() {
            let (lf, lt, cnt) = (&self.load_force, &self.load_torque, &self.count);
            let states = &world.pair_state;
            let pass2_pair = |k: usize, out: &mut ContactResult| {
                if out.touching() {
                    let [i, j] = w.neighbours.pairs[k];
                    pair_tangential(
                        w, &law, i as usize, j as usize, out, states[k], lf, lt, cnt, kick,
                    );
                }
            };
            if parallel {
                self.pair
                    .par_iter_mut()
                    .enumerate()
                    .for_each(|(k, out)| pass2_pair(k, out));
            } else {
                self.pair
                    .iter_mut()
                    .enumerate()
                    .for_each(|(k, out)| pass2_pair(k, out));
            }
            if nw > 0 {
                let wstates = &world.wall_state;
                let pass2_wall = |i: usize, ws: &mut [ContactResult]| {
                    for (wi, out) in ws.iter_mut().enumerate() {
                        if out.touching() {
                            wall_tangential(
                                w,
                                &law,
                                i,
                                wi,
                                out,
                                wstates[i * nw + wi],
                                lf,
                                lt,
                                cnt,
                                kick,
                            );
                        }
                    }
                };
                if parallel {
                    self.wall
                        .par_chunks_mut(nw)
                        .enumerate()
                        .for_each(|(i, ws)| pass2_wall(i, ws));
                } else {
                    self.wall
                        .chunks_mut(nw)
                        .enumerate()
                        .for_each(|(i, ws)| pass2_wall(i, ws));
                }
            }
        }

        // States of this evaluation.
        let state_of = |r: &ContactResult| -> ContactState {
            if r.touching() {
                r.state
            } else {
                ContactState::Open
            }
        };
        for (s, r) in world.pair_state.iter_mut().zip(&self.pair) {
            *s = state_of(r);
        }
        for (s, r) in world.wall_state.iter_mut().zip(&self.wall) {
            *s = state_of(r);
        }

        // Final gather per particle (force and torque are taken out of the
        // world so that the gather can read the rest of it).
        let mut force_out = std::mem::take(&mut world.particles.force);
        let mut torque_out = std::mem::take(&mut world.particles.torque);
        force_out.resize(n, Vec3::zeros());
        torque_out.resize(n, Vec3::zeros());
        {
            let w: &World = world;
            let pair = &self.pair;
            let wall = &self.wall;
            let (lf, lt) = (&self.load_force, &self.load_torque);
            let gather = |i: usize,
                          force: &mut Vec3,
                          torque: &mut Vec3,
                          mf: Option<&mut [Vec3; MECHANISMS]>,
                          mt: Option<&mut [Vec3; MECHANISMS]>| {
                let mut f = lf[i];
                let mut t = lt[i];
                let mut mfa = [Vec3::zeros(); MECHANISMS];
                let mut mta = [Vec3::zeros(); MECHANISMS];
                let mut add = |r: &ContactResult, sign: f64, lever: f64, state: ContactState| {
                    let ft = sign * r.tangential;
                    let tq = -lever * r.normal.cross(&ft) + sign * r.moment;
                    f += ft;
                    t += tq;
                    mfa[DAMPING] += sign * r.damping * r.normal;
                    mta[TWIST] += sign * r.twist;
                    let bucket = match state {
                        ContactState::Static => STATIC,
                        ContactState::Rolling => ROLLING,
                        _ => SLIDING,
                    };
                    mfa[bucket] += ft;
                    mta[bucket] += tq;
                };
                for (k, side) in w.neighbours.incident_or_empty(i) {
                    let r = &pair[k];
                    if r.touching() {
                        let (sign, lever) = if side == 0 {
                            (1.0, r.lever_i)
                        } else {
                            (-1.0, r.lever_j)
                        };
                        add(r, sign, lever, w.pair_state[k]);
                    }
                }
                for wi in 0..nw {
                    let r = &wall[i * nw + wi];
                    if r.touching() {
                        add(r, 1.0, r.lever_i, w.wall_state[i * nw + wi]);
                    }
                }
                *force = f;
                *torque = t;
                if let (Some(mf), Some(mt)) = (mf, mt) {
                    *mf = mfa;
                    *mt = mta;
                }
            };
            let p = (&mut force_out, &mut torque_out);
            if ledger {
                let it = |(i, (((f, t), mf), mt)): (
                    usize,
                    (
                        ((&mut Vec3, &mut Vec3), &mut [Vec3; MECHANISMS]),
                        &mut [Vec3; MECHANISMS],
                    ),
                )| { gather(i, f, t, Some(mf), Some(mt)) };
                if parallel {
                    p.0.par_iter_mut()
                        .zip(p.1.par_iter_mut())
                        .zip(self.mech_force.par_iter_mut())
                        .zip(self.mech_torque.par_iter_mut())
                        .enumerate()
                        .for_each(it);
                } else {
                    p.0.iter_mut()
                        .zip(p.1.iter_mut())
                        .zip(self.mech_force.iter_mut())
                        .zip(self.mech_torque.iter_mut())
                        .enumerate()
                        .for_each(it);
                }
            } else if parallel {
                p.0.par_iter_mut()
                    .zip(p.1.par_iter_mut())
                    .enumerate()
                    .for_each(|(i, (f, t))| gather(i, f, t, None, None));
            } else {
                p.0.iter_mut()
                    .zip(p.1.iter_mut())
                    .enumerate()
                    .for_each(|(i, (f, t))| gather(i, f, t, None, None));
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
        let mut tally = |s: ContactState| match s {
            ContactState::Static => counts.static_ += 1,
            ContactState::Rolling => counts.rolling += 1,
            ContactState::Sliding => counts.sliding += 1,
            ContactState::Open => {}
        };
        for (k, r) in self.pair.iter().enumerate() {
            if r.touching() {
                energy += r.energy;
                tally(world.pair_state[k]);
                let [i, j] = world.neighbours.pairs[k];
                let rmin =
                    world.particles.radius[i as usize].min(world.particles.radius[j as usize]);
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
                    tally(world.wall_state[i * nw + wi]);
                    counts.wall += 1;
                    let f = r.force();
                    world.walls[wi].force -= f;
                    world.walls[wi].normal_load += r.elastic + r.damping;
                    self.wall_total[wi] += f;
                    let m = &mut self.wall_mech[wi];
                    m[DAMPING] += r.damping * r.normal;
                    let bucket = match world.wall_state[i * nw + wi] {
                        ContactState::Static => STATIC,
                        ContactState::Rolling => ROLLING,
                        _ => SLIDING,
                    };
                    m[bucket] += r.tangential;
                    let ov = r.overlap / world.particles.radius[i];
                    if ov > worst.0 {
                        worst = (ov, i);
                    }
                }
            }
        }
        self.elastic_energy = energy;
        self.counts = counts;
        self.max_overlap = worst;
        self.evaluations += 1;
        if worst.0 > world.max_overlap_fraction {
            return Err(instability(world, worst.1, format!(
                "overlap {:.3}% of the radius exceeds the limit {:.3}% (`limits.max_overlap_fraction`)",
                100.0 * worst.0,
                100.0 * world.max_overlap_fraction
            )));
        }
        Ok(())
    }
}

/// The instability error of §S, with a suggested time step.
pub fn instability(world: &World, particle: usize, reason: String) -> Error {
    Error::Instability {
        step: world.step,
        time: world.time,
        particle,
        reason,
        suggested_dt: world.dt / 4.0,
    }
}

/// Eq. 1–2 for pair (i, j).
#[inline]
fn pair_normal(w: &World, law: &OquendoMunoz2008, i: usize, j: usize) -> ContactResult {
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
    let k = crate::contact::normal_force::hertz_stiffness(
        w.e_star(p.material[i], p.material[j]),
        r_star,
    );
    let vn = (p.velocity[i] - p.velocity[j]).dot(&normal);
    let spin = p.angular_velocity[i] - p.angular_velocity[j];
    let part = law.normal(k, h, m_ij, r_star, vn, &spin, &normal);
    ContactResult {
        normal,
        overlap: h,
        elastic: part.force.elastic,
        damping: part.force.damping,
        twist: part.twist,
        energy: part.energy,
        lever_i: p.radius[i] - h,
        lever_j: p.radius[j] - h,
        state: ContactState::Sliding,
        ..Default::default()
    }
}

/// Eq. 1–2 for particle i against wall `wi`.
#[inline]
fn wall_normal(w: &World, law: &OquendoMunoz2008, i: usize, wi: usize) -> ContactResult {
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
    let k = crate::contact::normal_force::hertz_stiffness(
        w.e_star(p.material[i], wall.material),
        p.radius[i],
    );
    let vn = (p.velocity[i] - wall.velocity).dot(&c.normal);
    let part = law.normal(
        k,
        c.overlap,
        p.mass[i],
        p.radius[i],
        vn,
        &p.angular_velocity[i],
        &c.normal,
    );
    ContactResult {
        normal: c.normal,
        overlap: c.overlap,
        elastic: part.force.elastic,
        damping: part.force.damping,
        twist: part.twist,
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

#[allow(clippy::too_many_arguments)]
#[inline]
fn pair_tangential(
    w: &World,
    law: &OquendoMunoz2008,
    i: usize,
    j: usize,
    out: &mut ContactResult,
    previous: ContactState,
    lf: &[Vec3],
    lt: &[Vec3],
    cnt: &[u32],
    kick: f64,
) {
    let p = &w.particles;
    let n = out.normal;
    let (li, lj) = (out.lever_i, out.lever_j);
    let vrel = p.velocity[i] - p.velocity[j];
    let contact_velocity =
        vrel - (li * p.angular_velocity[i] + lj * p.angular_velocity[j]).cross(&n);
    let slip = tangent(contact_velocity, &n);
    let roll = tangent(p.angular_velocity[i] - p.angular_velocity[j], &n);
    let (ai, aj) = (lf[i] / p.mass[i], lf[j] / p.mass[j]);
    let (alpha_i, alpha_j) = (lt[i] / p.inertia[i], lt[j] / p.inertia[j]);
    let free_slip_rate = tangent(ai - aj - (li * alpha_i + lj * alpha_j).cross(&n), &n);
    let free_roll_rate = tangent(alpha_i - alpha_j, &n);
    let (si, sj) = (cnt[i] as f64, cnt[j] as f64);
    let compliance = TangentialCompliance::new(
        si / p.mass[i],
        si / p.inertia[i],
        li,
        sj / p.mass[j],
        sj / p.inertia[j],
        lj,
    );
    let t = law.tangential(&TangentialInput {
        normal: n,
        normal_force: out.elastic + out.damping,
        slip,
        roll,
        free_slip_rate,
        free_roll_rate,
        roll_lever: li * lj / (li + lj),
        compliance,
        kick,
        previous,
    });
    out.tangential = t.force;
    out.moment = t.moment;
    out.state = t.state;
}

#[allow(clippy::too_many_arguments)]
#[inline]
fn wall_tangential(
    w: &World,
    law: &OquendoMunoz2008,
    i: usize,
    wi: usize,
    out: &mut ContactResult,
    previous: ContactState,
    lf: &[Vec3],
    lt: &[Vec3],
    cnt: &[u32],
    kick: f64,
) {
    let p = &w.particles;
    let n = out.normal;
    let li = out.lever_i;
    let vrel = p.velocity[i] - w.walls[wi].velocity;
    let slip = tangent(vrel - li * p.angular_velocity[i].cross(&n), &n);
    let roll = tangent(p.angular_velocity[i], &n);
    let ai = lf[i] / p.mass[i];
    let alpha_i = lt[i] / p.inertia[i];
    let free_slip_rate = tangent(ai - li * alpha_i.cross(&n), &n);
    let free_roll_rate = tangent(alpha_i, &n);
    let si = cnt[i] as f64;
    let compliance =
        TangentialCompliance::new(si / p.mass[i], si / p.inertia[i], li, 0.0, 0.0, 0.0);
    let t = law.tangential(&TangentialInput {
        normal: n,
        normal_force: out.elastic + out.damping,
        slip,
        roll,
        free_slip_rate,
        free_roll_rate,
        roll_lever: li,
        compliance,
        kick,
        previous,
    });
    out.tangential = t.force;
    out.moment = t.moment;
    out.state = t.state;
}
