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
//!
//! Torsional friction (an option, `torsional_friction` in the scene): a
//! twisting torque cannot exceed the moment that makes the whole contact disc
//! slide, (3π/16) μk a |F^n| for a Hertzian pressure over the disc of radius
//! a = √(R* h) (Lubkin, J. Appl. Mech. 18, 1951, 183). Eq. 2 as printed has
//! no such bound; with it, the torque is the least of eq. 2, the
//! no-reversal cap and this bound.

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

/// Eq. 2 on i and whether the no-reversal cap replaced it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Twist {
    /// Torque on i, N m.
    pub torque: Vec3,
    /// The printed law would have reversed the relative spin within the
    /// kick, so the torque is the cap's (the time step does not resolve eq. 2).
    pub capped: bool,
}

/// The full-slip twisting moment of a Hertzian contact disc,
/// (3π/16) μ a |F^n| with a = √(R* h) (Lubkin 1951), N m.
#[inline]
pub fn torsional_friction_bound(mu: f64, reduced_radius: f64, overlap: f64, normal_force: f64) -> f64 {
    3.0 * std::f64::consts::PI / 16.0 * mu * (reduced_radius * overlap.max(0.0)).sqrt() * normal_force.max(0.0)
}

/// One contact's inputs to the capped eq. 2.
#[derive(Debug, Clone, Copy)]
pub struct TwistInput {
    /// m_ij, kg.
    pub reduced_mass: f64,
    /// h, m.
    pub overlap: f64,
    /// R*, m.
    pub reduced_radius: f64,
    /// ω_i − ω_j, rad/s.
    pub relative_spin: Vec3,
    /// n̂.
    pub normal: Vec3,
    /// k_tw = n_i/I_i + n_j/I_j, 1/(kg m²).
    pub split_inverse_inertia: f64,
    /// The duration of the coming kick, s.
    pub kick: f64,
}

/// Eq. 2 with the no-reversal cap of the module doc; `bound` a further
/// bound on the torque's magnitude (∞: none; see
/// [`torsional_friction_bound`]). `capped` says the no-reversal cap acted.
#[inline]
pub fn capped_twisting_torque(gamma_n: f64, c: &TwistInput, bound: f64) -> Twist {
    let (spin, normal) = (&c.relative_spin, &c.normal);
    let t = twisting_torque(gamma_n, c.reduced_mass, c.overlap, c.reduced_radius, spin, normal);
    let cap = spin.dot(normal).abs() / (c.kick.abs() * c.split_inverse_inertia);
    let m = t.norm();
    // Written as selects, without branches, so that a loop of contacts
    // compiles to SIMD code (`forces/paper.rs`): the torque is the least
    // of the three, and the arithmetic of each choice is that of its case.
    let bounded = m > bound && bound <= cap;
    let capped = !bounded && m > cap;
    let scale = if bounded { bound / m } else { cap / m };
    Twist {
        torque: if bounded || capped { t * scale } else { t },
        capped,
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
        let c = TwistInput {
            reduced_mass: 1e-5,
            overlap: 1e-5,
            reduced_radius: 1e-3,
            relative_spin: spin,
            normal: n,
            split_inverse_inertia: 1.0 / inertia,
            kick,
        };
        let t = capped_twisting_torque(1e9, &c, f64::INFINITY);
        assert!(t.capped);
        let after = spin.z + t.torque.z / inertia * kick;
        assert!(after.abs() < 1e-9 && after >= -1e-12, "spin after one kick {after}");
        // Resolved case: the printed law unchanged.
        let small = capped_twisting_torque(1.0, &c, f64::INFINITY);
        assert!(!small.capped);
        assert_eq!(small.torque, twisting_torque(1.0, 1e-5, 1e-5, 1e-3, &spin, &n));
        // Torsional friction below both: the torque is the bound, opposing the spin.
        let bound = 0.5 * small.torque.norm();
        let held = capped_twisting_torque(1.0, &c, bound);
        assert!(!held.capped && (held.torque.norm() - bound).abs() < 1e-15 * bound);
        assert!(held.torque.dot(&small.torque) > 0.0);
    }

    #[test]
    fn torsional_friction_bound_is_lubkins_full_slip_moment() {
        // μ = 0.5, R* = 1 mm, h = 1 µm: a = √(1e-9) m, F = 2 N.
        let m = torsional_friction_bound(0.5, 1e-3, 1e-6, 2.0);
        let expected = 3.0 * std::f64::consts::PI / 16.0 * 0.5 * (1e-9f64).sqrt() * 2.0;
        assert!((m - expected).abs() < 1e-18, "{m} against {expected}");
        assert_eq!(torsional_friction_bound(0.5, 1e-3, -1e-6, 2.0), 0.0);
    }
}
