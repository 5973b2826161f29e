//! §E4: a sphere released on an incline of slope α stays at rest, rolls
//! without slip, or slides, each as the closed form says.

mod common;

use granudem::closed_form::incline::{motion, Regime};
use granudem::contact::ContactState;
use granudem::step::Stepper;

const G: f64 = 9.81;

struct Run {
    /// Acceleration along the slope between t = 0.2 s and 0.6 s, m/s².
    accel: f64,
    /// Largest speed seen, m/s.
    max_speed: f64,
    /// States seen after the first 10 ms.
    states: Vec<ContactState>,
}

fn release(alpha_deg: f64, mu_s: f64, mu_k: f64, tan_theta_r: f64) -> Run {
    let mut scene = common::example("incline");
    let a = alpha_deg.to_radians();
    scene["gravity"] = serde_json::json!([G * a.sin(), 0.0, -G * a.cos()]);
    scene["contact"]["mu_s"] = mu_s.into();
    scene["contact"]["mu_k"] = mu_k.into();
    scene["contact"]["tan_theta_r"] = tan_theta_r.into();
    // Start at the static overlap under the normal component of gravity.
    let p = &scene["particles"][0]["source"]["particles"][0];
    let r = p["radius"].as_f64().unwrap();
    let mat = &scene["materials"]["grain"];
    let (e, nu, rho) = (
        mat["youngs_modulus"].as_f64().unwrap(),
        mat["poisson_ratio"].as_f64().unwrap(),
        mat["density"].as_f64().unwrap(),
    );
    let k = 4.0 / 3.0 * (e / (1.0 - nu * nu) / 2.0) * r.sqrt();
    let m = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * rho;
    let h = (m * G * a.cos() / k).powf(2.0 / 3.0);
    scene["particles"][0]["source"]["particles"][0]["position"] = serde_json::json!([0.0, 0.0, r - h]);
    let built = common::build(&scene);
    let mut world = built.world;
    let mut stepper = Stepper::new();
    stepper.prime(&mut world).unwrap();
    let (mut v02, mut v06) = (None, None);
    let mut max_speed: f64 = 0.0;
    let mut states = Vec::new();
    while world.time < 0.6 {
        stepper.step(&mut world).unwrap();
        let v = world.particles.velocity[0];
        max_speed = max_speed.max(v.norm());
        if world.time > 0.01 && !states.contains(&world.wall_state[0]) {
            states.push(world.wall_state[0]);
        }
        if v02.is_none() && world.time >= 0.2 {
            v02 = Some((world.time, v.x));
        }
    }
    v06.get_or_insert((world.time, world.particles.velocity[0].x));
    let ((t1, a1), (t2, a2)) = (v02.unwrap(), v06.unwrap());
    Run {
        accel: (a2 - a1) / (t2 - t1),
        max_speed,
        states,
    }
}

#[test]
fn at_rest_below_the_rolling_angle() {
    let (tan_r, alpha) = (0.1, 4.0f64); // tan 4° = 0.0699 < 0.1
    let (regime, _) = motion(alpha.to_radians(), G, 0.4, 0.3, tan_r);
    assert_eq!(regime, Regime::Rest);
    let run = release(alpha, 0.4, 0.3, tan_r);
    println!(
        "α = {alpha}°, tanθr = {tan_r}: max speed {:.3e} m/s, states {:?}",
        run.max_speed, run.states
    );
    assert!(
        run.max_speed < 1e-9,
        "should stay at rest: max speed {:.3e} m/s",
        run.max_speed
    );
    assert_eq!(run.states, vec![ContactState::Static], "states seen: {:?}", run.states);
}

#[test]
fn rolls_without_slip_above_the_rolling_angle() {
    for &(alpha, tan_r) in &[(10.0, 0.05), (10.0, 0.0), (16.0, 0.0)] {
        let (regime, expected) = motion(f64::to_radians(alpha), G, 0.1, 0.08, tan_r);
        assert_eq!(regime, Regime::Rolling, "α = {alpha}° should roll (tan α ≤ 3.5 μs)");
        let run = release(alpha, 0.1, 0.08, tan_r);
        let e = common::rel(run.accel, expected);
        println!(
            "α = {alpha}°, tanθr = {tan_r}: a = {:.6} vs {:.6} m/s² ({e:.2e}); states {:?}",
            run.accel, expected, run.states
        );
        assert!(
            e < 5e-3,
            "rolling acceleration at α = {alpha}°: measured {} expected {} (rel {e:.2e} > 5e-3)",
            run.accel,
            expected
        );
        assert!(
            run.states
                .iter()
                .all(|s| *s == ContactState::Rolling || *s == ContactState::Static),
            "must not slide: states {:?}",
            run.states
        );
    }
}

#[test]
fn slides_above_three_and_a_half_mu_s() {
    // tan 20° = 0.364 > 3.5 μs = 0.35.
    let (alpha, mu_s, mu_k) = (20.0, 0.1, 0.08);
    let (regime, expected) = motion(f64::to_radians(alpha), G, mu_s, mu_k, 0.0);
    assert_eq!(regime, Regime::Sliding);
    let run = release(alpha, mu_s, mu_k, 0.0);
    let e = common::rel(run.accel, expected);
    println!(
        "α = {alpha}°: a = {:.6} vs {:.6} m/s² ({e:.2e}); states {:?}",
        run.accel, expected, run.states
    );
    assert!(
        e < 5e-3,
        "sliding acceleration: measured {} expected {} (rel {e:.2e})",
        run.accel,
        expected
    );
    assert_eq!(run.states, vec![ContactState::Sliding], "states seen: {:?}", run.states);
}
