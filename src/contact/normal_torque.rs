//! Normal (twisting) torque (paper, eq. 2).
//!
//! τ^tor = −4π γn m_ij h R* ω^n,  ω^n = ((ω_i − ω_j)·n̂) n̂,
//!
//! the net dissipative torque over the contact disc of a relative spin about
//! the normal, acting on i (and −τ on j).
//!
//! Dimensional caveat: with γn in the units eq. 1 gives it (m^{-1/2} s^{-1}),
//! the right-hand side has units kg m^{3/2} s^{-2}, not N m; as printed,
//! eq. 2 lacks a factor of length^{1/2} (√h or √R* would restore it). We
//! implement it exactly as printed, so that results are comparable with the
//! paper's model, and a scene can switch it off (`normal_torque: false`).

use crate::particles::Vec3;

/// Eq. 2 on particle i, N m (as printed; see the module doc for units).
#[inline]
pub fn twisting_torque(
    gamma_n: f64,
    reduced_mass: f64,
    overlap: f64,
    reduced_radius: f64,
    relative_spin: &Vec3,
    normal: &Vec3,
) -> Vec3 {
    let spin_n = relative_spin.dot(normal);
    -4.0 * std::f64::consts::PI
        * gamma_n
        * reduced_mass
        * overlap
        * reduced_radius
        * spin_n
        * normal
}
