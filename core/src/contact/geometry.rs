//! The geometry and kinematics of one touching contact, the same record for
//! a pair of spheres and for a sphere against a wall: a wall is a body of
//! infinite radius and mass that moves with its prescribed velocity and
//! does not turn, so that R* = R_i, m* = m_i, ω_j = 0 and R_j enters no
//! lever (`material.rs`). Every term of a composed law
//! ([`super::terms`]) reads its contact through this record alone, so a
//! term is written once for pairs and walls. The force pipeline builds it
//! from the world (`forces/geometry.rs`).

use crate::material::Material;
use crate::particles::Vec3;

/// One touching contact (overlap h > 0) between body i and body j or a wall.
#[derive(Debug, Clone, Copy)]
pub struct Geometry {
    /// Unit normal n̂ from j (or the wall) to i.
    pub normal: Vec3,
    /// Overlap h > 0, m.
    pub overlap: f64,
    /// R_i and R_j (0 for a wall), m.
    pub radius: [f64; 2],
    /// R* = R_i R_j/(R_i + R_j) (R_i against a wall), m.
    pub reduced_radius: f64,
    /// m* = m_i m_j/(m_i + m_j) (m_i against a wall), kg.
    pub reduced_mass: f64,
    /// v_i − v_j (v_i minus the wall's velocity), m/s.
    pub velocity: Vec3,
    /// ω_i and ω_j (zero for a wall), rad/s.
    pub angular_velocity: [Vec3; 2],
    /// E* of the two materials, Pa.
    pub effective_modulus: f64,
    /// The shares s_ij, s_ji of the overlap taken by i and by j (1 and 0
    /// against a wall, which does not deform).
    pub share: [f64; 2],
    /// The materials of i and of j (or the wall).
    pub materials: [Material; 2],
    /// j is a wall.
    pub wall: bool,
}

impl Geometry {
    /// v_n = (v_i − v_j)·n̂ (negative while approaching), m/s.
    #[inline(always)]
    pub fn normal_velocity(&self) -> f64 {
        self.velocity.dot(&self.normal)
    }

    /// ω_i − ω_j, rad/s.
    #[inline(always)]
    pub fn spin(&self) -> Vec3 {
        self.angular_velocity[0] - self.angular_velocity[1]
    }

    /// The relative velocity of the two bodies' points at the contact, in
    /// the tangent plane, with levers `lever` = [R'_i, R'_j] from each
    /// centre to the contact point: v_i − v_j − (R'_i ω_i + R'_j ω_j) × n̂,
    /// projected (against a wall only i turns).
    #[inline(always)]
    pub fn slip(&self, lever: [f64; 2]) -> Vec3 {
        let n = &self.normal;
        let [wi, wj] = &self.angular_velocity;
        let v = if self.wall {
            self.velocity - lever[0] * wi.cross(n)
        } else {
            self.velocity - (lever[0] * wi + lever[1] * wj).cross(n)
        };
        v - v.dot(n) * n
    }
}
