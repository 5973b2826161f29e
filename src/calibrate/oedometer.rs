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

use crate::error::Result;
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
    /// Inertial number during the approach to this level.
    pub inertial_number: f64,
    pub unbalanced_force: f64,
    /// Whether the level was reached and relaxed within its time budget.
    pub converged: bool,
    /// I < 1e-3 and wall and Love–Weber pressures within 5%.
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

/// Closes the container with a piston just above the packing and compresses
/// it through the schedule. `world` must be at rest in a cylinder.
///
/// 1. The piston comes down (under the scene's gravity) until it carries the
///    first level's stress.
/// 2. Gravity is ramped down to g/s while the piston is servo-controlled to
///    keep that stress: the packing relaxes the overlaps gravity gave it
///    without losing its contact network (released at once, a poured
///    packing springs apart in the near-absence of gravity).
/// 3. Each level is reached by a servo on the mean wall pressure, with the
///    piston speed limited to the strain rate of the inertial number
///    `protocol.inertial_number` at that pressure, then held until the
///    unbalanced force is below its bound, and recorded.
pub fn compress(world: &mut World, protocol: &Protocol) -> Result<Vec<CurvePoint>> {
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
    // The piston starts a tenth of a diameter above the highest grain.
    let piston = world.walls.len();
    world.walls.push(Wall {
        name: "piston".into(),
        shape: WallShape::Plane {
            point: Vec3::new(c.axis_x, c.axis_y, top + 0.1 * d_mean),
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
    let check = 10u64;
    let height = |w: &World| w.walls[piston].plane_point().unwrap().0.z - c.floor_z;
    let rate_at = |p: f64| protocol.inertial_number / (d_mean * (rho / p).sqrt());
    let first = protocol.schedule_real[0] / s;
    // Servo: speed ∝ relative error, saturated at the inertial-number limit.
    let servo = |w: &mut World, error: f64, target: f64| {
        let v = -rate_at(target) * height(w) * (5.0 * error).clamp(-1.0, 1.0);
        w.walls[piston].velocity = Vec3::new(0.0, 0.0, v);
    };
    // 1. Approach under gravity.
    let g0 = world.gravity;
    let t0 = world.time;
    while world.walls[piston].normal_load / area < first {
        let sp = world.walls[piston].normal_load / area;
        servo(world, (first - sp) / first, first);
        for _ in 0..check {
            stepper.step(world)?;
        }
        if world.time - t0 > protocol.max_time_per_level {
            break;
        }
    }
    // 2. Ramp gravity down to g/s, holding the piston stress.
    let ramp = (protocol.max_time_per_level / 2.0 / (check as f64 * world.dt)).ceil() as u64;
    for k in 1..=ramp {
        let lambda = k as f64 / ramp as f64;
        world.gravity = g0 * ((1.0 - lambda) + lambda / s);
        let sp = world.walls[piston].normal_load / area;
        servo(world, (first - sp) / first, first);
        for _ in 0..check {
            stepper.step(world)?;
        }
    }
    // 3. The levels.
    let mut out = Vec::with_capacity(protocol.schedule_real.len());
    for &target_real in &protocol.schedule_real {
        let target = target_real / s;
        let (t0, h0) = (world.time, height(world));
        let mut calm = 0;
        let mut converged = false;
        while world.time - t0 < protocol.max_time_per_level {
            let (pm, _, _) = wall_pressure(world, piston);
            let err = (target - pm) / target;
            servo(world, err, target);
            for _ in 0..check {
                stepper.step(world)?;
            }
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
        world.walls[piston].velocity = Vec3::zeros();
        let h1 = height(world);
        let strain_rate = ((h0 - h1) / h0).abs() / (world.time - t0).max(f64::MIN_POSITIVE);
        let obs = observe(world, &stepper, protocol.interior_samples);
        let (pm, sv, sh) = wall_pressure(world, piston);
        let lw = obs.love_weber_pa.unwrap_or(f64::NAN);
        let inertial = strain_rate * d_mean * (rho / pm.max(f64::MIN_POSITIVE)).sqrt();
        let agree = pm > 0.0 && ((lw - pm) / pm).abs() < 0.05;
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
            converged,
            quasi_static: inertial < 1e-3 && agree,
            time: world.time,
        });
    }
    Ok(out)
}

/// `points` log-spaced pressures from `lo` to `hi` (inclusive).
pub fn log_schedule(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..points)
        .map(|k| (a + (b - a) * k as f64 / (points - 1) as f64).exp())
        .collect()
}
