//! The billiard closed-form check at a sweep point's μk and θr (§E8): the
//! retro draw shot of the paper's Fig. 1 with the point's contact law, its
//! slide-end time and time of rest against the closed form with R' = R − h.
//! The slide end is located within its step (`validate::billiard::SlideEnd`).
//!
//! The closed form does not depend on γn (the ball rests on the table in the
//! normal direction), and a sweep's γn is chosen for its grains (d = 2 mm,
//! softened E), not for the billiard ball (R = 10 mm, E = 10 MPa): with the
//! grains' γn = 5e5 the ball's normal contact is overdamped on a time scale
//! m/(γn √h) ≈ 4 µs, 200× below its Rayleigh time, which forced the time step
//! (and the cost: a minute per point) down for nothing. So the check keeps
//! the scene's own γn and takes μk, μs and tanθr from the point.

use serde::Serialize;

use crate::closed_form::billiard::DrawShot;
use crate::contact::ContactState;
use crate::error::Result;
use crate::scene::Scene;
use crate::step::Stepper;
use crate::validate::billiard::SlideEnd;

/// Relative errors of the draw shot at one parameter point.
#[derive(Debug, Clone, Copy, Serialize, serde::Deserialize, PartialEq)]
pub struct BilliardErrors {
    pub t1_rel_error: f64,
    pub v1_rel_error: f64,
    /// None when tanθr = 0 (the ball never stops).
    pub t_rest_rel_error: Option<f64>,
}

/// Runs the draw shot of `experiments/billiard.json` (embedded) with the
/// given contact parameters.
pub fn check(mu_k: f64, mu_s: f64, tan_theta_r: f64) -> Result<BilliardErrors> {
    let mut scene: serde_json::Value =
        serde_json::from_str(include_str!("../../experiments/billiard.json")).expect("embedded billiard scene");
    scene["contact"]["mu_k"] = mu_k.into();
    scene["contact"]["mu_s"] = mu_s.into();
    scene["contact"]["tan_theta_r"] = tan_theta_r.into();
    scene["output"]["ledger"] = false.into();
    let built = Scene::from_json(&scene.to_string(), "billiard")?.build()?;
    let mut world = built.world;
    let p = &world.particles;
    let (m, i, r) = (p.mass[0], p.inertia[0], p.radius[0]);
    let h = r - p.position[0].z;
    let theory = DrawShot {
        v0: p.velocity[0].x,
        omega0: p.angular_velocity[0].y,
        lever: r - h,
        mass: m,
        inertia: i,
        mu_k,
        tan_theta_r,
        g: -world.gravity.z,
    };
    let mut stepper = Stepper::new();
    stepper.prime(&mut world)?;
    let end = if tan_theta_r > 0.0 {
        1.2 * theory.t_rest()
    } else {
        1.2 * theory.t1()
    };
    let (mut t1, mut v1, mut t_rest) = (f64::NAN, f64::NAN, f64::NAN);
    let mut slide = SlideEnd::default();
    while world.time < end {
        stepper.step(&mut world)?;
        let s = world.wall_state[0];
        let (t, vx, wy) = (
            world.time,
            world.particles.velocity[0].x,
            world.particles.angular_velocity[0].y,
        );
        if t1.is_nan() && s == ContactState::Sliding {
            slide.sliding(t, vx, wy);
        } else if t1.is_nan() {
            (t1, v1, _) = slide.locate(theory.lever, t, vx, wy);
        }
        if !t1.is_nan() && t_rest.is_nan() && s == ContactState::Static {
            t_rest = world.time;
            if tan_theta_r > 0.0 {
                break;
            }
        }
    }
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    Ok(BilliardErrors {
        t1_rel_error: rel(t1, theory.t1()),
        v1_rel_error: rel(v1, theory.v1()),
        t_rest_rel_error: (tan_theta_r > 0.0).then(|| rel(t_rest, theory.t_rest())),
    })
}

#[cfg(test)]
mod tests {
    use super::check;

    /// At the embedded scene's time step, the check meets the validation's
    /// billiard tolerances (t1, v1 1e-3; t_rest 2e-3) at the default sweep's
    /// extreme μk and tanθr.
    #[test]
    fn meets_the_validation_tolerances_at_the_sweep_extremes() {
        for (mu_k, mu_s, tan_r) in [(0.15, 0.4, 0.02), (0.4, 0.8, 0.12)] {
            let e = check(mu_k, mu_s, tan_r).unwrap();
            let t_rest = e.t_rest_rel_error.unwrap();
            assert!(
                e.t1_rel_error <= 1e-3 && e.v1_rel_error <= 1e-3 && t_rest <= 2e-3,
                "billiard check at mu_k {mu_k}, tan_r {tan_r}: t1 {:.2e}, v1 {:.2e} (tolerance 1e-3), t_rest {t_rest:.2e} (2e-3)",
                e.t1_rel_error,
                e.v1_rel_error
            );
        }
    }
}
