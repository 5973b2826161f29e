//! Velocity Verlet (2nd order, symplectic):
//! kick dt/2 → drift dt → forces → kick dt/2 (the first two in one sweep,
//! [`super::kick_drift`]).
//!
//! The forces of one step's end serve the next step's first half-kick, so
//! the stick constraints see a kick of length dt after each evaluation.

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
