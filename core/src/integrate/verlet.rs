//! Velocity Verlet (2nd order, symplectic):
//! kick dt/2 → drift dt → forces → kick dt/2 (the first two in one sweep,
//! [`super::kick_drift`]).
//!
//! The forces of one step's end serve the next step's first half-kick, so
//! the stick constraints see a kick of length dt after each evaluation.
//! [`steps`] runs several steps with the closing half-kick of each and the
//! first of the next in one sweep over the bodies: the same bits as
//! [`step`] called again and again, one pass over the particle arrays a step
//! fewer.

use crate::error::Result;
use crate::forces::Forces;
use crate::world::World;

/// One step of length `world.dt`; `forces` holds the forces at the start.
pub fn step(world: &mut World, forces: &mut Forces) -> Result<()> {
    let dt = world.dt;
    super::kick_drift(world, forces, 0.5 * dt, dt);
    forces.evaluate(world, dt)?;
    super::kick(world, forces, 0.5 * dt);
    Ok(())
}

/// `count` steps, as many calls of [`step`] would take them (the same
/// operations on each body, hence the same bits), but with each step's
/// closing half-kick and the next step's first half-kick in one sweep
/// ([`super::kicks_drift`]). `world.step` counts the steps as they complete,
/// so that an evaluation that fails leaves the world as [`step`] would.
pub fn steps(world: &mut World, forces: &mut Forces, count: u64) -> Result<()> {
    if count == 0 {
        return Ok(());
    }
    let dt = world.dt;
    super::kick_drift(world, forces, 0.5 * dt, dt);
    forces.evaluate(world, dt)?;
    for _ in 1..count {
        super::kicks_drift(world, forces, [0.5 * dt, 0.5 * dt], dt);
        world.step += 1;
        forces.evaluate(world, dt)?;
    }
    super::kick(world, forces, 0.5 * dt);
    world.step += 1;
    Ok(())
}
