//! Accuracy against cost (§P2): for each closed-form scene and integrator,
//! the error over a ladder of time steps and the wall time it cost.
//!
//! Scenes and errors:
//! - `billiard`: the paper's draw shot (experiments/billiard.json, v0 = 1
//!   m/s, ω0 = −400 rad/s): |v − v_th| / |v1| at the first step after the
//!   middle of the rolling phase (closed form with R' = R − h); tolerance
//!   1e-3. The slide → roll and roll → rest transitions happen inside a
//!   step, so the order is limited to about 1 whatever the integrator.
//! - `hertz`: elastic impact of a 1 mm glass sphere on glass at 1 m/s:
//!   |z − z_exact| / (v0 t_c) after the rebound, with z_exact = R + v0 (t −
//!   t_out) and t_out from the exact contact time; tolerance 1e-3. The force
//!   ∝ h^{3/2} starts inside a step, whose non-smoothness limits the order.
//! - `oscillation`: a sphere resting on a plane (R = 1 cm, E = 1e7 Pa, no
//!   damping, no friction), released 5% of the static overlap below its
//!   equilibrium, so it oscillates without leaving the contact: |z(T) −
//!   z_ref(T)| / δ at T = 5.25 linearised periods, z_ref from PEFRL at 1/16 of
//!   the finest step; tolerance 1e-3. Smooth: orders 2 and 4 expected.
//!
//! Orders are least-squares slopes of log error against log dt over the
//! points whose error is above 1e-9 (the oscillation's round-off floor is
//! ≈ 5e-11 of δ: ε z/δ ≈ 2e-12 per step, accumulated) and below 0.3.

use std::time::Instant;

use serde_json::json;

use crate::closed_form::billiard::DrawShot;
use crate::validate::billiard::{self, Case};
use crate::validate::scenes::{self, GLASS, GRAIN};

/// One run of the ladder.
#[derive(Debug, Clone)]
pub struct Record {
    pub scene: &'static str,
    pub integrator: &'static str,
    pub dt_fraction: f64,
    pub wall_seconds: f64,
    pub error: f64,
}

/// A scene's tolerance.
pub fn tolerance(_scene: &str) -> f64 {
    1e-3
}

const INTEGRATORS: [&str; 2] = ["verlet", "pefrl"];

fn ladder(coarse: f64, n: usize) -> Vec<f64> {
    (0..n).map(|k| coarse / 2f64.powi(k as i32)).collect()
}

/// Rayleigh time of a scene (as built at its defaults).
fn rayleigh(v: &serde_json::Value) -> crate::Result<f64> {
    Ok(scenes::build(v)?.timing.rayleigh_time)
}

fn billiard_error(f: f64, integrator: &str) -> crate::Result<f64> {
    let c = Case::BASE;
    let mut v = billiard::scene(&c, &[c.radius]);
    let t_r = rayleigh(&v)?;
    scenes::set_dt(&mut v, f * t_r, integrator);
    let th: DrawShot = billiard::theory(&c, GRAIN, c.radius);
    let t_eval = 0.5 * (th.t1() + th.t_rest());
    let (built, mut st) = scenes::start(&v)?;
    let mut w = built.world;
    while w.time < t_eval {
        st.step(&mut w)?;
    }
    Ok((w.particles.velocity[0].x - th.state(w.time).0).abs() / th.v1().abs())
}

fn hertz_error(f: f64, integrator: &str) -> crate::Result<f64> {
    let (r, v0) = (0.001, 1.0);
    let mut v = crate::validate::impacts::drop_scene(GLASS, None, r, v0, json!({"gamma_n": 0.0}));
    let t_r = rayleigh(&v)?;
    scenes::set_dt(&mut v, f * t_r, integrator);
    let (built, mut st) = scenes::start(&v)?;
    let mut w = built.world;
    let m = w.particles.mass[0];
    let e_star = w.e_star(0, w.walls[0].material);
    let (_, tc) = scenes::hertz_closed_form(m, r, e_star, v0);
    let t_out = (w.particles.position[0].z - r) / v0 + tc;
    while w.time < t_out + 0.5 * tc {
        st.step(&mut w)?;
    }
    let z_exact = r + v0 * (w.time - t_out);
    Ok((w.particles.position[0].z - z_exact).abs() / (v0 * tc))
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
    let t_r = rayleigh(&v)?;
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
    for integrator in INTEGRATORS {
        for f in ladder(0.8, n) {
            let (error, wall_seconds) = timed(|| billiard_error(f, integrator))?;
            out.push(Record {
                scene: "billiard",
                integrator,
                dt_fraction: f,
                wall_seconds,
                error,
            });
        }
        log(&format!("billiard {integrator} done"));
        for f in ladder(0.8, n + 1) {
            let (error, wall_seconds) = timed(|| hertz_error(f, integrator))?;
            out.push(Record {
                scene: "hertz",
                integrator,
                dt_fraction: f,
                wall_seconds,
                error,
            });
        }
        log(&format!("hertz {integrator} done"));
    }
    // Oscillation: steps from 50 (≈ 1 T_R) up, against a PEFRL reference.
    let (_, _, delta) = oscillation_scene();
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
    let mut s = String::from("scene,integrator,dt_fraction,wall_seconds,error\n");
    for r in records {
        s += &format!(
            "{},{},{:.6e},{:.6e},{:.6e}\n",
            r.scene, r.integrator, r.dt_fraction, r.wall_seconds, r.error
        );
    }
    s
}

/// Per scene and integrator: measured order, and the cheapest run meeting
/// the tolerance.
#[derive(Debug, Clone)]
pub struct Order {
    pub scene: &'static str,
    pub integrator: &'static str,
    pub order: f64,
    pub points: usize,
    pub tolerance: f64,
    /// (dt fraction of T_R, wall seconds) of the cheapest run within tolerance.
    pub cheapest: Option<(f64, f64)>,
}

/// Fits the orders.
pub fn orders(records: &[Record]) -> Vec<Order> {
    let mut out = Vec::new();
    for scene in ["billiard", "hertz", "oscillation"] {
        for integrator in INTEGRATORS {
            let g: Vec<&Record> = records
                .iter()
                .filter(|r| r.scene == scene && r.integrator == integrator)
                .collect();
            let pts: Vec<(f64, f64)> = g
                .iter()
                .filter(|r| r.error > 1e-9 && r.error < 0.3)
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
            let tol = tolerance(scene);
            let cheapest = g
                .iter()
                .filter(|r| r.error <= tol)
                .min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds))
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
        "scene,integrator,measured_order,points_fitted,tolerance,cheapest_dt_fraction_meeting_tolerance,its_wall_seconds\n",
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
            .caption("Accuracy against cost (error vs wall time)", ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("wall time (s)")
            .y_desc("error")
            .draw()
            .map_err(|e| err(e.to_string()))?;
        let colours = [BLUE, RED, GREEN];
        for (si, scene) in ["billiard", "hertz", "oscillation"].iter().enumerate() {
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
