//! Observables (§O): energies (from [`crate::energy`]) and the ledger's
//! closure, momenta, contacts by state, coordination number, void ratio
//! (global and interior), pressures from the walls and from the
//! Love–Weber stress, and the rest criterion (§G4).

use serde::Serialize;

use crate::forces::StateCounts;
use crate::particles::Vec3;
use crate::step::Stepper;
use crate::world::{Ledger, World};

pub use crate::energy::{
    elastic_energy, energy_scale, lowest_bottom, potential_energy, potential_reference, total_energy,
};

/// Pressures measured on a cylindrical container: the sample's mean stress
/// from the forces its boundary exerts ([`wall_pressures`]).
#[derive(Debug, Clone, Copy, Serialize, Default, PartialEq)]
pub struct WallPressures {
    /// Floor normal load / area, Pa.
    pub floor_pa: f64,
    /// Piston normal load / area, Pa (0 without a piston).
    pub piston_pa: f64,
    /// σ_v: the sample's mean vertical stress σ̄_zz from its boundary, Pa
    /// (the mean of floor and piston when the side wall carries no shear
    /// and gravity is negligible).
    pub vertical_pa: f64,
    /// σ_h: the mean horizontal stress (σ̄_xx + σ̄_yy)/2 from the boundary,
    /// Pa (the side wall's normal load / lateral area of the sample when the
    /// floor and piston carry no shear).
    pub horizontal_pa: f64,
    /// p = (σ_v + 2 σ_h)/3 = tr σ̄/3, Pa.
    pub mean_pa: f64,
    /// Mean vertical shear the side wall exerts on the grains over the
    /// sample's lateral area, Pa (positive upward: the load the wall's
    /// friction takes off the floor, Janssen's effect).
    pub side_shear_pa: f64,
}

/// Everything a row of `series.csv` and the summary report.
#[derive(Debug, Clone, Serialize)]
pub struct Observation {
    pub time: f64,
    pub step: u64,
    pub kinetic: f64,
    pub rotational: f64,
    pub elastic: f64,
    pub potential: f64,
    pub ledger: Ledger,
    /// Closure error of the ledger, J.
    pub closure: f64,
    /// Closure relative to the energy scale.
    pub closure_rel: f64,
    pub momentum: [f64; 3],
    pub angular_momentum: [f64; 3],
    pub contacts: StateCounts,
    /// (2 C_pp + C_pw)/N.
    pub coordination: f64,
    pub max_speed: f64,
    /// Mean |net force| / mean |contact force| (YADE's unbalancedForce).
    pub unbalanced_force: f64,
    /// Bed height: highest particle top above the floor, m.
    pub bed_height: f64,
    pub void_ratio: Option<f64>,
    pub void_ratio_interior: Option<f64>,
    pub wall_pressures: Option<WallPressures>,
    /// Love–Weber mean stress tr σ/3 over the container volume, Pa.
    pub love_weber_pa: Option<f64>,
    /// The stick solve's residual (eq. 7): RMS contact-point slip speed of
    /// the contacts labelled static, m/s (0 without any).
    pub static_slip_rms: f64,
    /// RMS rolling speed R'* |(ω_i − ω_j)_t| of the contacts labelled
    /// static, m/s (0 without any).
    pub static_roll_rms: f64,
    /// Touching contacts whose twisting torque (eq. 2) is its no-reversal
    /// cap: the time step does not resolve the printed law there.
    pub twist_capped: usize,
}

/// Each particle's touching contacts (pairs and walls) by state: static,
/// rolling, sliding. Read by `track.csv` and the ParaView files.
pub fn contact_states(world: &World, f: &crate::forces::Forces) -> Vec<[usize; 3]> {
    use crate::contact::ContactState;
    let mut states = vec![[0usize; 3]; world.particles.len()];
    let mut count = |i: usize, state: ContactState| match state {
        ContactState::Static => states[i][0] += 1,
        ContactState::Rolling => states[i][1] += 1,
        ContactState::Sliding => states[i][2] += 1,
        ContactState::Open => {}
    };
    for (k, r) in f.pair.iter().enumerate().filter(|(_, r)| r.touching()) {
        let [i, j] = world.neighbours.pairs[k];
        count(i as usize, r.state);
        count(j as usize, r.state);
    }
    let walls = world.walls.len().max(1);
    for (k, r) in f.wall.iter().enumerate().filter(|(_, r)| r.touching()) {
        count(k / walls, r.state);
    }
    states
}

/// The stick solve's residual and the twist caps (see [`Observation`]):
/// (RMS slip speed, RMS roll speed, twist-capped count).
fn contact_residuals(world: &World, f: &crate::forces::Forces) -> (f64, f64, usize) {
    let p = &world.particles;
    let (mut slip2, mut roll2, mut statics, mut capped) = (0.0, 0.0, 0usize, 0usize);
    let mut add = |r: &crate::forces::ContactResult, i: usize, v_j: Vec3, w_j: Vec3, lever_roll: f64| {
        capped += r.twist_capped as usize;
        if r.state != crate::contact::ContactState::Static {
            return;
        }
        let n = r.normal;
        let v = (p.velocity[i] + p.angular_velocity[i].cross(&(-r.lever_i * n))) - (v_j + w_j.cross(&(r.lever_j * n)));
        let slip = v - v.dot(&n) * n;
        let spin = p.angular_velocity[i] - w_j;
        let roll = (spin - spin.dot(&n) * n) * lever_roll;
        slip2 += slip.norm_squared();
        roll2 += roll.norm_squared();
        statics += 1;
    };
    for (k, r) in f.pair.iter().enumerate().filter(|(_, r)| r.touching()) {
        let [i, j] = world.neighbours.pairs[k];
        let (i, j) = (i as usize, j as usize);
        let omega_j = p.angular_velocity[j];
        let lever = r.lever_i * r.lever_j / (r.lever_i + r.lever_j);
        // The pair's j moves: its contact point velocity is v_j + ω_j × (R'_j n̂).
        add(r, i, p.velocity[j], omega_j, lever);
    }
    let walls = world.walls.len();
    for (k, r) in f.wall.iter().enumerate().filter(|(_, r)| r.touching()) {
        let (i, w) = (k / walls.max(1), k % walls.max(1));
        add(r, i, world.walls[w].velocity, Vec3::zeros(), r.lever_i);
    }
    let rms = |x: f64| if statics > 0 { (x / statics as f64).sqrt() } else { 0.0 };
    (rms(slip2), rms(roll2), capped)
}

/// Observes the world now. `interior_samples` points estimate the interior
/// void ratio (0 skips it).
pub fn observe(world: &World, stepper: &Stepper, interior_samples: usize) -> Observation {
    let p = &world.particles;
    let n = p.len();
    let f = &stepper.forces;
    let kinetic = world.kinetic_energy();
    let rotational = world.rotational_energy();
    let elastic = elastic_energy(world);
    let potential = potential_energy(world);
    let closure = kinetic + rotational + elastic + potential + world.ledger.dissipated()
        - world.ledger.wall_work
        - stepper.initial_energy;
    let pair_contacts = f.pair.iter().filter(|r| r.touching()).count();
    let wall_contacts = f.wall.iter().filter(|r| r.touching()).count();
    let coordination = if n > 0 {
        (2 * pair_contacts + wall_contacts) as f64 / n as f64
    } else {
        0.0
    };
    let max_speed = p.velocity.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let mean_net = p.force.iter().map(|x| x.norm()).sum::<f64>() / n.max(1) as f64;
    let contact_sum: f64 = f
        .pair
        .iter()
        .chain(f.wall.iter())
        .filter(|r| r.touching())
        .map(|r| r.force().norm())
        .sum();
    let contact_count = pair_contacts + wall_contacts;
    let unbalanced_force = if contact_count > 0 {
        mean_net / (contact_sum / contact_count as f64)
    } else {
        f64::INFINITY
    };
    let floor_z = potential_reference(world);
    let bed_height = (0..n).map(|i| p.position[i].z + p.radius[i]).fold(floor_z, f64::max) - floor_z;
    let mut obs = Observation {
        time: world.time,
        step: world.step,
        kinetic,
        rotational,
        elastic,
        potential,
        ledger: world.ledger,
        closure,
        closure_rel: closure / stepper.energy_scale.max(f64::MIN_POSITIVE),
        momentum: world.momentum().into(),
        angular_momentum: world.angular_momentum().into(),
        contacts: f.counts,
        coordination,
        max_speed,
        unbalanced_force,
        bed_height,
        void_ratio: None,
        void_ratio_interior: None,
        wall_pressures: None,
        love_weber_pa: None,
        static_slip_rms: 0.0,
        static_roll_rms: 0.0,
        twist_capped: 0,
    };
    (obs.static_slip_rms, obs.static_roll_rms, obs.twist_capped) = contact_residuals(world, f);
    if let Some(c) = world.container {
        let height = match c.piston {
            Some(k) => world.walls[k]
                .plane_point()
                .map(|(x, _)| x.z - c.floor_z)
                .unwrap_or(bed_height),
            None => bed_height,
        };
        let area = std::f64::consts::PI * c.radius * c.radius;
        let volume = area * height;
        let solid = solid_volume(world, f);
        obs.void_ratio = Some((volume - solid) / solid);
        obs.wall_pressures = Some(wall_pressures(world, f, height));
        obs.love_weber_pa = Some(love_weber_trace(world, f) / (3.0 * volume));
        if interior_samples > 0 {
            obs.void_ratio_interior = interior_void_ratio(world, height, interior_samples);
        }
    }
    obs
}

/// Σ solid volume minus the lenses of overlapping pairs and the caps cut by
/// walls, m³.
fn solid_volume(world: &World, f: &crate::forces::Forces) -> f64 {
    let p = &world.particles;
    let mut v = p.solid_volume();
    let pi = std::f64::consts::PI;
    for (k, r) in f.pair.iter().enumerate() {
        if r.touching() {
            let [i, j] = world.neighbours.pairs[k];
            let (a, b) = (p.radius[i as usize], p.radius[j as usize]);
            let d = a + b - r.overlap;
            v -= pi * r.overlap.powi(2) * (d * d + 2.0 * d * (a + b) - 3.0 * (a - b).powi(2)) / (12.0 * d);
        }
    }
    let nw = world.walls.len();
    for (idx, r) in f.wall.iter().enumerate() {
        if r.touching() {
            let a = p.radius[idx / nw];
            v -= pi * r.overlap.powi(2) * (3.0 * a - r.overlap) / 3.0;
        }
    }
    v
}

/// The mean stress of a cylindrical sample of height `height` from its
/// boundary (compression positive):
///
/// σ̄ = −(1/V) [Σ_c (x_c − o) ⊗ f_c + Σ_i m_i (x_i − o) ⊗ g]
///
/// over the wall contacts c (contact point x_c, force f_c on the grain) and
/// the grains i, V = π R² H, o on the axis at mid-height: the divergence
/// theorem applied to the grains' equilibrium, so at rest it is the
/// Love–Weber stress exactly (pairs' forces cancel at their common contact
/// point), whatever the walls' friction. Where the side wall's friction
/// carries part of the load, the mean of the floor and piston stresses is
/// not the sample's mean σ_zz (the stress decays from the piston down,
/// Janssen's effect): the shear's moment about mid-height corrects it. Out
/// of equilibrium the two differ by the grains' inertia, Σ m a ⊗ x / V.
pub fn wall_pressures(world: &World, f: &crate::forces::Forces, height: f64) -> WallPressures {
    let c = world.container.expect("wall pressures need a container");
    let p = &world.particles;
    let area = std::f64::consts::PI * c.radius * c.radius;
    let volume = area * height;
    let lateral = 2.0 * std::f64::consts::PI * c.radius * height;
    let o = Vec3::new(c.axis_x, c.axis_y, c.floor_z + 0.5 * height);
    let nw = world.walls.len().max(1);
    let (mut trace, mut zz, mut side_shear) = (0.0, 0.0, 0.0);
    for (k, r) in f.wall.iter().enumerate().filter(|(_, r)| r.touching()) {
        let (i, w) = (k / nw, k % nw);
        let force = r.force();
        let arm = p.position[i] - r.lever_i * r.normal - o;
        trace += arm.dot(&force);
        zz += arm.z * force.z;
        if w == c.side {
            side_shear += force.z;
        }
    }
    for i in 0..p.len() {
        let arm = p.position[i] - o;
        let weight = p.mass[i] * world.gravity;
        trace += arm.dot(&weight);
        zz += arm.z * weight.z;
    }
    let (mean, vertical) = (-trace / (3.0 * volume), -zz / volume);
    WallPressures {
        floor_pa: world.walls[c.floor].normal_load / area,
        piston_pa: c.piston.map(|k| world.walls[k].normal_load / area).unwrap_or(0.0),
        vertical_pa: vertical,
        horizontal_pa: 0.5 * (3.0 * mean - vertical),
        mean_pa: mean,
        side_shear_pa: side_shear / lateral,
    }
}

/// tr Σ_c f^c ⊗ l^c (compression positive), N m.
fn love_weber_trace(world: &World, f: &crate::forces::Forces) -> f64 {
    let p = &world.particles;
    let mut tr = 0.0;
    for (k, r) in f.pair.iter().enumerate() {
        if r.touching() {
            let [i, j] = world.neighbours.pairs[k];
            tr += r.force().dot(&(p.position[i as usize] - p.position[j as usize]));
        }
    }
    for r in f.wall.iter().filter(|r| r.touching()) {
        tr += r.force().dot(&(r.lever_i * r.normal));
    }
    tr
}

/// Void ratio of the interior of the sample, at least two largest
/// diameters from every wall (side, floor, and top of the sample), by
/// quasi-random (Halton 2, 3, 5) sampling of the region. None when the
/// region is empty.
pub fn interior_void_ratio(world: &World, height: f64, samples: usize) -> Option<f64> {
    let c = world.container?;
    let p = &world.particles;
    let margin = 4.0 * p.max_radius();
    let (r_in, z0, z1) = (c.radius - margin, c.floor_z + margin, c.floor_z + height - margin);
    if r_in <= 0.0 || z1 <= z0 {
        return None;
    }
    // Uniform grid of cell 2 R_max over the region for point queries.
    let cell = 2.0 * p.max_radius();
    let lo = Vec3::new(c.axis_x - r_in - cell, c.axis_y - r_in - cell, z0 - cell);
    let dims = [
        ((2.0 * (r_in + cell)) / cell).ceil() as usize + 1,
        ((2.0 * (r_in + cell)) / cell).ceil() as usize + 1,
        ((z1 - z0 + 2.0 * cell) / cell).ceil() as usize + 1,
    ];
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
    let key = |x: &Vec3| -> Option<usize> {
        let k = [0, 1, 2].map(|a| ((x[a] - lo[a]) / cell).floor());
        if (0..3).any(|a| k[a] < 0.0 || k[a] >= dims[a] as f64) {
            return None;
        }
        Some((k[2] as usize * dims[1] + k[1] as usize) * dims[0] + k[0] as usize)
    };
    for i in 0..p.len() {
        if let Some(k) = key(&p.position[i]) {
            grid[k].push(i as u32);
        }
    }
    let mut inside = 0usize;
    for s in 1..=samples {
        let (u, v, w) = (halton(s, 2), halton(s, 3), halton(s, 5));
        let rr = r_in * u.sqrt();
        let th = 2.0 * std::f64::consts::PI * v;
        let x = Vec3::new(c.axis_x + rr * th.cos(), c.axis_y + rr * th.sin(), z0 + (z1 - z0) * w);
        let k = [0, 1, 2].map(|a| ((x[a] - lo[a]) / cell).floor() as i64);
        let mut hit = false;
        'search: for dz in -1..=1 {
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let q = [k[0] + dx, k[1] + dy, k[2] + dz];
                    if (0..3).any(|a| q[a] < 0 || q[a] >= dims[a] as i64) {
                        continue;
                    }
                    let idx = (q[2] as usize * dims[1] + q[1] as usize) * dims[0] + q[0] as usize;
                    for &j in &grid[idx] {
                        if (p.position[j as usize] - x).norm_squared() < p.radius[j as usize].powi(2) {
                            hit = true;
                            break 'search;
                        }
                    }
                }
            }
        }
        inside += hit as usize;
    }
    let solid_fraction = inside as f64 / samples as f64;
    (solid_fraction > 0.0).then(|| (1.0 - solid_fraction) / solid_fraction)
}

/// The k-th element of the van der Corput sequence in `base`.
fn halton(mut k: usize, base: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while k > 0 {
        f /= base as f64;
        r += f * (k % base) as f64;
        k /= base;
    }
    r
}

/// Rest criterion of §G4.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct RestCriterion {
    /// Largest (translational + rotational) kinetic energy per particle over
    /// m̄ |g| d̄ (the work of lifting a mean grain by one diameter). Default 1e-6.
    #[serde(default = "default_kinetic_ratio")]
    pub kinetic_ratio: f64,
    /// Largest particle speed over √(|g| d̄). Default 1e-2 (1.4 mm/s for
    /// 2 mm grains: a grain creeping off a saddle at the rolling threshold
    /// can keep a stricter bound from ever holding).
    #[serde(default = "default_speed_ratio")]
    pub speed_ratio: f64,
    /// Largest unbalanced-force ratio (YADE's `unbalancedForce`). Default 1e-2.
    #[serde(default = "default_unbalanced")]
    pub unbalanced_force: f64,
}

fn default_kinetic_ratio() -> f64 {
    1e-6
}
fn default_speed_ratio() -> f64 {
    1e-2
}
fn default_unbalanced() -> f64 {
    1e-2
}

impl Default for RestCriterion {
    fn default() -> Self {
        RestCriterion {
            kinetic_ratio: default_kinetic_ratio(),
            speed_ratio: default_speed_ratio(),
            unbalanced_force: default_unbalanced(),
        }
    }
}

impl RestCriterion {
    /// Whether the world is at rest by this criterion (needs gravity).
    pub fn at_rest(&self, world: &World, obs: &Observation) -> bool {
        let p = &world.particles;
        let n = p.len().max(1) as f64;
        let g = world.gravity.norm();
        let m = p.mass.iter().sum::<f64>() / n;
        let d = 2.0 * p.radius.iter().sum::<f64>() / n;
        let e_ref = m * g * d;
        (obs.kinetic + obs.rotational) / n <= self.kinetic_ratio * e_ref
            && obs.max_speed <= self.speed_ratio * (g * d).sqrt()
            && obs.unbalanced_force <= self.unbalanced_force
    }
}
