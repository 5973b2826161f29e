//! Tracked particles (`output.track`): their state at every output row of
//! `run` (`track.csv`), and for a particle that starts on a plane under the
//! paper's law, its v(t) and ω(t) beside the closed form of the draw shot
//! (§E1, the paper's Fig. 1: `track.svg`).

use std::path::Path;

use plotters::prelude::*;

use crate::closed_form::billiard::DrawShot;
use crate::contact::ContactLaw;
use crate::error::{Error, Result};
use crate::particles::Vec3;
use crate::step::Stepper;
use crate::world::World;

/// One tracked particle at one output row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackRow {
    pub time: f64,
    pub id: usize,
    pub position: Vec3,
    pub velocity: Vec3,
    pub spin: Vec3,
    /// Its touching contacts (pairs and walls) by state: static, rolling, sliding.
    pub contacts: [usize; 3],
}

/// The rows of the tracked particles `ids` now.
pub fn rows(world: &World, stepper: &Stepper, ids: &[usize]) -> Vec<TrackRow> {
    if ids.is_empty() {
        return Vec::new();
    }
    let states = crate::observe::contact_states(world, &stepper.forces);
    let p = &world.particles;
    ids.iter()
        .map(|&id| TrackRow {
            time: world.time,
            id,
            position: p.position[id],
            velocity: p.velocity[id],
            spin: p.angular_velocity[id],
            contacts: states[id],
        })
        .collect()
}

/// `track.csv`.
pub fn csv(rows: &[TrackRow]) -> String {
    let mut s = String::from("time_s,id,x,y,z,vx,vy,vz,wx,wy,wz,static,rolling,sliding\n");
    for r in rows {
        let (x, v, w) = (r.position, r.velocity, r.spin);
        s.push_str(&format!(
            "{:.9e},{},{:.12e},{:.12e},{:.12e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{},{}\n",
            r.time, r.id, x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z, r.contacts[0], r.contacts[1], r.contacts[2]
        ));
    }
    s
}

/// The closed-form draw shot of particle `id` as the run starts, with the
/// direction it moves along (t̂) and the axis it rolls about (n̂ × t̂): if it
/// touches exactly one plane, gravity presses it onto that plane, it moves
/// along the plane, and the law is the paper's.
pub fn draw_shot(world: &World, id: usize) -> Option<(DrawShot, Vec3, Vec3)> {
    let ContactLaw::OquendoMunoz2008(law) = world.law else {
        return None;
    };
    let p = &world.particles;
    let touching: Vec<_> = world
        .walls
        .iter()
        .filter_map(|w| {
            let (point, normal) = w.plane_point()?;
            let gap = (p.position[id] - point).dot(&normal) - p.radius[id];
            (gap <= 0.0).then_some((normal, -gap))
        })
        .collect();
    let [(normal, overlap)] = touching[..] else {
        return None;
    };
    let g = world.gravity;
    if g.norm() == 0.0 || (g.dot(&normal) + g.norm()).abs() > 1e-9 * g.norm() {
        return None;
    }
    let v = p.velocity[id];
    let v_t = v - v.dot(&normal) * normal;
    if v_t.norm() == 0.0 {
        return None;
    }
    let along = v_t / v_t.norm();
    let axis = normal.cross(&along);
    let shot = DrawShot {
        v0: v.dot(&along),
        omega0: p.angular_velocity[id].dot(&axis),
        lever: p.radius[id] - overlap,
        mass: p.mass[id],
        inertia: p.inertia[id],
        mu_k: law.mu_k,
        tan_theta_r: law.tan_theta_r,
        g: g.norm(),
    };
    Some((shot, along, axis))
}

fn plot_err(e: impl std::fmt::Display) -> Error {
    Error::Failed(format!("plot: {e}"))
}

/// `track.svg`: v along t̂ and ω about n̂ × t̂ against time, the run's rows
/// as points and the closed form as a line, one panel each.
pub fn svg(rows: &[TrackRow], id: usize, shot: &DrawShot, along: Vec3, axis: Vec3, path: &Path) -> Result<()> {
    let mine: Vec<&TrackRow> = rows.iter().filter(|r| r.id == id).collect();
    let Some(last) = mine.last() else {
        return Ok(());
    };
    let t_end = last.time.max(f64::MIN_POSITIVE);
    let root = SVGBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (top, bottom) = root.split_vertically(350);
    let panels = [
        (
            top,
            "velocity v (m/s)",
            mine.iter()
                .map(|r| (r.time, r.velocity.dot(&along)))
                .collect::<Vec<_>>(),
            0usize,
        ),
        (
            bottom,
            "spin ω (rad/s)",
            mine.iter().map(|r| (r.time, r.spin.dot(&axis))).collect::<Vec<_>>(),
            1usize,
        ),
    ];
    for (area, label, data, k) in panels {
        let theory: Vec<(f64, f64)> = (0..400)
            .map(|i| {
                let t = t_end * i as f64 / 399.0;
                let (v, w) = shot.state(t);
                (t, if k == 0 { v } else { w })
            })
            .collect();
        let (lo, hi) = data
            .iter()
            .chain(&theory)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let pad = 0.08 * (hi - lo).max(1e-12);
        let caption = if k == 0 {
            format!("Particle {id}: the draw shot of the paper's Fig. 1 (points: run; line: closed form)")
        } else {
            format!(
                "sliding ends at t1 = {:.4} s, rest at t = {:.4} s (closed form)",
                shot.t1(),
                shot.t_rest()
            )
        };
        let mut chart = ChartBuilder::on(&area)
            .caption(caption, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(plot_err)?;
        let span = hi - lo;
        chart
            .configure_mesh()
            .x_desc("time t (s)")
            .y_desc(label)
            // A tick at zero reads 0, not -0.0 from round-off.
            .y_label_formatter(&|v| format!("{:.1}", if v.abs() < 1e-9 * span { 0.0 } else { *v }))
            .draw()
            .map_err(plot_err)?;
        // At most about 80 markers, open, under the closed form's line.
        let stride = data.len().div_ceil(80).max(1);
        chart
            .draw_series(
                data.iter()
                    .step_by(stride)
                    .map(|&p| Circle::new(p, 4, BLUE.stroke_width(1))),
            )
            .map_err(plot_err)?
            .label("granudem")
            .legend(|(x, y)| Circle::new((x + 7, y), 4, BLUE.stroke_width(1)));
        chart
            .draw_series(LineSeries::new(theory, RED.stroke_width(1)))
            .map_err(plot_err)?
            .label("closed form")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], RED.stroke_width(1)));
        chart
            .configure_series_labels()
            .position(if k == 0 {
                SeriesLabelPosition::UpperRight
            } else {
                SeriesLabelPosition::LowerRight
            })
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)
}
