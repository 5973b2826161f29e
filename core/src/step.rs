//! One step of the simulation, reading like the algorithm:
//! neighbours → contacts → forces → integrate → walls → observe.
//!
//! Neighbours, contacts and forces are the force stage
//! ([`crate::forces::Forces::evaluate`], called by the integrator at each of
//! its stages); walls move inside the integrator's drifts; the stepper adds
//! the checks of §S (non-finite state, energy growth, particles leaving).

use crate::error::Result;
use crate::forces::{instability, Forces};
use crate::integrate::{pefrl, verlet};
use crate::world::{Integrator, World};

/// How often (in steps) the O(N) stability checks run.
const CHECK_EVERY: u64 = 50;

/// Scratch buffers and bookkeeping of a run; the state itself is the World's.
#[derive(Debug, Default, Clone)]
pub struct Stepper {
    pub forces: Forces,
    primed: bool,
    /// Total energy at the start, J (for the ledger's closure).
    pub initial_energy: f64,
    /// Energy scale of the run for relative closure errors, J.
    pub energy_scale: f64,
}

impl Stepper {
    pub fn new() -> Self {
        Self::default()
    }

    /// Evaluates the initial forces and records the initial energy.
    pub fn prime(&mut self, world: &mut World) -> Result<()> {
        self.forces.evaluate(world, world.dt)?;
        if world.container.is_none() && world.potential_zero_z.is_none() {
            world.potential_zero_z = Some(crate::energy::lowest_bottom(world));
        }
        let e = crate::energy::total_energy(world);
        self.initial_energy = e;
        self.energy_scale = crate::energy::energy_scale(world);
        self.primed = true;
        Ok(())
    }

    /// Advances the world by one step of `world.dt`.
    pub fn step(&mut self, world: &mut World) -> Result<()> {
        if !self.primed {
            self.prime(world)?;
        }
        match world.integrator {
            Integrator::Verlet => verlet::step(world, &mut self.forces)?,
            Integrator::Pefrl => pefrl::step(world, &mut self.forces)?,
        }
        world.step += 1;
        if world.step.is_multiple_of(CHECK_EVERY) {
            self.check(world)?;
        }
        Ok(())
    }

    /// Advances the world by `count` steps of `world.dt`: the same bits and
    /// the same checks as `count` calls of [`Stepper::step`], in fewer passes
    /// over the particles where the integrator allows (velocity Verlet:
    /// [`verlet::steps`]; with the ledger, whose work a kick books in the
    /// same order either way, the fewer passes over the contacts' ledger).
    /// For runs that do nothing to the world between the steps.
    pub fn steps(&mut self, world: &mut World, count: u64) -> Result<()> {
        if !self.primed {
            self.prime(world)?;
        }
        if world.integrator != Integrator::Verlet {
            for _ in 0..count {
                self.step(world)?;
            }
            return Ok(());
        }
        let mut left = count;
        while left > 0 {
            // Up to the next check, which needs the whole step's velocities.
            let run = left.min(CHECK_EVERY - world.step % CHECK_EVERY);
            verlet::steps(world, &mut self.forces, run)?;
            left -= run;
            if world.step.is_multiple_of(CHECK_EVERY) {
                self.check(world)?;
            }
        }
        Ok(())
    }

    /// [`Self::steps`], with the per-contact records (`Forces::pair`,
    /// `Forces::wall`, which observers read) built at the last step only:
    /// the steps between two observations take the fused stage's SIMD
    /// passes, which keep none, with the same bits
    /// (tests/fused_force_stage.rs). The records are on again after it.
    pub fn steps_to_observation(&mut self, world: &mut World, count: u64) -> Result<()> {
        if count > 1 {
            self.forces.path.records = false;
            let between = self.steps(world, count - 1);
            self.forces.path.records = true;
            between?;
        }
        self.steps(world, count.min(1))
    }

    /// The ledger's closure error E(t) + dissipated − wall work − E(0), J.
    pub fn closure(&self, world: &World) -> f64 {
        self.closure_with(world, crate::energy::elastic_energy(world))
    }

    /// [`Self::closure`] with the contacts' elastic energy given, J.
    fn closure_with(&self, world: &World, elastic: f64) -> f64 {
        world.kinetic_energy()
            + world.rotational_energy()
            + elastic
            + crate::energy::potential_energy(world)
            + world.ledger.dissipated()
            - world.ledger.wall_work
            - self.initial_energy
    }

    /// §S: stop on non-finite state, energy growth beyond the ledger, or a
    /// particle that left its container.
    pub fn check(&self, world: &World) -> Result<()> {
        let p = &world.particles;
        for i in 0..p.len() {
            if !(p.position[i].iter().all(|x| x.is_finite()) && p.velocity[i].iter().all(|x| x.is_finite())) {
                return Err(instability(world, i, "position or velocity is not finite".into()));
            }
            for wall in &world.walls {
                if wall.distance(&p.position[i]) < -p.radius[i] {
                    return Err(instability(
                        world,
                        i,
                        format!("the particle passed through wall `{}`", wall.name),
                    ));
                }
            }
        }
        if world.ledger_enabled {
            // The closure with the elastic energy the last evaluation
            // summed where the bodies have not moved since (every Verlet
            // step ends so), instead of a pass over every contact again.
            let f = &self.forces;
            let closure = if f.evaluations > 0 && f.drifted == 0.0 {
                self.closure_with(world, f.elastic_energy)
            } else {
                self.closure(world)
            };
            // The ledger closes to O(dt²) of the energy scale; an error of
            // the order of the energy itself is growth, not integration error.
            if closure > 0.5 * self.energy_scale {
                let fastest = (0..p.len())
                    .max_by(|&a, &b| p.velocity[a].norm_squared().total_cmp(&p.velocity[b].norm_squared()))
                    .unwrap_or(0);
                return Err(instability(
                    world,
                    fastest,
                    format!(
                        "energy grew by {closure:.3e} J beyond what the ledger accounts for (scale {:.3e} J)",
                        self.energy_scale
                    ),
                ));
            }
        }
        Ok(())
    }
}
