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

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::observe::{observe, WallPressures};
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
    /// Relative tolerance on the sample's boundary pressure at a level.
    pub pressure_tolerance: f64,
    /// Unbalanced-force ratio below which a level counts as relaxed.
    pub unbalanced_force: f64,
    /// Longest simulated time spent on one level, s.
    pub max_time_per_level: f64,
    /// Interior void-ratio samples per record.
    pub interior_samples: usize,
    /// τ of the background drag, s, at every stage; None: `drag_inertial_times`.
    pub drag_time: Option<f64>,
    /// τ of the background drag in inertial times d √(ρ/p) at each stage's
    /// target pressure (used when `drag_time` is None).
    pub drag_inertial_times: f64,
    /// A level's budget in inertial times d √(ρ/p) at its target: it gets
    /// max(`max_time_per_level`, this × t_i); None: `max_time_per_level`.
    pub level_inertial_times: Option<f64>,
    /// Gravity during the compression, m/s² (g_real/s: ρ g d/p keeps its
    /// real value). The world's gravity is ramped to it if it differs.
    pub gravity: Vec3,
    /// The record's window, in inertial times d √(ρ/p) at the target: the
    /// criteria of [`AtRest`] are judged on the last this-many inertial
    /// times before the record (at least [`MIN_WINDOW_CHECKS`] servo checks).
    pub window_inertial_times: f64,
    /// A level may hold past its budget until its record is at rest, up to
    /// this many budgets in all; a record taken at the bound says so.
    pub level_time_bound: f64,
    /// Largest net drift of e over the window, as a fraction of the level's
    /// step in e (e(p_k) − e(p_{k+1}); the last level: the step to it).
    pub drift_fraction: f64,
}

/// Fewest servo checks in a record's window.
pub const MIN_WINDOW_CHECKS: usize = 10;

/// Largest inertial number of a quasi-static record (§E6).
pub const QUASI_STATIC_INERTIAL_NUMBER: f64 = 1e-3;

/// Largest relative difference of the wall and Love–Weber pressures at rest.
pub const PRESSURES_AGREE: f64 = 0.05;

/// Largest background-drag stress of a record at rest, as a fraction of p.
pub const DRAG_FRACTION: f64 = 0.01;

/// One recorded point of the curve (a line of the journal: f64 fields that
/// may be NaN are written as null).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CurvePoint {
    /// Target mean pressure, real Pa.
    #[serde(with = "super::nan_as_null")]
    pub target_pa: f64,
    /// The sample's mean pressure from its boundary, p = (σ_v + 2σ_h)/3,
    /// real Pa ([`crate::observe::wall_pressures`]).
    #[serde(with = "super::nan_as_null")]
    pub p_pa: f64,
    /// σ_v: mean vertical stress σ̄_zz of the sample from its boundary, real Pa.
    #[serde(with = "super::nan_as_null")]
    pub sigma_v_pa: f64,
    /// σ_h: mean horizontal stress of the sample from its boundary, real Pa.
    #[serde(with = "super::nan_as_null")]
    pub sigma_h_pa: f64,
    /// The piston's normal load per area, real Pa.
    #[serde(default, with = "super::nan_as_null")]
    pub sigma_piston_pa: f64,
    /// Mean upward shear of the side wall on the grains per lateral area,
    /// real Pa (the load its friction carries).
    #[serde(default, with = "super::nan_as_null")]
    pub side_shear_pa: f64,
    /// Love–Weber mean stress, real Pa.
    #[serde(with = "super::nan_as_null")]
    pub p_love_weber_pa: f64,
    /// Global void ratio.
    #[serde(with = "super::nan_as_null")]
    pub e: f64,
    /// Interior void ratio (≥ 2 d from every wall), if the region is not empty.
    pub e_interior: Option<f64>,
    /// Coordination number.
    #[serde(with = "super::nan_as_null")]
    pub coordination: f64,
    /// Inertial number measured in the record's window: the window's mean
    /// strain rate |Δh|/(h Δt) times d √(ρ/p) at the target.
    #[serde(with = "super::nan_as_null")]
    pub inertial_number: f64,
    /// Inertial number of the approach to this level: its mean strain rate
    /// times d √(ρ/p), p the pressure it started from (an upper bound).
    #[serde(with = "super::nan_as_null")]
    pub approach_inertial_number: f64,
    /// Unbalanced-force ratio at the record.
    #[serde(with = "super::nan_as_null")]
    pub unbalanced_force: f64,
    /// Mean unbalanced-force ratio over the window.
    #[serde(with = "super::nan_as_null")]
    pub unbalanced_force_window: f64,
    /// Largest |p − target|/target of the boundary pressure in the window.
    #[serde(with = "super::nan_as_null")]
    pub pressure_deviation: f64,
    /// Net change of e over the window (last minus first sample).
    #[serde(with = "super::nan_as_null")]
    pub e_drift: f64,
    /// The level's step in e that the drift is judged against.
    #[serde(with = "super::nan_as_null")]
    pub e_step: f64,
    /// Length of the window, s.
    #[serde(with = "super::nan_as_null")]
    pub window_s: f64,
    /// Simulated time the level took (approach and hold), s.
    #[serde(with = "super::nan_as_null")]
    pub level_time_s: f64,
    /// Whether the level held until its time bound without coming to rest.
    pub bound_hit: bool,
    /// How many times the level was held again from its record because
    /// its drift failed against the measured step to the next level.
    #[serde(default)]
    pub retakes: usize,
    /// The criteria of [`AtRest`] this record fails, `;`-separated (empty: at rest).
    pub not_at_rest: String,
    /// Stress of the background drag at the record, real Pa: Σ m|v_z|/τ over
    /// the grains, divided by the piston area (0 at rest).
    #[serde(with = "super::nan_as_null")]
    pub drag_stress_pa: f64,
    /// Whether the approach reached the target with the unbalanced force
    /// below its bound within the level's budget.
    pub converged: bool,
    /// Every criterion of [`AtRest`] holds on the record's own window.
    pub quasi_static: bool,
    /// Simulated time at the record, s.
    #[serde(with = "super::nan_as_null")]
    pub time: f64,
    /// Contacts static / rolling / sliding at the record (eqs. 3–7).
    pub contacts: [usize; 3],
    /// Contacts whose twisting torque is eq. 2's no-reversal cap, at the record.
    pub twist_capped: usize,
    /// RMS slip speed of the static contacts at the record (eq. 7's residual), m/s.
    #[serde(with = "super::nan_as_null")]
    pub static_slip_rms: f64,
    /// RMS rolling speed of the static contacts at the record, m/s.
    #[serde(with = "super::nan_as_null")]
    pub static_roll_rms: f64,
}

/// The sample's mean stress from its boundary at the last force evaluation,
/// model Pa ([`crate::observe::wall_pressures`]: piston, floor and side wall
/// with the side wall's shear, so that the servo holds the sample's mean
/// pressure also where wall friction carries part of the load).
fn wall_pressure(world: &World, stepper: &Stepper) -> WallPressures {
    let c = world.container.expect("compression needs a container");
    let piston = c.piston.expect("compression needs a piston");
    let top = world.walls[piston].plane_point().expect("piston is a plane").0.z;
    crate::observe::wall_pressures(world, &stepper.forces, top - c.floor_z)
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

/// The strain the placement may take at the quasi-static rate.
const PLACEMENT_STRAIN: f64 = 0.05;

/// Default τ of the background drag, in inertial times d √(ρ/p) at the
/// stage's target pressure (docs/calibration.md, "Why a background drag").
pub const DRAG_INERTIAL_TIMES: f64 = 1.5;

/// Steps between two servo updates.
const CHECK: u64 = 10;

/// Most times a level is held again from its record in one approach, and
/// per level on average over a compression (see [`compress`]).
pub const MAX_RETAKES: usize = 3;

/// A level held again is held until its drift is within this fraction of
/// the drift bound on the measured step to the next level: that level is
/// then approached anew and its step measured again, and a record held only
/// to the bound itself fails again as soon as the new step comes out
/// smaller.
const RETAKE_MARGIN: f64 = 0.5;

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
/// 1. Placement under the preparation's gravity: the piston comes down on
///    the packing (quickly, at inertial number 1e-2, until it carries half
///    the holding stress, then at the recording limit) until it carries the
///    holding stress, the larger of the first level and the packing's weight
///    per area (the sample's preparation stress, reported per point). A
///    sample poured at the compression's gravity weighs a fraction of the
///    first level, which it then reaches by first loading.
/// 2. Gravity is ramped to `protocol.gravity` while the servo holds the
///    boundary pressure at the holding stress, then held as long again (only if
///    the two gravities differ).
/// 3. The servo brings the pressure to the first level and holds it.
/// 4. Each level is approached by the servo on the sample's boundary
///    pressure ([`crate::observe::wall_pressures`]), the
///    piston speed limited to the strain rate of `protocol.inertial_number`
///    at the pressure the level starts from, until the pressure is within
///    tolerance and the unbalanced force below its bound for three checks in
///    a row, within the level's budget (`max_time_per_level`, or
///    `level_inertial_times` inertial times d √(ρ/p) at the target if that
///    is longer). Then the servo holds the target and the level is recorded
///    as soon as its last window (`window_inertial_times` inertial times)
///    meets every criterion of [`AtRest`], or when the level has lasted
///    `level_time_bound` budgets (`bound_hit`). A record's drift is judged
///    against the level's step in e to the next level, which is known only
///    once that level is recorded: while a level holds it is judged against
///    the step to it (at the first level, the step the loading from the
///    own-weight stress predicts per level). If the record then drifts by
///    more than `drift_fraction` of the measured step to the next level,
///    the level is held again from its record with that step and the next
///    level approached anew (`retakes`: at most [`MAX_RETAKES`] times in
///    one approach and [`MAX_RETAKES`] × levels in all, within the level's
///    time bound). The verdicts are taken again at the end with
///    each level's step to the next.
///
/// The servo moves the piston per check by Δz = α (p_target − p) A / k_p,
/// k_p the stiffness of the piston's contacts and α = 1/2 (k_p bounds the
/// packing's elastic stiffness from above, so the step is never too large),
/// or, if faster, at the speed limit times 2 (p_target − p)/p_target, for a
/// packing that yields; never faster than the speed limit.
///
/// Background drag. Every step multiplies every grain's velocity and spin by
/// e^{−dt/τ}. τ is `protocol.drag_time` if set, else
/// `protocol.drag_inertial_times` inertial times d √(ρ/p) at the stage's
/// target p (default [`DRAG_INERTIAL_TIMES`]): for grains moving with the
/// piston at inertial number I the drag then carries about
/// (ρ_bulk/ρ)(H/d)² I /(2 τ/t_i) of p, the same share at every level, where a
/// fixed τ would carry a share that grows as 1/√p towards the low levels.
/// Without any drag, a softened packing released from its weight comes
/// apart: its contacts give back their elastic energy as motion and the slow
/// impacts of eq. 1 are nearly elastic (e → 1 as v → 0), so the grains fly
/// as a gas the servo cannot catch (coordination 3.4 → 0.2 within 5 ms of
/// the first level without it). The drag acts on moving grains only: a
/// record at rest is an equilibrium of the contact law alone, and a record
/// whose drag stress (Σ m|v_z|/τ over the grains per piston area) reaches
/// [`DRAG_FRACTION`] of p is not at rest.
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
    // The drag's τ at a stage whose target pressure is `p` (model Pa).
    let tau_at = |p: f64| {
        protocol
            .drag_time
            .unwrap_or(protocol.drag_inertial_times * d_mean * (rho / p).sqrt())
    };
    let advance = |w: &mut World, stepper: &mut Stepper, tau: f64| -> Result<()> {
        let factor = (-w.dt / tau).exp();
        // The per-contact records, which the check reads, at its step only.
        for k in 1..=CHECK {
            stepper.forces.path.records = k == CHECK;
            stepper.step(w)?;
            apply_drag(w, factor);
        }
        Ok(())
    };
    // The drag's stress: Σ m|v_z|/τ over the grains per piston area.
    let drag_stress = |w: &World, tau: f64| {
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
    // Time to close three grain diameters at the fast rate, plus a level's
    // time, plus 5 % strain at the quasi-static rate (a loose packing
    // yields that far before it carries the holding stress, and the servo
    // slows as the stress nears it): a guard against a piston that never
    // arrives, not a schedule.
    let placement_budget =
        3.0 * d_mean / (fast * height(world)) + protocol.max_time_per_level + PLACEMENT_STRAIN / slow;
    let t0 = world.time;
    let void_ratio = |w: &World, st: &Stepper| observe(w, st, 0).void_ratio.unwrap_or(f64::NAN);
    let e_placed = void_ratio(world, &stepper);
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
        advance(world, &mut stepper, tau_at(hold))?;
    }
    // 2. Gravity ramped to the compression's, holding the boundary pressure
    //    (nothing to ramp after a pour at the compression's gravity).
    if g0 != protocol.gravity {
        let ramp = (protocol.max_time_per_level / 2.0 / check_time).ceil() as u64;
        for k in 1..=2 * ramp {
            let lambda = (k as f64 / ramp as f64).min(1.0);
            world.gravity = g0 * (1.0 - lambda) + protocol.gravity * lambda;
            let pm = wall_pressure(world, &stepper).mean_pa;
            servo(world, hold - pm, hold, slow * height(world));
            advance(world, &mut stepper, tau_at(hold))?;
        }
    }
    // 3. Unloading to the first level and holding it.
    let t1 = world.time;
    let mut calm = 0;
    while world.time - t1 < 2.0 * protocol.max_time_per_level && calm < 10 {
        let pm = wall_pressure(world, &stepper).mean_pa;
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
        advance(world, &mut stepper, tau_at(first))?;
    }
    // 4. The levels.
    let at_rest = AtRest {
        pressure_tolerance: protocol.pressure_tolerance,
        unbalanced_force: protocol.unbalanced_force,
        drift_fraction: protocol.drift_fraction,
    };
    let schedule = &protocol.schedule_real;
    let dlnp = if schedule.len() > 1 {
        (schedule[1] / schedule[0]).ln()
    } else {
        1.0
    };
    let own_weight = weight / area / 2.0;
    // A level's state from its approach to its record.
    #[derive(Clone)]
    struct Level {
        target: f64,
        tau: f64,
        budget: f64,
        window_len: f64,
        t0: f64,
        e_start: f64,
        p_ref: f64,
        converged: bool,
        approach_rate: f64,
        samples: Vec<Sample>,
        hold_start: f64,
        /// The step in e the drift is judged on while a level is held again:
        /// [`RETAKE_MARGIN`] times the measured step to the next level.
        next_step: Option<f64>,
        retakes: usize,
    }
    // Approach: until the pressure is within tolerance and the unbalanced
    // force below its bound for three checks in a row, within the budget.
    let approach = |world: &mut World, stepper: &mut Stepper, k: usize| -> Result<Level> {
        let target = schedule[k] / s;
        // The level's budget: at least `level_inertial_times` inertial times
        // d √(ρ/p) at its target (the time scale of a grain's rearrangement
        // under p: 2.7 of them in 0.04 s at 10 kPa-real, 87 at 10 MPa-real
        // on the default), never less than `max_time_per_level`.
        let t_inertial = d_mean * (rho / target).sqrt();
        let tau = tau_at(target);
        let budget = protocol.level_inertial_times.map_or(protocol.max_time_per_level, |k| {
            protocol.max_time_per_level.max(k * t_inertial)
        });
        let window_len = (protocol.window_inertial_times * t_inertial).max(MIN_WINDOW_CHECKS as f64 * check_time);
        let (t0, h0) = (world.time, height(world));
        let e_start = void_ratio(world, stepper);
        // The pressure the approach starts from: the speed limit and the
        // approach's I refer to it, the lowest pressure of a monotone
        // approach, so that I is not underestimated.
        let previous = if k == 0 { first } else { schedule[k - 1] / s };
        let p_ref = wall_pressure(world, stepper).mean_pa.max(previous);
        let speed = rate(protocol.inertial_number, p_ref);
        let mut calm = 0;
        let mut converged = false;
        while world.time - t0 < budget {
            let pm = wall_pressure(world, stepper).mean_pa;
            let err = (target - pm) / target;
            servo(world, target - pm, target, speed * height(world));
            advance(world, stepper, tau)?;
            if err.abs() < protocol.pressure_tolerance
                && observe(world, stepper, 0).unbalanced_force < protocol.unbalanced_force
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
        let approach_rate = ((h0 - height(world)) / h0).abs() / (world.time - t0).max(f64::MIN_POSITIVE);
        Ok(Level {
            target,
            tau,
            budget,
            window_len,
            t0,
            e_start,
            p_ref,
            converged,
            approach_rate,
            samples: Vec::new(),
            hold_start: world.time,
            next_step: None,
            retakes: 0,
        })
    };
    // Hold: the servo keeps the target while the packing creeps (a held
    // piston would let the stress relax instead: a loose packing at low p
    // lost up to half its stress in 0.2 s), and the level is recorded once
    // the last window is at rest, or at the level's time bound.
    let hold =
        |world: &mut World, stepper: &mut Stepper, l: &mut Level, first_level: bool| -> Result<(CurvePoint, bool)> {
            let target = l.target;
            let speed = rate(protocol.inertial_number, l.p_ref);
            loop {
                let pm = wall_pressure(world, stepper).mean_pa;
                servo(world, target - pm, target, speed * height(world));
                advance(world, stepper, l.tau)?;
                let obs = observe(world, stepper, 0);
                l.samples.push(Sample {
                    time: world.time,
                    pressure: obs.wall_pressures.map_or(f64::NAN, |w| w.mean_pa),
                    unbalanced_force: obs.unbalanced_force,
                    height: height(world),
                    void_ratio: obs.void_ratio.unwrap_or(f64::NAN),
                });
                if world.time - l.hold_start < l.window_len {
                    continue;
                }
                let from = l.samples.partition_point(|x| x.time < world.time - l.window_len);
                let window = &l.samples[from..];
                // The level's step in e for the drift: the step to the next
                // level once it is known; before, the step to this level, or at
                // the first level the step the loading from the own-weight
                // stress predicts per level.
                let e_now = window[window.len() - 1].void_ratio;
                let e_step = l.next_step.unwrap_or(if first_level {
                    (e_placed - e_now).abs() * (dlnp / (first / own_weight).ln().abs().max(dlnp))
                } else {
                    (l.e_start - e_now).abs()
                });
                let point = record_point(world, protocol, window, target, e_step, &obs, drag_stress(world, l.tau));
                if at_rest.failures(&point).is_empty() {
                    return Ok((point, false));
                }
                if world.time - l.t0 >= protocol.level_time_bound * l.budget {
                    return Ok((point, true));
                }
            }
        };
    let mut out: Vec<CurvePoint> = Vec::with_capacity(schedule.len());
    // The last level's state at its record, to hold it again if its drift
    // fails against the step to the level after it.
    let mut checkpoint: Option<(World, Stepper, Level)> = None;
    let mut resumed: Option<Level> = None;
    // All retakes of the compression: a level approached anew may be held
    // again too, so each approach's own count alone would not bound them.
    let mut retakes_total = 0;
    let mut k = 0;
    while k < schedule.len() {
        let mut level = match resumed.take() {
            Some(l) => l,
            None => approach(world, &mut stepper, k)?,
        };
        let (record, bound_hit) = hold(world, &mut stepper, &mut level, k == 0)?;
        let state = (world.clone(), stepper.clone(), level.clone());
        world.walls[piston].velocity = Vec3::zeros();
        let obs = observe(world, &stepper, protocol.interior_samples);
        out.push(CurvePoint {
            e_interior: obs.void_ratio_interior,
            approach_inertial_number: level.approach_rate * d_mean * (rho / level.p_ref).sqrt(),
            converged: level.converged,
            level_time_s: world.time - level.t0,
            bound_hit,
            retakes: level.retakes,
            ..record
        });
        // The drift of the level before is judged against the step to this
        // one: a record that was at rest on the step it assumed but drifts
        // against the measured one is held again from its record, with that
        // step, and this level approached anew (within the level's time
        // bound and `MAX_RETAKES`).
        if k > 0 {
            let (before, now) = (&out[k - 1], &out[k]);
            let step = (before.e - now.e).abs();
            let drifts = before.e_drift.abs() > at_rest.drift_fraction * step;
            if drifts
                && !before.bound_hit
                && before.retakes < MAX_RETAKES
                && retakes_total < MAX_RETAKES * schedule.len()
            {
                retakes_total += 1;
                let (w, st, mut l) = checkpoint.take().expect("the level before was recorded");
                *world = w;
                stepper = st;
                l.next_step = Some(RETAKE_MARGIN * step);
                l.retakes += 1;
                out.truncate(k - 1);
                k -= 1;
                resumed = Some(l);
                continue;
            }
        }
        checkpoint = Some(state);
        k += 1;
    }
    // The final verdicts, with each level's step to the next (the last:
    // the step to it).
    let steps: Vec<f64> = (0..out.len())
        .map(|k| match (k + 1 < out.len(), k > 0) {
            (true, _) => (out[k].e - out[k + 1].e).abs(),
            (false, true) => (out[k - 1].e - out[k].e).abs(),
            (false, false) => out[k].e_step,
        })
        .collect();
    for (c, step) in out.iter_mut().zip(steps) {
        c.e_step = step;
        let failed = at_rest.failures(c);
        c.quasi_static = failed.is_empty();
        c.not_at_rest = failed.join(";");
    }
    Ok(Compression {
        curve: out,
        preparation_stress_pa: weight / area * s,
        drag_time: tau_at(first),
    })
}

/// One servo check of a level's hold (model units).
#[derive(Debug, Clone, Copy)]
struct Sample {
    time: f64,
    /// Boundary pressure, Pa.
    pressure: f64,
    unbalanced_force: f64,
    /// Piston above floor, m.
    height: f64,
    void_ratio: f64,
}

/// A record from the hold's last window and the state at its end; its
/// verdict fields are left for [`AtRest`].
#[allow(clippy::too_many_arguments)]
fn record_point(
    world: &World,
    protocol: &Protocol,
    window: &[Sample],
    target: f64,
    e_step: f64,
    obs: &crate::observe::Observation,
    drag_stress: f64,
) -> CurvePoint {
    let s = protocol.stress_scale;
    let (first, last) = (window[0], window[window.len() - 1]);
    let p = &world.particles;
    let d_mean = 2.0 * p.radius.iter().sum::<f64>() / p.len() as f64;
    let rho = world.materials[p.material[0] as usize].density;
    let span = (last.time - first.time).max(f64::MIN_POSITIVE);
    let strain_rate = ((first.height - last.height) / first.height).abs() / span;
    let w = obs.wall_pressures.unwrap_or_default();
    CurvePoint {
        target_pa: target * s,
        p_pa: w.mean_pa * s,
        sigma_v_pa: w.vertical_pa * s,
        sigma_h_pa: w.horizontal_pa * s,
        sigma_piston_pa: w.piston_pa * s,
        side_shear_pa: w.side_shear_pa * s,
        p_love_weber_pa: obs.love_weber_pa.unwrap_or(f64::NAN) * s,
        e: last.void_ratio,
        e_interior: None,
        coordination: obs.coordination,
        inertial_number: strain_rate * d_mean * (rho / target).sqrt(),
        approach_inertial_number: f64::NAN,
        unbalanced_force: obs.unbalanced_force,
        unbalanced_force_window: window.iter().map(|x| x.unbalanced_force).sum::<f64>() / window.len() as f64,
        pressure_deviation: window
            .iter()
            .map(|x| ((x.pressure - target) / target).abs())
            .fold(0.0, f64::max),
        e_drift: last.void_ratio - first.void_ratio,
        e_step,
        window_s: span,
        level_time_s: f64::NAN,
        bound_hit: false,
        retakes: 0,
        not_at_rest: String::new(),
        drag_stress_pa: drag_stress * s,
        converged: false,
        quasi_static: false,
        time: world.time,
        contacts: [obs.contacts.static_, obs.contacts.rolling, obs.contacts.sliding],
        twist_capped: obs.twist_capped,
        static_slip_rms: obs.static_slip_rms,
        static_roll_rms: obs.static_roll_rms,
    }
}

/// When a record counts as quasi-static (§E6), judged on what its own
/// window measured ([`CurvePoint`]'s window fields), never on a setting.
#[derive(Debug, Clone, Copy)]
pub struct AtRest {
    /// Largest |p − target|/target in the window.
    pub pressure_tolerance: f64,
    /// Largest unbalanced-force ratio, at the record and as the window's mean.
    pub unbalanced_force: f64,
    /// Largest |net drift of e| over the window, as a fraction of `e_step`.
    pub drift_fraction: f64,
}

impl AtRest {
    /// The criteria `c` fails, by name: `pressure` (target not held within
    /// tolerance), `unbalanced_force`, `pressures_disagree` (wall and
    /// Love–Weber beyond [`PRESSURES_AGREE`]), `drift` (e still moving),
    /// `inertial_number` (window's I ≥ [`QUASI_STATIC_INERTIAL_NUMBER`]),
    /// `drag` (the background drag carries ≥ [`DRAG_FRACTION`] of p).
    pub fn failures(&self, c: &CurvePoint) -> Vec<&'static str> {
        // Each test is what holds at rest, so that a NaN measurement fails it.
        let tests = [
            ("pressure", c.pressure_deviation <= self.pressure_tolerance),
            (
                "unbalanced_force",
                c.unbalanced_force <= self.unbalanced_force && c.unbalanced_force_window <= self.unbalanced_force,
            ),
            (
                "pressures_disagree",
                c.p_pa > 0.0 && ((c.p_love_weber_pa - c.p_pa) / c.p_pa).abs() <= PRESSURES_AGREE,
            ),
            ("drift", c.e_drift.abs() <= self.drift_fraction * c.e_step),
            ("inertial_number", c.inertial_number < QUASI_STATIC_INERTIAL_NUMBER),
            ("drag", c.drag_stress_pa < DRAG_FRACTION * c.p_pa),
        ];
        let failed: Vec<&'static str> = tests.iter().filter(|(_, ok)| !ok).map(|(name, _)| *name).collect();
        failed
    }
}

/// What a compression produced.
#[derive(Debug, Clone)]
pub struct Compression {
    pub curve: Vec<CurvePoint>,
    /// The packing's weight per area under the pour's gravity, in real Pa:
    /// the stress the bottom of the poured packing carried, so levels below
    /// it are reloading of a sample that saw it.
    pub preparation_stress_pa: f64,
    /// τ of the background drag at the first level, s.
    pub drag_time: f64,
}

/// `points` log-spaced pressures from `lo` to `hi` (inclusive).
pub fn log_schedule(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..points)
        .map(|k| (a + (b - a) * k as f64 / (points - 1) as f64).exp())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rest_record() -> CurvePoint {
        CurvePoint {
            target_pa: 1e5,
            p_pa: 1.001e5,
            sigma_v_pa: 1.2e5,
            sigma_h_pa: 0.9e5,
            sigma_piston_pa: 1.3e5,
            side_shear_pa: 2e3,
            p_love_weber_pa: 1.02e5,
            e: 0.8,
            e_interior: None,
            coordination: 5.0,
            inertial_number: 1e-6,
            approach_inertial_number: 1e-4,
            unbalanced_force: 5e-3,
            unbalanced_force_window: 6e-3,
            pressure_deviation: 8e-3,
            e_drift: -1e-5,
            e_step: 1e-2,
            window_s: 1e-2,
            level_time_s: 5e-2,
            bound_hit: false,
            retakes: 0,
            not_at_rest: String::new(),
            drag_stress_pa: 10.0,
            converged: true,
            quasi_static: false,
            time: 1.0,
            contacts: [100, 50, 10],
            twist_capped: 0,
            static_slip_rms: 1e-7,
            static_roll_rms: 1e-7,
        }
    }

    #[test]
    fn each_criterion_fails_alone_and_nan_fails() {
        let judge = AtRest {
            pressure_tolerance: 0.01,
            unbalanced_force: 1e-2,
            drift_fraction: 0.02,
        };
        assert!(judge.failures(&at_rest_record()).is_empty());
        let cases: [(&str, fn(&mut CurvePoint)); 8] = [
            ("pressure", |c| c.pressure_deviation = 0.011),
            ("unbalanced_force", |c| c.unbalanced_force = 0.013),
            ("unbalanced_force", |c| c.unbalanced_force_window = 0.011),
            ("pressures_disagree", |c| c.p_love_weber_pa = 1.06e5),
            ("drift", |c| c.e_drift = 2.1e-4),
            ("inertial_number", |c| c.inertial_number = 1e-3),
            ("drag", |c| c.drag_stress_pa = 1.1e3),
            ("drift", |c| c.e_drift = f64::NAN),
        ];
        for (name, spoil) in cases {
            let mut c = at_rest_record();
            spoil(&mut c);
            assert_eq!(judge.failures(&c), vec![name], "{c:?}");
        }
    }
}
