//! The [`Geometry`] of a touching contact, built from the world: for a pair
//! of spheres and for a sphere against a wall. The only place where pairs
//! and walls differ for a law composed of terms (`contact::terms`).

use crate::contact::geometry::Geometry;
use crate::particles::Vec3;
use crate::world::World;

/// Pair (i, j), if the spheres overlap.
#[inline(always)]
pub(super) fn pair(w: &World, i: usize, j: usize) -> Option<Geometry> {
    let p = &w.particles;
    let d = p.position[i] - p.position[j];
    let reach = p.radius[i] + p.radius[j];
    let dist2 = d.norm_squared();
    if dist2 >= reach * reach {
        return None;
    }
    let dist = dist2.sqrt();
    Some(pair_at(w, i, j, d / dist, reach - dist))
}

/// Touching pair (i, j) with its unit normal and overlap already known (a
/// record of this evaluation's normal pass).
#[inline(always)]
pub(super) fn pair_at(w: &World, i: usize, j: usize, normal: Vec3, overlap: f64) -> Geometry {
    let p = &w.particles;
    let (ri, rj) = (p.radius[i], p.radius[j]);
    let (a, b) = (p.material[i], p.material[j]);
    let (mi, mj) = (p.mass[i], p.mass[j]);
    Geometry {
        normal,
        overlap,
        radius: [ri, rj],
        reduced_radius: ri * rj / (ri + rj),
        reduced_mass: mi * mj / (mi + mj),
        velocity: p.velocity[i] - p.velocity[j],
        angular_velocity: [p.angular_velocity[i], p.angular_velocity[j]],
        effective_modulus: w.e_star(a, b),
        share: [w.indentation_share(a, b), w.indentation_share(b, a)],
        materials: [w.materials[a as usize], w.materials[b as usize]],
        wall: false,
    }
}

/// Particle i against wall `wi`, if they overlap: the wall a body of
/// infinite radius and mass that does not turn.
#[inline(always)]
pub(super) fn wall(w: &World, i: usize, wi: usize) -> Option<Geometry> {
    let p = &w.particles;
    let wall = &w.walls[wi];
    let c = wall.touch(&p.position[i], p.radius[i], 0.0)?;
    (c.overlap > 0.0).then(|| wall_at(w, i, wi, c.normal, c.overlap))
}

/// Particle i touching wall `wi`, with its unit normal and overlap already
/// known (a record of this evaluation's normal pass).
#[inline(always)]
pub(super) fn wall_at(w: &World, i: usize, wi: usize, normal: Vec3, overlap: f64) -> Geometry {
    let p = &w.particles;
    let wall = &w.walls[wi];
    let a = p.material[i];
    Geometry {
        normal,
        overlap,
        radius: [p.radius[i], 0.0],
        reduced_radius: p.radius[i],
        reduced_mass: p.mass[i],
        velocity: p.velocity[i] - wall.velocity,
        angular_velocity: [p.angular_velocity[i], Vec3::zeros()],
        effective_modulus: w.e_star(a, wall.material),
        share: [1.0, 0.0],
        materials: [w.materials[a as usize], w.materials[wall.material as usize]],
        wall: true,
    }
}
