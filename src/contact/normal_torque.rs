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
//!
//! Stability: as printed, with γn of the size eq. 1 needs for realistic
//! restitution (10⁵–10⁷ m^{-1/2} s^{-1} for mm grains), the spin damping rate
//! 4π γn m_ij h R*/I reaches 10⁵ s⁻¹: explicit integration of such a stiff
//! linear damping overshoots (reverses the spin) and, summed over several
//! contacts, diverges. A dissipative torque can at most stop the relative
//! spin, never reverse it, so the torque is capped at the one that stops
//! the relative normal spin within the coming kick, |ω^n|/(τ k_tw) with
//! k_tw = n_i/I_i + n_j/I_j (inverse inertias split over the bodies'
//! contact counts, as for static friction). The cap is inactive whenever
//! the printed law is resolved by the time step.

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
    -4.0 * std::f64::consts::PI * gamma_n * reduced_mass * overlap * reduced_radius * spin_n * normal
}

/// Eq. 2 with the no-reversal cap of the module doc: `split_inverse_inertia`
/// is k_tw = n_i/I_i + n_j/I_j, `kick` the duration of the coming kick.
#[allow(clippy::too_many_arguments)]
#[inline]
pub fn capped_twisting_torque(
    gamma_n: f64,
    reduced_mass: f64,
    overlap: f64,
    reduced_radius: f64,
    relative_spin: &Vec3,
    normal: &Vec3,
    split_inverse_inertia: f64,
    kick: f64,
) -> Vec3 {
    let t = twisting_torque(gamma_n, reduced_mass, overlap, reduced_radius, relative_spin, normal);
    let cap = relative_spin.dot(normal).abs() / (kick.abs() * split_inverse_inertia);
    let m = t.norm();
    if m > cap {
        t * (cap / m)
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cap_stops_but_never_reverses_the_spin() {
        let n = Vec3::z();
        let spin = Vec3::new(0.3, 0.0, 5.0);
        let (inertia, kick) = (1e-9, 1e-5);
        let t = capped_twisting_torque(1e9, 1e-5, 1e-5, 1e-3, &spin, &n, 1.0 / inertia, kick);
        let after = spin.z + t.z / inertia * kick;
        assert!(after.abs() < 1e-9 && after >= -1e-12, "spin after one kick {after}");
        // Resolved case: the printed law unchanged.
        let small = capped_twisting_torque(1.0, 1e-5, 1e-5, 1e-3, &spin, &n, 1.0 / inertia, kick);
        assert_eq!(small, twisting_torque(1.0, 1e-5, 1e-5, 1e-3, &spin, &n));
    }
}
