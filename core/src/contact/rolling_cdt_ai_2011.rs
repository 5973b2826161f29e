//! Constant directional torque (CDT) rolling resistance, model A of Ai,
//! Chen, Rotter & Ooi, Powder Technol. 206 (2011) 269, in the form of
//! LIGGGHTS-PUBLIC 3.8.0 `rolling_friction cdt` (`src/rolling_model_cdt.h`):
//!
//! τ_i = −μr R* k_n h ω̂_rel, then its normal (twisting) component removed;
//! τ_j = −τ_i,
//!
//! with ω_rel = ω_i − ω_j (ω_i on a wall), R* = R_iR_j/(R_i+R_j) (R_i on a
//! wall) and k_n h the *elastic* normal force only. It acts whenever
//! ω_rel ≠ 0, also while the contact slides, and has no static state: at
//! rest it flips sign every step and the grain creeps (LIGGGHTS does the
//! same; compare with the paper's eqs. 5–6, [`super::rolling_friction`],
//! which stop the roll).

use super::geometry::Geometry;
use super::terms::{NormalForce, Rolling, RollingTerm};
use crate::particles::Vec3;

/// The cdt term of a composed law (`contact::terms`), lever R*.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cdt {
    /// μr of particle–particle contacts (0: off).
    pub mu_r: f64,
    /// μr of particle–wall contacts.
    pub mu_r_wall: f64,
}

impl RollingTerm for Cdt {
    fn active(&self) -> bool {
        self.mu_r > 0.0 || self.mu_r_wall > 0.0
    }

    #[inline(always)]
    fn torque(&self, g: &Geometry, f: &NormalForce, _: &Vec3, _: f64) -> Rolling {
        let mu_r = if g.wall { self.mu_r_wall } else { self.mu_r };
        if mu_r > 0.0 {
            Rolling {
                torque: cdt_torque(mu_r, f.elastic, g.reduced_radius, &g.spin(), &g.normal),
                history: Vec3::zeros(),
            }
        } else {
            Rolling::NONE
        }
    }
}

/// The cdt torque on i, N m.
#[inline]
pub fn cdt_torque(mu_r: f64, elastic_force: f64, lever: f64, spin: &Vec3, normal: &Vec3) -> Vec3 {
    let w = spin.norm();
    if w <= 0.0 {
        return Vec3::zeros();
    }
    let t = spin * (-mu_r * elastic_force * lever / w);
    t - t.dot(normal) * normal
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opposes_the_roll_with_constant_magnitude() {
        let n = Vec3::z();
        let t = cdt_torque(0.05, 2.0, 1e-3, &Vec3::new(0.0, -600.0, 0.0), &n);
        assert!((t - Vec3::new(0.0, 1e-4, 0.0)).norm() < 1e-18);
        let u = cdt_torque(0.05, 2.0, 1e-3, &Vec3::new(0.0, -1e-9, 0.0), &n);
        assert_eq!(t, u);
        // The twisting part is removed.
        let s = cdt_torque(0.05, 2.0, 1e-3, &Vec3::new(3.0, 0.0, 4.0), &n);
        assert_eq!(s.z, 0.0);
        assert!((s.x + 0.05 * 2.0 * 1e-3 * 0.6).abs() < 1e-18);
    }
}
