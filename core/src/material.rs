//! Materials and the reduced quantities of a contact (paper, eq. 1).
//!
//! V = E/(1 − ν²) is the paper's "stiffness coefficient"; the effective
//! modulus of a contact is E* = V_i V_j/(V_i + V_j), the reduced radius
//! R* = R_i R_j/(R_i + R_j) and the reduced mass m_ij = m_i m_j/(m_i + m_j).
//! A wall is a body of infinite radius and mass: R* = R_i, m_ij = m_i, and
//! E* is formed with the wall's own (E, ν).

use serde::{Deserialize, Serialize};

/// An isotropic elastic material.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Young's modulus E, Pa (> 0).
    pub youngs_modulus: f64,
    /// Poisson's ratio ν, dimensionless, in (−1, 0.5).
    pub poisson_ratio: f64,
    /// Density ρ, kg/m³ (> 0). Ignored for walls.
    pub density: f64,
}

impl Material {
    /// The paper's stiffness coefficient V = E/(1 − ν²), Pa.
    pub fn stiffness_coefficient(&self) -> f64 {
        self.youngs_modulus / (1.0 - self.poisson_ratio * self.poisson_ratio)
    }

    /// Shear modulus G = E/(2(1 + ν)), Pa.
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Rayleigh time T_R = π R √(ρ/G)/(0.1631 ν + 0.8766) of a sphere of
    /// radius `radius` (§I3), s.
    pub fn rayleigh_time(&self, radius: f64) -> f64 {
        std::f64::consts::PI * radius * (self.density / self.shear_modulus()).sqrt()
            / (0.1631 * self.poisson_ratio + 0.8766)
    }
}

/// Effective modulus E* = V_i V_j/(V_i + V_j) (paper, eq. 1), Pa.
#[inline]
pub fn effective_modulus(a: &Material, b: &Material) -> f64 {
    let (vi, vj) = (a.stiffness_coefficient(), b.stiffness_coefficient());
    vi * vj / (vi + vj)
}

/// The part of a contact's overlap h taken by body `a` against body `b`:
/// each body's indentation is in proportion to its compliance 1/V
/// (V = E/(1 − ν²)), so a's is h V_b/(V_a + V_b); ½ for like materials.
/// The lever arms R_a − share_ab h and R_b − share_ba h then reach the same
/// contact point, and tangential forces conserve angular momentum.
#[inline]
pub fn indentation_share(a: &Material, b: &Material) -> f64 {
    let (va, vb) = (a.stiffness_coefficient(), b.stiffness_coefficient());
    vb / (va + vb)
}

/// Reduced radius R* = R_i R_j/(R_i + R_j), m.
#[inline]
pub fn reduced(a: f64, b: f64) -> f64 {
    a * b / (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effective_modulus_of_identical_materials_is_half_v() {
        let m = Material {
            youngs_modulus: 1e9,
            poisson_ratio: 0.25,
            density: 2500.0,
        };
        let v = 1e9 / (1.0 - 0.0625);
        assert!((effective_modulus(&m, &m) - v / 2.0).abs() < 1e-6 * v);
    }
}
