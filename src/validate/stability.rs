//! Stability stress tests (full `validate` only, §S): for Verlet and PEFRL,
//! four scenes, Young's modulus E from 1e6 to 1e12 Pa and dt from 0.01 to 2
//! Rayleigh times (forced past the dt guard). Each run ends in one of:
//!
//! - `accurate`: finished, error ≤ the scene's tolerance;
//! - `inaccurate`: finished, error above the tolerance but below 1 (100%);
//! - `unstable`: stopped with `Error::Instability` (the §S behaviour);
//! - `silent`: finished with a non-finite result or an error ≥ 100% and no
//!   instability error — a bug of the simulator, counted in the rows.
//!
//! Scenes and errors:
//! - `hertz`: glass-density sphere, R = 1 mm, on a plane at 0.1 m/s, no
//!   gravity, elastic: max relative error of h_max, t_c, rebound speed
//!   (tolerance 1e-3, as the impact family);
//! - `billiard`: R = 1 cm, v0 = 0.2 m/s, ω0 = −60 rad/s (comes back), μk =
//!   0.4, tanθr = 0.2: max relative error of t1, v1, t_rest (2e-3), the
//!   slide end located within its step as the billiard family does;
//! - `column`: 5 grains of R = 1 mm stacked touching on a floor under
//!   gravity, elastic, run for 400 T_R: |ledger closure| / energy scale
//!   (1e-3), the integrator's energy error;
//! - `overlap`: two grains released with an overlap of 3% of R, elastic:
//!   |final kinetic − initial elastic energy| / initial elastic (1e-3).
//!
//! The table of every run is written as `stability.csv`; docs/stability.md
//! summarises the limits as fractions of T_R and t_c.

use std::sync::Mutex;

use serde_json::json;

use super::scenes::{self, Mat};
use super::Row;
use crate::Error;

/// The dt/T_R grid.
pub const FRACTIONS: [f64; 11] = [0.01, 0.03, 0.1, 0.2, 0.3, 0.4, 0.5, 0.7, 1.0, 1.5, 2.0];
/// The Young's moduli, Pa.
pub const MODULI: [f64; 4] = [1e6, 1e8, 1e10, 1e12];
pub const SCENES: [&str; 4] = ["hertz", "billiard", "column", "overlap"];
pub const INTEGRATORS: [&str; 2] = ["verlet", "pefrl"];

/// The last sweep as CSV, for `validate` to write next to validation.csv.
pub static LAST_CSV: Mutex<Option<String>> = Mutex::new(None);

/// One run of the sweep.
#[derive(Debug, Clone)]
pub struct Record {
    pub scene: &'static str,
    pub integrator: &'static str,
    pub youngs_modulus: f64,
    pub dt_over_rayleigh: f64,
    pub dt_over_contact: f64,
    pub error: f64,
    pub tolerance: f64,
    pub outcome: &'static str,
    pub message: String,
}

fn mat(e: f64) -> Mat {
    Mat {
        e,
        nu: 0.3,
        rho: 2500.0,
    }
}

/// Builds the scene at dt = `f` T_R; returns the built world's critical
/// times (T_R, t_c) and the error of the run, or the run's error.
fn run(scene: &str, integrator: &str, e: f64, f: f64) -> (f64, f64, crate::Result<(f64, f64)>) {
    let m = mat(e);
    let (v, tol) = match scene {
        "hertz" => (
            super::impacts::drop_scene(m, None, 0.001, 0.1, json!({"gamma_n": 0.0})),
            1e-3,
        ),
        "billiard" => {
            let c = super::billiard::Case {
                v0: 0.2,
                omega0: -60.0,
                mu_k: 0.4,
                tan_theta_r: 0.2,
                radius: 0.01,
            };
            let mut v = super::billiard::scene(&c, &[0.01]);
            v["materials"]["grain"] = m.json();
            let h = scenes::static_overlap(m, 0.01, m.mass(0.01) * scenes::G);
            v["particles"][0]["source"]["particles"][0]["position"] = json!([0.0, 0.0, 0.01 - h]);
            (v, 2e-3)
        }
        "column" => {
            let r = 0.001;
            let ps = (0..5)
                .map(|k| scenes::particle([0.0, 0.0, r + 2.0 * r * k as f64], r, [0.0; 3], [0.0; 3]))
                .collect();
            (
                scenes::scene(m, Some(None), ps, json!({"gamma_n": 0.0}), [0.0, 0.0, -scenes::G]),
                1e-3,
            )
        }
        _ => {
            let r = 0.001;
            let ps = vec![
                scenes::particle([0.0, 0.0, 0.0], r, [0.0; 3], [0.0; 3]),
                scenes::particle([2.0 * r - 0.03 * r, 0.0, 0.0], r, [0.0; 3], [0.0; 3]),
            ];
            let mut v = scenes::scene(m, None, ps, json!({"gamma_n": 0.0}), [0.0; 3]);
            v["particles"][0]["source"]["allow_overlap"] = json!(true);
            (v, 1e-3)
        }
    };
    // Critical times at the scene's default settings.
    let (t_r, t_c) = match scenes::build(&v) {
        Ok(b) => (b.timing.rayleigh_time, b.timing.contact_time),
        Err(e) => return (f64::NAN, f64::NAN, Err(e)),
    };
    let mut v = v;
    scenes::set_dt(&mut v, f * t_r, integrator);
    let res = (|| -> crate::Result<(f64, f64)> {
        let (built, mut st) = scenes::start(&v)?;
        let mut w = built.world;
        let err = match scene {
            "hertz" => {
                let imp = scenes::impact(&mut w, &mut st, false, 1.0)?;
                let (m0, r) = (w.particles.mass[0], w.particles.radius[0]);
                let e_star = w.e_star(0, w.walls[0].material);
                let (h, tc) = scenes::hertz_closed_form(m0, r, e_star, 0.1);
                let errs = [
                    (imp.h_max - h).abs() / h,
                    (imp.t_c - tc).abs() / tc,
                    (imp.vn_out - 0.1).abs() / 0.1,
                ];
                errs.iter()
                    .fold(0.0f64, |a, &b| if b.is_nan() { f64::NAN } else { a.max(b) })
            }
            "billiard" => {
                let c = super::billiard::Case {
                    v0: 0.2,
                    omega0: -60.0,
                    mu_k: 0.4,
                    tan_theta_r: 0.2,
                    radius: 0.01,
                };
                let th = super::billiard::theory(&c, m, 0.01);
                let (mut t1, mut v1, mut t_rest) = (None, 0.0, None);
                let mut slide = super::billiard::SlideEnd::default();
                while w.time < 1.15 * th.t_rest() {
                    st.step(&mut w)?;
                    let s = w.wall_state[0];
                    let (t, vx, wy) = (w.time, w.particles.velocity[0].x, w.particles.angular_velocity[0].y);
                    if t1.is_none() && s == crate::contact::ContactState::Sliding {
                        slide.sliding(t, vx, wy);
                    } else if t1.is_none() {
                        let (t_end, v_end, _) = slide.locate(th.lever, t, vx, wy);
                        t1 = Some(t_end);
                        v1 = v_end;
                    }
                    if t1.is_some() && t_rest.is_none() && s == crate::contact::ContactState::Static {
                        t_rest = Some(w.time);
                    }
                }
                let rel = |a: Option<f64>, b: f64| a.map(|a| (a - b).abs() / b.abs()).unwrap_or(f64::INFINITY);
                rel(t1, th.t1())
                    .max(rel(Some(v1), th.v1()))
                    .max(rel(t_rest, th.t_rest()))
            }
            "column" => {
                let end = 400.0 * t_r;
                while w.time < end {
                    st.step(&mut w)?;
                }
                st.check(&w)?;
                st.closure(&w).abs() / st.energy_scale
            }
            _ => {
                let e0 = crate::observe::elastic_energy(&w);
                let end = 60.0 * t_r;
                while w.time < end {
                    st.step(&mut w)?;
                }
                st.check(&w)?;
                let ke = w.kinetic_energy() + crate::observe::elastic_energy(&w);
                (ke - e0).abs() / e0
            }
        };
        Ok((err, tol))
    })();
    (t_r, t_c, res)
}

/// Runs the whole sweep.
pub fn sweep(mut log: impl FnMut(&str)) -> Vec<Record> {
    let mut out = Vec::new();
    for scene in SCENES {
        for integrator in INTEGRATORS {
            for e in MODULI {
                for f in FRACTIONS {
                    let (t_r, t_c, res) = run(scene, integrator, e, f);
                    let (error, tolerance, outcome, message) = match res {
                        Ok((err, tol)) if err <= tol => (err, tol, "accurate", String::new()),
                        Ok((err, tol)) if err < 1.0 => (err, tol, "inaccurate", String::new()),
                        Ok((err, tol)) => (err, tol, "silent", "finished with error >= 100% or NaN".into()),
                        Err(e @ Error::Instability { .. }) => (f64::NAN, f64::NAN, "unstable", e.to_string()),
                        Err(e) => (f64::NAN, f64::NAN, "error", e.to_string()),
                    };
                    out.push(Record {
                        scene,
                        integrator,
                        youngs_modulus: e,
                        dt_over_rayleigh: f,
                        dt_over_contact: f * t_r / t_c,
                        error,
                        tolerance,
                        outcome,
                        message: message.replace([',', '\n'], ";"),
                    });
                }
            }
            log(&format!("stability: {scene} {integrator} done"));
        }
    }
    out
}

/// `stability.csv`.
pub fn csv(records: &[Record]) -> String {
    let mut s = String::from(
        "scene,integrator,youngs_modulus_pa,dt_over_rayleigh,dt_over_contact_time,error,tolerance,outcome,message\n",
    );
    for r in records {
        s += &format!(
            "{},{},{:e},{},{:.4e},{:.4e},{:e},{},{}\n",
            r.scene,
            r.integrator,
            r.youngs_modulus,
            r.dt_over_rayleigh,
            r.dt_over_contact,
            r.error,
            r.tolerance,
            r.outcome,
            r.message
        );
    }
    s
}

/// Largest dt/T_R (and dt/t_c) below which every run of the group is
/// accurate, and the smallest dt/T_R at which a run stopped as unstable.
pub fn limits(records: &[Record]) -> Vec<(String, f64, f64, Option<f64>)> {
    let mut out = Vec::new();
    for scene in SCENES {
        for integrator in INTEGRATORS {
            for e in MODULI {
                let g: Vec<&Record> = records
                    .iter()
                    .filter(|r| r.scene == scene && r.integrator == integrator && r.youngs_modulus == e)
                    .collect();
                let mut acc = (0.0, 0.0);
                for r in &g {
                    if r.outcome == "accurate" {
                        acc = (r.dt_over_rayleigh, r.dt_over_contact);
                    } else {
                        break;
                    }
                }
                let unstable = g.iter().find(|r| r.outcome == "unstable").map(|r| r.dt_over_rayleigh);
                out.push((format!("{scene},{integrator},E={e:e}"), acc.0, acc.1, unstable));
            }
        }
    }
    out
}

/// Rows of the stability family: per scene and integrator, the number of
/// silent failures (must be 0) and of runs that could not be built.
pub fn rows(_quick: bool) -> Vec<Row> {
    let records = sweep(|l| eprintln!("validate: {l}"));
    *LAST_CSV.lock().unwrap_or_else(|e| e.into_inner()) = Some(csv(&records));
    let mut rows = Vec::new();
    for scene in SCENES {
        for integrator in INTEGRATORS {
            let g: Vec<&Record> = records
                .iter()
                .filter(|r| r.scene == scene && r.integrator == integrator)
                .collect();
            let silent = g
                .iter()
                .filter(|r| r.outcome == "silent" || r.outcome == "error")
                .count();
            let label = format!("stability/{scene},{integrator}");
            rows.push(Row::scaled(
                &label,
                "silent_failures_or_errors",
                silent as f64,
                0.0,
                1.0,
                0.0,
            ));
            // Accurate at the default time step fraction's neighbourhood.
            let at = |f: f64| {
                g.iter()
                    .filter(|r| r.dt_over_rayleigh == f)
                    .all(|r| r.outcome == "accurate")
            };
            rows.push(Row::scaled(
                &label,
                "runs_not_accurate_at_dt=0.03T_R",
                if at(0.03) { 0.0 } else { 1.0 },
                0.0,
                1.0,
                0.0,
            ));
        }
    }
    rows
}
