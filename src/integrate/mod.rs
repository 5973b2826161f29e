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
use crate::particles::Vec3;
use crate::world::World;

const PARALLEL_MIN: usize = 4096;

/// v += F/m τ and ω += T/I τ, with the ledger's work of each mechanism.
pub fn kick(world: &mut World, forces: &Forces, tau: f64) {
    let rotate = forces.has_torque;
    let p = &mut world.particles;
    if world.ledger_enabled {
        let n = p.len();
        let mut work = [0.0; MECHANISMS];
        for i in 0..n {
            let dv = p.force[i] * (tau / p.mass[i]);
            let v_mean = p.velocity[i] + 0.5 * dv;
            let mf = &forces.mech_force[i];
            let mt = &forces.mech_torque[i];
            let dw = if rotate {
                p.torque[i] * (tau / p.inertia[i])
            } else {
                Vec3::zeros()
            };
            let w_mean = p.angular_velocity[i] + 0.5 * dw;
            for k in 0..MECHANISMS {
                work[k] += (mf[k].dot(&v_mean) + mt[k].dot(&w_mean)) * tau;
            }
            p.velocity[i] += dv;
            p.angular_velocity[i] += dw;
        }
        // Moving walls: dissipation is F·(v_i − v_wall); the rest is wall work.
        let mut wall_work = 0.0;
        for (wi, wall) in world.walls.iter().enumerate() {
            if wall.velocity != Vec3::zeros() {
                for k in 0..MECHANISMS {
                    work[k] -= forces.wall_mech[wi][k].dot(&wall.velocity) * tau;
                }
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
        return;
    }
    let body = |(((v, w), (f, t)), (m, i)): (((&mut Vec3, &mut Vec3), (&Vec3, &Vec3)), (&f64, &f64))| {
        *v += f * (tau / m);
        if rotate {
            *w += t * (tau / i);
        }
    };
    if p.len() >= PARALLEL_MIN && rayon::current_num_threads() > 1 {
        p.velocity
            .par_iter_mut()
            .zip(p.angular_velocity.par_iter_mut())
            .zip(p.force.par_iter().zip(p.torque.par_iter()))
            .zip(p.mass.par_iter().zip(p.inertia.par_iter()))
            .for_each(body);
    } else {
        p.velocity
            .iter_mut()
            .zip(p.angular_velocity.iter_mut())
            .zip(p.force.iter().zip(p.torque.iter()))
            .zip(p.mass.iter().zip(p.inertia.iter()))
            .for_each(body);
    }
}

/// r += v τ, orientations advanced, walls moved, time advanced (and the
/// time drifted since the last force evaluation, by which history laws
/// advance their springs: dt for Verlet, the sum of the drifts between two
/// stages for PEFRL).
pub fn drift(world: &mut World, forces: &mut Forces, tau: f64) {
    forces.drifted += tau;
    let p = &mut world.particles;
    let rotate = forces.has_torque || p.angular_velocity.iter().any(|w| *w != Vec3::zeros());
    // Orientations eight at a time in SIMD lanes (the scalar call's bits).
    let body = |x: &mut [Vec3], q: &mut [nalgebra::Quaternion<f64>], v: &[Vec3], w: &[Vec3]| {
        for (x, v) in x.iter_mut().zip(v) {
            *x += v * tau;
        }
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
