//! Static friction (paper, eq. 7) and the tangential load of a contact.
//!
//! f^t = −F^t  if |F^t| < μs |F^n|,   (7)
//!
//! where F^t is "the tangential load on the contact": the tangential force
//! that keeps the contact from slipping. For one sphere on a plane it is the
//! tangential part of the other forces (gravity on an incline); for a
//! contact between two moving grains we generalise it to the force F (and,
//! with rolling resistance, the moment M) that keeps the two bodies from
//! slipping (and rolling) relative to each other, given every other load on
//! the two bodies:
//!
//! slip rate  ṡ = ṡ0 + k_F F + c n̂×M,
//! roll rate  ṙ = ṙ0 − c n̂×F + k_M M,
//!
//! k_F = 1/m_i + 1/m_j + R'_i²/I_i + R'_j²/I_j,  k_M = 1/I_i + 1/I_j,
//! c = R'_i/I_i − R'_j/I_j (a wall has 1/m = 1/I = 0), with ṡ0, ṙ0 the
//! relative accelerations without this contact's tangential force. Asking
//! ṡ = −s/τ and ṙ = −r/τ (remove any residual slip s and roll r over the
//! kick τ that follows the force evaluation) gives the closed solution
//! F = (k_M b_s − c n̂×b_r)/D, M = (k_F b_r + c n̂×b_s)/D, D = k_F k_M − c² > 0,
//! with b_s = −ṡ0 − s/τ, b_r = −ṙ0 − r/τ.
//!
//! Many contacts on one grain are solved together by mass splitting (Tonge,
//! Benevolenskiy & Tamaddon, 2012): each contact sees its bodies' inverse
//! masses multiplied by their numbers of contacts, so that k contacts
//! holding one load share it instead of each cancelling all of it. For a
//! single contact this is exact.

use crate::particles::Vec3;

/// The inverse-mass couplings of one contact's tangential constraint.
#[derive(Debug, Clone, Copy)]
pub struct TangentialCompliance {
    /// k_F, 1/kg: slip acceleration per unit tangential force.
    pub k_force: f64,
    /// k_M, 1/(kg m²): roll acceleration per unit moment.
    pub k_moment: f64,
    /// c, 1/(kg m): coupling of force and moment through the lever arms.
    pub coupling: f64,
}

impl TangentialCompliance {
    /// From the (split) inverse masses and inertias of i and j and their lever
    /// arms R'_i, R'_j. Pass 0 for the inverse masses of a wall.
    #[inline]
    pub fn new(inv_m_i: f64, inv_i_i: f64, lever_i: f64, inv_m_j: f64, inv_i_j: f64, lever_j: f64) -> Self {
        TangentialCompliance {
            k_force: inv_m_i + inv_m_j + lever_i * lever_i * inv_i_i + lever_j * lever_j * inv_i_j,
            k_moment: inv_i_i + inv_i_j,
            coupling: lever_i * inv_i_i - lever_j * inv_i_j,
        }
    }

    /// The force and moment on i that bring the slip and roll rates to
    /// `b_slip` and `b_roll` (tangential vectors).
    #[inline]
    pub fn stick(&self, normal: &Vec3, b_slip: &Vec3, b_roll: &Vec3) -> (Vec3, Vec3) {
        let d = self.k_force * self.k_moment - self.coupling * self.coupling;
        let force = (self.k_moment * b_slip - self.coupling * normal.cross(b_roll)) / d;
        let moment = (self.k_force * b_roll + self.coupling * normal.cross(b_slip)) / d;
        (force, moment)
    }

    /// The force on i that brings the slip rate to `b_slip` when the moment
    /// `moment` is imposed (rolling state).
    #[inline]
    pub fn stick_force_given_moment(&self, normal: &Vec3, b_slip: &Vec3, moment: &Vec3) -> Vec3 {
        (b_slip - self.coupling * normal.cross(moment)) / self.k_force
    }

    /// The moment on i that brings the roll rate to `b_roll` when the force
    /// `force` is imposed (sliding state).
    #[inline]
    pub fn stick_moment_given_force(&self, normal: &Vec3, b_roll: &Vec3, force: &Vec3) -> Vec3 {
        if self.k_moment == 0.0 {
            return Vec3::zeros();
        }
        (b_roll + self.coupling * normal.cross(force)) / self.k_moment
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sphere on a plane, load along x: the static force is −m·load and the
    /// moment cancels the friction torque, −R' m a (ŷ).
    #[test]
    fn sphere_on_plane_static_load() {
        let (m, r) = (2.0, 0.1);
        let inertia = 0.4 * m * r * r;
        let c = TangentialCompliance::new(1.0 / m, 1.0 / inertia, r, 0.0, 0.0, 0.0);
        let n = Vec3::z();
        let load = 3.0;
        let (f, mo) = c.stick(&n, &Vec3::new(-load, 0.0, 0.0), &Vec3::zeros());
        assert!((f - Vec3::new(-m * load, 0.0, 0.0)).norm() < 1e-12);
        assert!((mo - Vec3::new(0.0, -r * m * load, 0.0)).norm() < 1e-12);
    }

    /// The solution satisfies both rate equations for two unequal grains.
    #[test]
    fn stick_solves_the_coupled_equations() {
        let c = TangentialCompliance::new(1.0 / 2.0, 1.0 / 0.01, 0.09, 1.0 / 5.0, 1.0 / 0.2, 0.2);
        let n = Vec3::new(0.0, 0.6, 0.8);
        let bs = Vec3::new(1.0, 0.8, -0.6);
        let br = Vec3::new(0.0, -0.8, 0.6) * 2.0;
        let (f, m) = c.stick(&n, &bs, &br);
        let s = c.k_force * f + c.coupling * n.cross(&m);
        let r = -c.coupling * n.cross(&f) + c.k_moment * m;
        assert!((s - bs).norm() < 1e-12 * bs.norm(), "{s} vs {bs}");
        assert!((r - br).norm() < 1e-12 * br.norm(), "{r} vs {br}");
    }
}
