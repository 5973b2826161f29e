//! Time step (§I3): the critical times of a scene and the guard against a
//! time step that would be unsafe.
//!
//! - Rayleigh time T_R = π R √(ρ/G)/(0.1631 ν + 0.8766), minimum over the
//!   particles (the time a Rayleigh wave needs to cross a grain);
//! - Hertz contact time t_c = 2.9432 h_max/v with
//!   h_max = (15 m* v²/(16 E* √R*))^{2/5}, at the largest expected speed,
//!   shortest over particle–particle and particle–wall contacts.

use crate::error::{Error, Result};
use crate::world::World;

/// Default dt as a fraction of min(T_R, t_c).
pub const DEFAULT_FRACTION: f64 = 0.05;
/// A dt above this fraction of T_R is refused unless forced.
pub const SAFE_RAYLEIGH_FRACTION: f64 = 0.5;
/// A dt above this fraction of t_c is refused unless forced. Measured
/// (docs/stability.md, stability.csv of `validate`): the elastic impact
/// error is 4e-3–9e-3 at 0.1 t_c for E = 1e6–1e12 Pa and both integrators,
/// 1.1e-2–2.1e-2 at 0.2 t_c and ~5e-2 at 0.3 t_c; 0.2 admitted runs with
/// errors of a few percent, stable but not trustworthy.
pub const SAFE_CONTACT_FRACTION: f64 = 0.1;

/// The two critical times of a scene, s.
#[derive(Debug, Clone, Copy)]
pub struct CriticalTimes {
    pub rayleigh: f64,
    pub contact: f64,
}

impl CriticalTimes {
    pub fn critical(&self) -> f64 {
        self.rayleigh.min(self.contact)
    }
}

/// Maximum overlap and duration of an elastic Hertz impact at speed `v`:
/// (h_max, t_c).
pub fn hertz_impact(reduced_mass: f64, reduced_radius: f64, effective_modulus: f64, v: f64) -> (f64, f64) {
    let h_max = (15.0 * reduced_mass * v * v / (16.0 * effective_modulus * reduced_radius.sqrt())).powf(0.4);
    (h_max, 2.9432 * h_max / v)
}

/// The largest speed a scene can be expected to reach: initial speeds, free
/// fall from the highest particle to the lowest point, moving walls.
pub fn expected_speed(world: &World) -> f64 {
    let p = &world.particles;
    let mut v = p.velocity.iter().map(|v| v.norm()).fold(0.0, f64::max);
    for (x, w) in p.angular_velocity.iter().zip(&p.radius) {
        v = v.max(x.norm() * w);
    }
    let g = world.gravity.norm();
    if g > 0.0 && !p.is_empty() {
        let zs = p.position.iter().map(|x| x.z);
        let (lo, hi) = zs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| (a.min(z), b.max(z)));
        let floor = world.container.map(|c| c.floor_z).unwrap_or(lo).min(lo);
        v = v.max((2.0 * g * (hi - floor)).sqrt());
    }
    for w in &world.walls {
        v = v.max(w.velocity.norm());
    }
    v.max(1e-3)
}

/// Critical times of the world's particles and walls at impact speed `v`.
pub fn critical_times(world: &World, v: f64) -> CriticalTimes {
    let p = &world.particles;
    let mut rayleigh = f64::INFINITY;
    let mut contact = f64::INFINITY;
    // Each distinct (radius, material) is checked against itself and each wall.
    let mut seen: Vec<(u64, u16)> = Vec::new();
    for i in 0..p.len() {
        let key = (p.radius[i].to_bits(), p.material[i]);
        if seen.contains(&key) {
            continue;
        }
        if seen.len() < 64 {
            seen.push(key);
        }
        let mat = &world.materials[p.material[i] as usize];
        rayleigh = rayleigh.min(mat.rayleigh_time(p.radius[i]));
        let (m, r) = (p.mass[i], p.radius[i]);
        let (_, tc) = hertz_impact(0.5 * m, 0.5 * r, world.e_star(p.material[i], p.material[i]), v);
        contact = contact.min(tc);
        for w in &world.walls {
            let (_, tc) = hertz_impact(m, r, world.e_star(p.material[i], w.material), v);
            contact = contact.min(tc);
        }
    }
    CriticalTimes { rayleigh, contact }
}

/// Refuses a dt above the safe fractions, saying what to use instead.
pub fn guard(dt: f64, crit: &CriticalTimes, field: &str) -> Result<()> {
    let (fr, fc) = (dt / crit.rayleigh, dt / crit.contact);
    if fr > SAFE_RAYLEIGH_FRACTION || fc > SAFE_CONTACT_FRACTION {
        // The largest dt both limits allow, and the same as a fraction of
        // min(T_R, t_c) (what `time.dt_fraction` is a fraction of).
        let largest = (SAFE_RAYLEIGH_FRACTION * crit.rayleigh).min(SAFE_CONTACT_FRACTION * crit.contact);
        let fraction = largest / crit.critical();
        return Err(Error::input(
            field,
            format!("dt = {dt:.4e} s"),
            format!(
                "the time step is {fr:.3} Rayleigh times (T_R = {:.4e} s) and {fc:.3} Hertz contact times (t_c = {:.4e} s); \
                 the safe limits are {SAFE_RAYLEIGH_FRACTION} T_R and {SAFE_CONTACT_FRACTION} t_c. Use dt <= {largest:.3e} s \
                 (time.dt_fraction <= {fraction:.3}; the default is {DEFAULT_FRACTION}), or set time.force_dt = true to run anyway",
                crit.rayleigh, crit.contact
            ),
        ));
    }
    Ok(())
}
