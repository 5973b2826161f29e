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

use super::cundall_strack_1979::CundallStrack;
use super::geometry::Geometry;
use super::rolling_cdt_ai_2011::Cdt;
use super::terms::{NormalTerm, Terms};

pub use super::cundall_strack_1979::liggghts_shear_modulus;
pub use super::normal_force::NormalForce;
pub use super::restitution_damping::{beta_from_restitution, liggghts_damping, SQRT_FIVE_OVER_SIX};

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

/// LIGGGHTS' Hertz normal force as the normal term of a composed law
/// (`contact::terms`), with LIGGGHTS' contact point: levers R − h/2 (`cri`,
/// `crj`; R_i − h/2 against a wall).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiggghtsHertz {
    /// β of the normal damping ([`beta_from_restitution`]).
    pub beta: f64,
    /// `limitForce`: total normal force ≥ 0.
    pub limit_force: bool,
}

impl NormalTerm for LiggghtsHertz {
    #[inline(always)]
    fn force(&self, g: &Geometry) -> (NormalForce, f64) {
        let f = liggghts_hertz_normal(
            g.effective_modulus,
            g.reduced_radius,
            g.reduced_mass,
            self.beta,
            g.overlap,
            g.normal_velocity(),
            self.limit_force,
        );
        (f, 0.4 * f.elastic * g.overlap)
    }

    #[inline(always)]
    fn levers(&self, g: &Geometry) -> [f64; 2] {
        let h = g.overlap;
        [g.radius[0] - 0.5 * h, if g.wall { 0.0 } else { g.radius[1] - 0.5 * h }]
    }
}

/// `hertz_history` as a combination of terms.
pub type HertzHistoryTerms = Terms<LiggghtsHertz, CundallStrack, Cdt>;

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

    /// The law as its terms: LIGGGHTS' Hertz force, the Cundall–Strack
    /// spring (damped with the normal β when `tangential_damping`) and the
    /// cdt torque.
    pub fn terms(&self) -> HertzHistoryTerms {
        Terms {
            normal: LiggghtsHertz {
                beta: self.beta,
                limit_force: self.limit_force,
            },
            tangential: CundallStrack {
                mu: self.mu,
                mu_wall: self.mu_wall,
                damping_beta: self.tangential_damping.then_some(self.beta),
            },
            rolling: Cdt {
                mu_r: self.mu_r,
                mu_r_wall: self.mu_r_wall,
            },
        }
    }

    /// Whether any contact can have a tangential force.
    pub fn has_friction(&self) -> bool {
        self.mu > 0.0 || self.mu_wall > 0.0
    }

    /// Whether any contact can have a rolling torque.
    pub fn has_rolling(&self) -> bool {
        self.mu_r > 0.0 || self.mu_r_wall > 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
