//! Time integration (§I): splitting methods built from two primitives,
//! a velocity *kick* (v += F/m τ, ω += T/I τ) and a position *drift*
//! (r += v τ, orientation by Omelyan's quaternion leap-frog, walls move).
//!
//! - [`verlet`]: velocity Verlet, 2nd order;
//! - [`pefrl`]: PEFRL (Omelyan, Mryglod & Folk 2002), 4th order.
//!
//! Velocity-dependent forces (damping, friction) are evaluated with the
//! velocity held at the stage being evaluated: in velocity Verlet that is
//! the half-step velocity v(t + dt/2) (as in LAMMPS and LIGGGHTS), in PEFRL
//! the velocity after the preceding kick.
//!
//! The energy ledger is kept at the kicks: the work of mechanism k over a
//! kick of length τ is F_k · v̄ τ with v̄ the mean of the velocities before
//! and after it, which makes ΔE_kin equal to the work of all forces exactly,
//! so that the ledger's closure error is the integrator's error on the
//! conservative forces alone (O(dt²) for Verlet).

pub mod omelyan_quaternion;
pub mod pefrl;
pub mod verlet;

use rayon::prelude::*;

use crate::forces::{Forces, MECHANISMS};
use crate::particles::{flat, flat_mut, Vec3};
use crate::world::World;

const PARALLEL_MIN: usize = 4096;

/// v += F/m τ and ω += T/I τ, with the ledger's work of each mechanism.
pub fn kick(world: &mut World, forces: &mut Forces, tau: f64) {
    if world.ledger_enabled {
        if !forces.mech_force.is_empty() {
            kicks_with_ledger(world, forces, [tau]);
            return;
        }
        book_rates(world, forces, [tau]);
    }
    let rotate = forces.has_torque;
    let p = &mut world.particles;
    let chunk = |v: &mut [Vec3], w: &mut [Vec3], f: &[Vec3], t: &[Vec3], m: &[f64], i: &[f64]| {
        kick_simd(flat_mut(v), flat(f), m, [tau]);
        if rotate {
            kick_simd(flat_mut(w), flat(t), i, [tau]);
        }
    };
    if p.len() >= PARALLEL_MIN && rayon::current_num_threads() > 1 {
        const CHUNK: usize = 1024;
        p.velocity
            .par_chunks_mut(CHUNK)
            .zip(p.angular_velocity.par_chunks_mut(CHUNK))
            .zip(p.force.par_chunks(CHUNK).zip(p.torque.par_chunks(CHUNK)))
            .zip(p.mass.par_chunks(CHUNK).zip(p.inertia.par_chunks(CHUNK)))
            .for_each(|(((v, w), (f, t)), (m, i))| chunk(v, w, f, t, m, i));
    } else {
        chunk(
            &mut p.velocity,
            &mut p.angular_velocity,
            &p.force,
            &p.torque,
            &p.mass,
            &p.inertia,
        );
    }
}

/// [`kick`] by `taus[0]`, then by `taus[1]`, … (the same forces), with the
/// energy ledger of a stage that books its dissipative forces per body
/// (`Forces::mech_force`): the work of each mechanism over each kick, F_k ·
/// v̄ τ, at each body's mean velocity and spin over it (v̄ = v + ½ F/m τ),
/// kick by kick: the additions of the calls one after the other.
fn kicks_with_ledger<const K: usize>(world: &mut World, forces: &Forces, taus: [f64; K]) {
    let rotate = forces.has_torque;
    let p = &mut world.particles;
    let n = p.len();
    let mut work = [[0.0; MECHANISMS]; K];
    // Kicks of the same τ divide once ([`repeats`]).
    let repeat = repeats(taus);
    for i in 0..n {
        let (mut qm, mut qi) = (0.0, 0.0);
        for (t, &tau) in taus.iter().enumerate() {
            if !repeat[t] {
                qm = tau / p.mass[i];
                qi = tau / p.inertia[i];
            }
            let dv = p.force[i] * qm;
            let v_mean = p.velocity[i] + 0.5 * dv;
            let dw = if rotate { p.torque[i] * qi } else { Vec3::zeros() };
            let w_mean = p.angular_velocity[i] + 0.5 * dw;
            let (mf, mt) = (&forces.mech_force[i], &forces.mech_torque[i]);
            for k in 0..MECHANISMS {
                work[t][k] += (mf[k].dot(&v_mean) + mt[k].dot(&w_mean)) * tau;
            }
            p.velocity[i] += dv;
            p.angular_velocity[i] += dw;
        }
    }
    for (t, &tau) in taus.iter().enumerate() {
        // Moving walls: dissipation is F·(v_i − v_wall); the rest is wall work.
        for (wi, wall) in world.walls.iter().enumerate() {
            if wall.velocity != Vec3::zeros() {
                for k in 0..MECHANISMS {
                    work[t][k] -= forces.wall_mech[wi][k].dot(&wall.velocity) * tau;
                }
            }
        }
        book(world, forces, &work[t], tau);
    }
}

/// The ledger's work over kicks of `taus` (in order, the same forces) of
/// a stage that booked its evaluation's work rates
/// (`Forces::work_rates`, contact by contact, see
/// `forces::WorkRates`): over a kick of τ that starts s after the
/// evaluation, mechanism k does τ P_k + τ (½τ + s) A_k, its work at the
/// bodies' mean velocities over the kick (v̄ = v + a (s + ½τ), v the
/// velocity at the evaluation). Nothing to do a body: the kicks
/// themselves are those without the ledger. The wall contacts' powers
/// are against each wall's velocity at the evaluation; a wall whose
/// velocity a driver has changed since (a piston stopped) has its
/// contacts' share booked at the new one, −F_k · (v_wall − v_eval) τ more
/// (F_k its mechanism's force on the particles, `Forces::wall_mech`), as
/// [`kicks_with_ledger`] books it.
fn book_rates<const K: usize>(world: &mut World, forces: &mut Forces, taus: [f64; K]) {
    let Some(r) = forces.work_rates else {
        return;
    };
    for tau in taus {
        let s = forces.kicked;
        let mut work: [f64; MECHANISMS] = std::array::from_fn(|k| tau * r.power[k] + tau * (0.5 * tau + s) * r.rate[k]);
        for ((wall, mech), was) in world.walls.iter().zip(&forces.wall_mech).zip(&forces.wall_velocity) {
            let change = wall.velocity - was;
            if change != Vec3::zeros() {
                for k in 0..MECHANISMS {
                    work[k] -= mech[k].dot(&change) * tau;
                }
            }
        }
        book(world, forces, &work, tau);
        forces.kicked += tau;
    }
}

/// Books a kick of `tau`: the mechanisms' `work` (done by their forces)
/// as dissipated energy, and the work of the moving walls.
fn book(world: &mut World, forces: &Forces, work: &[f64; MECHANISMS], tau: f64) {
    let mut wall_work = 0.0;
    for (wi, wall) in world.walls.iter().enumerate() {
        if wall.velocity != Vec3::zeros() {
            wall_work += forces.wall_total[wi].dot(&wall.velocity) * tau;
        }
    }
    let l = &mut world.ledger;
    // Work done *by* a dissipative force is negative: the ledger keeps
    // the dissipated energy, its opposite.
    l.normal_damping -= work[crate::forces::DAMPING];
    l.static_friction -= work[crate::forces::STATIC];
    l.rolling -= work[crate::forces::ROLLING];
    l.sliding -= work[crate::forces::SLIDING];
    l.twist -= work[crate::forces::TWIST];
    l.wall_work += wall_work;
}

/// [`kick`] by `tau_kick`, then [`drift`] by `tau_drift`, in one sweep over
/// the bodies, a block at a time: each block's velocities are kicked and
/// then drift its positions while they are in the first-level cache (the
/// two apart read every velocity twice from memory). The same operations
/// on each body as the two calls, hence the same bits. With the ledger
/// booked per body, [`kicks_with_ledger`], then [`drift`].
pub fn kick_drift(world: &mut World, forces: &mut Forces, tau_kick: f64, tau_drift: f64) {
    kicks_drift(world, forces, [tau_kick], tau_drift);
}

/// [`kick`] by `taus[0]`, then by `taus[1]`, … with the same forces, then
/// [`drift`] by `tau_drift`, in one sweep over the bodies, a block at a
/// time: the same operations on each body as the calls one after the other,
/// hence the same bits. Velocity Verlet's closing half-kick of one step and
/// the next step's first half-kick use the same forces, so a run of steps
/// needs one sweep between two force evaluations instead of two
/// ([`verlet::steps`]). With the ledger booked per body,
/// [`kicks_with_ledger`], then [`drift`].
pub fn kicks_drift<const K: usize>(world: &mut World, forces: &mut Forces, taus: [f64; K], tau_drift: f64) {
    if world.ledger_enabled {
        if !forces.mech_force.is_empty() {
            kicks_with_ledger(world, forces, taus);
            drift(world, forces, tau_drift);
            return;
        }
        book_rates(world, forces, taus);
    }
    forces.drifted += tau_drift;
    let torque = forces.has_torque;
    let p = &mut world.particles;
    // As in `drift`, with the angular velocities after the kicks.
    let turn = world.track_orientation && (torque || p.angular_velocity.iter().any(|w| *w != Vec3::zeros()));
    /// Bodies a block (their velocities: 6 kB).
    const BLOCK: usize = 256;
    let block = |x: &mut [Vec3],
                 q: &mut [nalgebra::Quaternion<f64>],
                 v: &mut [Vec3],
                 w: &mut [Vec3],
                 (f, t): (&[Vec3], &[Vec3]),
                 (m, i): (&[f64], &[f64])| {
        kick_simd(flat_mut(v), flat(f), m, taus);
        if torque {
            kick_simd(flat_mut(w), flat(t), i, taus);
        }
        drift_simd(flat_mut(x), flat(v), tau_drift);
        if turn {
            omelyan_quaternion::advance_all(q, w, tau_drift);
        }
    };
    if p.len() >= PARALLEL_MIN && rayon::current_num_threads() > 1 {
        p.position
            .par_chunks_mut(BLOCK)
            .zip(p.orientation.par_chunks_mut(BLOCK))
            .zip(p.velocity.par_chunks_mut(BLOCK))
            .zip(p.angular_velocity.par_chunks_mut(BLOCK))
            .zip(p.force.par_chunks(BLOCK).zip(p.torque.par_chunks(BLOCK)))
            .zip(p.mass.par_chunks(BLOCK).zip(p.inertia.par_chunks(BLOCK)))
            .for_each(|(((((x, q), v), w), ft), mi)| block(x, q, v, w, ft, mi));
    } else {
        let n = p.len();
        for a in (0..n).step_by(BLOCK) {
            let r = a..(a + BLOCK).min(n);
            block(
                &mut p.position[r.clone()],
                &mut p.orientation[r.clone()],
                &mut p.velocity[r.clone()],
                &mut p.angular_velocity[r.clone()],
                (&p.force[r.clone()], &p.torque[r.clone()]),
                (&p.mass[r.clone()], &p.inertia[r]),
            );
        }
    }
    for wall in &mut world.walls {
        wall.advance(tau_drift);
    }
    world.time += tau_drift;
}

/// u += a (τ/m) for each body (u, a: three numbers a body; m: one), as
/// nalgebra's `u += a * (τ / m)` evaluates it: the quotient once a body,
/// then the product and the sum of each component; once for each τ of
/// `taus`, in order. Eight bodies at a time with AVX-512, four with AVX2,
/// where the CPU has them (the same IEEE operations: the same bits, unit
/// test below), one at a time elsewhere.
fn kick_simd<const K: usize>(u: &mut [f64], a: &[f64], m: &[f64], taus: [f64; K]) {
    assert!(u.len() == 3 * m.len() && a.len() == u.len(), "three numbers a body");
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    match crate::simd::width() {
        // SAFETY: the CPU has AVX-512 F; the lengths were checked.
        2 => done = unsafe { kick_avx512(u, a, m, taus) },
        // SAFETY: the CPU has AVX2; the lengths were checked.
        1 => done = unsafe { kick_avx2(u, a, m, taus) },
        _ => {}
    }
    kick_scalar(&mut u[3 * done..], &a[3 * done..], &m[done..], taus);
}

/// Which τ of `taus` equal the one before them (the closing and opening
/// half kicks of a Verlet run share τ = dt/2): [`quotients`] divides once
/// for such a pair. Found once a call, before the loop over the bodies.
#[inline(always)]
fn repeats<const K: usize>(taus: [f64; K]) -> [bool; K] {
    std::array::from_fn(|q| q > 0 && taus[q].to_bits() == taus[q - 1].to_bits())
}

/// Each τ/m of `taus` for one body or block of bodies (`div`), dividing
/// once for a τ equal to the one before it (`repeat`, from [`repeats`]):
/// the quotient, once a body, is the same number (the same bits) the
/// second division would give.
#[inline(always)]
fn quotients<const K: usize, V: Copy>(taus: [f64; K], repeat: [bool; K], mut div: impl FnMut(f64) -> V) -> [V; K] {
    let first = div(taus[0]);
    let mut s = [first; K];
    for q in 1..K {
        s[q] = if repeat[q] { s[q - 1] } else { div(taus[q]) };
    }
    s
}

/// [`kick_simd`] one body at a time.
fn kick_scalar<const K: usize>(u: &mut [f64], a: &[f64], m: &[f64], taus: [f64; K]) {
    let repeat = repeats(taus);
    for ((u, a), m) in u.chunks_exact_mut(3).zip(a.chunks_exact(3)).zip(m) {
        for s in quotients(taus, repeat, |tau| tau / m) {
            for e in 0..3 {
                u[e] += a[e] * s;
            }
        }
    }
}

/// [`kick_simd`] on the whole blocks of eight bodies; returns how many
/// bodies it did.
///
/// # Safety
/// The CPU has AVX-512 F; `u` and `a` have three numbers for each of `m`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn kick_avx512<const K: usize>(u: &mut [f64], a: &[f64], m: &[f64], taus: [f64; K]) -> usize {
    use std::arch::x86_64::*;
    let blocks = m.len() / 8;
    // Each body's quotient, spread over its three components.
    let spread = [
        _mm512_setr_epi64(0, 0, 0, 1, 1, 1, 2, 2),
        _mm512_setr_epi64(2, 3, 3, 3, 4, 4, 4, 5),
        _mm512_setr_epi64(5, 5, 6, 6, 6, 7, 7, 7),
    ];
    let (up, ap, mp) = (u.as_mut_ptr(), a.as_ptr(), m.as_ptr());
    let repeat = repeats(taus);
    for b in 0..blocks {
        let mass = _mm512_loadu_pd(mp.add(8 * b));
        let s = quotients(taus, repeat, |tau| _mm512_div_pd(_mm512_set1_pd(tau), mass));
        for (c, idx) in spread.iter().enumerate() {
            let e = 24 * b + 8 * c;
            let a = _mm512_loadu_pd(ap.add(e));
            let mut x = _mm512_loadu_pd(up.add(e));
            for s in &s {
                x = _mm512_add_pd(x, _mm512_mul_pd(a, _mm512_permutexvar_pd(*idx, *s)));
            }
            _mm512_storeu_pd(up.add(e), x);
        }
    }
    8 * blocks
}

/// [`kick_simd`] on the whole blocks of four bodies, by AVX2 (the
/// quotients of four bodies in one division instead of four: the scalar
/// loop waits on the divider); returns how many bodies it did.
///
/// # Safety
/// The CPU has AVX2; `u` and `a` have three numbers for each of `m`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn kick_avx2<const K: usize>(u: &mut [f64], a: &[f64], m: &[f64], taus: [f64; K]) -> usize {
    use std::arch::x86_64::*;
    let blocks = m.len() / 4;
    let (up, ap, mp) = (u.as_mut_ptr(), a.as_ptr(), m.as_ptr());
    let repeat = repeats(taus);
    for b in 0..blocks {
        let mass = _mm256_loadu_pd(mp.add(4 * b));
        let s = quotients(taus, repeat, |tau| _mm256_div_pd(_mm256_set1_pd(tau), mass));
        // Each body's quotient over its three components: bodies 0 0 0 1,
        // 1 1 2 2, 2 3 3 3.
        let spread = |s: __m256d| {
            [
                _mm256_permute4x64_pd::<0b01_00_00_00>(s),
                _mm256_permute4x64_pd::<0b10_10_01_01>(s),
                _mm256_permute4x64_pd::<0b11_11_11_10>(s),
            ]
        };
        let s = s.map(spread);
        for c in 0..3 {
            let e = 12 * b + 4 * c;
            let a = _mm256_loadu_pd(ap.add(e));
            let mut x = _mm256_loadu_pd(up.add(e));
            for s in &s {
                x = _mm256_add_pd(x, _mm256_mul_pd(a, s[c]));
            }
            _mm256_storeu_pd(up.add(e), x);
        }
    }
    4 * blocks
}

/// x += v τ, component by component (three numbers a body).
#[inline(always)]
fn drift_lanes(x: &mut [f64], v: &[f64], tau: f64) {
    assert_eq!(x.len(), v.len(), "one velocity a position");
    for (x, v) in x.iter_mut().zip(v) {
        *x += v * tau;
    }
}

crate::simd::simd_versions! {
    /// [`drift_lanes`] at the CPU's widest SIMD width.
    fn drift_simd, drift_versions(x: &mut [f64], v: &[f64], tau: f64) = drift_lanes;
}

/// r += v τ, orientations advanced, walls moved, time advanced (and the
/// time drifted since the last force evaluation, by which history laws
/// advance their springs: dt for Verlet, the sum of the drifts between two
/// stages for PEFRL).
pub fn drift(world: &mut World, forces: &mut Forces, tau: f64) {
    forces.drifted += tau;
    let p = &mut world.particles;
    let rotate =
        world.track_orientation && (forces.has_torque || p.angular_velocity.iter().any(|w| *w != Vec3::zeros()));
    // Orientations eight at a time in SIMD lanes (the scalar call's bits).
    let body = |x: &mut [Vec3], q: &mut [nalgebra::Quaternion<f64>], v: &[Vec3], w: &[Vec3]| {
        drift_simd(flat_mut(x), flat(v), tau);
        if rotate {
            omelyan_quaternion::advance_all(q, w, tau);
        }
    };
    if p.len() >= PARALLEL_MIN && rayon::current_num_threads() > 1 {
        const CHUNK: usize = 1024;
        p.position
            .par_chunks_mut(CHUNK)
            .zip(p.orientation.par_chunks_mut(CHUNK))
            .zip(p.velocity.par_chunks(CHUNK).zip(p.angular_velocity.par_chunks(CHUNK)))
            .for_each(|((x, q), (v, w))| body(x, q, v, w));
    } else {
        body(&mut p.position, &mut p.orientation, &p.velocity, &p.angular_velocity);
    }
    for wall in &mut world.walls {
        wall.advance(tau);
    }
    world.time += tau;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX-512 or AVX2 kick (the CPU's widest) gives nalgebra's
    /// `u += a * (τ / m)` bits, blocks and remainder; so does the position
    /// drift at every width.
    #[test]
    fn kick_and_drift_lanes_equal_the_scalar_update() {
        let n = 3 * 8 + 5;
        let m: Vec<f64> = (0..n).map(|b| 1e-5 * (1.0 + 0.37 * b as f64)).collect();
        let a: Vec<Vec3> = (0..n)
            .map(|b| {
                let x = b as f64 - 10.0;
                Vec3::new(0.3 * x, -1e-3 * x * x, 7.0 / (x + 0.5))
            })
            .collect();
        let u0: Vec<Vec3> = (0..n)
            .map(|b| Vec3::new(b as f64 * 0.1, -0.2, 1e-3 * b as f64))
            .collect();
        let tau = 0.5e-5;
        let expected: Vec<Vec3> = u0.iter().zip(&a).zip(&m).map(|((u, a), m)| u + a * (tau / m)).collect();
        let mut u = u0.clone();
        kick_simd(flat_mut(&mut u), flat(&a), &m, [tau]);
        let mut s = u0.clone();
        kick_scalar(flat_mut(&mut s), flat(&a), &m, [tau]);
        for b in 0..n {
            for e in 0..3 {
                assert_eq!(u[b][e].to_bits(), expected[b][e].to_bits(), "kick, body {b}");
                assert_eq!(s[b][e].to_bits(), expected[b][e].to_bits(), "scalar kick, body {b}");
            }
        }
        // Two kicks in one call: the two calls' bits (and not those of one
        // kick by their sum, which rounds differently), with two τ and with
        // one τ twice (a Verlet run's two half kicks, one division).
        for taus in [[tau, 0.7 * tau], [tau, tau]] {
            let mut twice = u0.clone();
            kick_simd(flat_mut(&mut twice), flat(&a), &m, taus);
            let mut scalar_twice = u0.clone();
            kick_scalar(flat_mut(&mut scalar_twice), flat(&a), &m, taus);
            let mut apart = u0.clone();
            for t in taus {
                kick_simd(flat_mut(&mut apart), flat(&a), &m, [t]);
            }
            let mut differs_from_sum = false;
            for b in 0..n {
                let summed = u0[b] + a[b] * ((taus[0] + taus[1]) / m[b]);
                for e in 0..3 {
                    let expected = (u0[b][e] + a[b][e] * (taus[0] / m[b])) + a[b][e] * (taus[1] / m[b]);
                    assert_eq!(twice[b][e].to_bits(), expected.to_bits(), "two kicks, body {b}");
                    assert_eq!(
                        scalar_twice[b][e].to_bits(),
                        expected.to_bits(),
                        "scalar two kicks, body {b}"
                    );
                    assert_eq!(apart[b][e].to_bits(), expected.to_bits(), "kicks apart, body {b}");
                    differs_from_sum |= summed[e].to_bits() != expected.to_bits();
                }
            }
            assert!(
                differs_from_sum,
                "the test's data tell two kicks from one kick by their sum, {taus:?}"
            );
        }
        let moved: Vec<Vec3> = u0.iter().zip(&a).map(|(x, v)| x + v * tau).collect();
        for version in drift_versions::all() {
            let mut x = u0.clone();
            version(flat_mut(&mut x), flat(&a), tau);
            for b in 0..n {
                for e in 0..3 {
                    assert_eq!(x[b][e].to_bits(), moved[b][e].to_bits(), "drift, body {b}");
                }
            }
        }
    }
}
