//! The ledger's work of the forces, booked contact by contact: what a stage
//! hands on of its contacts ([`WorkChunk`], [`ContactWorks`]) and the sums
//! the kicks book from ([`WorkRates`]).

use rayon::prelude::*;

use crate::particles::Vec3;

use super::mechanisms::{DAMPING, MECHANISMS, ROLLING, SLIDING, STATIC, TWIST};

/// Contacts a [`WorkChunk`].
pub(crate) const WORK_LANES: usize = 16;

/// Up to [`WORK_LANES`] touching contacts' dissipative forces for the
/// ledger, as a stage hands them on for the rate of change of their power
/// under the evaluated forces (see [`WorkRates`]), structure of arrays (as
/// the stage's lanes compute them, and as [`WorkRates::of`] reads them, a
/// lane a contact). The torque of a tangential force F on a body is −R' n̂
/// × F (the same sign on both bodies, see [`tangential_contribution`]), so
/// a contact keeps its normal and the two levers; a couple (τ on i, −τ on
/// j) keeps τ. Each lane names the mechanism of its spring and of its
/// couple (the paper's law books both in the mechanism of the contact's
/// state, `hertz_history` the spring as static or sliding and its cdt
/// torque as rolling). Lanes past the contacts have zero forces. In single precision: the rate's share of a kick's work is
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
    /// A couple on i (−on j): its power is τ · (ω_i − ω_j) (the cdt
    /// torque, the paper's rolling-friction moment).
    pub(crate) couple: [[f32; WORK_LANES]; 3],
    /// The twisting torque on i (−on j), booked as twist; read only where
    /// the list has it ([`WorkRates::of`]'s `twist`).
    pub(crate) twist: [[f32; WORK_LANES]; 3],
    /// Body i (a particle) and body j (a particle; unread for a wall).
    pub(crate) i: [u32; WORK_LANES],
    pub(crate) j: [u32; WORK_LANES],
    /// The mechanism of the spring (STATIC, ROLLING or SLIDING, see
    /// `forces::mechanisms`) and of the couple.
    pub(crate) spring_mech: [u8; WORK_LANES],
    pub(crate) couple_mech: [u8; WORK_LANES],
}

/// What a part of a stage hands on for the ledger: its contacts'
/// [`WorkChunk`]s, and the sums of their powers at the evaluation's
/// velocities, F · (v_i − v_j) − (n̂ × F) · (R'_i ω_i + R'_j ω_j) of a
/// force and τ · (ω_i − ω_j) of a couple, by mechanism (the rows of
/// `forces::mechanisms`), lane by lane of the chunks, W.
/// The chunks are kept from evaluation to evaluation and overwritten
/// (the first `used` are this evaluation's): a new one would be zeroed
/// first, a kilobyte `memset` each.
#[derive(Debug, Clone, Default)]
pub(crate) struct ContactWorks {
    chunks: Vec<WorkChunk>,
    used: usize,
    pub(crate) power: [[f64; WORK_LANES]; MECHANISMS],
}

impl ContactWorks {
    pub(crate) fn clear(&mut self) {
        self.used = 0;
        self.power = [[0.0; WORK_LANES]; MECHANISMS];
    }

    /// This evaluation's chunks.
    pub(crate) fn chunks(&self) -> &[WorkChunk] {
        &self.chunks[..self.used]
    }

    /// The next chunk, to be written in full (it holds an earlier
    /// evaluation's contacts, or zeros).
    pub(crate) fn next(&mut self) -> &mut WorkChunk {
        if self.used == self.chunks.len() {
            self.chunks.push(WorkChunk::default());
        }
        self.used += 1;
        &mut self.chunks[self.used - 1]
    }
}

/// Up to [`WORK_LANES`] touching contacts as a stage's lanes hold them, a
/// row per quantity (the first `m` lanes are contacts), for
/// [`ContactWorks::push_rows`]: the normal n̂ from j to i, the normal
/// damping's magnitude and, for a law that has one, the tangential
/// damping force on i (booked as damping with it), the rest of the
/// tangential force on i booked in the lane's mechanism `mech`, the couple
/// on i (−on j) booked in `couple_mech`, the twisting torque, the levers,
/// the bodies, v_i − v_j and the two spins.
pub(crate) struct Rows<'a> {
    pub(crate) m: usize,
    pub(crate) normal: &'a [[f64; WORK_LANES]; 3],
    pub(crate) damping: &'a [f64; WORK_LANES],
    pub(crate) tangential_damping: Option<&'a [[f64; WORK_LANES]; 3]>,
    pub(crate) spring: &'a [[f64; WORK_LANES]; 3],
    pub(crate) couple: &'a [[f64; WORK_LANES]; 3],
    pub(crate) twist: &'a [[f64; WORK_LANES]; 3],
    pub(crate) mech: [u8; WORK_LANES],
    pub(crate) couple_mech: [u8; WORK_LANES],
    pub(crate) lever: [&'a [f64; WORK_LANES]; 2],
    pub(crate) bodies: [&'a [u32; WORK_LANES]; 2],
    pub(crate) vrel: &'a [[f64; WORK_LANES]; 3],
    pub(crate) omega: [&'a [[f64; WORK_LANES]; 3]; 2],
}

impl ContactWorks {
    /// Hands on the contacts of `r` as one chunk (its lanes past `r.m`
    /// zero, body 0), and their powers to the lanes' sums, F · (v_i − v_j −
    /// (R'_i ω_i + R'_j ω_j) × n̂) of each force and τ · (ω_i − ω_j) of each
    /// couple: in loops over the lanes that compile to SIMD code.
    #[inline(always)]
    pub(crate) fn push_rows(&mut self, r: &Rows) {
        const W: usize = WORK_LANES;
        // Without a tangential damping, zeros: d n̂ + 0 is d n̂ (but for the
        // sign of a zero), and the loops stay free of a branch.
        const NONE: [[f64; W]; 3] = [[0.0; W]; 3];
        let td = r.tangential_damping.unwrap_or(&NONE);
        let mut dot = [[0.0f64; W]; 4];
        for l in 0..W {
            let g = |v: &[[f64; W]; 3]| [v[0][l], v[1][l], v[2][l]];
            let (n, wi, wj) = (g(r.normal), g(r.omega[0]), g(r.omega[1]));
            let (li, lj) = (r.lever[0][l], r.lever[1][l]);
            let spin = [
                li * wi[0] + lj * wj[0],
                li * wi[1] + lj * wj[1],
                li * wi[2] + lj * wj[2],
            ];
            let v = g(r.vrel);
            let rel = [
                v[0] - (spin[1] * n[2] - spin[2] * n[1]),
                v[1] - (spin[2] * n[0] - spin[0] * n[2]),
                v[2] - (spin[0] * n[1] - spin[1] * n[0]),
            ];
            let dw = [wi[0] - wj[0], wi[1] - wj[1], wi[2] - wj[2]];
            let d = r.damping[l];
            let damping = [d * n[0] + td[0][l], d * n[1] + td[1][l], d * n[2] + td[2][l]];
            let on = l < r.m;
            let at = |f: [f64; 3], x: [f64; 3]| {
                if on {
                    f[0] * x[0] + f[1] * x[1] + f[2] * x[2]
                } else {
                    0.0
                }
            };
            dot[0][l] = at(damping, rel);
            dot[1][l] = at(g(r.spring), rel);
            dot[2][l] = at(g(r.couple), dw);
            dot[3][l] = at(g(r.twist), dw);
        }
        for l in 0..W {
            self.power[DAMPING][l] += dot[0][l];
            for k in [STATIC, ROLLING, SLIDING] {
                let (spring, couple) = (r.mech[l] as usize == k, r.couple_mech[l] as usize == k);
                self.power[k][l] += if spring { dot[1][l] } else { 0.0 };
                self.power[k][l] += if couple { dot[2][l] } else { 0.0 };
            }
            self.power[TWIST][l] += dot[3][l];
        }
        let c = self.next();
        for q in 0..3 {
            for l in 0..W {
                let on = l < r.m;
                let f = |v: f64| if on { v as f32 } else { 0.0 };
                c.damping[q][l] = f(r.damping[l] * r.normal[q][l] + td[q][l]);
                c.spring[q][l] = f(r.spring[q][l]);
                c.normal[q][l] = f(r.normal[q][l]);
                c.couple[q][l] = f(r.couple[q][l]);
                c.twist[q][l] = f(r.twist[q][l]);
            }
        }
        for l in 0..W {
            let on = l < r.m;
            c.lever_i[l] = if on { r.lever[0][l] as f32 } else { 0.0 };
            c.lever_j[l] = if on { r.lever[1][l] as f32 } else { 0.0 };
            c.i[l] = if on { r.bodies[0][l] } else { 0 };
            c.j[l] = if on { r.bodies[1][l] } else { 0 };
        }
        (c.spring_mech, c.couple_mech) = (r.mech, r.couple_mech);
    }

    /// Adds the chunks' forces on their particles to each wall's sums by
    /// mechanism (a list of wall contacts: j is the wall): the damping and
    /// each spring in its lane's mechanism, chunk by chunk, lane by lane.
    /// (From the single-precision rows: the kicks read them only where a
    /// wall's velocity changed after the evaluation.)
    pub(crate) fn add_wall_forces(&self, out: &mut [[Vec3; MECHANISMS]]) {
        for c in self.chunks() {
            for l in 0..WORK_LANES {
                let v = |r: &[[f32; WORK_LANES]; 3]| Vec3::new(r[0][l] as f64, r[1][l] as f64, r[2][l] as f64);
                let m = &mut out[c.j[l] as usize];
                m[DAMPING] += v(&c.damping);
                m[c.spring_mech[l] as usize] += v(&c.spring);
            }
        }
    }
}

/// [`ContactWorks::push_rows`] as a plain function, for [`push_rows`].
#[inline(always)]
fn push_rows_of(works: &mut ContactWorks, rows: &Rows) {
    works.push_rows(rows)
}

crate::simd::simd_versions! {
    /// [`ContactWorks::push_rows`] compiled for the CPU's widest SIMD width,
    /// for a stage whose own loops are not (the fused stage's lanes inline
    /// it into theirs): compiled for the baseline, its loops over the lanes
    /// take two lanes an instruction.
    pub(crate) fn push_rows, push_rows_versions(works: &mut ContactWorks, rows: &Rows) = push_rows_of;
}

/// A body's accelerations under the evaluated forces for [`WorkRates::of`]:
/// a = F/m and α = T/I, each padded to four numbers (one 16-byte load).
pub(crate) type Accel = [[f32; 4]; 2];

/// Every body's [`Accel`] under `force` and `torque` into `out` (on
/// several threads with `parallel`; each body its own, the same bits),
/// each number rounded once to single precision, as the chunks'.
pub(crate) fn accelerations(
    out: &mut Vec<Accel>,
    force: &[crate::particles::Vec3],
    torque: &[crate::particles::Vec3],
    mass: &[f64],
    inertia: &[f64],
    parallel: bool,
) {
    out.resize(force.len(), [[0.0; 4]; 2]);
    if parallel {
        const BLOCK: usize = 4096;
        out.par_chunks_mut(BLOCK).enumerate().for_each(|(b, out)| {
            let r = b * BLOCK..b * BLOCK + out.len();
            accelerations_of(
                out,
                (&force[r.clone()], &torque[r.clone()]),
                (&mass[r.clone()], &inertia[r]),
            );
        });
    } else {
        accelerations_of(out, (force, torque), (mass, inertia));
    }
}

/// [`accelerations`] of a block of bodies: a = F/m and α = T/I as F (1/m)
/// and T (1/I), each body its own.
#[inline(always)]
fn accelerations_block(out: &mut [Accel], (force, torque): (&[Vec3], &[Vec3]), (mass, inertia): (&[f64], &[f64])) {
    let single = |v: &Vec3, m: f64| {
        let q = 1.0 / m;
        [(v.x * q) as f32, (v.y * q) as f32, (v.z * q) as f32, 0.0]
    };
    for (k, a) in out.iter_mut().enumerate() {
        *a = [single(&force[k], mass[k]), single(&torque[k], inertia[k])];
    }
}

crate::simd::simd_versions! {
    /// [`accelerations_block`] at the CPU's widest SIMD width.
    fn accelerations_of, accelerations_versions(
        out: &mut [Accel],
        loads: (&[Vec3], &[Vec3]),
        bodies: (&[f64], &[f64]),
    ) = accelerations_block;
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
/// forces alone. A couple τ (on i, −τ on j) has P = τ · (ω_i − ω_j) and
/// A = τ · (α_i − α_j).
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
    /// evaluated forces; `couples` and `twist` = whether the pairs' and the
    /// walls' chunks hold couples and twisting torques. Each part's rates
    /// are summed on their own (on several threads with `parallel`), then
    /// the parts' sums in order: the same bits on any number of threads.
    pub(crate) fn of(
        pairs: [&ContactWorks; 2],
        walls: [&ContactWorks; 2],
        accel: &[Accel],
        couples: [bool; 2],
        twist: [bool; 2],
        parallel: bool,
    ) -> Self {
        let parts = [
            (pairs[0], false, [couples[0], twist[0]]),
            (pairs[1], false, [couples[0], twist[0]]),
            (walls[0], true, [couples[1], twist[1]]),
            (walls[1], true, [couples[1], twist[1]]),
        ];
        // Each lane's sums by mechanism (in double precision), added up
        // lane by lane at the end.
        let part = |&(works, wall, with): &(&ContactWorks, bool, [bool; 2])| {
            let mut acc = [[0.0f64; WORK_LANES]; MECHANISMS];
            chunks_rates(works.chunks(), accel, wall, with, &mut acc);
            acc
        };
        let mut accs = [[[0.0f64; WORK_LANES]; MECHANISMS]; 4];
        if parallel {
            accs.par_iter_mut().zip(&parts).for_each(|(a, p)| *a = part(p));
        } else {
            accs.iter_mut().zip(&parts).for_each(|(a, p)| *a = part(p));
        }
        let mut acc = [[0.0f64; WORK_LANES]; MECHANISMS];
        let mut power = [[0.0f64; WORK_LANES]; MECHANISMS];
        for ((works, ..), a) in parts.iter().zip(&accs) {
            for (sum, part) in power.iter_mut().flatten().zip(works.power.iter().flatten()) {
                *sum += part;
            }
            for (sum, part) in acc.iter_mut().flatten().zip(a.iter().flatten()) {
                *sum += part;
            }
        }
        let mut r = WorkRates::default();
        for k in 0..MECHANISMS {
            r.power[k] = power[k].iter().sum();
            r.rate[k] = acc[k].iter().sum();
        }
        r
    }
}

/// The [`WorkChunk`]s' rates A into each lane's sums `acc` by mechanism
/// (damping; each spring and, with `WITH_COUPLE`, each couple in its
/// lane's mechanism; with `WITH_TWIST` the twisting torques): each chunk's bodies'
/// accelerations copied a body at a time, the rest in loops over the
/// lanes that compile to SIMD code (the same operations on each lane at
/// any width, without fused multiply–adds: the same bits). A lane's
/// spring and couple reach their mechanisms' rows through factors 1 and 0
/// (a row that a lane does not book gets ±0, which leaves a sum that
/// starts at +0 as it is).
#[inline(always)]
fn rates<const WITH_COUPLE: bool, const WITH_TWIST: bool>(
    chunks: &[WorkChunk],
    accel: &[Accel],
    wall: bool,
    acc: &mut [[f64; WORK_LANES]; MECHANISMS],
) {
    const W: usize = WORK_LANES;
    for c in chunks {
        // a_i − a_j, R'_i α_i + R'_j α_j and α_i − α_j of each lane.
        let (mut da, mut turn, mut dw) = ([[0.0f32; W]; 3], [[0.0f32; W]; 3], [[0.0f32; W]; 3]);
        // Each body's accelerations copied whole, one 32-byte load, before
        // the lanes read them (loaded a number at a time into the lanes,
        // they compile to gathers, which take longer). A wall's j is not
        // read.
        let mut bi = [[[0.0f32; 4]; 2]; W];
        let mut bj = [[[0.0f32; 4]; 2]; W];
        // One test of the chunk's bodies (a loop over the lanes) instead of
        // one a load.
        let top = |b: &[u32; W]| b.iter().fold(0, |m, &x| m.max(x)) as usize;
        assert!(
            top(&c.i) < accel.len() && (wall || top(&c.j) < accel.len()),
            "a chunk's body beyond the accelerations"
        );
        for l in 0..W {
            // SAFETY: below accel.len(), asserted above.
            bi[l] = unsafe { *accel.get_unchecked(c.i[l] as usize) };
            if !wall {
                // SAFETY: as i's.
                bj[l] = unsafe { *accel.get_unchecked(c.j[l] as usize) };
            }
        }
        for l in 0..W {
            let [ai, wi] = bi[l];
            let [aj, wj] = bj[l];
            for e in 0..3 {
                da[e][l] = ai[e] - aj[e];
                turn[e][l] = c.lever_i[l] * wi[e] + c.lever_j[l] * wj[e];
                if WITH_COUPLE || WITH_TWIST {
                    dw[e][l] = wi[e] - wj[e];
                }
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
            let w = [dw[0][l], dw[1][l], dw[2][l]];
            let row = |r: &[[f32; W]; 3], v: [f32; 3]| r[0][l] * v[0] + r[1][l] * v[1] + r[2][l] * v[2];
            let s = row(&c.spring, x);
            acc[DAMPING][l] += row(&c.damping, x) as f64;
            let r = if WITH_COUPLE { row(&c.couple, w) } else { 0.0 };
            for k in [STATIC, ROLLING, SLIDING] {
                let of = |m: u8| if m as usize == k { 1.0f32 } else { 0.0 };
                let a = s * of(c.spring_mech[l]);
                acc[k][l] += if WITH_COUPLE { a + r * of(c.couple_mech[l]) } else { a } as f64;
            }
            if WITH_TWIST {
                acc[TWIST][l] += row(&c.twist, w) as f64;
            }
        }
    }
}

/// [`rates`] with couples and twisting torques (`with` = [couples,
/// twist]) or without, chosen once per chunk list.
#[inline(always)]
fn chunks_rates_lanes(
    chunks: &[WorkChunk],
    accel: &[Accel],
    wall: bool,
    with: [bool; 2],
    acc: &mut [[f64; WORK_LANES]; MECHANISMS],
) {
    match with {
        [true, true] => rates::<true, true>(chunks, accel, wall, acc),
        [true, false] => rates::<true, false>(chunks, accel, wall, acc),
        [false, true] => rates::<false, true>(chunks, accel, wall, acc),
        [false, false] => rates::<false, false>(chunks, accel, wall, acc),
    }
}

crate::simd::simd_versions! {
    /// [`chunks_rates_lanes`] at the CPU's widest SIMD width.
    fn chunks_rates, rates_versions(
        chunks: &[WorkChunk],
        accel: &[Accel],
        wall: bool,
        with: [bool; 2],
        acc: &mut [[f64; WORK_LANES]; MECHANISMS],
    ) = chunks_rates_lanes;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Vec3;

    /// Chunks of made-up contacts among `n` bodies, with accelerations.
    fn chunks(n: usize) -> (Vec<WorkChunk>, Vec<Accel>) {
        let x = |k: usize| ((k * 7919 % 1000) as f32 / 500.0) - 1.0;
        let accel = (0..n)
            .map(|i| {
                // The padding is not read: NaN there would show.
                [
                    std::array::from_fn(|e| if e < 3 { 9.0 * x(6 * i + e) } else { f32::NAN }),
                    std::array::from_fn(|e| if e < 3 { 50.0 * x(6 * i + 3 + e) } else { f32::NAN }),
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
                        w.couple[e][l] = 1e-4 * x(k + 23 + e);
                        w.twist[e][l] = 1e-4 * x(k + 31 + e);
                    }
                    (w.lever_i[l], w.lever_j[l]) = (1e-3, 2e-3);
                    (w.i[l], w.j[l]) = ((k % n) as u32, ((k + 3) % n) as u32);
                    let mech = [STATIC, ROLLING, SLIDING];
                    w.spring_mech[l] = mech[k % 3] as u8;
                    w.couple_mech[l] = mech[(k / 3) % 3] as u8;
                }
                w
            })
            .collect();
        (chunks, accel)
    }

    /// Each contact's rate F · (a_i − a_j − (R'_i α_i + R'_j α_j) × n̂) of
    /// its damping and spring, and τ · (α_i − α_j) of its couple and twist,
    /// each in its lane's mechanism, of the chunks at every SIMD width the
    /// CPU has, with and without the couples and the twist: the same bits,
    /// and the sums of the direct formula in double precision to single
    /// precision's round-off.
    #[test]
    fn work_rates_are_the_contacts_rates_at_every_width() {
        let (chunks, accel) = chunks(40);
        let mut direct = [[0.0f64; MECHANISMS]; 4];
        for (q, [couple, twist]) in [[false, false], [true, false], [false, true], [true, true]]
            .into_iter()
            .enumerate()
        {
            let d = &mut direct[q];
            for c in &chunks {
                for l in 0..WORK_LANES {
                    let v = |a: [f32; 4]| Vec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
                    let [ai, wi] = accel[c.i[l] as usize].map(v);
                    let [aj, wj] = accel[c.j[l] as usize].map(v);
                    let n = Vec3::new(c.normal[0][l] as f64, c.normal[1][l] as f64, c.normal[2][l] as f64);
                    let turn = c.lever_i[l] as f64 * wi + c.lever_j[l] as f64 * wj;
                    let x = ai - aj - turn.cross(&n);
                    let f = |r: &[[f32; WORK_LANES]; 3]| Vec3::new(r[0][l] as f64, r[1][l] as f64, r[2][l] as f64);
                    d[DAMPING] += f(&c.damping).dot(&x);
                    d[c.spring_mech[l] as usize] += f(&c.spring).dot(&x);
                    if couple {
                        d[c.couple_mech[l] as usize] += f(&c.couple).dot(&(wi - wj));
                    }
                    if twist {
                        d[TWIST] += f(&c.twist).dot(&(wi - wj));
                    }
                }
            }
        }
        let mut first = [None; 4];
        let versions = rates_versions::all();
        for run in versions.iter() {
            for (q, with) in [[false, false], [true, false], [false, true], [true, true]]
                .into_iter()
                .enumerate()
            {
                let mut acc = [[0.0; WORK_LANES]; MECHANISMS];
                run(&chunks, &accel, false, with, &mut acc);
                let bits = acc.map(|r| r.map(f64::to_bits));
                assert_eq!(*first[q].get_or_insert(bits), bits, "every width the same bits");
                if !with[1] {
                    assert_eq!(acc[TWIST], [0.0; WORK_LANES], "no twist booked");
                }
                for k in 0..MECHANISMS {
                    let sum: f64 = acc[k].iter().sum();
                    let want = direct[q][k];
                    assert!(
                        (sum - want).abs() <= 1e-5 * want.abs().max(1.0),
                        "{with:?}, mechanism {k}: {sum} against {want}"
                    );
                }
            }
        }
        // Every mechanism booked something, and the couples and twist
        // changed what was booked.
        assert!(direct[3].iter().all(|d| d.abs() > 1e-3), "{direct:?}");
        assert!(direct[0][TWIST] == 0.0 && direct[1][ROLLING] != direct[0][ROLLING]);
    }
}
