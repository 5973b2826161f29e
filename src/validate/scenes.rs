//! Scenes of the validation catalogue, built as JSON like any user scene
//! (so that validation goes through the same parsing and building), and
//! the measurement of a single impact.

use serde_json::{json, Value};

use crate::scene::{Built, Scene};
use crate::step::Stepper;
use crate::world::World;

/// Standard gravity used by the closed forms, m/s².
pub const G: f64 = 9.81;

/// An isotropic elastic material.
#[derive(Debug, Clone, Copy)]
pub struct Mat {
    /// Young's modulus E, Pa.
    pub e: f64,
    /// Poisson's ratio ν.
    pub nu: f64,
    /// Density ρ, kg/m³.
    pub rho: f64,
}

impl Mat {
    pub fn json(&self) -> Value {
        json!({"youngs_modulus": self.e, "poisson_ratio": self.nu, "density": self.rho})
    }
    /// V = E/(1 − ν²), Pa.
    pub fn plane_modulus(&self) -> f64 {
        self.e / (1.0 - self.nu * self.nu)
    }
    /// Mass of a sphere of radius r, kg.
    pub fn mass(&self, r: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * self.rho
    }
    /// A material so stiff that E* equals this one's V to 1e-9 (a rigid wall).
    pub fn rigid_partner(&self) -> Mat {
        Mat {
            e: self.e * 1e9,
            nu: self.nu,
            rho: self.rho,
        }
    }
}

/// Soft grain of the paper's draw shot and incline (experiments/*.json).
pub const GRAIN: Mat = Mat {
    e: 1e7,
    nu: 0.3,
    rho: 2500.0,
};
/// Glass of experiments/hertz_impact.json.
pub const GLASS: Mat = Mat {
    e: 63e9,
    nu: 0.2,
    rho: 2500.0,
};

/// Static overlap of a sphere of radius `r` resting on a plane of the same
/// material under a normal load `weight`: h = (W/k)^{2/3}, k = (4/3) E* √R.
pub fn static_overlap(mat: Mat, r: f64, weight: f64) -> f64 {
    let e_star = mat.plane_modulus() / 2.0;
    let k = 4.0 / 3.0 * e_star * r.sqrt();
    (weight / k).powf(2.0 / 3.0)
}

/// A particle of an explicit list.
pub fn particle(position: [f64; 3], radius: f64, velocity: [f64; 3], omega: [f64; 3]) -> Value {
    json!({"position": position, "radius": radius, "velocity": velocity, "angular_velocity": omega})
}

/// Spheres of one material, optionally above the plane z = 0 (of material
/// `wall`, the grain's by default), with the paper's law.
pub fn scene(mat: Mat, wall: Option<Option<Mat>>, particles: Vec<Value>, contact: Value, gravity: [f64; 3]) -> Value {
    let mut materials = json!({"grain": mat.json()});
    let walls = match wall {
        None => json!([]),
        Some(None) => json!([{"kind": "plane", "name": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}]),
        Some(Some(w)) => {
            materials["wall"] = w.json();
            json!([{"kind": "plane", "name": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "material": "wall"}])
        }
    };
    let mut law = json!({"law": "oquendo_munoz_2008"});
    for (k, v) in contact.as_object().expect("contact is an object") {
        law[k] = v.clone();
    }
    json!({
        "version": 1,
        "materials": materials,
        "contact": law,
        "gravity": gravity,
        "walls": walls,
        "particles": [{"material": "grain", "source": {"kind": "explicit", "particles": particles}}],
        "time": {"integrator": "verlet", "dt_fraction": crate::timestep::DEFAULT_FRACTION, "duration": 1.0},
        "output": {"rows": 10, "interior_samples": 0}
    })
}

/// Sets the time step to `dt` seconds (forced past the guard) and the integrator.
pub fn set_dt(v: &mut Value, dt: f64, integrator: &str) {
    v["time"] = json!({"integrator": integrator, "dt": dt, "duration": 1.0, "force_dt": true});
}

/// Parses and builds a scene.
pub fn build(v: &Value) -> crate::Result<Built> {
    Scene::from_json(&v.to_string(), "validate")?.build()
}

/// Builds a scene and primes a stepper on it.
pub fn start(v: &Value) -> crate::Result<(Built, Stepper)> {
    let mut built = build(v)?;
    let mut st = Stepper::new();
    st.prime(&mut built.world)?;
    Ok((built, st))
}

/// What one impact did.
#[derive(Debug, Clone, Copy)]
pub struct Impact {
    /// Largest overlap seen, m.
    pub h_max: f64,
    /// Contact duration (crossings of zero gap interpolated), s.
    pub t_c: f64,
    /// Time when the gap first closed, s.
    pub t_in: f64,
    /// Normal relative approach speed before, m/s (positive).
    pub vn_in: f64,
    /// Normal relative separation speed after, m/s (positive).
    pub vn_out: f64,
    /// Steps taken in contact.
    pub steps_in_contact: u64,
}

impl Impact {
    /// Coefficient of normal restitution.
    pub fn restitution(&self) -> f64 {
        self.vn_out / self.vn_in
    }
}

/// Gap between particle 0 and the plane z = 0 (`pair == false`) or
/// particle 1, and the normal relative velocity (positive when separating).
pub fn gap(w: &World, pair: bool) -> (f64, f64) {
    let p = &w.particles;
    if pair {
        let d = p.position[0] - p.position[1];
        let n = d / d.norm();
        (
            d.norm() - p.radius[0] - p.radius[1],
            (p.velocity[0] - p.velocity[1]).dot(&n),
        )
    } else {
        (p.position[0].z - p.radius[0], p.velocity[0].z)
    }
}

/// Runs until one impact is over (the bodies separated and one more step of
/// free flight taken), at most `max_time` s of simulated time.
pub fn impact(world: &mut World, st: &mut Stepper, pair: bool, max_time: f64) -> crate::Result<Impact> {
    let (g0, vn0) = gap(world, pair);
    let mut prev = (world.time, g0);
    let (mut t_in, mut t_out) = (None, None);
    let mut h_max: f64 = 0.0;
    let mut steps_in_contact = 0;
    let t_end = world.time + max_time;
    while t_out.is_none() {
        st.step(world)?;
        let (g, _) = gap(world, pair);
        h_max = h_max.max(-g);
        if g < 0.0 {
            steps_in_contact += 1;
        }
        // Between steps the motion at the crossings is free flight (the
        // force starts as h^{3/2}): linear interpolation is accurate.
        if t_in.is_none() && g < 0.0 {
            t_in = Some(prev.0 + (world.time - prev.0) * prev.1 / (prev.1 - g));
        }
        if t_in.is_some() && g > 0.0 && prev.1 <= 0.0 {
            t_out = Some(prev.0 + (world.time - prev.0) * (-prev.1) / (g - prev.1));
        }
        prev = (world.time, g);
        if world.time > t_end {
            return Err(crate::Error::Failed(format!(
                "no rebound within {max_time:.3e} s (gap {g:.3e} m)"
            )));
        }
    }
    st.step(world)?;
    let (_, vn1) = gap(world, pair);
    let t_in = t_in.unwrap_or(f64::NAN);
    Ok(Impact {
        h_max,
        t_c: t_out.unwrap_or(f64::NAN) - t_in,
        t_in,
        vn_in: -vn0,
        vn_out: vn1,
        steps_in_contact,
    })
}

/// The exact Hertz contact-time constant 2 ∫0^1 dx/√(1 − x^{5/2}) =
/// (4/5) B(2/5, 1/2) = 2.943275… (the spec quotes 2.9432, and
/// `timestep::hertz_impact` uses that, 2.5e-5 relative below it).
/// Computed by Gauss–Legendre quadrature after x = 1 − s², which removes
/// the endpoint singularity; 20 panels of 8 points reach round-off.
pub fn hertz_time_constant() -> f64 {
    const X: [f64; 4] = [
        0.1834346424956498,
        0.5255324099163290,
        0.7966664774136267,
        0.9602898564975363,
    ];
    const W: [f64; 4] = [
        0.3626837833783620,
        0.3137066458778873,
        0.2223810344533745,
        0.1012285362903763,
    ];
    let f = |s: f64| {
        // dx = 2 s ds, 1 − x^{5/2} with x = 1 − s².
        let x: f64 = 1.0 - s * s;
        2.0 * s / (1.0 - x.powf(2.5)).sqrt()
    };
    let panels = 20;
    let mut sum = 0.0;
    for k in 0..panels {
        let (a, b) = (k as f64 / panels as f64, (k + 1) as f64 / panels as f64);
        let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
        for (x, w) in X.iter().zip(W) {
            sum += w * h * (f(c + h * x) + f(c - h * x));
        }
    }
    2.0 * sum
}

/// h_max and t_c of the elastic Hertz impact with the exact constant.
pub fn hertz_closed_form(reduced_mass: f64, reduced_radius: f64, e_star: f64, v0: f64) -> (f64, f64) {
    let (h, _) = crate::timestep::hertz_impact(reduced_mass, reduced_radius, e_star, v0);
    (h, hertz_time_constant() * h / v0)
}

#[cfg(test)]
mod tests {
    #[test]
    fn time_constant_is_the_beta_function_value() {
        // (4/5) B(2/5, 1/2) = (4/5) Γ(2/5) Γ(1/2) / Γ(9/10).
        let c = super::hertz_time_constant();
        assert!((c - 2.9432751).abs() < 2e-7, "{c}");
    }
}
