//! Particle sources (§G2): an explicit list, a lattice fill of a region,
//! seeded random non-overlapping insertion, and pouring under gravity until
//! rest (§G4). Radii come from a distribution (§M8).

use std::collections::HashMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::observe::RestCriterion;
use crate::particles::Vec3;
use crate::rng::SplitMix64;
use crate::world::World;

/// Where particles come from.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SourceSpec {
    /// Particles listed one by one.
    Explicit {
        particles: Vec<ExplicitParticle>,
        /// Accept overlapping particles (for overlap stress tests). Default false.
        #[serde(default)]
        allow_overlap: bool,
    },
    /// Simple-cubic lattice of `spacing` filling `region` (centres inside
    /// it), layers from the region's bottom up.
    Lattice {
        region: Region,
        /// Lattice spacing, m (> the largest diameter).
        spacing: f64,
        radius: RadiusSpec,
        /// Each centre's x and y offset by uniform draws in ±jitter_xy, m. Default 0.
        #[serde(default)]
        jitter_xy: f64,
        /// At most this many particles (lowest layers first).
        #[serde(default)]
        max_count: Option<usize>,
        /// Initial velocity, m/s. Default 0.
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// `count` particles at seeded random non-overlapping positions (whole
    /// spheres inside `region`).
    Random {
        region: Region,
        count: usize,
        radius: RadiusSpec,
        #[serde(default)]
        velocity: [f64; 3],
    },
    /// Random insertion into `region`, then the world is run under gravity
    /// until the rest criterion holds (§G4); the run proper starts from the
    /// packing at rest, with time and ledger reset.
    Pour {
        region: Region,
        count: usize,
        radius: RadiusSpec,
        #[serde(default)]
        rest: RestCriterion,
        /// Longest settling time, s; not at rest by then is an error.
        max_time: f64,
    },
}

/// One particle of an explicit list.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExplicitParticle {
    /// Centre, m.
    pub position: [f64; 3],
    /// Radius, m (> 0).
    pub radius: f64,
    /// Velocity, m/s. Default 0.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Angular velocity, rad/s. Default 0.
    #[serde(default)]
    pub angular_velocity: [f64; 3],
}

/// A region of space.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Region {
    /// Axis-aligned box, m.
    Box { min: [f64; 3], max: [f64; 3] },
    /// Vertical cylinder, m.
    Cylinder {
        #[serde(default)]
        axis: [f64; 2],
        radius: f64,
        z_min: f64,
        z_max: f64,
    },
}

/// Distribution of radii (§M8).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RadiusSpec {
    /// All the same radius, m.
    Mono { radius: f64 },
    /// Uniform in [min, max], m.
    Uniform { min: f64, max: f64 },
    /// Lognormal of median `median` (m) and log-standard deviation `sigma`,
    /// truncated to [min, max] (m) by redrawing.
    Lognormal {
        median: f64,
        sigma: f64,
        min: f64,
        max: f64,
    },
    /// Radii (m) drawn with the given relative weights.
    Discrete { radii: Vec<f64>, weights: Vec<f64> },
}

impl RadiusSpec {
    fn validate(&self, field: &str) -> Result<()> {
        let pos = |k: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::input(
                    format!("{field}.{k}"),
                    v,
                    "a radius must be a positive length in m",
                ))
            }
        };
        match self {
            RadiusSpec::Mono { radius } => pos("radius", *radius),
            RadiusSpec::Uniform { min, max } | RadiusSpec::Lognormal { min, max, .. } => {
                pos("min", *min)?;
                pos("max", *max)?;
                if max < min {
                    return Err(Error::input(
                        format!("{field}.max"),
                        max,
                        format!("must be at least min = {min}"),
                    ));
                }
                if let RadiusSpec::Lognormal { median, sigma, .. } = self {
                    pos("median", *median)?;
                    if !(sigma.is_finite() && *sigma >= 0.0) {
                        return Err(Error::input(format!("{field}.sigma"), sigma, "must be >= 0"));
                    }
                }
                Ok(())
            }
            RadiusSpec::Discrete { radii, weights } => {
                if radii.is_empty() || radii.len() != weights.len() {
                    return Err(Error::input(
                        format!("{field}.weights"),
                        format!("{} weights", weights.len()),
                        format!("need one weight per radius ({} radii)", radii.len()),
                    ));
                }
                for (k, r) in radii.iter().enumerate() {
                    pos(&format!("radii[{k}]"), *r)?;
                }
                for (k, w) in weights.iter().enumerate() {
                    if !(w.is_finite() && *w >= 0.0) {
                        return Err(Error::input(format!("{field}.weights[{k}]"), w, "weights must be >= 0"));
                    }
                }
                if weights.iter().sum::<f64>() <= 0.0 {
                    return Err(Error::input(
                        format!("{field}.weights"),
                        "all zero",
                        "at least one weight must be positive",
                    ));
                }
                Ok(())
            }
        }
    }

    fn max(&self) -> f64 {
        match self {
            RadiusSpec::Mono { radius } => *radius,
            RadiusSpec::Uniform { max, .. } | RadiusSpec::Lognormal { max, .. } => *max,
            RadiusSpec::Discrete { radii, .. } => radii.iter().cloned().fold(0.0, f64::max),
        }
    }

    fn draw(&self, rng: &mut SplitMix64) -> f64 {
        match self {
            RadiusSpec::Mono { radius } => *radius,
            RadiusSpec::Uniform { min, max } => rng.range(*min, *max),
            RadiusSpec::Lognormal {
                median,
                sigma,
                min,
                max,
            } => loop {
                let r = median * (sigma * rng.normal()).exp();
                if r >= *min && r <= *max {
                    break r;
                }
            },
            RadiusSpec::Discrete { radii, weights } => {
                let total: f64 = weights.iter().sum();
                let mut u = rng.uniform() * total;
                for (r, w) in radii.iter().zip(weights) {
                    if u < *w {
                        return *r;
                    }
                    u -= w;
                }
                *radii.last().unwrap()
            }
        }
    }
}

impl Region {
    fn validate(&self, field: &str) -> Result<()> {
        match self {
            Region::Box { min, max } => {
                for k in 0..3 {
                    if !(min[k].is_finite() && max[k].is_finite() && max[k] > min[k]) {
                        return Err(Error::input(
                            format!("{field}.max[{k}]"),
                            max[k],
                            format!("must be finite and above min[{k}] = {}", min[k]),
                        ));
                    }
                }
            }
            Region::Cylinder {
                radius, z_min, z_max, ..
            } => {
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(Error::input(
                        format!("{field}.radius"),
                        radius,
                        "must be a positive length in m",
                    ));
                }
                if !(z_min.is_finite() && z_max.is_finite() && z_max >= z_min) {
                    return Err(Error::input(
                        format!("{field}.z_max"),
                        z_max,
                        format!("must be finite and at least z_min = {z_min}"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether a sphere of radius `r` at `x` lies wholly inside.
    fn holds(&self, x: &Vec3, r: f64) -> bool {
        match self {
            Region::Box { min, max } => (0..3).all(|k| x[k] - r >= min[k] && x[k] + r <= max[k]),
            Region::Cylinder {
                axis,
                radius,
                z_min,
                z_max,
            } => {
                ((x.x - axis[0]).powi(2) + (x.y - axis[1]).powi(2)).sqrt() + r <= *radius
                    && x.z - r >= *z_min
                    && x.z + r <= *z_max
            }
        }
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        match self {
            Region::Box { min, max } => (Vec3::from(*min), Vec3::from(*max)),
            Region::Cylinder {
                axis,
                radius,
                z_min,
                z_max,
            } => (
                Vec3::new(axis[0] - radius, axis[1] - radius, *z_min),
                Vec3::new(axis[0] + radius, axis[1] + radius, *z_max),
            ),
        }
    }
}

/// A hash grid of existing spheres for overlap queries during insertion.
struct Occupancy {
    cell: f64,
    map: HashMap<[i64; 3], Vec<u32>>,
}

impl Occupancy {
    fn new(world: &World, r_new: f64) -> Self {
        let cell = 2.0 * world.particles.max_radius().max(r_new);
        let mut o = Occupancy {
            cell,
            map: HashMap::new(),
        };
        for i in 0..world.particles.len() {
            o.add(&world.particles.position[i], i);
        }
        o
    }
    fn key(&self, x: &Vec3) -> [i64; 3] {
        [0, 1, 2].map(|k| (x[k] / self.cell).floor() as i64)
    }
    fn add(&mut self, x: &Vec3, i: usize) {
        let k = self.key(x);
        self.map.entry(k).or_default().push(i as u32);
    }
    /// The first existing particle overlapping a sphere at `x` of radius `r`.
    fn overlapping(&self, world: &World, x: &Vec3, r: f64) -> Option<usize> {
        let k = self.key(x);
        for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(list) = self.map.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        for &j in list {
                            let j = j as usize;
                            let reach = r + world.particles.radius[j];
                            if (world.particles.position[j] - x).norm_squared() < reach * reach {
                                return Some(j);
                            }
                        }
                    }
                }
            }
        }
        None
    }
}

/// Inserts the particles of one source.
pub fn insert(
    world: &mut World,
    spec: &SourceSpec,
    material: u16,
    density: f64,
    rng: &mut SplitMix64,
    field: &str,
) -> Result<()> {
    match spec {
        SourceSpec::Explicit {
            particles,
            allow_overlap,
        } => {
            if particles.is_empty() {
                return Err(Error::input(
                    format!("{field}.particles"),
                    "[]",
                    "list at least one particle",
                ));
            }
            let r_max = particles.iter().map(|p| p.radius).fold(0.0, f64::max);
            let mut occ = Occupancy::new(world, if r_max.is_finite() { r_max } else { 0.0 });
            for (k, p) in particles.iter().enumerate() {
                let f = |s: &str| format!("{field}.particles[{k}].{s}");
                if !(p.radius.is_finite() && p.radius > 0.0) {
                    return Err(Error::input(
                        f("radius"),
                        p.radius,
                        "a radius must be a positive length in m",
                    ));
                }
                for (name, v) in [
                    ("position", p.position),
                    ("velocity", p.velocity),
                    ("angular_velocity", p.angular_velocity),
                ] {
                    if !v.iter().all(|x| x.is_finite()) {
                        return Err(Error::input(f(name), format!("{v:?}"), "must be finite"));
                    }
                }
                let x = Vec3::from(p.position);
                if !allow_overlap {
                    if let Some(j) = occ.overlapping(world, &x, p.radius) {
                        return Err(Error::input(
                            f("position"),
                            format!("{:?}", p.position),
                            format!(
                                "the particle overlaps particle {j} at {:?}; move it or set allow_overlap",
                                world.particles.position[j].as_slice()
                            ),
                        ));
                    }
                }
                let i = world.particles.len();
                world.particles.push(
                    x,
                    Vec3::from(p.velocity),
                    Vec3::from(p.angular_velocity),
                    p.radius,
                    density,
                    material,
                );
                occ.add(&x, i);
            }
        }
        SourceSpec::Lattice {
            region,
            spacing,
            radius,
            jitter_xy,
            max_count,
            velocity,
        } => {
            region.validate(&format!("{field}.region"))?;
            radius.validate(&format!("{field}.radius"))?;
            let r_max = radius.max();
            if !(spacing.is_finite() && *spacing >= 2.0 * r_max + 2.0 * jitter_xy) {
                return Err(Error::input(
                    format!("{field}.spacing"),
                    spacing,
                    format!(
                        "must be at least the largest diameter plus twice the jitter ({:.4e} m)",
                        2.0 * r_max + 2.0 * jitter_xy
                    ),
                ));
            }
            if !(jitter_xy.is_finite() && *jitter_xy >= 0.0) {
                return Err(Error::input(format!("{field}.jitter_xy"), jitter_xy, "must be >= 0"));
            }
            let (lo, hi) = region.bounds();
            let (ox, oy) = match region {
                Region::Cylinder { axis, .. } => (axis[0], axis[1]),
                Region::Box { min, .. } => (min[0], min[1]),
            };
            let ix = |o: f64, a: f64, b: f64| -> (i64, i64) {
                (((a - o) / spacing).ceil() as i64, ((b - o) / spacing).floor() as i64)
            };
            let (x0, x1) = ix(ox, lo.x, hi.x);
            let (y0, y1) = ix(oy, lo.y, hi.y);
            let nz = ((hi.z - lo.z) / spacing).floor() as i64;
            let mut placed = 0usize;
            'fill: for kz in 0..=nz {
                for ky in y0..=y1 {
                    for kx in x0..=x1 {
                        if max_count.is_some_and(|m| placed >= m) {
                            break 'fill;
                        }
                        let centre = Vec3::new(
                            ox + kx as f64 * spacing,
                            oy + ky as f64 * spacing,
                            lo.z + kz as f64 * spacing,
                        );
                        if !region.holds(&centre, 0.0) {
                            continue;
                        }
                        let r = radius.draw(rng);
                        let jx = if *jitter_xy > 0.0 {
                            rng.range(-jitter_xy, *jitter_xy)
                        } else {
                            0.0
                        };
                        let jy = if *jitter_xy > 0.0 {
                            rng.range(-jitter_xy, *jitter_xy)
                        } else {
                            0.0
                        };
                        let x = centre + Vec3::new(jx, jy, 0.0);
                        world
                            .particles
                            .push(x, Vec3::from(*velocity), Vec3::zeros(), r, density, material);
                        placed += 1;
                    }
                }
            }
            if placed == 0 {
                return Err(Error::input(
                    format!("{field}.region"),
                    "(empty)",
                    "no lattice site lies inside the region",
                ));
            }
        }
        SourceSpec::Random {
            region,
            count,
            radius,
            velocity,
        } => {
            random_fill(
                world,
                region,
                *count,
                radius,
                Vec3::from(*velocity),
                material,
                density,
                rng,
                field,
            )?;
        }
        SourceSpec::Pour {
            region,
            count,
            radius,
            max_time,
            ..
        } => {
            if !(max_time.is_finite() && *max_time > 0.0) {
                return Err(Error::input(
                    format!("{field}.max_time"),
                    max_time,
                    "must be a positive time in s",
                ));
            }
            random_fill(
                world,
                region,
                *count,
                radius,
                Vec3::zeros(),
                material,
                density,
                rng,
                field,
            )?;
        }
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn random_fill(
    world: &mut World,
    region: &Region,
    count: usize,
    radius: &RadiusSpec,
    velocity: Vec3,
    material: u16,
    density: f64,
    rng: &mut SplitMix64,
    field: &str,
) -> Result<()> {
    region.validate(&format!("{field}.region"))?;
    radius.validate(&format!("{field}.radius"))?;
    if count == 0 {
        return Err(Error::input(
            format!("{field}.count"),
            0,
            "insert at least one particle",
        ));
    }
    let (lo, hi) = region.bounds();
    let mut occ = Occupancy::new(world, radius.max());
    let attempts_per = 2000;
    for k in 0..count {
        let r = radius.draw(rng);
        let mut ok = false;
        for _ in 0..attempts_per {
            let x = Vec3::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y), rng.range(lo.z, hi.z));
            if region.holds(&x, r) && occ.overlapping(world, &x, r).is_none() {
                let i = world.particles.len();
                world.particles.push(x, velocity, Vec3::zeros(), r, density, material);
                occ.add(&x, i);
                ok = true;
                break;
            }
        }
        if !ok {
            return Err(Error::input(
                format!("{field}.count"),
                count,
                format!("placed only {k} non-overlapping particles after {attempts_per} attempts for the next one; enlarge the region or insert fewer"),
            ));
        }
    }
    Ok(())
}

/// Every particle must start inside every wall (up to the overlap limit)
/// and below the piston.
pub fn check_inside_walls(world: &World) -> Result<()> {
    let p = &world.particles;
    for i in 0..p.len() {
        for w in &world.walls {
            let d = w.distance(&p.position[i]);
            if d < p.radius[i] * (1.0 - world.max_overlap_fraction) {
                let field = if w.name == "piston" {
                    "container.piston.z".to_string()
                } else {
                    format!("wall `{}`", w.name)
                };
                return Err(Error::input(
                    field,
                    format!("particle {i} at {:?}", p.position[i].as_slice()),
                    format!("the particle starts {:.3e} m from the wall surface, closer than its radius allows; move the wall or the particle", d),
                ));
            }
        }
    }
    Ok(())
}

/// Runs the world until the rest criterion holds (§G4), then resets time,
/// step count and ledger.
pub fn settle(world: &mut World, rest: &RestCriterion, max_time: f64, field: &str) -> Result<()> {
    let mut stepper = crate::step::Stepper::new();
    stepper.prime(world)?;
    let check_every = ((1e-3 / world.dt).ceil() as u64).max(10);
    let t0 = world.time;
    loop {
        stepper.steps_to_observation(world, check_every)?;
        let obs = crate::observe::observe(world, &stepper, 0);
        if rest.at_rest(world, &obs) {
            break;
        }
        if world.time - t0 > max_time {
            return Err(Error::input(
                format!("{field}.max_time"),
                max_time,
                format!(
                    "the pour was not at rest after {max_time} s (kinetic {:.3e} J, max speed {:.3e} m/s, unbalanced force {:.3e}); allow more time or loosen `rest`",
                    obs.kinetic + obs.rotational,
                    obs.max_speed,
                    obs.unbalanced_force
                ),
            ));
        }
    }
    world.time = 0.0;
    world.step = 0;
    world.ledger = Default::default();
    Ok(())
}
