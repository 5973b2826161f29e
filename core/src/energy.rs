//! Energies of a world (§O): kinetic, rotational, elastic and
//! gravitational, the potential's reference point and the scale the
//! ledger's closure is measured against. The ledger itself is
//! [`crate::world::Ledger`]; its closure, against the energy at the start,
//! is `Stepper::closure` (module `step`).

use crate::contact::normal_force::{hertz_energy, hertz_stiffness};
use crate::world::World;

/// Reference point of gravitational potential energy: the container floor,
/// or the lowest particle bottom at the start (fixed by
/// `Stepper::prime` (module `step`) in `World::potential_zero_z`; before
/// that, the current lowest bottom).
pub fn potential_reference(world: &World) -> f64 {
    match (world.container, world.potential_zero_z) {
        (Some(c), _) => c.floor_z,
        (None, Some(z)) => z,
        (None, None) => lowest_bottom(world),
    }
}

/// Lowest particle bottom z − R, or 0 if higher, m.
pub fn lowest_bottom(world: &World) -> f64 {
    let p = &world.particles;
    (0..p.len())
        .map(|i| p.position[i].z - p.radius[i])
        .fold(f64::INFINITY, f64::min)
        .min(0.0)
}

/// Elastic energy of all contacts at the current positions, recomputed from
/// scratch (does not touch contact states), J.
pub fn elastic_energy(world: &World) -> f64 {
    let p = &world.particles;
    let mut e = 0.0;
    for [i, j] in world.neighbours.pairs.iter().map(|p| [p[0] as usize, p[1] as usize]) {
        let d = (p.position[i] - p.position[j]).norm();
        let h = p.radius[i] + p.radius[j] - d;
        if h > 0.0 {
            let r_star = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
            e += hertz_energy(hertz_stiffness(world.e_star(p.material[i], p.material[j]), r_star), h);
        }
    }
    for i in 0..p.len() {
        for wall in &world.walls {
            if let Some(c) = wall.touch(&p.position[i], p.radius[i], 0.0) {
                if c.overlap > 0.0 {
                    e += hertz_energy(
                        hertz_stiffness(world.e_star(p.material[i], wall.material), p.radius[i]),
                        c.overlap,
                    );
                }
            }
        }
    }
    e
}

/// Gravitational potential energy relative to [`potential_reference`], J.
pub fn potential_energy(world: &World) -> f64 {
    world.potential_energy() + world.gravity.z * potential_reference(world) * world.particles.mass.iter().sum::<f64>()
}

/// Kinetic + rotational + elastic + gravitational energy, J.
pub fn total_energy(world: &World) -> f64 {
    world.kinetic_energy() + world.rotational_energy() + elastic_energy(world) + potential_energy(world)
}

/// Scale for relative closure errors: the initial total energy measured
/// from the potential reference (and at least the kinetic energy), J.
pub fn energy_scale(world: &World) -> f64 {
    total_energy(world)
        .abs()
        .max(world.kinetic_energy() + world.rotational_energy())
        .max(f64::MIN_POSITIVE)
}
