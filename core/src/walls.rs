//! Walls (§G1): infinite planes, the inner wall of a vertical cylinder, and
//! pistons (planes that move at a prescribed velocity or are driven by a
//! controller outside the core).
//!
//! A wall is a body of infinite radius and infinite mass (paper: "un plano se
//! considera una partícula de radio infinito"): in a particle–wall contact
//! R* = R_i and m_ij = m_i, and E* is formed with the wall's material.

use crate::particles::Vec3;

/// Geometry of a wall.
#[derive(Debug, Clone, PartialEq)]
pub enum WallShape {
    /// Plane through `point` with unit `normal` pointing into the region
    /// where particles live.
    Plane { point: Vec3, normal: Vec3 },
    /// Inner surface of the vertical cylinder of radius `radius` whose axis
    /// passes through (`axis_x`, `axis_y`); particles live inside.
    Cylinder { axis_x: f64, axis_y: f64, radius: f64 },
}

/// A wall with its material and motion.
#[derive(Debug, Clone)]
pub struct Wall {
    /// Name given in the scene (e.g. "floor", "piston").
    pub name: String,
    pub shape: WallShape,
    /// Index of the wall's material in `World::materials`.
    pub material: u16,
    /// Velocity of a translating wall, m/s (zero for fixed walls).
    pub velocity: Vec3,
    /// Total force the particles exert on the wall at the last evaluation, N.
    pub force: Vec3,
    /// Sum of normal-force magnitudes on the wall at the last evaluation, N.
    pub normal_load: f64,
}

/// Where a sphere touches a wall.
#[derive(Debug, Clone, Copy)]
pub struct WallContact {
    /// Overlap h = R − distance, m (> 0 in contact).
    pub overlap: f64,
    /// Unit normal from the wall towards the particle centre.
    pub normal: Vec3,
}

impl Wall {
    /// Contact of a sphere (centre `x`, radius `r`) with this wall, if it is
    /// closer than `r + margin`.
    #[inline]
    pub fn touch(&self, x: &Vec3, r: f64, margin: f64) -> Option<WallContact> {
        match &self.shape {
            WallShape::Plane { point, normal } => {
                let d = (x - point).dot(normal);
                let h = r - d;
                (h > -margin).then_some(WallContact {
                    overlap: h,
                    normal: *normal,
                })
            }
            WallShape::Cylinder { axis_x, axis_y, radius } => {
                let (dx, dy) = (x.x - axis_x, x.y - axis_y);
                let rho = (dx * dx + dy * dy).sqrt();
                let h = rho + r - radius;
                if h <= -margin {
                    return None;
                }
                // On the axis the normal is undefined, but then h ≤ −margin
                // unless the particle is as wide as the cylinder.
                let normal = if rho > 0.0 {
                    Vec3::new(-dx / rho, -dy / rho, 0.0)
                } else {
                    Vec3::x()
                };
                Some(WallContact { overlap: h, normal })
            }
        }
    }

    /// Whether a sphere (centre `x`, radius `r`) certainly does not touch
    /// this wall: a test without square root, with a margin far above
    /// round-off, that [`Self::touch`] would confirm (an early out for the
    /// force stages; a sphere near the surface is left to [`Self::touch`]).
    #[inline]
    pub fn surely_apart(&self, x: &Vec3, r: f64) -> bool {
        match &self.shape {
            WallShape::Plane { .. } => false,
            WallShape::Cylinder { axis_x, axis_y, radius } => {
                let (dx, dy) = (x.x - axis_x, x.y - axis_y);
                let inner = radius - r;
                inner > 0.0 && dx * dx + dy * dy < inner * inner * (1.0 - 1e-9)
            }
        }
    }

    /// Signed distance of a point from the wall surface (positive inside).
    pub fn distance(&self, x: &Vec3) -> f64 {
        match &self.shape {
            WallShape::Plane { point, normal } => (x - point).dot(normal),
            WallShape::Cylinder { axis_x, axis_y, radius } => {
                radius - ((x.x - axis_x).powi(2) + (x.y - axis_y).powi(2)).sqrt()
            }
        }
    }

    /// Moves the wall by its velocity over `dt`.
    pub fn advance(&mut self, dt: f64) {
        if self.velocity == Vec3::zeros() {
            return;
        }
        match &mut self.shape {
            WallShape::Plane { point, .. } => *point += self.velocity * dt,
            WallShape::Cylinder { axis_x, axis_y, .. } => {
                *axis_x += self.velocity.x * dt;
                *axis_y += self.velocity.y * dt;
            }
        }
    }

    /// Area-normalising measure for pressures: plane height (z of its point).
    pub fn plane_point(&self) -> Option<(Vec3, Vec3)> {
        match &self.shape {
            WallShape::Plane { point, normal } => Some((*point, *normal)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_normal_points_to_axis() {
        let w = Wall {
            name: "side".into(),
            shape: WallShape::Cylinder {
                axis_x: 0.0,
                axis_y: 0.0,
                radius: 1.0,
            },
            material: 0,
            velocity: Vec3::zeros(),
            force: Vec3::zeros(),
            normal_load: 0.0,
        };
        let c = w.touch(&Vec3::new(0.95, 0.0, 3.0), 0.1, 0.0).unwrap();
        assert!((c.overlap - 0.05).abs() < 1e-12);
        assert!((c.normal - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!(w.touch(&Vec3::new(0.5, 0.0, 0.0), 0.1, 0.0).is_none());
    }
}
