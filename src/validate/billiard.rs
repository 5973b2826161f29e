//! §E1: the billiard draw shot over a grid of v0, ω0, μk, tanθr and a
//! polydisperse pair, against the closed form with R' = R − h (h the static
//! overlap), and the paper's Fig. 1 as `billiard.svg`.
//!
//! Tolerances (docs/validation.md): the closed form is exact for the model
//! once the static overlap has settled (γn damps the start-up oscillation
//! of the normal force within a few ms), so what is left is the time step:
//! a change of state is seen at the end of the step in which it happens.
//! - t1, v1, ω1: 1e-3. The slide → roll change is located within its step
//!   ([`SlideEnd`]: the slip of the last two sliding steps extrapolated to
//!   zero), so these rows measure the sliding phase, which the integrators
//!   follow exactly under constant kinetic friction; the step that switches
//!   is measured by the rows below;
//! - t_rest: 2e-3 (the roll goes static within one kick of the stop, as
//!   the model specifies; the rest is the v1 error spread over the roll);
//! - max|v − v_th|/v_scale and max|Rω − Rω_th|/(R ω_scale) over the whole
//!   run: 2e-3 (the curves are piecewise linear and are compared at every
//!   step; around t1 and t_rest a one-step timing error shows as μk g dt).

use serde_json::json;

use super::scenes::{self, Mat, G, GRAIN};
use super::Row;
use crate::closed_form::billiard::DrawShot;
use crate::contact::ContactState;

/// One draw shot of the grid.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub v0: f64,
    pub omega0: f64,
    pub mu_k: f64,
    pub tan_theta_r: f64,
    pub radius: f64,
}

impl Case {
    pub const BASE: Case = Case {
        v0: 1.0,
        omega0: -400.0,
        mu_k: 0.2,
        tan_theta_r: 0.02,
        radius: 0.01,
    };
    fn label(&self) -> String {
        format!(
            "billiard/v0={},w0={},mu_k={},tan_r={},R={}mm",
            self.v0,
            self.omega0,
            self.mu_k,
            self.tan_theta_r,
            self.radius * 1e3
        )
    }
}

/// Measured draw shot of one sphere.
#[derive(Debug, Clone, Default)]
pub struct Measured {
    pub t1: Option<f64>,
    pub v1: f64,
    pub omega1: f64,
    pub t_rest: Option<f64>,
    pub max_dev_v: f64,
    pub max_dev_w: f64,
    /// (t, v, R'ω) every few steps, for the figure.
    pub series: Vec<(f64, f64, f64)>,
}

/// The end of the sliding phase, located within the step in which the
/// contact stopped sliding. Under constant kinetic friction the sliding
/// motion is linear in t (and the integrators reproduce it exactly), so the
/// slip u = v − R'ω of the last two sliding steps, extrapolated linearly,
/// crosses zero at t1, and v and ω extrapolated to t1 are v1 and ω1. Read
/// at the end of the switching step instead, t1 is late by up to dt and v1
/// off by up to μk g dt, an error of the measurement (linear in dt) that
/// swamps the model's when |v1| ≪ v0.
#[derive(Debug, Clone, Default)]
pub struct SlideEnd {
    /// (t, v, ω) at the ends of the last two sliding steps, latest last.
    last: [Option<(f64, f64, f64)>; 2],
}

impl SlideEnd {
    /// Records the state at the end of a step in which the contact slid.
    pub fn sliding(&mut self, t: f64, v: f64, omega: f64) {
        self.last = [self.last[1], Some((t, v, omega))];
    }

    /// (t1, v1, ω1) for a contact first seen not sliding at the end of the
    /// step ending at `t` with (`v`, `omega`); `lever` is R'. With fewer than
    /// two sliding steps recorded, the step end.
    pub fn locate(&self, lever: f64, t: f64, v: f64, omega: f64) -> (f64, f64, f64) {
        match self.last {
            [Some(a), Some(b)] => {
                let (ua, ub) = (a.1 - lever * a.2, b.1 - lever * b.2);
                if ua == ub {
                    return (t, v, omega);
                }
                // The state is chosen at the stage evaluation, between two
                // kicks: a contact can slide through the first half of the
                // step that reports it rolling, or be stopped by its stick
                // force only in the next step. So the crossing may lie from
                // the last sliding step to one step after the switching one.
                let t1 = (b.0 + ub * (b.0 - a.0) / (ua - ub)).clamp(a.0, t + (b.0 - a.0));
                let s = (t1 - b.0) / (b.0 - a.0);
                (t1, b.1 + s * (b.1 - a.1), b.2 + s * (b.2 - a.2))
            }
            _ => (t, v, omega),
        }
    }
}

/// The closed form of sphere `r` of the grid case (lever R − h).
pub fn theory(c: &Case, mat: Mat, r: f64) -> DrawShot {
    let m = mat.mass(r);
    let h = scenes::static_overlap(mat, r, m * G);
    DrawShot {
        v0: c.v0,
        omega0: c.omega0,
        lever: r - h,
        mass: m,
        inertia: 0.4 * m * r * r,
        mu_k: c.mu_k,
        tan_theta_r: c.tan_theta_r,
        g: G,
    }
}

/// A scene of spheres of `radii` (side by side, 0.5 m apart in y) on the
/// table at their static overlaps, each launched with (v0, ω0).
pub fn scene(c: &Case, radii: &[f64]) -> serde_json::Value {
    let mat = GRAIN;
    let particles = radii
        .iter()
        .enumerate()
        .map(|(k, &r)| {
            let h = scenes::static_overlap(mat, r, mat.mass(r) * G);
            scenes::particle([0.0, 0.5 * k as f64, r - h], r, [c.v0, 0.0, 0.0], [0.0, c.omega0, 0.0])
        })
        .collect();
    let contact = json!({"gamma_n": 50.0, "mu_k": c.mu_k, "mu_s": 1.5 * c.mu_k, "tan_theta_r": c.tan_theta_r});
    scenes::scene(mat, Some(None), particles, contact, [0.0, 0.0, -G])
}

/// Runs the scene to 1.15 × the latest closed-form time of rest; measures
/// each sphere. `dt` overrides the scene's default time step.
pub fn run(
    c: &Case,
    radii: &[f64],
    dt: Option<(f64, &str)>,
    series_every: u64,
) -> crate::Result<(Vec<Measured>, Vec<DrawShot>)> {
    let mut v = scene(c, radii);
    if let Some((dt, integrator)) = dt {
        scenes::set_dt(&mut v, dt, integrator);
    }
    let (built, mut st) = scenes::start(&v)?;
    let mut world = built.world;
    let th: Vec<DrawShot> = radii.iter().map(|&r| theory(c, GRAIN, r)).collect();
    let end = 1.15 * th.iter().map(|t| t.t_rest()).fold(0.0, f64::max);
    let mut m = vec![Measured::default(); radii.len()];
    let mut slide = vec![SlideEnd::default(); radii.len()];
    let walls = world.walls.len();
    while world.time < end {
        st.step(&mut world)?;
        let t = world.time;
        for (i, ((mi, ti), si)) in m.iter_mut().zip(&th).zip(&mut slide).enumerate() {
            let state = world.wall_state[i * walls];
            let vx = world.particles.velocity[i].x;
            let wy = world.particles.angular_velocity[i].y;
            if mi.t1.is_none() {
                if state == ContactState::Sliding {
                    si.sliding(t, vx, wy);
                } else if state != ContactState::Open {
                    let (t1, v1, omega1) = si.locate(ti.lever, t, vx, wy);
                    mi.t1 = Some(t1);
                    mi.v1 = v1;
                    mi.omega1 = omega1;
                }
            }
            if mi.t1.is_some() && mi.t_rest.is_none() && state == ContactState::Static {
                mi.t_rest = Some(t);
            }
            let (v_th, w_th) = ti.state(t);
            mi.max_dev_v = mi.max_dev_v.max((vx - v_th).abs());
            mi.max_dev_w = mi.max_dev_w.max((wy - w_th).abs());
            if series_every > 0 && world.step % series_every == 0 {
                mi.series.push((t, vx, wy * ti.lever));
            }
        }
    }
    Ok((m, th))
}

/// The rows of one sphere's draw shot: what it measured against its closed form.
pub fn case_rows(label: &str, m: &Measured, th: &DrawShot) -> Vec<Row> {
    let v_scale = th.v0.abs().max(th.v1().abs());
    let w_scale = th.omega0.abs().max(th.omega1().abs());
    let mut rows = Vec::new();
    match m.t1 {
        Some(t1) => {
            rows.push(Row::rel(label, "t1_s", t1, th.t1(), 1e-3));
            rows.push(Row::rel(label, "v1_m_per_s", m.v1, th.v1(), 1e-3));
            rows.push(Row::rel(label, "omega1_rad_per_s", m.omega1, th.omega1(), 1e-3));
        }
        None => rows.push(Row::new(
            label,
            "t1_s (never stopped sliding)",
            f64::NAN,
            th.t1(),
            f64::NAN,
            1e-3,
        )),
    }
    match m.t_rest {
        Some(t) => rows.push(Row::rel(label, "t_rest_s", t, th.t_rest(), 2e-3)),
        None => rows.push(Row::new(
            label,
            "t_rest_s (never at rest)",
            f64::NAN,
            th.t_rest(),
            f64::NAN,
            2e-3,
        )),
    }
    rows.push(Row::scaled(
        label,
        "max|v-v_th|/v_scale",
        m.max_dev_v / v_scale,
        0.0,
        1.0,
        2e-3,
    ));
    rows.push(Row::scaled(
        label,
        "max|w-w_th|/w_scale",
        m.max_dev_w / w_scale,
        0.0,
        1.0,
        2e-3,
    ));
    rows
}

/// The grid: the quick subset is the paper's retro case, forward spin and
/// no spin; the full run adds the rest of the grid and the polydisperse pair.
pub fn grid(quick: bool) -> Vec<Case> {
    let b = Case::BASE;
    let mut cases = vec![
        b,
        // Forward (top) spin faster than rolling (R ω0 = 1.5 > v0).
        Case {
            v0: 0.5,
            omega0: 150.0,
            ..b
        },
        // No spin.
        Case { omega0: 0.0, ..b },
    ];
    if !quick {
        cases.extend([
            // Backspin that does not bring the ball back (R|ω0| < 2.5 v0).
            Case { omega0: -100.0, ..b },
            Case { v0: 0.5, ..b },
            Case { v0: 2.0, ..b },
            Case { mu_k: 0.1, ..b },
            Case { mu_k: 0.4, ..b },
            Case { tan_theta_r: 0.01, ..b },
            Case { tan_theta_r: 0.05, ..b },
            // Smaller and larger sphere alone (radius changes R', I/m R'²
            // is the same but h/R is not).
            Case { radius: 0.004, ..b },
        ]);
    }
    cases
}

/// Rows of the billiard family.
pub fn rows(quick: bool) -> Vec<Row> {
    let mut rows = Vec::new();
    for c in grid(quick) {
        let label = c.label();
        match run(&c, &[c.radius], None, 0) {
            Ok((m, th)) => rows.extend(case_rows(&label, &m[0], &th[0])),
            Err(e) => rows.push(Row::error(label, &e)),
        }
    }
    if !quick {
        // The paper's case with PEFRL (dt 0.05 T_R, as the default).
        let c = Case::BASE;
        let label = format!("{},pefrl", c.label());
        let t_r = crate::validate::scenes::build(&scene(&c, &[c.radius])).map(|b| b.timing.rayleigh_time);
        match t_r.and_then(|t_r| run(&c, &[c.radius], Some((0.05 * t_r, "pefrl")), 0)) {
            Ok((m, th)) => rows.extend(case_rows(&label, &m[0], &th[0])),
            Err(e) => rows.push(Row::error(label, &e)),
        }
        // Polydisperse: two radii in one scene (the time step is set by the
        // smaller one; the Verlet list holds both).
        let c = Case::BASE;
        let radii = [0.006, 0.015];
        match run(&c, &radii, None, 0) {
            Ok((m, th)) => {
                for (k, r) in radii.iter().enumerate() {
                    let label = format!("billiard/polydisperse,R={}mm", r * 1e3);
                    rows.extend(case_rows(&label, &m[k], &th[k]));
                }
            }
            Err(e) => rows.push(Row::error("billiard/polydisperse", &e)),
        }
    }
    rows
}

/// `billiard.svg`: the paper's Fig. 1 (retro case), simulation over theory:
/// v(t) and R'ω(t).
pub fn figure() -> crate::Result<String> {
    use plotters::prelude::*;
    let c = Case::BASE;
    let (m, th) = run(&c, &[c.radius], None, 200)?;
    let (m, th) = (&m[0], &th[0]);
    let t_end = m.series.last().map(|s| s.0).unwrap_or(1.0);
    let theory: Vec<(f64, f64, f64)> = (0..=400)
        .map(|k| {
            let t = t_end * k as f64 / 400.0;
            let (v, w) = th.state(t);
            (t, v, w * th.lever)
        })
        .collect();
    let lo = m.series.iter().map(|s| s.1.min(s.2)).fold(0.0, f64::min);
    let hi = m.series.iter().map(|s| s.1.max(s.2)).fold(0.0, f64::max);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 500)).into_drawing_area();
        let err = |e: String| crate::Error::Failed(format!("billiard.svg: {e}"));
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Draw shot (paper Fig. 1): v0 = {} m/s, w0 = {} rad/s, mu_k = {}, tan(theta_r) = {}",
                    c.v0, c.omega0, c.mu_k, c.tan_theta_r
                ),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, (lo - 0.1 * (hi - lo))..(hi + 0.1 * (hi - lo)))
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("m/s")
            .draw()
            .map_err(|e| err(e.to_string()))?;
        chart
            .draw_series(LineSeries::new(theory.iter().map(|s| (s.0, s.1)), BLUE.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label("v, closed form")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        chart
            .draw_series(LineSeries::new(theory.iter().map(|s| (s.0, s.2)), RED.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label("R'w, closed form")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        let every = (m.series.len() / 60).max(1);
        chart
            .draw_series(
                m.series
                    .iter()
                    .step_by(every)
                    .map(|s| Circle::new((s.0, s.1), 3, BLACK.filled())),
            )
            .map_err(|e| err(e.to_string()))?
            .label("v, granudem")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLACK.filled()));
        chart
            .draw_series(
                m.series
                    .iter()
                    .step_by(every)
                    .map(|s| TriangleMarker::new((s.0, s.2), 4, BLACK.filled())),
            )
            .map_err(|e| err(e.to_string()))?
            .label("R'w, granudem")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 4, BLACK.filled()));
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
