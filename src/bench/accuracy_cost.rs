//! Accuracy against cost (§P2): for each closed-form scene and integrator,
//! the error over a ladder of time steps and the wall time it cost, and the
//! cheapest time step that meets the scene's tolerance within the dt guard
//! (`timestep::guard`: dt ≤ 0.5 T_R and ≤ 0.1 t_c). That is how the default
//! dt of each experiment is chosen (docs/validation.md, "Default time steps").
//!
//! Scenes and errors. The first three are the closed-form experiments, each
//! measured by the validation's own rows for it, and their error is the
//! largest rel_error/tolerance over those rows (≤ 1: every row passes;
//! tolerance 1):
//! - `billiard`: the paper's draw shot, experiments/billiard.json (v0 = 1
//!   m/s, ω0 = −400 rad/s), the `billiard/…` rows: t1, v1, ω1 (1e-3),
//!   t_rest (2e-3), max|v − v_th|, max|ω − ω_th| over the run (2e-3);
//! - `hertz`: experiments/hertz_impact.json, elastic impact of a 1 mm glass
//!   sphere on glass at 1 m/s, the `impact/elastic` rows: h_max, t_c (1e-3),
//!   rebound speed (1e-4). The force ∝ h^{3/2} starts inside a step, whose
//!   non-smoothness limits the order;
//! - `incline`: experiments/incline.json (α = 10°, μs = 0.4, μk = 0.3,
//!   tanθr = 0.05, rolls without slip), the `incline/…` rows: acceleration
//!   (1e-3), steps in a wrong state (0).
//!
//! And one that shows the design orders:
//! - `oscillation`: a sphere resting on a plane (R = 1 cm, E = 1e7 Pa, no
//!   damping, no friction), released 5% of the static overlap below its
//!   equilibrium, so it oscillates without leaving the contact: |z(T) −
//!   z_ref(T)| / δ at T = 5.25 linearised periods, z_ref from PEFRL at 1/16 of
//!   the finest step; tolerance 1e-3. Smooth: orders 2 and 4 expected.
//!
//! Orders are least-squares slopes of log error against log dt over the
//! points whose error is between 1e-6 and 300 tolerances (the oscillation's
//! round-off floor is ≈ 5e-11 of δ: ε z/δ ≈ 2e-12 per step, accumulated).

use std::time::Instant;

use serde_json::json;

use crate::timestep::{self, CriticalTimes};
use crate::validate::billiard::{self, Case};
use crate::validate::scenes::{self, GLASS, GRAIN};
use crate::validate::{impacts, incline, Row};

/// One run of the ladder.
#[derive(Debug, Clone)]
pub struct Record {
    pub scene: &'static str,
    pub integrator: &'static str,
    /// dt/T_R (T_R the scene's Rayleigh time; for these scenes also dt over
    /// min(T_R, t_c), what `time.dt_fraction` is a fraction of).
    pub dt_fraction: f64,
    /// Whether the dt guard admits this dt without `force_dt`.
    pub within_guard: bool,
    pub wall_seconds: f64,
    pub error: f64,
}

/// The scenes, in table order.
pub const SCENES: [&str; 4] = ["billiard", "hertz", "incline", "oscillation"];

/// A scene's tolerance: 1 for the scenes measured by their validation rows
/// (error in units of each row's tolerance), 1e-3 for the oscillation.
pub fn tolerance(scene: &str) -> f64 {
    if scene == "oscillation" {
        1e-3
    } else {
        1.0
    }
}

const INTEGRATORS: [&str; 2] = ["verlet", "pefrl"];

/// dt/T_R from `coarse` down by halves (`n` rungs), plus the largest dt the
/// guard admits for the scene `v` (the rung an experiment's default is most
/// often taken from), in decreasing order.
fn ladder(v: &serde_json::Value, coarse: f64, n: usize) -> crate::Result<Vec<f64>> {
    let t = scenes::build(v)?.timing;
    let limit = (timestep::SAFE_RAYLEIGH_FRACTION * t.rayleigh_time)
        .min(timestep::SAFE_CONTACT_FRACTION * t.contact_time)
        / t.rayleigh_time;
    let mut fs: Vec<f64> = (0..n).map(|k| coarse / 2f64.powi(k as i32)).collect();
    // Rounded down at the fourth significant figure so that it passes the guard.
    let limit = {
        let scale = 10f64.powi(3 - limit.log10().floor() as i32);
        (limit * scale).floor() / scale
    };
    if !fs.iter().any(|f| (f / limit - 1.0).abs() < 1e-9) {
        fs.push(limit);
    }
    fs.sort_by(|a, b| b.total_cmp(a));
    Ok(fs)
}

/// The largest rel_error/tolerance over validation rows (a row of
/// tolerance 0 counts 0 when met exactly, infinity otherwise; NaN stays).
fn worst(rows: &[Row]) -> f64 {
    rows.iter().fold(0.0f64, |a, r| {
        let e = if r.tolerance > 0.0 {
            r.rel_error / r.tolerance
        } else if r.rel_error == 0.0 {
            0.0
        } else if r.rel_error.is_nan() {
            f64::NAN
        } else {
            f64::INFINITY
        };
        if e.is_nan() || a.is_nan() {
            f64::NAN
        } else {
            a.max(e)
        }
    })
}

/// Critical times of a scene as built at its defaults, and whether `f` T_R
/// passes the guard.
fn guard(v: &serde_json::Value, f: f64) -> crate::Result<(f64, bool)> {
    let t = scenes::build(v)?.timing;
    let crit = CriticalTimes {
        rayleigh: t.rayleigh_time,
        contact: t.contact_time,
    };
    Ok((
        t.rayleigh_time,
        timestep::guard(f * t.rayleigh_time, &crit, "time.dt").is_ok(),
    ))
}

/// (error, within guard) of the draw shot at dt = `f` T_R.
fn billiard_error(f: f64, integrator: &str) -> crate::Result<(f64, bool)> {
    let c = Case::BASE;
    let (t_r, ok) = guard(&billiard::scene(&c, &[c.radius]), f)?;
    let (m, th) = billiard::run(&c, &[c.radius], Some((f * t_r, integrator)), 0)?;
    Ok((worst(&billiard::case_rows("billiard", &m[0], &th[0])), ok))
}

/// (error, within guard) of the elastic impact at dt = `f` T_R.
fn hertz_error(f: f64, integrator: &str) -> crate::Result<(f64, bool)> {
    let mut v = hertz_scene();
    let (t_r, ok) = guard(&v, f)?;
    scenes::set_dt(&mut v, f * t_r, integrator);
    Ok((worst(&impacts::elastic_rows("hertz", &v, HERTZ_SPEED)?), ok))
}

/// Impact speed of the Hertz scene, m/s.
const HERTZ_SPEED: f64 = 1.0;

/// The elastic impact of experiments/hertz_impact.json (glass, R = 1 mm).
fn hertz_scene() -> serde_json::Value {
    impacts::drop_scene(GLASS, None, 0.001, HERTZ_SPEED, json!({"gamma_n": 0.0}))
}

/// The incline case of experiments/incline.json: (α °, μs, μk, tanθr).
const INCLINE: (f64, f64, f64, f64) = (10.0, 0.4, 0.3, 0.05);

/// (error, within guard) of the incline release at dt = `f` T_R.
fn incline_error(f: f64, integrator: &str) -> crate::Result<(f64, bool)> {
    let (a, s, k, r) = INCLINE;
    let (t_r, ok) = guard(&incline::scene(a, s, k, r), f)?;
    Ok((
        worst(&incline::case_rows("incline", INCLINE, Some((f * t_r, integrator)))?),
        ok,
    ))
}

/// The oscillation scene and its end time T and amplitude δ.
fn oscillation_scene() -> (serde_json::Value, f64, f64) {
    let r = 0.01;
    let m = GRAIN.mass(r);
    let h = scenes::static_overlap(GRAIN, r, m * scenes::G);
    let delta = 0.05 * h;
    let k = 4.0 / 3.0 * GRAIN.plane_modulus() / 2.0 * r.sqrt();
    let omega = (1.5 * k * h.sqrt() / m).sqrt();
    // 5.25 periods: the sphere passes its equilibrium at full speed there,
    // so a phase error shows at first order (at whole periods it would sit
    // at a turning point, where a phase error shows only at second order).
    let end = 5.25 * 2.0 * std::f64::consts::PI / omega;
    let p = scenes::particle([0.0, 0.0, r - h - delta], r, [0.0; 3], [0.0; 3]);
    let v = scenes::scene(
        GRAIN,
        Some(None),
        vec![p],
        json!({"gamma_n": 0.0}),
        [0.0, 0.0, -scenes::G],
    );
    (v, end, delta)
}

/// z at the end of the oscillation run with `n` steps.
fn oscillation_z(n: u64, integrator: &str) -> crate::Result<(f64, f64)> {
    let (mut v, end, _) = oscillation_scene();
    let t_r = scenes::build(&v)?.timing.rayleigh_time;
    let dt = end / n as f64;
    scenes::set_dt(&mut v, dt, integrator);
    let (built, mut st) = scenes::start(&v)?;
    let mut w = built.world;
    for _ in 0..n {
        st.step(&mut w)?;
    }
    Ok((w.particles.position[0].z, dt / t_r))
}

/// Runs `f` (repeating it until 20 ms have passed, so that short runs are
/// timed above the clock's noise); returns its result and the mean wall time.
fn timed<T>(f: impl Fn() -> crate::Result<T>) -> crate::Result<(T, f64)> {
    let t = Instant::now();
    let x = f()?;
    let mut runs = 1;
    while t.elapsed().as_secs_f64() < 0.02 {
        f()?;
        runs += 1;
    }
    Ok((x, t.elapsed().as_secs_f64() / runs as f64))
}

/// Runs every ladder.
pub fn measure(quick: bool, mut log: impl FnMut(&str)) -> crate::Result<Vec<Record>> {
    let mut out = Vec::new();
    let n = if quick { 4 } else { 6 };
    type Error = fn(f64, &str) -> crate::Result<(f64, bool)>;
    let c = Case::BASE;
    let (a, mu_s, mu_k, tan_r) = INCLINE;
    let ladders: [(&'static str, Error, Vec<f64>); 3] = [
        (
            "billiard",
            billiard_error,
            ladder(&billiard::scene(&c, &[c.radius]), 0.8, n)?,
        ),
        ("hertz", hertz_error, ladder(&hertz_scene(), 0.8, n + 1)?),
        (
            "incline",
            incline_error,
            ladder(&incline::scene(a, mu_s, mu_k, tan_r), 0.8, n)?,
        ),
    ];
    for integrator in INTEGRATORS {
        for (scene, error_of, rungs) in &ladders {
            let (scene, error_of) = (*scene, *error_of);
            for &f in rungs {
                let ((error, within_guard), wall_seconds) = timed(|| error_of(f, integrator))?;
                out.push(Record {
                    scene,
                    integrator,
                    dt_fraction: f,
                    within_guard,
                    wall_seconds,
                    error,
                });
            }
            log(&format!("{scene} {integrator} done"));
        }
    }
    // Oscillation: steps from 50 (≈ 1 T_R) up, against a PEFRL reference.
    let (v, _, delta) = oscillation_scene();
    let finest = 50u64 << (n + 1);
    let (z_ref, _) = oscillation_z(16 * finest, "pefrl")?;
    for integrator in INTEGRATORS {
        for k in 0..=(n + 1) {
            let steps = 50u64 << k;
            let ((z, f), wall_seconds) = timed(|| oscillation_z(steps, integrator))?;
            out.push(Record {
                scene: "oscillation",
                integrator,
                dt_fraction: f,
                within_guard: guard(&v, f)?.1,
                wall_seconds,
                error: (z - z_ref).abs() / delta,
            });
        }
        log(&format!("oscillation {integrator} done"));
    }
    Ok(out)
}

/// `accuracy_cost.csv`.
pub fn csv(records: &[Record]) -> String {
    let mut s = String::from("scene,integrator,dt_fraction,within_dt_guard,wall_seconds,error\n");
    for r in records {
        s += &format!(
            "{},{},{:.6e},{},{:.6e},{:.6e}\n",
            r.scene, r.integrator, r.dt_fraction, r.within_guard, r.wall_seconds, r.error
        );
    }
    s
}

/// Per scene and integrator: measured order, and the cheapest run meeting
/// the tolerance within the dt guard.
#[derive(Debug, Clone)]
pub struct Order {
    pub scene: &'static str,
    pub integrator: &'static str,
    pub order: f64,
    pub points: usize,
    pub tolerance: f64,
    /// (dt fraction of T_R, wall seconds) of the cheapest run within
    /// tolerance and within the dt guard.
    pub cheapest: Option<(f64, f64)>,
}

/// Fits the orders.
pub fn orders(records: &[Record]) -> Vec<Order> {
    let mut out = Vec::new();
    for scene in SCENES {
        let tol = tolerance(scene);
        for integrator in INTEGRATORS {
            let g: Vec<&Record> = records
                .iter()
                .filter(|r| r.scene == scene && r.integrator == integrator)
                .collect();
            let pts: Vec<(f64, f64)> = g
                .iter()
                .filter(|r| r.error > 1e-6 * tol && r.error < 300.0 * tol)
                .map(|r| (r.dt_fraction.ln(), r.error.ln()))
                .collect();
            let order = if pts.len() >= 2 {
                let n = pts.len() as f64;
                let (mx, my) = (
                    pts.iter().map(|p| p.0).sum::<f64>() / n,
                    pts.iter().map(|p| p.1).sum::<f64>() / n,
                );
                let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
                let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
                sxy / sxx
            } else {
                f64::NAN
            };
            // Within one integrator the cost is the number of steps: the
            // largest dt (timing runs of 0.1 ms is noise on a shared machine).
            let cheapest = g
                .iter()
                .filter(|r| r.error <= tol && r.within_guard)
                .max_by(|a, b| a.dt_fraction.total_cmp(&b.dt_fraction))
                .map(|r| (r.dt_fraction, r.wall_seconds));
            out.push(Order {
                scene,
                integrator,
                order,
                points: pts.len(),
                tolerance: tol,
                cheapest,
            });
        }
    }
    out
}

/// `accuracy_cost_orders.csv`.
pub fn orders_csv(orders: &[Order]) -> String {
    let mut s = String::from(
        "scene,integrator,measured_order,points_fitted,tolerance,cheapest_dt_fraction_meeting_tolerance_within_guard,its_wall_seconds\n",
    );
    for o in orders {
        let (f, w) = o
            .cheapest
            .map(|c| (format!("{:.4e}", c.0), format!("{:.4e}", c.1)))
            .unwrap_or_default();
        s += &format!(
            "{},{},{:.3},{},{:e},{},{}\n",
            o.scene, o.integrator, o.order, o.points, o.tolerance, f, w
        );
    }
    s
}

/// The printed table.
pub fn table(orders: &[Order]) -> String {
    let mut s = format!(
        "{:<12} {:<8} {:>6} {:>10} {:>18} {:>10}\n",
        "scene", "integ.", "order", "tolerance", "cheapest dt/T_R", "wall s"
    );
    for o in orders {
        let (f, w) = o
            .cheapest
            .map(|c| (format!("{:.4}", c.0), format!("{:.3e}", c.1)))
            .unwrap_or(("none".into(), String::new()));
        s += &format!(
            "{:<12} {:<8} {:>6.2} {:>10.0e} {:>18} {:>10}\n",
            o.scene, o.integrator, o.order, o.tolerance, f, w
        );
    }
    s
}

/// `accuracy_cost.svg`: error against wall seconds, log-log.
pub fn figure(records: &[Record]) -> crate::Result<String> {
    use plotters::prelude::*;
    let err = |e: String| crate::Error::Failed(format!("accuracy_cost.svg: {e}"));
    let pos: Vec<&Record> = records
        .iter()
        .filter(|r| r.error > 0.0 && r.wall_seconds > 0.0)
        .collect();
    let (x0, x1) = pos.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
        (a.min(r.wall_seconds), b.max(r.wall_seconds))
    });
    let (y0, y1) = pos
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(r.error), b.max(r.error)));
    let (x0, x1, y0, y1) = if pos.is_empty() {
        (1e-3, 1.0, 1e-6, 1.0)
    } else {
        (x0 / 2.0, x1 * 2.0, y0 / 3.0, y1 * 3.0)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Accuracy against cost (error vs wall time; oscillation in units of delta, others in tolerances)",
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("wall time (s)")
            .y_desc("error")
            .x_label_formatter(&|t| format!("{t:.0e}"))
            .y_label_formatter(&|e| format!("{e:.0e}"))
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let colours = [BLUE, RED, MAGENTA, GREEN];
        for (si, scene) in SCENES.iter().enumerate() {
            for integrator in INTEGRATORS {
                let pts: Vec<(f64, f64)> = pos
                    .iter()
                    .filter(|r| r.scene == *scene && r.integrator == integrator)
                    .map(|r| (r.wall_seconds, r.error))
                    .collect();
                let colour = colours[si];
                let style = if integrator == "verlet" {
                    colour.stroke_width(2)
                } else {
                    colour.mix(0.6).stroke_width(1)
                };
                chart
                    .draw_series(LineSeries::new(pts.clone(), style))
                    .map_err(|e| err(e.to_string()))?
                    .label(format!("{scene} {integrator}"))
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                if integrator == "verlet" {
                    chart
                        .draw_series(pts.iter().map(|p| Circle::new(*p, 3, colour.filled())))
                        .map_err(|e| err(e.to_string()))?;
                } else {
                    chart
                        .draw_series(pts.iter().map(|p| TriangleMarker::new(*p, 4, colour.filled())))
                        .map_err(|e| err(e.to_string()))?;
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    Ok(svg)
}
