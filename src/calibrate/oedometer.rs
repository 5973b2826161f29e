//! Oedometric compression (§E6): a piston closes the cylinder above a
//! packing at rest and is servo-controlled through a pressure schedule,
//! relaxing to rest at each level before recording (e, p).
//!
//! Stress scaling. Grain stiffness is softened for speed by a factor
//! s = E_real/E_model, and every stress of the schedule is divided by s:
//! the model runs at the same p/E* as the real grains would (the quantity
//! the quasi-static response of Hertzian grains depends on), and h_s, which
//! scales with E*, is reported multiplied back by s. Gravity is divided by s
//! during compression too, so that ρ g d/p keeps its real value (it is
//! negligible above a few kPa). The scaling holds while the compression is
//! quasi-static; each point records the inertial number I = ε̇ d √(ρ/p) and
//! the agreement of wall and contact (Love–Weber) pressures, which say so.

use serde::Serialize;

use crate::error::{Error, Result};
use crate::observe::observe;
use crate::particles::Vec3;
use crate::step::Stepper;
use crate::walls::{Wall, WallShape};
use crate::world::World;

/// How the compression runs (model units unless named `_real`).
#[derive(Debug, Clone)]
pub struct Protocol {
    /// Pressures to record, real Pa, increasing.
    pub schedule_real: Vec<f64>,
    /// Stress scale s = E_real/E_model (1 for real stiffness).
    pub stress_scale: f64,
    /// Inertial number the piston speed is limited to while approaching a level.
    pub inertial_number: f64,
    /// Relative tolerance on the mean wall pressure at a level.
    pub pressure_tolerance: f64,
    /// Unbalanced-force ratio below which a level counts as relaxed.
    pub unbalanced_force: f64,
    /// Longest simulated time spent on one level, s.
    pub max_time_per_level: f64,
    /// Interior void-ratio samples per record.
    pub interior_samples: usize,
    /// τ of the background drag, s; None: [`DRAG_RAYLEIGH_TIMES`] Rayleigh times.
    pub drag_time: Option<f64>,
    /// A level's budget in inertial times d √(ρ/p) at its target: it gets
    /// max(`max_time_per_level`, this × t_i); None: `max_time_per_level`.
    pub level_inertial_times: Option<f64>,
}

/// One recorded point of the curve.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CurvePoint {
    /// Target mean pressure, real Pa.
    pub target_pa: f64,
    /// Mean wall pressure p = (σ_v + 2σ_h)/3, real Pa.
    pub p_pa: f64,
    /// σ_v (mean of piston and floor), real Pa.
    pub sigma_v_pa: f64,
    /// σ_h (side wall), real Pa.
    pub sigma_h_pa: f64,
    /// Love–Weber mean stress, real Pa.
    pub p_love_weber_pa: f64,
    /// Global void ratio.
    pub e: f64,
    /// Interior void ratio (≥ 2 d from every wall), if the region is not empty.
    pub e_interior: Option<f64>,
    /// Coordination number.
    pub coordination: f64,
    /// Inertial number of the approach to this level: its mean strain rate
    /// times d √(ρ/p), p the pressure it started from (an upper bound).
    pub inertial_number: f64,
    pub unbalanced_force: f64,
    /// Stress of the background drag at the record, real Pa: Σ m|v_z|/τ over
    /// the grains, divided by the piston area (0 at rest).
    pub drag_stress_pa: f64,
    /// Whether the level was reached and relaxed within its time budget.
    pub converged: bool,
    /// I < 1e-3, wall and Love–Weber pressures within 5%, drag stress < 1% of p.
    pub quasi_static: bool,
    /// Simulated time at the record, s.
    pub time: f64,
}

fn side_and_floor(world: &World) -> (usize, usize, f64, f64, f64) {
    let c = world.container.expect("compression needs a container");
    (
        c.side,
        c.floor,
        c.radius,
        c.floor_z,
        std::f64::consts::PI * c.radius * c.radius,
    )
}

/// Mean wall pressure (model Pa) and its parts from the last force evaluation.
fn wall_pressure(world: &World, piston: usize) -> (f64, f64, f64) {
    let (side, floor, radius, floor_z, area) = side_and_floor(world);
    let top = world.walls[piston].plane_point().expect("piston is a plane").0.z;
    let height = top - floor_z;
    let sigma_v = 0.5 * (world.walls[piston].normal_load + world.walls[floor].normal_load) / area;
    let sigma_h = world.walls[side].normal_load / (2.0 * std::f64::consts::PI * radius * height);
    ((sigma_v + 2.0 * sigma_h) / 3.0, sigma_v, sigma_h)
}

/// Normal stiffness dF/dh of the piston's contacts, N/m: Σ 2 E* √(R h) over
/// the grains touching it (the derivative of eq. 1's Hertz term). It is the
/// servo's gain: the piston moves per check by the overlap that would change
/// its stress by a fraction of the error, the rule of PFC's wall servo.
fn piston_stiffness(world: &World, piston: usize) -> f64 {
    let w = &world.walls[piston];
    let p = &world.particles;
    (0..p.len())
        .filter_map(|i| {
            let c = w.touch(&p.position[i], p.radius[i], 0.0)?;
            (c.overlap > 0.0).then(|| 2.0 * world.e_star(p.material[i], w.material) * (p.radius[i] * c.overlap).sqrt())
        })
        .sum()
}

/// Fraction of the stress error the servo corrects per check.
const SERVO_GAIN: f64 = 0.5;

/// Inertial number the piston is limited to while it comes down on the
/// packing before it carries half the holding stress (nothing is recorded then).
const PLACEMENT_INERTIAL_NUMBER: f64 = 1e-2;

/// Default τ of the background drag, in Rayleigh times. At 10 the drag
/// carried 1–6 kPa-real of a held low level after relaxation (it resists the
/// packing's own slow rearrangements, which then never finish within a
/// level); at 30 the levels from ~65 kPa-real up relax below 1% of p on the
/// 150-grain sample (docs/calibration.md). Much weaker drags (≥ 300) let the
/// released packing come apart again.
pub const DRAG_RAYLEIGH_TIMES: f64 = 30.0;

/// Steps between two servo updates.
const CHECK: u64 = 10;

/// Background drag v ← v e^{−dt/τ} on every grain's velocity and spin
/// (see [`compress`]).
fn apply_drag(world: &mut World, factor: f64) {
    for v in world.particles.velocity.iter_mut() {
        *v *= factor;
    }
    for o in world.particles.angular_velocity.iter_mut() {
        *o *= factor;
    }
}

/// Closes the container with a piston just above the packing and compresses
/// it through the schedule. `world` must be at rest in a cylinder.
///
/// 1. Placement under the pour's gravity: the piston comes down on the
///    packing (quickly, at inertial number 1e-2, until it carries half the
///    holding stress, then at the recording limit) until it carries the
///    holding stress, the larger of the first level and the packing's weight
///    per area (the stress gravity gave the bottom of the packing during the
///    pour: the sample's preparation stress, reported per point).
/// 2. Gravity is ramped from g to g/s while the servo holds the mean wall
///    pressure at the holding stress, then held as long again.
/// 3. The servo unloads to the first level and holds it.
/// 4. Each level is reached by the servo on the mean wall pressure, the
///    piston speed limited to the strain rate of `protocol.inertial_number`
///    at the pressure the level starts from, then held until the pressure is
///    within tolerance and the unbalanced force below its bound for three
///    checks in a row, within the level's budget (`max_time_per_level`, or
///    `level_inertial_times` inertial times d √(ρ/p) at the target if that
///    is longer); then the packing relaxes, the servo still holding the
///    target, until the drag carries less than 0.2% of p and the pressure
///    is within tolerance (at most half the budget), and the level is
///    recorded. (With the piston held instead, a loose packing
///    at low p kept compacting and lost up to half its stress in 0.2 s: a
///    record at neither the target nor rest.)
///
/// The servo moves the piston per check by Δz = α (p_target − p) A / k_p,
/// k_p the stiffness of the piston's contacts and α = 1/2 (k_p bounds the
/// packing's elastic stiffness from above, so the step is never too large),
/// or, if faster, at the speed limit times 2 (p_target − p)/p_target, for a
/// packing that yields; never faster than the speed limit.
///
/// Background drag. Every step multiplies every grain's velocity and spin by
/// e^{−dt/τ}, τ = `protocol.drag_time` (default 30 Rayleigh times). Without
/// it the softened packing, released from its weight, comes apart: its
/// contacts give back their elastic energy as motion and the slow impacts of
/// eq. 1 are nearly elastic (e → 1 as v → 0), so the grains fly as a gas the
/// servo cannot catch (measured: coordination 3.4 → 0.2 within 5 ms of the
/// first level; the same with the LIGGGHTS-type law at e = 0.5, and with
/// Cundall's local damping 0.2 instead). The drag acts on moving grains
/// only: a record at rest is an equilibrium of the contact law alone. Each
/// record therefore carries the drag's stress, Σ m|v_z|/τ over the grains
/// divided by the piston area, and counts as quasi-static only if it is
/// below 1% of p (with I < 1e-3 and wall and Love–Weber pressures within 5%).
pub fn compress(world: &mut World, protocol: &Protocol) -> Result<Compression> {
    let s = protocol.stress_scale;
    let mut c = world.container.expect("compression needs a container");
    let p = &world.particles;
    let top = (0..p.len())
        .map(|i| p.position[i].z + p.radius[i])
        .fold(c.floor_z, f64::max);
    let d_mean = 2.0 * p.radius.iter().sum::<f64>() / p.len() as f64;
    let rho = world.materials[p.material[0] as usize].density;
    let material = world.walls[c.side].material;
    let area = std::f64::consts::PI * c.radius * c.radius;
    // The piston starts a hundredth of a diameter above the highest grain.
    let piston = world.walls.len();
    world.walls.push(Wall {
        name: "piston".into(),
        shape: WallShape::Plane {
            point: Vec3::new(c.axis_x, c.axis_y, top + 0.01 * d_mean),
            normal: -Vec3::z(),
        },
        material,
        velocity: Vec3::zeros(),
        force: Vec3::zeros(),
        normal_load: 0.0,
    });
    c.piston = Some(piston);
    world.container = Some(c);
    world.ledger_enabled = false;
    let mut stepper = Stepper::new();
    stepper.prime(world)?;
    let check_time = CHECK as f64 * world.dt;
    let height = |w: &World| w.walls[piston].plane_point().unwrap().0.z - c.floor_z;
    // Strain rate of inertial number `i` at pressure `p`: I = ε̇ d √(ρ/p).
    let rate = |i: f64, p: f64| i / (d_mean * (rho / p).sqrt());
    // Sets the piston velocity for the next check: `error` is target − measured
    // stress (model Pa), `speed` the largest piston speed allowed, m/s.
    let servo = |w: &mut World, error: f64, target: f64, speed: f64| {
        let k = piston_stiffness(w, piston);
        let dz = if k > 0.0 {
            SERVO_GAIN * error * area / k
        } else {
            error.signum() * f64::INFINITY
        };
        // A packing that yields is far softer than its piston contacts: then
        // the speed follows the relative error (full speed at 50%).
        let proportional = speed * (2.0 * error / target).clamp(-1.0, 1.0);
        let v = if dz.abs() / check_time > proportional.abs() {
            dz / check_time
        } else {
            proportional
        }
        .clamp(-speed, speed);
        w.walls[piston].velocity = Vec3::new(0.0, 0.0, -v);
    };
    let tau = protocol
        .drag_time
        .unwrap_or(DRAG_RAYLEIGH_TIMES * crate::timestep::critical_times(world, 0.0).rayleigh);
    let factor = (-world.dt / tau).exp();
    let advance = |w: &mut World, stepper: &mut Stepper| -> Result<()> {
        for _ in 0..CHECK {
            stepper.step(w)?;
            apply_drag(w, factor);
        }
        Ok(())
    };
    // The drag's stress: Σ m|v_z|/τ over the grains per piston area.
    let drag_stress = |w: &World| {
        let p = &w.particles;
        (0..p.len()).map(|i| p.mass[i] * p.velocity[i].z.abs()).sum::<f64>() / tau / area
    };
    let first = protocol.schedule_real[0] / s;
    // 1. Placement under the pour's gravity.
    let g0 = world.gravity;
    let weight: f64 = world.particles.mass.iter().sum::<f64>() * g0.norm();
    let hold = (weight / area).max(first);
    let fast = rate(PLACEMENT_INERTIAL_NUMBER, hold);
    let slow = rate(protocol.inertial_number, hold);
    let placement_budget = 3.0 * d_mean / (fast * height(world)) + protocol.max_time_per_level;
    let t0 = world.time;
    loop {
        let sp = world.walls[piston].normal_load / area;
        if (sp - hold).abs() < 0.1 * hold {
            break;
        }
        if world.time - t0 > placement_budget {
            return Err(Error::Failed(format!(
                "oedometer: the piston did not reach the holding stress ({hold:.3e} Pa model) within \
                 {placement_budget:.3e} s of placement; its stress is {sp:.3e} Pa"
            )));
        }
        let speed = if sp < 0.5 * hold { fast } else { slow } * height(world);
        servo(world, hold - sp, hold, speed);
        advance(world, &mut stepper)?;
    }
    // 2. Gravity ramped from g to g/s, holding the mean wall pressure.
    let ramp = (protocol.max_time_per_level / 2.0 / check_time).ceil() as u64;
    for k in 1..=2 * ramp {
        let lambda = (k as f64 / ramp as f64).min(1.0);
        world.gravity = g0 * ((1.0 - lambda) + lambda / s);
        let (pm, _, _) = wall_pressure(world, piston);
        servo(world, hold - pm, hold, slow * height(world));
        advance(world, &mut stepper)?;
    }
    // 3. Unloading to the first level and holding it.
    let t1 = world.time;
    let mut calm = 0;
    while world.time - t1 < 2.0 * protocol.max_time_per_level && calm < 10 {
        let (pm, _, _) = wall_pressure(world, piston);
        calm = if ((pm - first) / first).abs() < protocol.pressure_tolerance {
            calm + 1
        } else {
            0
        };
        servo(
            world,
            first - pm,
            first,
            rate(protocol.inertial_number, first) * height(world),
        );
        advance(world, &mut stepper)?;
    }
    // 4. The levels.
    let mut out = Vec::with_capacity(protocol.schedule_real.len());
    let mut previous = first;
    for &target_real in &protocol.schedule_real {
        let target = target_real / s;
        // The level's budget: at least `level_inertial_times` inertial times
        // d √(ρ/p) at its target (the time scale of a grain's rearrangement
        // under p: 2.7 of them in 0.04 s at 10 kPa-real, 87 at 10 MPa-real
        // on the default), never less than `max_time_per_level`.
        let budget = protocol.level_inertial_times.map_or(protocol.max_time_per_level, |k| {
            protocol.max_time_per_level.max(k * d_mean * (rho / target).sqrt())
        });
        let (t0, h0) = (world.time, height(world));
        // The pressure the approach starts from: the speed limit and the
        // recorded I refer to it, the lowest pressure of a monotone approach,
        // so that I is not underestimated.
        let p_ref = wall_pressure(world, piston).0.max(previous);
        previous = target;
        let mut calm = 0;
        let mut converged = false;
        while world.time - t0 < budget {
            let (pm, _, _) = wall_pressure(world, piston);
            let err = (target - pm) / target;
            servo(
                world,
                target - pm,
                target,
                rate(protocol.inertial_number, p_ref) * height(world),
            );
            advance(world, &mut stepper)?;
            if err.abs() < protocol.pressure_tolerance
                && observe(world, &stepper, 0).unbalanced_force < protocol.unbalanced_force
            {
                calm += 1;
                if calm >= 3 {
                    converged = true;
                    break;
                }
            } else {
                calm = 0;
            }
        }
        // Relaxation at the target stress: the servo keeps the pressure
        // while the packing creeps, and the record waits until the drag no
        // longer carries stress (the grains are at rest), at most half a
        // level's time. A held piston would let the stress relax instead.
        let h1 = height(world);
        let strain_rate = ((h0 - h1) / h0).abs() / (world.time - t0).max(f64::MIN_POSITIVE);
        let t_relax = world.time;
        while world.time - t_relax < 0.5 * budget {
            let (pm, _, _) = wall_pressure(world, piston);
            if drag_stress(world) < 0.002 * pm && ((target - pm) / target).abs() < protocol.pressure_tolerance {
                break;
            }
            servo(
                world,
                target - pm,
                target,
                rate(protocol.inertial_number, p_ref) * height(world),
            );
            advance(world, &mut stepper)?;
        }
        world.walls[piston].velocity = Vec3::zeros();
        let obs = observe(world, &stepper, protocol.interior_samples);
        let (pm, sv, sh) = wall_pressure(world, piston);
        let lw = obs.love_weber_pa.unwrap_or(f64::NAN);
        let inertial = strain_rate * d_mean * (rho / p_ref).sqrt();
        let agree = pm > 0.0 && ((lw - pm) / pm).abs() < 0.05;
        let drag_stress = drag_stress(world);
        out.push(CurvePoint {
            target_pa: target_real,
            p_pa: pm * s,
            sigma_v_pa: sv * s,
            sigma_h_pa: sh * s,
            p_love_weber_pa: lw * s,
            e: obs.void_ratio.unwrap_or(f64::NAN),
            e_interior: obs.void_ratio_interior,
            coordination: obs.coordination,
            inertial_number: inertial,
            unbalanced_force: obs.unbalanced_force,
            drag_stress_pa: drag_stress * s,
            converged,
            quasi_static: inertial < 1e-3 && agree && drag_stress < 0.01 * pm,
            time: world.time,
        });
    }
    Ok(Compression {
        curve: out,
        preparation_stress_pa: weight / area * s,
        drag_time: tau,
    })
}

/// What a compression produced.
#[derive(Debug, Clone)]
pub struct Compression {
    pub curve: Vec<CurvePoint>,
    /// The packing's weight per area under the pour's gravity, in real Pa:
    /// the stress the bottom of the poured packing carried, so levels below
    /// it are reloading of a sample that saw it.
    pub preparation_stress_pa: f64,
    /// τ of the background drag, s.
    pub drag_time: f64,
}

/// `points` log-spaced pressures from `lo` to `hi` (inclusive).
pub fn log_schedule(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..points)
        .map(|k| (a + (b - a) * k as f64 / (points - 1) as f64).exp())
        .collect()
}
