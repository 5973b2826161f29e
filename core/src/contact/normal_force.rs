//! Normal force: Hertz elasticity with √h damping (paper, eq. 1).
//!
//! F^n = (4/3) √R* E* h^{3/2} n̂ − m_ij √h γn v^n,  v^n = (v_ij·n̂) n̂,
//!
//! with E* = V_i V_j/(V_i + V_j), V = E/(1 − ν²). Units: γn carries
//! m^{-1/2} s^{-1}, so that m_ij √h γn v is a force. This is the
//! viscoelastic Hertz law of Brilliantov et al. (PRE 53, 1996); LAMMPS
//! calls it `damping viscoelastic` (γn = η0 √R*), MercuryDPM
//! `HertzianBSHP`.
//!
//! Clamp: by default the total normal force is not allowed below zero (a
//! dry contact cannot pull). The clamp makes the grains separate before
//! h = 0 when the damping would turn the force attractive ("delayed
//! recovery", Schwager & Pöschel, PRE 78, 2008), which changes restitution
//! slightly; the validation accounts for it. A scene can switch the clamp
//! off to match LAMMPS `pair granular` without `limit_damping`.

use super::geometry::Geometry;
pub use super::terms::NormalForce;
use super::terms::NormalTerm;

/// Hertz stiffness k = (4/3) E* √R*, N/m^{3/2}.
#[inline]
pub fn hertz_stiffness(effective_modulus: f64, reduced_radius: f64) -> f64 {
    4.0 / 3.0 * effective_modulus * reduced_radius.sqrt()
}

/// Eq. 1 for overlap `overlap` = h > 0 and normal relative velocity
/// `normal_velocity` = v_ij·n̂ (negative while approaching).
#[inline]
pub fn oquendo_munoz_normal(
    stiffness: f64,
    overlap: f64,
    reduced_mass: f64,
    gamma_n: f64,
    normal_velocity: f64,
    clamp: bool,
) -> NormalForce {
    let sqrt_h = overlap.sqrt();
    let elastic = stiffness * overlap * sqrt_h;
    let mut damping = -reduced_mass * sqrt_h * gamma_n * normal_velocity;
    if clamp && elastic + damping < 0.0 {
        damping = -elastic;
    }
    NormalForce { elastic, damping }
}

/// Elastic energy stored in a Hertz contact, ∫ k h^{3/2} dh = (2/5) k h^{5/2}, J.
#[inline]
pub fn hertz_energy(stiffness: f64, overlap: f64) -> f64 {
    0.4 * stiffness * overlap * overlap * overlap.sqrt()
}

/// Eq. 1 as the normal term of a composed law (`contact::terms`), with
/// the paper's contact point: each sphere's lever reaches it, R'_i = R_i −
/// s_ij h (R_i − h against a wall, which does not deform; docs/model.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OquendoMunozNormal {
    /// γn, m^{-1/2} s^{-1}.
    pub gamma_n: f64,
    /// Clamp the total at zero.
    pub clamp: bool,
}

impl NormalTerm for OquendoMunozNormal {
    #[inline(always)]
    fn force(&self, g: &Geometry) -> (NormalForce, f64) {
        let k = hertz_stiffness(g.effective_modulus, g.reduced_radius);
        let f = oquendo_munoz_normal(
            k,
            g.overlap,
            g.reduced_mass,
            self.gamma_n,
            g.normal_velocity(),
            self.clamp,
        );
        (f, hertz_energy(k, g.overlap))
    }

    #[inline(always)]
    fn levers(&self, g: &Geometry) -> [f64; 2] {
        let h = g.overlap;
        [g.radius[0] - g.share[0] * h, g.radius[1] - g.share[1] * h]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elastic_force_is_minus_derivative_of_energy() {
        let k = 3.0e9;
        for &h in &[1e-7, 1e-6, 3e-5] {
            let dh = h * 1e-5;
            let de = (hertz_energy(k, h + dh) - hertz_energy(k, h - dh)) / (2.0 * dh);
            let f = oquendo_munoz_normal(k, h, 1.0, 0.0, 0.0, true).elastic;
            assert!((de - f).abs() < 1e-8 * f, "dE/dh {de} vs F {f}");
        }
    }

    #[test]
    fn clamp_never_lets_the_force_pull() {
        let f = oquendo_munoz_normal(1e6, 1e-6, 1e-3, 1e6, 10.0, true);
        assert_eq!(f.total(), 0.0);
        let g = oquendo_munoz_normal(1e6, 1e-6, 1e-3, 1e6, 10.0, false);
        assert!(g.total() < 0.0);
    }
}
