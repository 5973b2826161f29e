//! The [`Geometry`] of a touching contact, built from the world: for a pair
//! of spheres and for a sphere against a wall. The only place where pairs
//! and walls differ for a law composed of terms (`contact::terms`).

use crate::contact::geometry::Geometry;
use crate::world::World;

/// Pair (i, j), if the spheres overlap.
#[inline(always)]
pub(super) fn pair(w: &World, i: usize, j: usize) -> Option<Geometry> {
    let p = &w.particles;
    let d = p.position[i] - p.position[j];
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let reach = ri + rj;
    let dist2 = d.norm_squared();
    if dist2 >= reach * reach {
        return None;
    }
    let dist = dist2.sqrt();
    let (a, b) = (p.material[i], p.material[j]);
    let (mi, mj) = (p.mass[i], p.mass[j]);
    Some(Geometry {
        normal: d / dist,
        overlap: reach - dist,
        radius: [ri, rj],
        reduced_radius: ri * rj / reach,
        reduced_mass: mi * mj / (mi + mj),
        velocity: p.velocity[i] - p.velocity[j],
        angular_velocity: [p.angular_velocity[i], p.angular_velocity[j]],
        effective_modulus: w.e_star(a, b),
        share: [w.indentation_share(a, b), w.indentation_share(b, a)],
        materials: [w.materials[a as usize], w.materials[b as usize]],
        wall: false,
    })
}

/// Particle i against wall `wi`, if they overlap: the wall a body of
/// infinite radius and mass that does not turn.
#[inline(always)]
pub(super) fn wall(w: &World, i: usize, wi: usize) -> Option<Geometry> {
    let p = &w.particles;
    let wall = &w.walls[wi];
    let c = wall.touch(&p.position[i], p.radius[i], 0.0)?;
    if c.overlap <= 0.0 {
        return None;
    }
    let a = p.material[i];
    Some(Geometry {
        normal: c.normal,
        overlap: c.overlap,
        radius: [p.radius[i], 0.0],
        reduced_radius: p.radius[i],
        reduced_mass: p.mass[i],
        velocity: p.velocity[i] - wall.velocity,
        angular_velocity: [p.angular_velocity[i], crate::particles::Vec3::zeros()],
        effective_modulus: w.e_star(a, wall.material),
        share: [1.0, 0.0],
        materials: [w.materials[a as usize], w.materials[wall.material as usize]],
        wall: true,
    })
}
