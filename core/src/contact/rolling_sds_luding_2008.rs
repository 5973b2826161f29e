//! Spring–dashpot–slider (SDS) rolling resistance: Luding, Granular Matter
//! 10 (2008) 235, with the rolling velocity of Wang, Alonso-Marroquin & Guo,
//! Particuology 23 (2015) 49, in the form of LAMMPS `pair granular …
//! rolling sds k_roll gamma_roll mu_roll`
//! (`src/GRANULAR/gran_sub_mod_rolling.cpp`):
//!
//! v_roll = R* (ω_i − ω_j) × n̂,   ξ_roll ← ξ_roll + v_roll Δt,
//! F_roll = −k_roll ξ_roll − γ_roll v_roll,
//! if |F_roll| > μ_roll |F^n|:  F_roll ← μ_roll |F^n| F̂_roll,
//!                              ξ_roll ← −(F_roll + γ_roll v_roll)/k_roll,
//! τ_i = R* n̂ × F_roll,  τ_j = −τ_i,
//!
//! with R* = R_i against a wall and F^n the total normal force. F_roll is a
//! pseudo-force: it acts on neither body, only through its torque. Unlike
//! the cdt torque ([`super::rolling_cdt_ai_2011`]) it has a static state: a
//! grain at rest is held by the spring and does not creep. The history is
//! kept in the world frame and projected onto the current tangent plane, as
//! the Cundall–Strack spring's ([`super::cundall_strack_1979`]; LAMMPS
//! rotates it and keeps its length, which differs only where the normal
//! turns).

use super::geometry::Geometry;
use super::terms::{NormalForce, Rolling, RollingTerm};
use crate::particles::Vec3;

/// The SDS term of a composed law (`contact::terms`), the same for pairs
/// and walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sds {
    /// k_roll > 0, N/m.
    pub k_roll: f64,
    /// γ_roll ≥ 0, N s/m.
    pub gamma_roll: f64,
    /// μ_roll ≥ 0 (0: off).
    pub mu_roll: f64,
}

impl RollingTerm for Sds {
    fn active(&self) -> bool {
        self.mu_roll > 0.0
    }

    #[inline(always)]
    fn torque(&self, g: &Geometry, f: &NormalForce, history: &Vec3, advance: f64) -> Rolling {
        if self.mu_roll <= 0.0 {
            return Rolling::NONE;
        }
        let n = &g.normal;
        let r = g.reduced_radius;
        let v = r * g.spin().cross(n);
        let mut xi = history + v * advance;
        xi -= xi.dot(n) * n;
        let mut force = -self.k_roll * xi - self.gamma_roll * v;
        let cap = self.mu_roll * f.total().abs();
        let magnitude = force.norm();
        if magnitude > cap {
            if xi.norm() != 0.0 {
                force *= cap / magnitude;
                xi = -(force + self.gamma_roll * v) / self.k_roll;
            } else {
                force = Vec3::zeros();
            }
        }
        Rolling {
            torque: r * n.cross(&force),
            history: xi,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;

    fn rolling_on_a_floor(omega_y: f64) -> Geometry {
        let m = Material {
            youngs_modulus: 1e7,
            poisson_ratio: 0.3,
            density: 2500.0,
        };
        Geometry {
            normal: Vec3::z(),
            overlap: 1e-6,
            radius: [1e-2, 0.0],
            reduced_radius: 1e-2,
            reduced_mass: 1e-2,
            velocity: Vec3::new(omega_y * 1e-2, 0.0, 0.0),
            angular_velocity: [Vec3::new(0.0, omega_y, 0.0), Vec3::zeros()],
            effective_modulus: 5e6,
            share: [1.0, 0.0],
            materials: [m; 2],
            wall: true,
        }
    }

    #[test]
    fn opposes_the_roll_and_slides_at_its_cap() {
        let s = Sds {
            k_roll: 1e3,
            gamma_roll: 0.0,
            mu_roll: 0.1,
        };
        let f = NormalForce {
            elastic: 2.0,
            damping: 0.0,
        };
        let g = rolling_on_a_floor(10.0);
        // A long roll: the spring reaches its cap, torque −μ_roll |F^n| R* ŷ.
        let r = s.torque(&g, &f, &Vec3::zeros(), 1.0);
        assert!(
            (r.torque - Vec3::new(0.0, -0.1 * 2.0 * 1e-2, 0.0)).norm() < 1e-15,
            "{:?}",
            r.torque
        );
        assert!((s.k_roll * r.history.x - 0.2).abs() < 1e-12, "the spring holds the cap");
        // A short one: the spring is linear, −k ξ with ξ = v_roll Δt.
        let r = s.torque(&g, &f, &Vec3::zeros(), 1e-5);
        let xi = 10.0 * 1e-2 * 1e-5;
        assert!((r.history.x - xi).abs() < 1e-18);
        assert!((r.torque.y + 1e-2 * s.k_roll * xi).abs() < 1e-15);
        // At rest the spring alone holds its torque (no creep).
        let held = s.torque(&rolling_on_a_floor(0.0), &f, &r.history, 1e-5);
        assert_eq!(held.torque, r.torque);
    }
}
