//! Hertz normal force with restitution-based damping, as LIGGGHTS-PUBLIC
//! 3.8.0 `model hertz` (`src/normal_model_hertz.h`), and the composed
//! peer-compatible law `hertz_history` (SPEC §M9): this normal force, the
//! Cundall–Strack tangential spring with history
//! ([`super::cundall_strack_1979`], LIGGGHTS `tangential history`) and the
//! constant directional rolling torque ([`super::rolling_cdt_ai_2011`],
//! LIGGGHTS `rolling_friction cdt`).
//!
//! Normal force on i along n̂ (from j to i), overlap h, v_n = v_ij·n̂:
//!
//! F^n = k_n h − γ_n v_n,   k_n = (4/3) E* √(R* h),
//! γ_n = −2 √(5/6) β √(S_n m*),   S_n = 2 E* √(R* h),
//! β = ln e / √(ln²e + π²)   (β ≤ 0, so γ_n ≥ 0),
//!
//! i.e. γ_n = √5 |β| √(m* (4/3) E* √(R* h)). E* = 1/((1−ν_i²)/E_i + (1−ν_j²)/E_j)
//! from both materials (a wall has its own), R* = R_iR_j/(R_i+R_j) (R_i on a
//! wall), m* likewise (m_i on a wall). The elastic part equals the paper's
//! (4/3) E* √R* h^{3/2}; the damping grows as h^{1/4}, which gives a
//! restitution nearly independent of the impact speed (not exactly e: the
//! linear-spring value of β is used on a Hertz spring).
//!
//! `limitForce` (LIGGGHTS default **off**) clamps the total at F^n ≥ 0.
//! The Coulomb cap of the tangential spring uses |F^n| (damping included),
//! the cdt torque the elastic part k_n h only, as LIGGGHTS.
//!
//! Reference: C. Kloss et al., Prog. Comput. Fluid Dyn. 12 (2012) 140;
//! LIGGGHTS-PUBLIC 3.8.0 source; measured in `reference/CONVENTIONS.md`.

use super::cundall_strack_1979::{tangential_spring, Spring};
use super::normal_force::NormalForce;
use super::rolling_cdt_ai_2011::cdt_torque;
use super::state::ContactState;
use crate::particles::Vec3;

/// √(5/6), the factor LIGGGHTS writes as `sqrtFiveOverSix`.
pub const SQRT_FIVE_OVER_SIX: f64 = 0.912_870_929_175_276_9;

/// β = ln e / √(ln²e + π²) of a restitution coefficient e ∈ (0, 1] (β = 0 at e = 1).
#[inline]
pub fn beta_from_restitution(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// LIGGGHTS damping coefficient −2√(5/6) β √(S m*) for a stiffness S
/// (S_n = 2E*√(R*h) normal, S_t = 8G*√(R*h) tangential), kg/s.
#[inline(always)]
pub fn liggghts_damping(beta: f64, stiffness: f64, reduced_mass: f64) -> f64 {
    -2.0 * SQRT_FIVE_OVER_SIX * beta * (stiffness * reduced_mass).sqrt()
}

/// The LIGGGHTS Hertz normal force for overlap h > 0 and normal velocity
/// v_n (negative approaching). With `limit_force` the total is kept ≥ 0
/// (the damping part absorbs the clamp).
#[inline(always)]
pub fn liggghts_hertz_normal(
    effective_modulus: f64,
    reduced_radius: f64,
    reduced_mass: f64,
    beta: f64,
    overlap: f64,
    normal_velocity: f64,
    limit_force: bool,
) -> NormalForce {
    let a = (reduced_radius * overlap).sqrt();
    let kn = 4.0 / 3.0 * effective_modulus * a;
    let gamma_n = liggghts_damping(beta, 2.0 * effective_modulus * a, reduced_mass);
    let elastic = kn * overlap;
    let mut damping = -gamma_n * normal_velocity;
    if limit_force && elastic + damping < 0.0 {
        damping = -elastic;
    }
    NormalForce { elastic, damping }
}

/// Effective shear modulus G* = 1/(2(2−ν_i)(1+ν_i)/E_i + 2(2−ν_j)(1+ν_j)/E_j)
/// as LIGGGHTS (= E/(4(2−ν)(1+ν)) for one material), Pa.
#[inline]
pub fn liggghts_shear_modulus(e_i: f64, nu_i: f64, e_j: f64, nu_j: f64) -> f64 {
    1.0 / (2.0 * (2.0 - nu_i) * (1.0 + nu_i) / e_i + 2.0 * (2.0 - nu_j) * (1.0 + nu_j) / e_j)
}

/// Parameters of the peer-compatible law (scene `contact.law = "hertz_history"`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzHistory {
    /// Coefficient of normal restitution e ∈ (0, 1] (LIGGGHTS `coefficientRestitution`).
    pub restitution: f64,
    /// β = ln e/√(ln²e + π²), from `restitution`.
    pub beta: f64,
    /// Coulomb coefficient μ of particle–particle contacts.
    pub mu: f64,
    /// Coulomb coefficient μ of particle–wall contacts.
    pub mu_wall: f64,
    /// cdt rolling coefficient μr of particle–particle contacts.
    pub mu_r: f64,
    /// cdt rolling coefficient μr of particle–wall contacts.
    pub mu_r_wall: f64,
    /// LIGGGHTS `tangential_damping` (default on): −γ_t v_t added while the spring sticks.
    pub tangential_damping: bool,
    /// LIGGGHTS `limitForce` (default off): total normal force ≥ 0.
    pub limit_force: bool,
}

/// The tangential and rolling terms of one contact at one evaluation.
#[derive(Debug, Clone, Copy)]
pub struct HistoryPart {
    /// Tangential force on i (spring, capped, plus damping), N.
    pub force: Vec3,
    /// The damping part of `force`, N.
    pub damping: Vec3,
    /// The new spring displacement ξ, world frame, m.
    pub history: Vec3,
    /// cdt rolling torque on i (−on j), N m.
    pub rolling_torque: Vec3,
    pub state: ContactState,
}

/// Kinematics of one contact for the tangential terms.
#[derive(Debug, Clone, Copy)]
pub struct HistoryInput {
    pub normal: Vec3,
    /// Total normal force F^n (elastic + damping), N.
    pub normal_force: f64,
    /// Elastic normal force k_n h, N.
    pub elastic_force: f64,
    /// Spring displacement ξ stored at the last evaluation (world frame), m.
    pub history: Vec3,
    /// Contact-point relative velocity in the tangent plane, m/s.
    pub slip: Vec3,
    /// ω_i − ω_j (ω_i on a wall), rad/s.
    pub spin: Vec3,
    /// Time since the last evaluation (0: do not advance the history, as
    /// LIGGGHTS at set-up), s.
    pub advance: f64,
    /// k_t = 8 G* √(R* h), N/m.
    pub tangential_stiffness: f64,
    /// m* (m_i on a wall), kg.
    pub reduced_mass: f64,
    /// R* (R_i on a wall): the cdt lever, m.
    pub reduced_radius: f64,
    /// μ and μr of this contact.
    pub mu: f64,
    pub mu_r: f64,
}

impl HertzHistory {
    /// A law with LIGGGHTS defaults (tangential damping on, no force limit).
    pub fn new(restitution: f64, mu: f64, mu_r: f64) -> Self {
        HertzHistory {
            restitution,
            beta: beta_from_restitution(restitution),
            mu,
            mu_wall: mu,
            mu_r,
            mu_r_wall: mu_r,
            tangential_damping: true,
            limit_force: false,
        }
    }

    /// The normal force and elastic energy (2/5) k_n h² of a contact.
    #[inline(always)]
    pub fn normal(
        &self,
        effective_modulus: f64,
        reduced_radius: f64,
        reduced_mass: f64,
        overlap: f64,
        normal_velocity: f64,
    ) -> (NormalForce, f64) {
        let f = liggghts_hertz_normal(
            effective_modulus,
            reduced_radius,
            reduced_mass,
            self.beta,
            overlap,
            normal_velocity,
            self.limit_force,
        );
        (f, 0.4 * f.elastic * overlap)
    }

    /// Whether any contact can have a tangential force.
    pub fn has_friction(&self) -> bool {
        self.mu > 0.0 || self.mu_wall > 0.0
    }

    /// Whether any contact can have a rolling torque.
    pub fn has_rolling(&self) -> bool {
        self.mu_r > 0.0 || self.mu_r_wall > 0.0
    }

    /// Tangential spring with history and Coulomb cap, tangential damping,
    /// and the cdt rolling torque.
    #[inline(always)]
    pub fn tangential(&self, t: &HistoryInput) -> HistoryPart {
        let (force, damping, history, state) = if t.mu > 0.0 {
            let gamma_t = if self.tangential_damping {
                liggghts_damping(self.beta, t.tangential_stiffness, t.reduced_mass)
            } else {
                0.0
            };
            let Spring {
                force,
                damping,
                history,
                sliding,
            } = tangential_spring(
                &t.history,
                &t.normal,
                &t.slip,
                t.advance,
                t.tangential_stiffness,
                gamma_t,
                t.mu * t.normal_force.abs(),
            );
            let state = if sliding {
                ContactState::Sliding
            } else {
                ContactState::Static
            };
            (force, damping, history, state)
        } else {
            (Vec3::zeros(), Vec3::zeros(), Vec3::zeros(), ContactState::Sliding)
        };
        let rolling_torque = if t.mu_r > 0.0 {
            cdt_torque(t.mu_r, t.elastic_force, t.reduced_radius, &t.spin, &t.normal)
        } else {
            Vec3::zeros()
        };
        HistoryPart {
            force,
            damping,
            history,
            rolling_torque,
            state,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_of_half_and_one() {
        assert_eq!(beta_from_restitution(1.0), 0.0);
        // √5 |β(0.5)| = 0.48177 (reference/settle_cylinder/README.md).
        let b = beta_from_restitution(0.5);
        assert!((5f64.sqrt() * b.abs() - 0.48177).abs() < 1e-5, "{b}");
    }

    #[test]
    fn damping_is_the_documented_equivalent_form() {
        // γ_n = −2√(5/6)β√(S_n m*) = √5|β|√(m* 4/3 E*√(R*h)).
        let (e, r, m, h, beta): (f64, f64, f64, f64, f64) = (5.3e8, 1e-3, 1.05e-5, 1e-6, beta_from_restitution(0.3));
        let a = (r * h).sqrt();
        let g1 = liggghts_damping(beta, 2.0 * e * a, m);
        let g2 = 5f64.sqrt() * beta.abs() * (m * 4.0 / 3.0 * e * a).sqrt();
        assert!((g1 - g2).abs() < 1e-12 * g2);
    }

    #[test]
    fn elastic_part_is_the_paper_hertz_force() {
        let (e, r, h) = (5.3e8, 1e-3, 2e-6);
        let f = liggghts_hertz_normal(e, r, 1e-5, 0.0, h, 0.0, false);
        let k = 4.0 / 3.0 * e * r.sqrt();
        assert!((f.elastic - k * h.powf(1.5)).abs() < 1e-12 * f.elastic);
        assert_eq!(f.damping, 0.0);
    }

    #[test]
    fn limit_force_keeps_the_total_non_negative() {
        let b = beta_from_restitution(0.1);
        let f = liggghts_hertz_normal(1e7, 1e-3, 1e-3, b, 1e-7, 5.0, true);
        assert_eq!(f.total(), 0.0);
        let g = liggghts_hertz_normal(1e7, 1e-3, 1e-3, b, 1e-7, 5.0, false);
        assert!(g.total() < 0.0);
    }

    #[test]
    fn shear_modulus_of_one_material() {
        let g = liggghts_shear_modulus(1e9, 0.25, 1e9, 0.25);
        assert!((8.0 * g - 9.142857142857143e8).abs() < 1.0);
    }
}
