//! The paper's normal damping (eq. 1) in LAMMPS's terms: `pair_style
//! granular … damping viscoelastic` (LAMMPS 29 Sep 2021, `pair_granular.cpp`)
//! has the damping force η_n ḣ with η_n = η0 a m*, a = √(R* h), i.e.
//!
//! F_damp = η0 √R* · m* √h · v_n  =  eq. 1 with  γn = η0 √R*   (SPEC §M10).
//!
//! η0 is in 1/(m s). For a monodisperse system (one R* per kind of contact)
//! the two laws are identical; with polydispersity LAMMPS's γn varies as
//! √R* from contact to contact while the paper's is one number, so a scene
//! converts with the R* of the contact it wants to match. `limit_damping`
//! corresponds to `contact.clamp = true` (LAMMPS's default is unclamped).
//! MercuryDPM's `HertzianBSHP` is the same law. Verified against stored
//! LAMMPS runs in `tests/reference_viscoelastic_sweep.rs`.

/// γn (m^{-1/2} s^{-1}) of eq. 1 equivalent to LAMMPS `damping viscoelastic`
/// η0 (1/(m s)) on a contact of reduced radius R* (m).
#[inline]
pub fn gamma_n_from_lammps_eta0(eta0: f64, reduced_radius: f64) -> f64 {
    eta0 * reduced_radius.sqrt()
}

/// The inverse: LAMMPS η0 of eq. 1's γn on a contact of reduced radius R*.
#[inline]
pub fn lammps_eta0_from_gamma_n(gamma_n: f64, reduced_radius: f64) -> f64 {
    gamma_n / reduced_radius.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::normal_force::{hertz_stiffness, oquendo_munoz_normal};

    #[test]
    fn damping_forces_agree() {
        let (eta0, r_star, m_star, h, v): (f64, f64, f64, f64, f64) = (1e9, 5e-4, 5.2e-6, 3e-6, -0.3);
        // LAMMPS: η_n = η0 a m*, force −η_n v_n.
        let lammps = -eta0 * (r_star * h).sqrt() * m_star * v;
        let k = hertz_stiffness(5.3e8, r_star);
        let ours = oquendo_munoz_normal(k, h, m_star, gamma_n_from_lammps_eta0(eta0, r_star), v, false).damping;
        assert!((ours - lammps).abs() < 1e-12 * lammps.abs());
        assert!((lammps_eta0_from_gamma_n(gamma_n_from_lammps_eta0(eta0, r_star), r_star) - eta0).abs() < 1e-3);
    }
}
