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
//! Same numbers, not just the same physics: the contact terms are the same
//! functions ([`HertzHistory::normal`], [`HertzHistory::tangential`]) and each
//! body sums its contributions in the reference's order — the normal part
//! (from m g, pairs in pair order, then walls), the tangential part and the
//! torque apart, added at the end — so the forces, states and histories are
//! bit-identical to the reference stage (`tests/fused_force_stage.rs`).
//!
//! Threads: one thread scatters in pair order (pairs are sorted by i, so a
//! body's contributions arrive in pair order). With several threads, pass 1
//! (pairs, by chunks of i) writes each touching pair's contribution into its
//! own slot and pass 2 (bodies) gathers them through the incidence list in
//! the same order: bit-identical for any thread count. Serial reductions
//! (energy, walls, counts, worst overlap) run in the reference's order.
//!
//! Used when the law has no rolling resistance and the energy ledger is off
//! (the ledger's per-mechanism accumulators stay in the reference stage).
//! `Forces::pair` / `Forces::wall` (full per-contact records, for observers)
//! are written only while [`Scratch::full_results`] is set (default: always).

use rayon::prelude::*;

use crate::contact::hertz_mindlin_liggghts::{liggghts_shear_modulus, HertzHistory, HistoryInput};
use crate::contact::ContactState;
use crate::error::Result;
use crate::forces::{ContactResult, Forces, StateCounts, DAMPING, MECHANISMS, ROLLING, SLIDING, STATIC};
use crate::particles::Vec3;
use crate::world::World;

/// Particles per chunk of the parallel passes.
const CHUNK: usize = 1024;
/// Below this many particles the stage runs on one thread.
const PARALLEL_MIN: usize = 2048;

/// Scratch of the fused stage (reused every evaluation).
#[derive(Debug, Clone)]
pub struct Scratch {
    /// Use the fused stage, and the paper's law's compact stage
    /// ([`crate::paper_stage`]), where they apply (default); false forces
    /// the reference stage (for comparisons).
    pub enabled: bool,
    /// Write the full per-contact records `Forces::pair` / `Forces::wall`
    /// at each evaluation (observers read them). A driver that observes
    /// rarely clears it and sets it for the evaluation before it observes.
    pub full_results: bool,
    /// Per body: normal part of the force (m g + normal forces), N.
    normal: Vec<Vec3>,
    /// Per body: tangential part of the force, N.
    tangential: Vec<Vec3>,
    /// Per body: torque, N m.
    torque: Vec<Vec3>,
    /// First pair of each particle as i (pairs are sorted by i), n + 1 entries.
    row: Vec<u32>,
    /// Neighbour builds the `row` index was made for.
    row_builds: u64,
    /// Neighbour builds whose pairs [`check_pairs`] has checked.
    checked_builds: u64,
    /// Per pair (parallel pass): the contribution of a touching pair.
    slot: Vec<Slot>,
    /// Per pair (parallel pass): elastic energy, J (0 when open).
    energy: Vec<f64>,
    /// Per particle–wall contact (parallel pass): what the serial wall reduction needs.
    wall: Vec<WallSlot>,
    /// G* of each ordered pair of materials, row-major (`World::effective_modulus` layout).
    shear_modulus: Vec<f64>,
}

impl Default for Scratch {
    fn default() -> Self {
        Scratch {
            enabled: true,
            full_results: true,
            normal: Vec::new(),
            tangential: Vec::new(),
            torque: Vec::new(),
            row: Vec::new(),
            row_builds: u64::MAX,
            checked_builds: u64::MAX,
            slot: Vec::new(),
            energy: Vec::new(),
            wall: Vec::new(),
            shear_modulus: Vec::new(),
        }
    }
}

/// One touching pair's contribution: ±`normal` and ±`tangential` to i/j,
/// torque −R'_i c on i and −R'_j c on j with c = n̂ × F^t.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    normal: Vec3,
    tangential: Vec3,
    cross: Vec3,
    lever_i: f64,
    lever_j: f64,
}

/// One touching particle–wall contact, for the serial reduction.
#[derive(Debug, Clone, Copy, Default)]
struct WallSlot {
    /// Normal force vector (elastic + damping) n̂, N.
    normal: Vec3,
    /// n̂ × F^t.
    cross: Vec3,
    /// R'_i, m.
    lever: f64,
    /// Total force on the particle, N.
    force: Vec3,
    /// Damping normal force vector, N.
    damping_normal: Vec3,
    tangential: Vec3,
    tangential_damping: Vec3,
    normal_load: f64,
    energy: f64,
    /// Overlap / radius.
    overlap_ratio: f64,
}

/// Whether the fused stage computes this world's forces.
pub fn applies(forces: &Forces, world: &World, law: &HertzHistory) -> bool {
    forces.fused.enabled && law.mu_r == 0.0 && law.mu_r_wall == 0.0 && !world.ledger_enabled
}

/// The particle fields the contacts read, as plain slices (their base
/// pointers stay in registers across the loop).
struct Bodies<'a> {
    position: &'a [Vec3],
    velocity: &'a [Vec3],
    angular_velocity: &'a [Vec3],
    radius: &'a [f64],
    mass: &'a [f64],
    material: &'a [u16],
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

/// Per-evaluation constants.
struct Cx<'a> {
    law: &'a HertzHistory,
    world: &'a World,
    p: Bodies<'a>,
    shear_modulus: &'a [f64],
    nm: usize,
    advance: f64,
    friction: bool,
}

/// What one touching pair produced.
struct PairOut {
    slot: Slot,
    energy: f64,
    state: ContactState,
    history: Vec3,
    overlap_ratio: f64,
}

impl Cx<'_> {
    /// The reference's `pair_normal` then `pair_tangential` of `HertzHistory`.
    #[inline(always)]
    fn pair<const FULL: bool>(&self, i: usize, j: usize, hist: &Vec3, rec: &mut ContactResult) -> Option<PairOut> {
        let p = &self.p;
        let d = at!(p.position, i) - at!(p.position, j);
        let reach = at!(p.radius, i) + at!(p.radius, j);
        let dist2 = d.norm_squared();
        if dist2 >= reach * reach {
            return None;
        }
        let dist = dist2.sqrt();
        let h = reach - dist;
        let normal = d / dist;
        let r_star = at!(p.radius, i) * at!(p.radius, j) / reach;
        let m_ij = at!(p.mass, i) * at!(p.mass, j) / (at!(p.mass, i) + at!(p.mass, j));
        let vrel = at!(p.velocity, i) - at!(p.velocity, j);
        let vn = vrel.dot(&normal);
        let (mi, mj) = (at!(p.material, i) as usize, at!(p.material, j) as usize);
        let (f, energy) = self
            .law
            .normal(self.world.effective_modulus[mi * self.nm + mj], r_star, m_ij, h, vn);
        let (li, lj) = (at!(p.radius, i) - 0.5 * h, at!(p.radius, j) - 0.5 * h);
        let (mut tangential, mut tdamp, mut history, mut state) =
            (Vec3::zeros(), Vec3::zeros(), Vec3::zeros(), ContactState::Sliding);
        if self.friction {
            let slip = tangent(
                vrel - (li * at!(p.angular_velocity, i) + lj * at!(p.angular_velocity, j)).cross(&normal),
                &normal,
            );
            let g = self.shear_modulus[mi * self.nm + mj];
            let t = self.law.tangential(&HistoryInput {
                normal,
                normal_force: f.elastic + f.damping,
                elastic_force: f.elastic,
                history: *hist,
                slip,
                spin: at!(p.angular_velocity, i) - at!(p.angular_velocity, j),
                advance: self.advance,
                tangential_stiffness: 8.0 * g * (r_star * h).sqrt(),
                reduced_mass: m_ij,
                reduced_radius: r_star,
                mu: self.law.mu,
                mu_r: 0.0,
            });
            tangential = t.force;
            tdamp = t.damping;
            history = t.history;
            state = t.state;
        }
        if FULL {
            *rec = ContactResult {
                normal,
                overlap: h,
                elastic: f.elastic,
                damping: f.damping,
                energy,
                tangential,
                lever_i: li,
                lever_j: lj,
                state,
                tangential_damping: tdamp,
                history,
                ..Default::default()
            };
        }
        let rmin = at!(p.radius, i).min(at!(p.radius, j));
        Some(PairOut {
            slot: Slot {
                normal: (f.elastic + f.damping) * normal,
                tangential,
                cross: normal.cross(&tangential),
                lever_i: li,
                lever_j: lj,
            },
            energy,
            state,
            history,
            overlap_ratio: h / rmin,
        })
    }

    /// The reference's `wall_normal` then `wall_tangential` of `HertzHistory`.
    #[inline(always)]
    fn wall<const FULL: bool>(
        &self,
        i: usize,
        wi: usize,
        hist: &Vec3,
        rec: &mut ContactResult,
    ) -> Option<(WallSlot, Vec3, ContactState)> {
        let p = &self.p;
        let wall = &self.world.walls[wi];
        let c = wall.touch(&at!(p.position, i), at!(p.radius, i), 0.0)?;
        if c.overlap <= 0.0 {
            return None;
        }
        let (mi, mw) = (at!(p.material, i) as usize, wall.material as usize);
        let vrel = at!(p.velocity, i) - wall.velocity;
        let vn = vrel.dot(&c.normal);
        let (f, energy) = self.law.normal(
            self.world.effective_modulus[mi * self.nm + mw],
            at!(p.radius, i),
            at!(p.mass, i),
            c.overlap,
            vn,
        );
        let n = c.normal;
        let li = at!(p.radius, i) - 0.5 * c.overlap;
        let (mut tangential, mut tdamp, mut history, mut state) =
            (Vec3::zeros(), Vec3::zeros(), Vec3::zeros(), ContactState::Sliding);
        if self.friction {
            let slip = tangent(vrel - li * at!(p.angular_velocity, i).cross(&n), &n);
            let g = self.shear_modulus[mi * self.nm + mw];
            let t = self.law.tangential(&HistoryInput {
                normal: n,
                normal_force: f.elastic + f.damping,
                elastic_force: f.elastic,
                history: *hist,
                slip,
                spin: at!(p.angular_velocity, i),
                advance: self.advance,
                tangential_stiffness: 8.0 * g * (at!(p.radius, i) * c.overlap).sqrt(),
                reduced_mass: at!(p.mass, i),
                reduced_radius: at!(p.radius, i),
                mu: self.law.mu_wall,
                mu_r: 0.0,
            });
            tangential = t.force;
            tdamp = t.damping;
            history = t.history;
            state = t.state;
        }
        let slot = WallSlot {
            normal: (f.elastic + f.damping) * n,
            cross: n.cross(&tangential),
            lever: li,
            force: (f.elastic + f.damping) * n + tangential,
            damping_normal: f.damping * n,
            tangential,
            tangential_damping: tdamp,
            normal_load: f.elastic + f.damping,
            energy,
            overlap_ratio: c.overlap / at!(p.radius, i),
        };
        if FULL {
            *rec = ContactResult {
                normal: n,
                overlap: c.overlap,
                elastic: f.elastic,
                damping: f.damping,
                energy,
                tangential,
                lever_i: li,
                lever_j: 0.0,
                state,
                tangential_damping: tdamp,
                history,
                ..Default::default()
            };
        }
        Some((slot, history, state))
    }
}

#[inline(always)]
fn tangent(v: Vec3, n: &Vec3) -> Vec3 {
    v - v.dot(n) * n
}

/// An open contact's record (as the reference writes it).
fn open() -> ContactResult {
    ContactResult {
        overlap: -1.0,
        ..Default::default()
    }
}

/// The fused stage: forces and torques of all particles, states and
/// histories of all contacts, and the reductions of [`Forces`].
pub fn evaluate(forces: &mut Forces, world: &mut World, law: &HertzHistory) -> Result<()> {
    if forces.fused.full_results {
        evaluate_with::<true>(forces, world, law)
    } else {
        evaluate_with::<false>(forces, world, law)
    }
}

/// Neighbours; contact state and history follow their pairs (as the reference stage).
pub(crate) fn refresh_neighbours(world: &mut World) {
    if world.particles.len() >= 2 && world.neighbours.needs_rebuild(&world.particles.position) {
        let map = world
            .neighbours
            .rebuild(&world.particles.position, &world.particles.radius);
        let (old_state, old_hist) = (
            std::mem::take(&mut world.pair_state),
            std::mem::take(&mut world.pair_history),
        );
        world.pair_state = map
            .iter()
            .map(|m| m.map_or(ContactState::Open, |k| old_state[k as usize]))
            .collect();
        world.pair_history = map
            .iter()
            .map(|m| m.map_or([Vec3::zeros(); 2], |k| old_hist[k as usize]))
            .collect();
    }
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
        p.material.iter().all(|&m| (m as usize) < nm),
        "material index out of range"
    );
}

/// Running reductions of the pair pass, combined in pair order.
#[derive(Clone, Copy)]
struct Tally {
    static_: usize,
    sliding: usize,
    worst: (f64, usize),
}

impl Tally {
    fn new() -> Self {
        Tally {
            static_: 0,
            sliding: 0,
            worst: (0.0, usize::MAX),
        }
    }
    #[inline(always)]
    fn add(&mut self, state: ContactState, ratio: f64, i: usize) {
        match state {
            ContactState::Static => self.static_ += 1,
            _ => self.sliding += 1,
        }
        if ratio > self.worst.0 {
            self.worst = (ratio, i);
        }
    }
    /// `other` follows `self` in pair order.
    fn then(mut self, other: Tally) -> Tally {
        self.static_ += other.static_;
        self.sliding += other.sliding;
        if other.worst.0 > self.worst.0 {
            self.worst = other.worst;
        }
        self
    }
}

fn evaluate_with<const FULL: bool>(forces: &mut Forces, world: &mut World, law: &HertzHistory) -> Result<()> {
    forces.has_torque = law.has_friction() || law.has_rolling();
    let n = world.particles.len();
    let nw = world.walls.len();
    refresh_neighbours(world);
    let npairs = world.neighbours.pairs.len();
    if forces.fused.checked_builds != world.neighbours.builds {
        check_pairs(world);
        forces.fused.checked_builds = world.neighbours.builds;
    }
    if world.wall_state.len() != n * nw {
        world.wall_state = vec![ContactState::Open; n * nw];
        world.wall_history = vec![[Vec3::zeros(); 2]; n * nw];
    }
    let s = &mut forces.fused;
    let nm = world.materials.len();
    if s.shear_modulus.len() != nm * nm {
        s.shear_modulus = (0..nm * nm)
            .map(|k| {
                let (a, b) = (&world.materials[k / nm], &world.materials[k % nm]);
                liggghts_shear_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio)
            })
            .collect();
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
    let w: &World = world;
    let cx = Cx {
        law,
        world: w,
        p: Bodies {
            position: &w.particles.position,
            velocity: &w.particles.velocity,
            angular_velocity: &w.particles.angular_velocity,
            radius: &w.particles.radius,
            mass: &w.particles.mass,
            material: &w.particles.material,
        },
        shear_modulus: &s.shear_modulus,
        nm,
        advance: if forces.evaluations > 0 { forces.drifted } else { 0.0 },
        friction: law.has_friction(),
    };
    let pairs = &w.neighbours.pairs;
    let mut energy = 0.0;
    let mut tally = Tally::new();
    s.wall.resize(n * nw, WallSlot::default());

    // First pair of each particle as i.
    if s.row_builds != w.neighbours.builds || s.row.len() != n + 1 {
        s.row.clear();
        s.row.resize(n + 1, 0);
        for p in pairs {
            s.row[p[0] as usize + 1] += 1;
        }
        for a in 0..n {
            s.row[a + 1] += s.row[a];
        }
        s.row_builds = w.neighbours.builds;
    }
    if !parallel {
        let mut out = SerialOut {
            normal: &mut s.normal,
            tangential: &mut s.tangential,
            torque: &mut s.torque,
            row: &s.row,
            ps: &mut ps,
            ph: &mut ph,
            ws: &mut ws,
            wh: &mut wh,
            wall: &mut s.wall,
            pair_records: &mut pair_records,
            wall_records: &mut wall_records,
            force: &mut force,
            torque_out: &mut torque,
        };
        let (e, t) = serial::<FULL>(&cx, &mut out);
        energy = e;
        tally = t;
    } else {
        s.slot.resize(npairs, Slot::default());
        s.energy.resize(npairs, 0.0);
        // Pass 1, by chunks of particles i: each pair writes its own slot.
        let row = &s.row;
        let chunks = n.div_ceil(CHUNK);
        let mut work = Vec::with_capacity(chunks);
        {
            let (mut ps_r, mut ph_r, mut sl_r, mut en_r) =
                (&mut ps[..], &mut ph[..], &mut s.slot[..], &mut s.energy[..]);
            let mut rec_r: &mut [ContactResult] = &mut pair_records[..];
            for c in 0..chunks {
                let (a0, a1) = (row[c * CHUNK] as usize, row[((c + 1) * CHUNK).min(n)] as usize);
                let len = a1 - a0;
                let (x, y) = std::mem::take(&mut ps_r).split_at_mut(len);
                ps_r = y;
                let (hx, hy) = std::mem::take(&mut ph_r).split_at_mut(len);
                ph_r = hy;
                let (sx, sy) = std::mem::take(&mut sl_r).split_at_mut(len);
                sl_r = sy;
                let (ex, ey) = std::mem::take(&mut en_r).split_at_mut(len);
                en_r = ey;
                let (rx, ry) = if FULL {
                    std::mem::take(&mut rec_r).split_at_mut(len)
                } else {
                    (&mut [][..], &mut [][..])
                };
                rec_r = ry;
                work.push((a0, x, hx, sx, ex, rx));
            }
        }
        let tallies: Vec<Tally> = work
            .into_par_iter()
            .map(|(k0, ps, ph, slot, en, rec)| {
                let mut t = Tally::new();
                let mut spare = ContactResult::default();
                for q in 0..ps.len() {
                    let [i, j] = pairs[k0 + q];
                    let (i, j) = (i as usize, j as usize);
                    let r = if FULL { &mut rec[q] } else { &mut spare };
                    match cx.pair::<FULL>(i, j, &ph[q][0], r) {
                        Some(o) => {
                            slot[q] = o.slot;
                            en[q] = o.energy;
                            t.add(o.state, o.overlap_ratio, i);
                            ps[q] = o.state;
                            ph[q] = [o.history, Vec3::zeros()];
                        }
                        None => {
                            en[q] = 0.0;
                            if ps[q] != ContactState::Open {
                                ps[q] = ContactState::Open;
                                ph[q] = [Vec3::zeros(); 2];
                            }
                            if FULL {
                                *r = open();
                            }
                        }
                    }
                }
                t
            })
            .collect();
        for t in tallies {
            tally = tally.then(t);
        }
        for e in &s.energy {
            energy += e;
        }
        // Pass 2, by chunks of bodies: gather in incidence (= pair) order, then walls.
        let (ps, slot) = (&ps, &s.slot);
        let nb = &w.neighbours;
        let chunk_walls = CHUNK * nw;
        let wrec: &mut [ContactResult] = if FULL { &mut wall_records[..] } else { &mut [] };
        let mut wrec_chunks: Vec<&mut [ContactResult]> = if FULL && nw > 0 {
            wrec.chunks_mut(chunk_walls).collect()
        } else {
            Vec::new()
        };
        wrec_chunks.resize_with(chunks, || &mut []);
        let wsl: Vec<&mut [WallSlot]> = if nw > 0 {
            s.wall.chunks_mut(chunk_walls).collect()
        } else {
            (0..chunks).map(|_| &mut [][..]).collect()
        };
        let wst: Vec<&mut [ContactState]> = if nw > 0 {
            ws.chunks_mut(chunk_walls).collect()
        } else {
            (0..chunks).map(|_| &mut [][..]).collect()
        };
        let wht: Vec<&mut [[Vec3; 2]]> = if nw > 0 {
            wh.chunks_mut(chunk_walls).collect()
        } else {
            (0..chunks).map(|_| &mut [][..]).collect()
        };
        force
            .par_chunks_mut(CHUNK)
            .zip(torque.par_chunks_mut(CHUNK))
            .zip(wsl.into_par_iter().zip(wst).zip(wht).zip(wrec_chunks))
            .enumerate()
            .for_each(|(c, ((fo, to), (((wsl, wst), wht), wrec)))| {
                let mut spare = ContactResult::default();
                for q in 0..fo.len() {
                    let a = c * CHUNK + q;
                    let mut fnorm = w.particles.mass[a] * w.gravity;
                    let mut ftang = Vec3::zeros();
                    let mut t = Vec3::zeros();
                    for (k, side) in nb.incident_or_empty(a) {
                        if ps[k] != ContactState::Open {
                            let c = &slot[k];
                            if side == 0 {
                                fnorm += c.normal;
                                ftang += c.tangential;
                                t += -c.lever_i * c.cross;
                            } else {
                                fnorm -= c.normal;
                                ftang -= c.tangential;
                                t += -c.lever_j * c.cross;
                            }
                        }
                    }
                    for wi in 0..nw {
                        let l = q * nw + wi;
                        let r = if FULL { &mut wrec[l] } else { &mut spare };
                        match cx.wall::<FULL>(a, wi, &wht[l][0], r) {
                            Some((slot, hist, state)) => {
                                fnorm += slot.normal;
                                ftang += slot.tangential;
                                t += -slot.lever * slot.cross;
                                wsl[l] = slot;
                                wst[l] = state;
                                wht[l] = [hist, Vec3::zeros()];
                            }
                            None => {
                                if wst[l] != ContactState::Open {
                                    wst[l] = ContactState::Open;
                                    wht[l] = [Vec3::zeros(); 2];
                                }
                                if FULL {
                                    *r = open();
                                }
                            }
                        }
                    }
                    fo[q] = fnorm + ftang;
                    to[q] = t;
                }
            });
    }

    // Serial reductions in the reference's order: pairs (above), then walls.
    forces.wall_mech.clear();
    forces.wall_mech.resize(nw, [Vec3::zeros(); MECHANISMS]);
    forces.wall_total.clear();
    forces.wall_total.resize(nw, Vec3::zeros());
    for wall in world.walls.iter_mut() {
        wall.force = Vec3::zeros();
        wall.normal_load = 0.0;
    }
    let mut counts = StateCounts {
        static_: tally.static_,
        rolling: 0,
        sliding: tally.sliding,
        wall: 0,
    };
    let mut worst = tally.worst;
    for i in 0..n {
        for wi in 0..nw {
            let c = i * nw + wi;
            let state = ws[c];
            if state == ContactState::Open {
                continue;
            }
            let r = &s.wall[c];
            energy += r.energy;
            match state {
                ContactState::Static => counts.static_ += 1,
                ContactState::Rolling => counts.rolling += 1,
                _ => counts.sliding += 1,
            }
            counts.wall += 1;
            world.walls[wi].force -= r.force;
            world.walls[wi].normal_load += r.normal_load;
            forces.wall_total[wi] += r.force;
            let m = &mut forces.wall_mech[wi];
            m[DAMPING] += r.damping_normal;
            m[DAMPING] += r.tangential_damping;
            m[bucket(state)] += r.tangential - r.tangential_damping;
            if r.overlap_ratio > worst.0 {
                worst = (r.overlap_ratio, i);
            }
        }
    }
    world.pair_state = ps;
    world.pair_history = ph;
    world.wall_state = ws;
    world.wall_history = wh;
    world.particles.force = force;
    world.particles.torque = torque;
    forces.pair = pair_records;
    forces.wall = wall_records;
    forces.finish(world, energy, counts, worst)
}

/// What the one-thread pass writes.
struct SerialOut<'a> {
    normal: &'a mut Vec<Vec3>,
    tangential: &'a mut Vec<Vec3>,
    torque: &'a mut Vec<Vec3>,
    row: &'a [u32],
    ps: &'a mut [ContactState],
    ph: &'a mut [[Vec3; 2]],
    ws: &'a mut [ContactState],
    wh: &'a mut [[Vec3; 2]],
    wall: &'a mut [WallSlot],
    pair_records: &'a mut [ContactResult],
    wall_records: &'a mut [ContactResult],
    force: &'a mut [Vec3],
    torque_out: &'a mut [Vec3],
}

/// The one-thread pass: particle by particle, its pairs as i (scattering
/// the j side; the pairs where it is j came earlier, so its pair sums are
/// complete after its own row, in pair order), then its walls, then its
/// total. Returns the pairs' energy and tally, in pair order.
fn serial<const FULL: bool>(cx: &Cx, o: &mut SerialOut) -> (f64, Tally) {
    // (An AVX2 build of this loop measured no faster: it is bound by the
    // latency of each contact's sqrt/div chain, not by issue width.)
    serial_body::<FULL>(cx, o)
}

#[inline(always)]
fn serial_body<const FULL: bool>(cx: &Cx, o: &mut SerialOut) -> (f64, Tally) {
    let w = cx.world;
    let n = w.particles.len();
    let nw = w.walls.len();
    let pairs = &w.neighbours.pairs[..];
    let (fnorm, ftang, torq) = (&mut *o.normal, &mut *o.tangential, &mut *o.torque);
    fnorm.clear();
    fnorm.extend(w.particles.mass.iter().map(|m| *m * w.gravity));
    ftang.clear();
    ftang.resize(n, Vec3::zeros());
    torq.clear();
    torq.resize(n, Vec3::zeros());
    let npairs = pairs.len();
    let (ps, ph) = (&mut o.ps[..npairs], &mut o.ph[..npairs]);
    let (ws, wh, wslot) = (&mut o.ws[..n * nw], &mut o.wh[..n * nw], &mut o.wall[..n * nw]);
    let (force, torque) = (&mut o.force[..n], &mut o.torque_out[..n]);
    let row = &o.row[..n + 1];
    // Written instead of a record when records are off (never, in fact: FULL is false then).
    let mut spare = ContactResult::default();
    let mut energy = 0.0;
    let mut tally = Tally::new();
    for i in 0..n {
        let (mut fn_i, mut ft_i, mut t_i) = (fnorm[i], ftang[i], torq[i]);
        for k in row[i] as usize..row[i + 1] as usize {
            let j = pairs[k][1] as usize;
            let rec = if FULL { &mut o.pair_records[k] } else { &mut spare };
            match cx.pair::<FULL>(i, j, &ph[k][0], rec) {
                Some(c) => {
                    let sl = &c.slot;
                    fn_i += sl.normal;
                    ft_i += sl.tangential;
                    t_i += -sl.lever_i * sl.cross;
                    // SAFETY: i < j < n (check_pairs) and the three arrays have n entries.
                    unsafe {
                        *fnorm.get_unchecked_mut(j) -= sl.normal;
                        *ftang.get_unchecked_mut(j) -= sl.tangential;
                        *torq.get_unchecked_mut(j) += -sl.lever_j * sl.cross;
                    }
                    energy += c.energy;
                    tally.add(c.state, c.overlap_ratio, i);
                    ps[k] = c.state;
                    ph[k] = [c.history, Vec3::zeros()];
                }
                None => {
                    // An open pair's history is already zero.
                    if ps[k] != ContactState::Open {
                        ps[k] = ContactState::Open;
                        ph[k] = [Vec3::zeros(); 2];
                    }
                    if FULL {
                        *rec = open();
                    }
                }
            }
        }
        for wi in 0..nw {
            let c = i * nw + wi;
            let rec = if FULL { &mut o.wall_records[c] } else { &mut spare };
            match cx.wall::<FULL>(i, wi, &wh[c][0], rec) {
                Some((slot, hist, state)) => {
                    fn_i += slot.normal;
                    ft_i += slot.tangential;
                    t_i += -slot.lever * slot.cross;
                    wslot[c] = slot;
                    ws[c] = state;
                    wh[c] = [hist, Vec3::zeros()];
                }
                None => {
                    if ws[c] != ContactState::Open {
                        ws[c] = ContactState::Open;
                        wh[c] = [Vec3::zeros(); 2];
                    }
                    if FULL {
                        *rec = open();
                    }
                }
            }
        }
        force[i] = fn_i + ft_i;
        torque[i] = t_i;
    }
    (energy, tally)
}

/// Ledger bucket of the tangential terms of a contact in state `s`.
#[inline]
fn bucket(s: ContactState) -> usize {
    match s {
        ContactState::Static => STATIC,
        ContactState::Rolling => ROLLING,
        _ => SLIDING,
    }
}
