//! Sliding (kinetic) friction and its torque (paper, eqs. 3–4).
//!
//! F^t_DYN = −μk |F^n| t̂,  t̂ = v^t/|v^t|,   (3)
//! τ_i = −R'_i n̂ × F^t_DYN,                   (4)
//!
//! with the modified radius R'_i as lever arm: R_i − h on a wall, as the
//! paper's sphere on a plane; between two spheres each takes its share of h
//! (R_i − h/2 for like materials, `material::indentation_share`), so that
//! both levers end at one contact point. On j the force is −F^t and the
//! torque −R'_j n̂ × F^t (lever +R'_j n̂, force −F^t).

use crate::particles::Vec3;

/// Eq. 3: the kinetic-friction force on i for a slip along `slip_direction`
/// (unit vector of the contact-point relative velocity v^t).
#[inline]
pub fn kinetic_friction(mu_k: f64, normal_force: f64, slip_direction: &Vec3) -> Vec3 {
    -mu_k * normal_force * slip_direction
}

/// Eq. 4: the torque on a body of modified radius `lever` = R' from a
/// tangential force `force` applied at its contact point −R' n̂.
#[inline]
pub fn lever_torque(lever: f64, normal: &Vec3, force: &Vec3) -> Vec3 {
    -lever * normal.cross(force)
}
