//! Outputs of `calibrate`: calibration.csv, curves.csv, report.md and the
//! plots void_ratio.svg, sensitivity.svg, hs_n.svg (SVG via plotters).

use std::path::Path;

use plotters::prelude::*;

use super::experiment::PARAMETERS;
use super::sensitivity::Sensitivity;
use super::sweep::PointResult;
use crate::error::{Error, Result};
use crate::fit::bauer_void_ratio;

fn opt(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map(|v| format!("{v:.6e}"))
        .unwrap_or_default()
}

fn flag(x: Option<bool>) -> String {
    x.map(|b| b.to_string()).unwrap_or_default()
}

/// calibration.csv: one row per sweep point.
pub fn calibration_csv(results: &[PointResult]) -> String {
    let mut s = String::from(
        "id,seed,base,gamma_n,mu_k,mu_s,tan_theta_r,particles,e_poured,e0,e0_lo,e0_hi,e0_se,h_s_pa,h_s_lo,h_s_hi,n,n_lo,n_hi,rmse,fit_converged,\
         corr_e0_ln_h_s,corr_e0_n,corr_ln_h_s_n,e_100kpa,e_100kpa_se,lambda_100kpa,lambda_100kpa_se,lambda_1mpa,lambda_1mpa_se,\
         fit_p_lo_pa,fit_p_hi_pa,fitted_levels,e0_below_data,\
         h_s_over_e_star,two_point_n,two_point_h_s_pa,two_point_disagrees,billiard_t1_err,billiard_v1_err,billiard_t_rest_err,\
         quasi_static_levels,levels,bound_hits,stress_scale,preparation_stress_pa\n",
    );
    for r in results {
        let f = r.fit.as_ref();
        let lo = |c: Option<(f64, f64)>| opt(c.map(|x| x.0));
        let hi = |c: Option<(f64, f64)>| opt(c.map(|x| x.1));
        let corr = |i: usize, j: usize| opt(f.and_then(|f| f.correlation).map(|c| c[i][j]));
        let identified = |q: Option<crate::fit::Identified>| [opt(q.map(|q| q.value)), opt(q.and_then(|q| q.se))];
        let [e100, e100_se] = identified(f.map(|f| f.e_100kpa));
        let [l100, l100_se] = identified(f.map(|f| f.lambda_100kpa));
        let [l1m, l1m_se] = identified(f.map(|f| f.lambda_1mpa));
        let row = [
            r.id.clone(),
            r.seed.to_string(),
            r.base.to_string(),
            r.values[0].to_string(),
            r.values[1].to_string(),
            r.values[2].to_string(),
            r.values[3].to_string(),
            r.particles.to_string(),
            format!("{:.6}", r.e_poured),
            opt(f.map(|f| f.e0)),
            lo(f.and_then(|f| f.e0_ci95)),
            hi(f.and_then(|f| f.e0_ci95)),
            opt(f.and_then(|f| f.e0_se)),
            opt(f.map(|f| f.h_s_pa)),
            lo(f.and_then(|f| f.h_s_ci95)),
            hi(f.and_then(|f| f.h_s_ci95)),
            opt(f.map(|f| f.n)),
            lo(f.and_then(|f| f.n_ci95)),
            hi(f.and_then(|f| f.n_ci95)),
            opt(f.map(|f| f.rmse)),
            f.is_some_and(|f| f.converged).to_string(),
            corr(0, 1),
            corr(0, 2),
            corr(1, 2),
            e100,
            e100_se,
            l100,
            l100_se,
            l1m,
            l1m_se,
            lo(r.fit_window_pa),
            hi(r.fit_window_pa),
            f.map(|f| f.points.to_string()).unwrap_or_default(),
            flag(r.e0_below_data),
            opt(f.map(|f| f.h_s_pa / r.e_star_real)),
            opt(r.two_point_n),
            opt(r.two_point_h_s_pa),
            flag(r.two_point_disagrees),
            opt(r.billiard.map(|b| b.t1_rel_error)),
            opt(r.billiard.map(|b| b.v1_rel_error)),
            opt(r.billiard.and_then(|b| b.t_rest_rel_error)),
            r.curve.iter().filter(|c| c.quasi_static).count().to_string(),
            r.curve.len().to_string(),
            r.curve.iter().filter(|c| c.bound_hit).count().to_string(),
            r.stress_scale.to_string(),
            format!("{:.4e}", r.preparation_stress_pa),
        ];
        s.push_str(&row.join(","));
        s.push('\n');
    }
    s
}

/// curves.csv: every recorded level of every point, with what its window
/// measured and the criteria it fails (`not_at_rest`, empty when at rest).
pub fn curves_csv(results: &[PointResult]) -> String {
    let mut s = String::from(
        "id,seed,level,target_pa,p_pa,sigma_v_pa,sigma_h_pa,sigma_piston_pa,side_shear_pa,p_love_weber_pa,e,e_interior,coordination,\
         inertial_number,approach_inertial_number,unbalanced_force,unbalanced_force_window,pressure_deviation,\
         e_drift,e_step,window_s,level_time_s,drag_stress_pa,static_contacts,rolling_contacts,sliding_contacts,twist_capped,\
         static_slip_rms,static_roll_rms,converged,bound_hit,retakes,quasi_static,not_at_rest\n",
    );
    for r in results {
        for (k, c) in r.curve.iter().enumerate() {
            let row = [
                r.id.clone(),
                r.seed.to_string(),
                k.to_string(),
                format!("{:.6e}", c.target_pa),
                format!("{:.6e}", c.p_pa),
                format!("{:.6e}", c.sigma_v_pa),
                format!("{:.6e}", c.sigma_h_pa),
                format!("{:.6e}", c.sigma_piston_pa),
                format!("{:.6e}", c.side_shear_pa),
                format!("{:.6e}", c.p_love_weber_pa),
                format!("{:.6}", c.e),
                c.e_interior.map(|x| format!("{x:.6}")).unwrap_or_default(),
                format!("{:.4}", c.coordination),
                format!("{:.3e}", c.inertial_number),
                format!("{:.3e}", c.approach_inertial_number),
                format!("{:.3e}", c.unbalanced_force),
                format!("{:.3e}", c.unbalanced_force_window),
                format!("{:.3e}", c.pressure_deviation),
                format!("{:.3e}", c.e_drift),
                format!("{:.3e}", c.e_step),
                format!("{:.4e}", c.window_s),
                format!("{:.4e}", c.level_time_s),
                format!("{:.3e}", c.drag_stress_pa),
                c.contacts[0].to_string(),
                c.contacts[1].to_string(),
                c.contacts[2].to_string(),
                c.twist_capped.to_string(),
                format!("{:.3e}", c.static_slip_rms),
                format!("{:.3e}", c.static_roll_rms),
                c.converged.to_string(),
                c.bound_hit.to_string(),
                c.retakes.to_string(),
                c.quasi_static.to_string(),
                c.not_at_rest.clone(),
            ];
            s.push_str(&row.join(","));
            s.push('\n');
        }
    }
    s
}

pub(crate) fn plot_err(e: impl std::fmt::Display) -> Error {
    Error::Failed(format!("plot: {e}"))
}

/// A pressure in Pa as the axis reads it: kPa below 1 MPa, MPa above.
pub(crate) fn pressure_label(p_pa: f64) -> String {
    let (v, unit) = if p_pa >= 1e6 {
        (p_pa / 1e6, "MPa")
    } else {
        (p_pa / 1e3, "kPa")
    };
    let digits = if v >= 10.0 || (v - v.round()).abs() < 1e-9 {
        0
    } else {
        1
    };
    format!("{v:.digits$} {unit}")
}

/// Greek names of the swept parameters, for legends and axes.
pub(crate) const SYMBOLS: [&str; 4] = ["γn", "μk", "μs", "tanθr"];

/// What a point varies against the base point: "base, seed 2" or "μk = 0.15".
fn point_label(r: &PointResult, base: Option<&[f64; 4]>) -> String {
    let differs: Vec<String> = base
        .map(|b| {
            (0..4)
                .filter(|&k| r.values[k] != b[k])
                .map(|k| format!("{} = {}", SYMBOLS[k], short(r.values[k])))
                .collect()
        })
        .unwrap_or_default();
    if differs.is_empty() {
        format!("base, seed {}", r.seed)
    } else {
        differs.join(", ")
    }
}

/// A parameter value in few characters (1e6, 0.15).
pub(crate) fn short(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e4 || x.abs() < 1e-3) {
        let e = x.abs().log10().floor() as i32;
        let m = x / 10f64.powi(e);
        if (m - m.round()).abs() < 1e-9 {
            format!("{}e{e}", m.round())
        } else {
            format!("{m:.1}e{e}")
        }
    } else {
        format!("{x}")
    }
}

/// The axes of an e(p) plot: p on a log axis in kPa/MPa, e with `digits`.
pub(crate) fn void_ratio_chart<'a, DB: DrawingBackend + 'a>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    (p_lo, p_hi): (f64, f64),
    (e_lo, e_hi): (f64, f64),
    digits: usize,
) -> Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::combinators::LogCoord<f64>, plotters::coord::types::RangedCoordf64>,
    >,
> {
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((p_lo..p_hi).log_scale(), e_lo..e_hi)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("mean pressure p = (σv + 2σh)/3")
        .y_desc("void ratio e")
        .x_label_formatter(&|p| pressure_label(*p))
        .y_label_formatter(&|e| format!("{e:.digits$}"))
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// void_ratio.svg: e against p (log, kPa/MPa) for every point, with its
/// Bauer fit; the legend, outside the data, names what each point varies.
pub fn void_ratio_svg(results: &[PointResult], path: &Path) -> Result<()> {
    let root = SVGBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (plot, legend) = root.split_horizontally(760);
    let pts: Vec<(f64, f64)> = results
        .iter()
        .flat_map(|r| r.curve.iter().map(|c| (c.p_pa, c.e)))
        .filter(|(p, e)| *p > 0.0 && e.is_finite())
        .collect();
    if pts.is_empty() {
        return Ok(());
    }
    let (pmin, pmax) = pts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), (p, _)| (a.min(*p), b.max(*p)));
    let (emin, emax) = pts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), (_, e)| (a.min(*e), b.max(*e)));
    let pad = 0.05 * (emax - emin).max(1e-3);
    let mut chart = void_ratio_chart(
        &plot,
        "Void ratio against mean pressure, with Bauer fits",
        (pmin * 0.8, pmax * 1.25),
        (emin - pad, emax + pad),
        2,
    )?;
    let base = results.iter().find(|r| r.base).map(|r| &r.values);
    let mut entries = Vec::new();
    for (k, r) in results.iter().enumerate() {
        let color = Palette99::pick(k).mix(0.9);
        // Filled: records at rest (the fitted ones); open: the others.
        let data: Vec<(f64, f64, bool)> = r
            .curve
            .iter()
            .map(|c| (c.p_pa, c.e, c.quasi_static))
            .filter(|(p, e, _)| *p > 0.0 && e.is_finite())
            .collect();
        chart
            .draw_series(
                data.iter()
                    .map(|&(p, e, q)| Circle::new((p, e), 3, if q { color.filled() } else { color.stroke_width(1) })),
            )
            .map_err(plot_err)?;
        if let Some(f) = r.fit.as_ref().filter(|f| f.converged) {
            let line: Vec<(f64, f64)> = (0..100)
                .map(|i| {
                    let p = pmin * 0.8 * ((pmax * 1.25) / (pmin * 0.8)).powf(i as f64 / 99.0);
                    (p, bauer_void_ratio(p, f.e0, f.h_s_pa, f.n))
                })
                .collect();
            chart
                .draw_series(LineSeries::new(line, color.stroke_width(1)))
                .map_err(plot_err)?;
        }
        entries.push((color, point_label(r, base)));
    }
    // The legend in its own area, beside the data.
    let font = ("sans-serif", 14).into_font();
    legend
        .draw(&Text::new("filled: at rest; open: not at rest", (5, 22), font.clone()))
        .map_err(plot_err)?;
    legend
        .draw(&Text::new(
            "lines: Bauer fits on the common window",
            (5, 40),
            font.clone(),
        ))
        .map_err(plot_err)?;
    for (k, (color, label)) in entries.iter().enumerate() {
        let y = 65 + 20 * k as i32;
        legend
            .draw(&PathElement::new(vec![(5, y), (25, y)], color.stroke_width(2)))
            .map_err(plot_err)?;
        legend
            .draw(&Circle::new((15, y), 3, color.filled()))
            .map_err(plot_err)?;
        legend
            .draw(&Text::new(label.clone(), (32, y - 7), font.clone()))
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)
}

/// sensitivity.svg: one panel per output of the fit (e0, h_s, n, e at
/// 100 kPa, λ at 100 kPa and 1 MPa), a bar per swept input: the
/// elasticity d ln y/d ln x at the base point ± the replicate spread.
/// The billiard checks are not sensitivities; they have their own table.
pub fn sensitivity_svg(rows: &[Sensitivity], path: &Path) -> Result<()> {
    let outputs = [
        ("e0", "e0"),
        ("h_s_pa", "h_s"),
        ("n", "n"),
        ("e_100kpa", "e at 100 kPa"),
        ("lambda_100kpa", "λ at 100 kPa"),
        ("lambda_1mpa", "λ at 1 MPa"),
    ];
    let root = SVGBackend::new(path, (1050, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(40);
    title
        .draw(&Text::new(
            "Elasticity d ln y / d ln x at the base point (bars: ± replicate spread)",
            (15, 12),
            ("sans-serif", 20).into_font(),
        ))
        .map_err(plot_err)?;
    let panels = body.split_evenly((2, 3));
    for (panel, (key, name)) in panels.iter().zip(outputs) {
        let bars: Vec<(usize, f64, f64)> = PARAMETERS
            .iter()
            .enumerate()
            .filter_map(|(k, input)| {
                let r = rows.iter().find(|r| r.output == key && r.input == *input)?;
                Some((k, r.elasticity?, r.elasticity_spread.unwrap_or(0.0)))
            })
            .collect();
        let lim = bars.iter().map(|b| b.1.abs() + b.2).fold(0.05f64, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(panel)
            .caption(name, ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d((0..PARAMETERS.len() - 1).into_segmented(), -lim..lim)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_label_formatter(&|seg| match seg {
                SegmentValue::CenterOf(k) => SYMBOLS.get(*k).copied().unwrap_or("").to_string(),
                _ => String::new(),
            })
            .y_label_formatter(&|v| format!("{v:.2}"))
            .y_desc("elasticity")
            .draw()
            .map_err(plot_err)?;
        for &(k, el, sd) in &bars {
            let color = Palette99::pick(k);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(SegmentValue::Exact(k), 0.0), (SegmentValue::Exact(k + 1), el)],
                    color.mix(0.8).filled(),
                )))
                .map_err(plot_err)?;
            if sd > 0.0 {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![
                            (SegmentValue::CenterOf(k), el - sd),
                            (SegmentValue::CenterOf(k), el + sd),
                        ],
                        BLACK.stroke_width(2),
                    )))
                    .map_err(plot_err)?;
            }
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![
                    (SegmentValue::Exact(0), 0.0),
                    (SegmentValue::Exact(PARAMETERS.len()), 0.0),
                ],
                BLACK,
            )))
            .map_err(plot_err)?;
    }
    root.present().map_err(plot_err)
}

/// The h_s–n relation: least-squares line ln h_s = a + b ln n over the
/// converged fits. Returns (prefactor e^a in Pa, exponent b, points).
pub fn hs_n_line(results: &[PointResult]) -> Option<(f64, f64, usize)> {
    let pts: Vec<(f64, f64)> = results
        .iter()
        .filter_map(|r| r.fit.as_ref().filter(|f| f.converged))
        .map(|f| (f.n.ln(), f.h_s_pa.ln()))
        .collect();
    let k = pts.len();
    if k < 3 {
        return None;
    }
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / k as f64,
        pts.iter().map(|p| p.1).sum::<f64>() / k as f64,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let b = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>() / sxx;
    Some(((my - b * mx).exp(), b, k))
}

/// hs_n.svg: h_s (GPa) against n for every point, with the fitted
/// line h_s = a n^b.
pub fn hs_n_svg(results: &[PointResult], path: &Path) -> Result<()> {
    let root = SVGBackend::new(path, (760, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let pts: Vec<(f64, f64)> = results
        .iter()
        .filter_map(|r| r.fit.as_ref().filter(|f| f.converged))
        .map(|f| (f.n, f.h_s_pa / 1e9))
        .collect();
    if pts.is_empty() {
        return Ok(());
    }
    let (nmin, nmax) = pts
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let hmax = pts.iter().map(|p| p.1).fold(0.0f64, f64::max);
    let npad = 0.1 * (nmax - nmin).max(0.02);
    let (n_lo, n_hi) = ((nmin - npad).max(0.0), nmax + npad);
    let mut chart = ChartBuilder::on(&root)
        .caption("Bauer parameters of the sweep: h_s against n", ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(n_lo..n_hi, 0.0..hmax * 1.15)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc("exponent n")
        .y_desc("granular hardness h_s (GPa)")
        .x_label_formatter(&|n| format!("{n:.2}"))
        .y_label_formatter(&|h| format!("{h:.0}"))
        .draw()
        .map_err(plot_err)?;
    chart
        .draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLUE.filled())))
        .map_err(plot_err)?
        .label("fitted points")
        .legend(|(x, y)| Circle::new((x + 7, y), 4, BLUE.filled()));
    if let Some((a, b, _)) = hs_n_line(results) {
        let line: Vec<(f64, f64)> = (0..50)
            .map(|i| {
                let n = n_lo.max(1e-3) + (n_hi - n_lo.max(1e-3)) * i as f64 / 49.0;
                (n, a * n.powf(b) / 1e9)
            })
            .collect();
        chart
            .draw_series(LineSeries::new(line, BLUE))
            .map_err(plot_err)?
            .label(format!("h_s = {:.3} GPa · n^{b:.2}", a / 1e9))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], BLUE));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(plot_err)?;
    root.present().map_err(plot_err)
}
