//! §E4: a sphere released at rest on an incline (gravity tilted by α, the
//! plane horizontal) stays at rest, rolls without slip or slides, as the
//! closed form `closed_form::incline::motion` says.
//!
//! Tolerances (docs/validation.md):
//! - acceleration along the slope, from the velocities at 0.2 s and 0.6 s:
//!   1e-3, against the closed form with the simulator's lever R' = R − h
//!   (`closed_form::incline` is the rigid limit R' = R, which is off by
//!   ≈ 0.57 h/R = 1.5e-3 here for rolling); the velocities are read at step
//!   ends and the start-up oscillation of the normal force is damped by 0.2 s;
//! - at rest: largest speed below 1e-9 m/s (absolute: the contact must
//!   hold exactly, no creep);
//! - the state seen after 10 ms must be the regime's (a rolling or static
//!   contact for rolling, sliding only for sliding): 0 wrong steps;
//! - with the spring–dashpot–slider rolling resistance (a law composed of
//!   terms, [`sds_case_rows`]): the acceleration (a least-squares slope:
//!   the undamped tangential spring oscillates) 1e-3 as above; held, the
//!   mean displacement against the springs' static deflection, 1e-3.

use serde_json::json;

use super::scenes::{self, G, GRAIN};
use super::Row;
use crate::closed_form::incline::{motion, Regime};
use crate::contact::ContactState;

struct Run {
    accel: f64,
    max_speed: f64,
    wrong_states: usize,
}

/// The scene: a sphere of R = 1 cm at its static overlap on a plane, gravity
/// tilted by α (experiments/incline.json is α = 10°, μs = 0.4, μk = 0.3,
/// tanθr = 0.05).
pub fn scene(alpha_deg: f64, mu_s: f64, mu_k: f64, tan_theta_r: f64) -> serde_json::Value {
    let a = alpha_deg.to_radians();
    let r = 0.01;
    let m = GRAIN.mass(r);
    let h = scenes::static_overlap(GRAIN, r, m * G * a.cos());
    let p = scenes::particle([0.0, 0.0, r - h], r, [0.0; 3], [0.0; 3]);
    let contact = json!({"gamma_n": 50.0, "mu_k": mu_k, "mu_s": mu_s, "tan_theta_r": tan_theta_r});
    scenes::scene(GRAIN, Some(None), vec![p], contact, [G * a.sin(), 0.0, -G * a.cos()])
}

fn release(v: &serde_json::Value, regime: Regime) -> crate::Result<Run> {
    let (built, mut st) = scenes::start(v)?;
    let mut world = built.world;
    let mut v02 = None;
    let mut max_speed: f64 = 0.0;
    let mut wrong_states = 0;
    while world.time < 0.6 {
        st.step(&mut world)?;
        let v = world.particles.velocity[0];
        max_speed = max_speed.max(v.norm());
        if world.time > 0.01 {
            let s = world.wall_state[0];
            let ok = match regime {
                Regime::Rest => s == ContactState::Static,
                Regime::Rolling => s == ContactState::Rolling || s == ContactState::Static,
                Regime::Sliding => s == ContactState::Sliding,
            };
            if !ok {
                wrong_states += 1;
            }
        }
        if v02.is_none() && world.time >= 0.2 {
            v02 = Some((world.time, v.x));
        }
    }
    let (t1, a1) = v02.unwrap_or((0.0, 0.0));
    Ok(Run {
        accel: (world.particles.velocity[0].x - a1) / (world.time - t1),
        max_speed,
        wrong_states,
    })
}

/// The rows of one release (the closed form's regime decides which);
/// `dt` overrides the scene's default time step.
pub fn case_rows(
    label: &str,
    (alpha, mu_s, mu_k, tan_r): (f64, f64, f64, f64),
    dt: Option<(f64, &str)>,
) -> crate::Result<Vec<Row>> {
    let (regime, expected) = motion(f64::to_radians(alpha), G, mu_s, mu_k, tan_r);
    let mut v = scene(alpha, mu_s, mu_k, tan_r);
    if let Some((dt, integrator)) = dt {
        scenes::set_dt(&mut v, dt, integrator);
    }
    let run = release(&v, regime)?;
    let mut rows = Vec::new();
    if regime == Regime::Rest {
        rows.push(Row::scaled(label, "max_speed_m_per_s", run.max_speed, 0.0, 1.0, 1e-9));
    } else {
        // The closed form with the simulator's lever R' = R − h (h the
        // static overlap under m g cos α) for rolling.
        let expected = if regime == Regime::Rolling {
            let a = f64::to_radians(alpha);
            let r = 0.01;
            let lever = r - scenes::static_overlap(GRAIN, r, GRAIN.mass(r) * G * a.cos());
            G * (a.sin() - a.cos() * tan_r) / (1.0 + 0.4 * r * r / (lever * lever))
        } else {
            expected
        };
        rows.push(Row::rel(label, "acceleration_m_per_s2", run.accel, expected, 1e-3));
    }
    rows.push(Row::scaled(
        label,
        "steps_in_wrong_state",
        run.wrong_states as f64,
        0.0,
        1.0,
        0.0,
    ));
    Ok(rows)
}

/// The sphere of [`scene`] with a law composed of terms (`contact.law =
/// "terms"`): the paper's eq. 1 (γn as [`scene`]), a Cundall–Strack spring
/// of friction `mu` and the spring–dashpot–slider rolling resistance
/// (LAMMPS `rolling sds`) of friction `mu_roll`, its stiffness that of the
/// tangential spring at the static overlap and its damping a fifth of
/// critical on the sphere's mass. Returns the scene, the static overlap, the
/// two stiffnesses k_t and k_roll.
fn sds_scene(alpha_deg: f64, mu: f64, mu_roll: f64) -> (serde_json::Value, f64, f64) {
    use crate::contact::hertz_mindlin_liggghts::liggghts_shear_modulus;
    let a = alpha_deg.to_radians();
    let r = 0.01;
    let m = GRAIN.mass(r);
    let h = scenes::static_overlap(GRAIN, r, m * G * a.cos());
    let k_t = 8.0 * liggghts_shear_modulus(GRAIN.e, GRAIN.nu, GRAIN.e, GRAIN.nu) * (r * h).sqrt();
    let contact = json!({
        "law": "terms",
        "normal": {"term": "oquendo_munoz_2008", "gamma_n": 50.0},
        "tangential": {"term": "cundall_strack_1979", "mu": mu},
        "rolling": {"term": "sds_luding_2008", "k_roll": k_t, "gamma_roll": 0.4 * (k_t * m).sqrt(), "mu_roll": mu_roll},
    });
    let p = scenes::particle([0.0, 0.0, r - h], r, [0.0; 3], [0.0; 3]);
    let v = scenes::scene(GRAIN, Some(None), vec![p], contact, [G * a.sin(), 0.0, -G * a.cos()]);
    (v, h, k_t)
}

/// Rows of a release with the SDS rolling resistance ([`sds_scene`]):
/// rolling (tan α > μ_roll R/R'): the acceleration, the least-squares
/// slope of the velocity over 0.2–0.6 s, against a = g (sin α − μ_roll cos α R/R')/(1 + (2/5)
/// R²/R'²), the torque's lever R* = R, the friction's R' = R − h (the
/// paper's contact point); held (tan α below it): the mean displacement
/// over 0.3–0.6 s against the two springs' static deflection
/// x = m g sin α (R'²/(R² k_roll) + 1/k_t), the spring holding the roll
/// with no creep (the cdt torque has no such state).
fn sds_case_rows(label: &str, alpha: f64, mu: f64, mu_roll: f64) -> crate::Result<Vec<Row>> {
    let (v, h, k) = sds_scene(alpha, mu, mu_roll);
    let (built, mut st) = scenes::start(&v)?;
    let mut world = built.world;
    let a = alpha.to_radians();
    let r = 0.01;
    let lever = r - h;
    let rolls = a.tan() > mu_roll * r / lever;
    // Least-squares slope of v_x(t) over 0.2–0.6 s (the undamped tangential
    // spring's oscillation, ~5 ms, averages out; two samples would not),
    // and the mean position over 0.3–0.6 s.
    let mut fit = [0.0f64; 5]; // Σ1, Σt, Σv, Σt², Σtv
    let (mut x_sum, mut x_n) = (0.0, 0usize);
    while world.time < 0.6 {
        st.step(&mut world)?;
        let p = &world.particles;
        let (t, v) = (world.time, p.velocity[0].x);
        if t >= 0.2 {
            for (sum, x) in fit.iter_mut().zip([1.0, t, v, t * t, t * v]) {
                *sum += x;
            }
        }
        if t >= 0.3 {
            x_sum += p.position[0].x;
            x_n += 1;
        }
    }
    Ok(if rolls {
        let [n, t, v, tt, tv] = fit;
        let accel = (n * tv - t * v) / (n * tt - t * t);
        let expected = G * (a.sin() - mu_roll * a.cos() * r / lever) / (1.0 + 0.4 * r * r / (lever * lever));
        vec![Row::rel(label, "acceleration_m_per_s2", accel, expected, 1e-3)]
    } else {
        let m = GRAIN.mass(r);
        let x = m * G * a.sin() * (lever * lever / (r * r * k) + 1.0 / k);
        vec![Row::rel(label, "mean_displacement_m", x_sum / x_n as f64, x, 1e-3)]
    })
}

/// Rows of the incline family.
pub fn rows(quick: bool) -> Vec<Row> {
    // (α in degrees, μs, μk, tanθr).
    let mut cases = vec![(4.0, 0.4, 0.3, 0.1), (10.0, 0.1, 0.08, 0.05), (20.0, 0.1, 0.08, 0.0)];
    if !quick {
        cases.extend([(10.0, 0.1, 0.08, 0.0), (16.0, 0.1, 0.08, 0.0), (30.0, 0.3, 0.2, 0.02)]);
    }
    let mut rows = Vec::new();
    for case in cases {
        let (alpha, mu_s, mu_k, tan_r) = case;
        let (regime, _) = motion(f64::to_radians(alpha), G, mu_s, mu_k, tan_r);
        let label = format!("incline/{regime:?},alpha={alpha}deg,mu_s={mu_s},mu_k={mu_k},tan_r={tan_r}").to_lowercase();
        match case_rows(&label, case, None) {
            Ok(mut r) => rows.append(&mut r),
            Err(e) => rows.push(Row::error(label, &e)),
        }
    }
    // (α in degrees, μ, μ_roll) with eq. 1, a Cundall–Strack spring and SDS.
    let sds: &[(f64, f64, f64)] = if quick {
        &[(10.0, 0.4, 0.05), (4.0, 0.4, 0.2)]
    } else {
        &[
            (10.0, 0.4, 0.0),
            (10.0, 0.4, 0.05),
            (20.0, 0.5, 0.1),
            (4.0, 0.4, 0.2),
            (8.0, 0.4, 0.4),
        ]
    };
    for &(alpha, mu, mu_roll) in sds {
        let label = format!("incline/eq1+cundall_strack+sds,alpha={alpha}deg,mu={mu},mu_roll={mu_roll}");
        match sds_case_rows(&label, alpha, mu, mu_roll) {
            Ok(mut r) => rows.append(&mut r),
            Err(e) => rows.push(Row::error(label, &e)),
        }
    }
    rows
}
