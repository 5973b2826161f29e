//! Tangential spring with history and Coulomb cap: Cundall & Strack,
//! Géotechnique 29 (1979) 47, in the form of LIGGGHTS-PUBLIC 3.8.0
//! `tangential history` (`src/tangential_model_history.h`), with Mindlin's
//! stiffness k_t = 8 G* √(R* h) supplied by the caller.
//!
//! Each evaluation, with the contact-point relative tangential velocity
//! v_t and the time Δt since the last one:
//!
//! ξ ← ξ + v_t Δt,   ξ ← ξ − (ξ·n̂) n̂        (history kept in the world frame and
//!                                          projected onto the current tangent plane,
//!                                          without rescaling, as LIGGGHTS)
//! F^t = −k_t ξ;  if |F^t| > μ|F^n|:  F^t ← μ|F^n| F^t/|F^t|,  ξ ← −F^t/k_t  (sliding)
//!                else F^t ← F^t − γ_t v_t  (damping only while sticking, and
//!                outside the Coulomb check, as LIGGGHTS).
//!
//! A fresh contact with a large slip and γ_t > 0 therefore gets |F^t| = γ_t|v_t| ≫ μ|F^n|
//! on its first evaluation (`reference/billiard/README.md`).

use super::geometry::Geometry;
use super::restitution_damping::liggghts_damping;
pub use super::terms::Spring;
use super::terms::{NormalForce, TangentialTerm};
use crate::particles::Vec3;

/// The Cundall–Strack term of a composed law (`contact::terms`): Mindlin's
/// stiffness k_t = 8 G* √(R* h) (G* of [`liggghts_shear_modulus`]), the
/// Coulomb cap μ|F^n|, and LIGGGHTS' tangential damping
/// γ_t = −2√(5/6) β √(k_t m*) while the spring sticks when `damping_beta`
/// is set ([`super::restitution_damping`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CundallStrack {
    /// μ of particle–particle contacts (0: no tangential force).
    pub mu: f64,
    /// μ of particle–wall contacts.
    pub mu_wall: f64,
    /// β of the tangential damping (`restitution_damping`), or none.
    pub damping_beta: Option<f64>,
}

/// Effective shear modulus G* = 1/(2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j)
/// as LIGGGHTS (= E/(4(2−ν)(1+ν)) for one material), Pa.
#[inline]
pub fn liggghts_shear_modulus(e_i: f64, nu_i: f64, e_j: f64, nu_j: f64) -> f64 {
    1.0 / (2.0 * (2.0 - nu_i) * (1.0 + nu_i) / e_i + 2.0 * (2.0 - nu_j) * (1.0 + nu_j) / e_j)
}

impl TangentialTerm for CundallStrack {
    fn active(&self) -> bool {
        self.mu > 0.0 || self.mu_wall > 0.0
    }

    #[inline(always)]
    fn force(&self, g: &Geometry, f: &NormalForce, slip: &Vec3, history: &Vec3, advance: f64) -> Spring {
        let mu = if g.wall { self.mu_wall } else { self.mu };
        if mu <= 0.0 {
            return Spring::NONE;
        }
        let [a, b] = &g.materials;
        let shear = liggghts_shear_modulus(a.youngs_modulus, a.poisson_ratio, b.youngs_modulus, b.poisson_ratio);
        let stiffness = 8.0 * shear * (g.reduced_radius * g.overlap).sqrt();
        let damping = match self.damping_beta {
            Some(beta) => liggghts_damping(beta, stiffness, g.reduced_mass),
            None => 0.0,
        };
        tangential_spring(
            history,
            &g.normal,
            slip,
            advance,
            stiffness,
            damping,
            mu * f.total().abs(),
        )
    }
}

/// One update of the Cundall–Strack spring; `cap` = μ|F^n|, N.
#[inline(always)]
pub fn tangential_spring(
    history: &Vec3,
    normal: &Vec3,
    slip: &Vec3,
    advance: f64,
    stiffness: f64,
    damping: f64,
    cap: f64,
) -> Spring {
    let mut xi = history + slip * advance;
    xi -= xi.dot(normal) * normal;
    let mut force = -stiffness * xi;
    let magnitude = force.norm();
    if magnitude > cap {
        if xi.norm() != 0.0 {
            let ratio = cap / magnitude;
            xi *= ratio;
            force *= ratio;
        } else {
            force = Vec3::zeros();
        }
        return Spring {
            force,
            damping: Vec3::zeros(),
            history: xi,
            sliding: true,
        };
    }
    let d = -damping * slip;
    Spring {
        force: force + d,
        damping: d,
        history: xi,
        sliding: false,
    }
}

/// Elastic energy of the spring ½ k_t |ξ|², J (k_t at the current overlap;
/// the spring is not conservative when k_t changes with h).
#[inline]
pub fn spring_energy(stiffness: f64, history: &Vec3) -> f64 {
    0.5 * stiffness * history.norm_squared()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_never_exceeds_the_cap_when_sliding() {
        let n = Vec3::z();
        let s = tangential_spring(&Vec3::zeros(), &n, &Vec3::new(3.0, 1.0, 0.5), 1e-3, 1e4, 0.0, 2.0);
        assert!(s.sliding);
        assert!((s.force.norm() - 2.0).abs() < 1e-12);
        assert!((s.force + 1e4 * s.history).norm() < 1e-12, "history is -F/k_t");
        assert!(s.history.dot(&n).abs() < 1e-15, "history lies in the tangent plane");
    }

    #[test]
    fn sticking_spring_is_linear_with_damping_outside_the_cap() {
        let n = Vec3::z();
        let v = Vec3::new(1e-3, 0.0, 0.0);
        let s = tangential_spring(&Vec3::new(1e-6, 0.0, 1e-7), &n, &v, 1e-3, 1e3, 5.0, 1.0);
        assert!(!s.sliding);
        assert!((s.history - Vec3::new(2e-6, 0.0, 0.0)).norm() < 1e-18);
        assert!((s.force - Vec3::new(-2e-3 - 5e-3, 0.0, 0.0)).norm() < 1e-15);
        assert!((spring_energy(1e3, &s.history) - 0.5 * 1e3 * 4e-12).abs() < 1e-24);
    }
}
