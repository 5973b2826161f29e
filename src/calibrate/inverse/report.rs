//! Outputs of the inverse calibration: inverse.json (the answer),
//! inverse.csv (every simulation), inverse.svg (the target against the
//! verified curves and the surrogate) and report.md (the answer in words).

use std::path::Path;

use plotters::prelude::*;
use serde_json::json;

use super::misfit::rmse;
use super::{Outcome, Phase};
use crate::calibrate::experiment::PARAMETERS;
use crate::calibrate::report::{plot_err, pressure_label, short, void_ratio_chart, SYMBOLS};
use crate::error::{Error, Result};
use crate::output_dir::write_atomic;

/// A parameter whose interval spans more than this share of its box (in the
/// search coordinates) is not identified by the curve.
pub const IDENTIFIABLE_SHARE: f64 = 0.5;

/// One searched parameter's answer.
pub struct Answer {
    pub name: &'static str,
    pub value: f64,
    pub ci95: (f64, f64),
    pub identifiable: bool,
    pub bounds: (f64, f64),
    /// The value sits within 2 % of the box's face.
    pub on_bound: bool,
}

/// The answers, in table order.
pub fn answers(o: &Outcome) -> Vec<Answer> {
    let b = &o.search_box;
    (0..b.dim())
        .map(|i| {
            let (ulo, uhi) = o.region.extent[i];
            let u = o.verification.unit[i];
            Answer {
                name: PARAMETERS[b.free[i]],
                value: o.verification.values[b.free[i]],
                ci95: (b.value(i, ulo), b.value(i, uhi)),
                identifiable: uhi - ulo <= IDENTIFIABLE_SHARE,
                bounds: (b.lo[i], b.hi[i]),
                on_bound: !(0.02..=0.98).contains(&u),
            }
        })
        .collect()
}

/// Least-squares slope of y against ln p.
fn slope(p: &[f64], y: &[f64]) -> f64 {
    let x: Vec<f64> = p.iter().map(|p| p.ln()).collect();
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

/// Whether the target was reached: the verified misfit within twice the
/// noise (the realisation noise and the target's own, combined).
pub fn reachable(o: &Outcome) -> bool {
    o.verification.misfit_rmse <= 2.0 * o.combined_sd
}

/// What of the curve cannot be matched: the mean offset in e and the
/// compressibility −de/d ln p of the grains' curve against the target's.
fn mismatch(o: &Outcome) -> Option<String> {
    let t_all = o.comparison.target_values(&o.target);
    let p_all = o.comparison.pressures(&o.target);
    let known: Vec<usize> = (0..t_all.len())
        .filter(|&i| o.verification.mean_curve[i].is_some())
        .collect();
    if known.len() < 2 {
        return None;
    }
    let m: Vec<f64> = known.iter().filter_map(|&i| o.verification.mean_curve[i]).collect();
    let t: Vec<f64> = known.iter().map(|&i| t_all[i]).collect();
    let p: Vec<f64> = known.iter().map(|&i| p_all[i]).collect();
    let m = &m;
    let offset = m.iter().zip(&t).map(|(a, b)| a - b).sum::<f64>() / m.len() as f64;
    let (lg, lt) = (-slope(&p, m), -slope(&p, &t));
    let x: Vec<f64> = p.iter().map(|v| v.ln()).collect();
    let sx = (x
        .iter()
        .map(|a| (a - x.iter().sum::<f64>() / x.len() as f64).powi(2))
        .sum::<f64>()
        / x.len() as f64)
        .sqrt();
    let level = format!(
        "the grains' curve lies {:.4} {} the target on average",
        offset.abs(),
        if offset > 0.0 { "above" } else { "below" }
    );
    let compress = format!("their compressibility λ = −de/d ln p is {lg:.4} against the target's {lt:.4}");
    Some(if offset.abs() >= (lg - lt).abs() * sx {
        format!("{level} (the larger part of the misfit); {compress}")
    } else {
        format!("{compress} (the larger part of the misfit); {level}")
    })
}

/// The answer in one paragraph.
pub fn message(o: &Outcome) -> String {
    let a = answers(o);
    let reach = reachable(o);
    let mut s = String::new();
    let fixed: Vec<String> = a
        .iter()
        .filter(|x| x.identifiable)
        .map(|x| {
            format!(
                "{} = {} (95 % range {}–{})",
                x.name,
                short3(x.value),
                short3(x.ci95.0),
                short3(x.ci95.1)
            )
        })
        .collect();
    let open: Vec<String> = a
        .iter()
        .filter(|x| !x.identifiable)
        .map(|x| format!("{} anywhere in {}–{}", x.name, short3(x.ci95.0), short3(x.ci95.1)))
        .collect();
    if reach {
        s.push_str(&format!(
            "Reached: the verified curve is {:.4} from the target (RMSE in e), within twice the noise {:.4}. ",
            o.verification.misfit_rmse, o.combined_sd
        ));
    } else {
        s.push_str(&format!(
            "Not reached: the best verified curve is {:.4} from the target (RMSE in e), more than twice the noise {:.4}; ",
            o.verification.misfit_rmse, o.combined_sd
        ));
        match mismatch(o) {
            Some(m) => s.push_str(&format!("{m}. ")),
            None => s.push_str("no verification seed came to rest at every compared pressure. "),
        }
    }
    if !fixed.is_empty() {
        s.push_str(&format!("The curve determines {}. ", fixed.join(", ")));
    }
    if !open.is_empty() {
        s.push_str(&format!(
            "It does not determine {}: those values fit equally well. ",
            open.join(", ")
        ));
    }
    let bound: Vec<String> = a
        .iter()
        .filter(|x| x.on_bound)
        .map(|x| format!("{} = {}", x.name, short3(x.value)))
        .collect();
    if !bound.is_empty() {
        s.push_str(&format!(
            "The best point lies on the box's face at {}: a wider sweep.parameters range may fit better. ",
            bound.join(", ")
        ));
    }
    s.trim_end().to_string()
}

/// Four significant digits, short.
fn short3(x: f64) -> String {
    if x != 0.0 && (x.abs() >= 1e4 || x.abs() < 1e-3) {
        format!("{x:.3e}")
    } else {
        format!("{:.4}", x)
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    }
}

/// The flat direction of the fitting region, in words, if it has one: its
/// longest axis at least 3× its shortest and mixing two or more parameters.
fn flat_direction(o: &Outcome) -> Option<String> {
    let (axis, long, shortest) = o.region.axis.as_ref()?;
    if o.search_box.dim() < 2 || *long < 3.0 * shortest {
        return None;
    }
    let names = o.search_box.names();
    let parts: Vec<String> = axis
        .iter()
        .zip(&names)
        .filter(|(c, _)| c.abs() >= 0.3)
        .map(|(c, n)| format!("{c:+.2} {n}"))
        .collect();
    (parts.len() >= 2).then(|| {
        format!(
            "the region that fits is longest along ({}) in the box's unit coordinates (spread {:.2} against {:.2} across): moving these together changes the curve least",
            parts.join(", "),
            long,
            shortest
        )
    })
}

fn json_answer(o: &Outcome) -> serde_json::Value {
    let a = answers(o);
    let params: serde_json::Map<String, serde_json::Value> = a
        .iter()
        .map(|x| {
            (
                x.name.to_string(),
                json!({
                    "value": x.value,
                    "ci95": [x.ci95.0, x.ci95.1],
                    "identifiable": x.identifiable,
                    "bounds": [x.bounds.0, x.bounds.1],
                    "on_bound": x.on_bound,
                }),
            )
        })
        .collect();
    let held: serde_json::Map<String, serde_json::Value> = (0..4)
        .filter(|k| !o.search_box.free.contains(k))
        .map(|k| (PARAMETERS[k].to_string(), json!(o.search_box.held[k])))
        .collect();
    let v = &o.verification;
    let seeds: Vec<serde_json::Value> = v
        .runs
        .iter()
        .map(|&k| {
            let r = &o.simulations[k].result;
            let m = o.comparison.curve(&o.target, r);
            let m = rmse(&m, &o.comparison.target_values(&o.target));
            json!({"id": r.id, "seed": r.seed, "misfit_rmse": m})
        })
        .collect();
    let lengths: serde_json::Map<String, serde_json::Value> = o
        .search_box
        .names()
        .iter()
        .zip(&o.surrogate.gp.hyper.lengths)
        .map(|(n, l)| (n.to_string(), json!(l)))
        .collect();
    let noise_sd = o.surrogate.gp.noise_sd();
    json!({
        "parameters": params,
        "held": held,
        "misfit_rmse": v.misfit_rmse,
        "noise_rmse": o.noise_rmse,
        "noise_source": match o.noise_source {
            super::NoiseSource::Replicates => "replicates",
            super::NoiseSource::Surrogate => "surrogate",
        },
        "target_sd_rms": o.target.mean_variance().sqrt(),
        "reachable": reachable(o),
        "simulations": o.simulations.len(),
        "wall_seconds": o.wall_seconds,
        "message": message(o),
        "ended": o.ended,
        "verification": {"values": v.values, "seeds": seeds},
        "void_ratio": o.comparison.void_ratio,
        "compared_pa": o.comparison.pressures(&o.target),
        "dropped_pa": o.comparison.dropped.iter().map(|&i| o.target.p_pa[i]).collect::<Vec<f64>>(),
        "surrogate": {
            "kind": "gaussian_process",
            "lengths_unit_box": lengths,
            "noise_sd_e": noise_sd.iter().sum::<f64>() / noise_sd.len().max(1) as f64,
            "leave_one_out_rmse": o.surrogate.leave_one_out_rmse(),
            "optimum_values": o.search_box.values(&o.surrogate_optimum.0),
            "optimum_predicted_rmse": o.surrogate_optimum.1.sqrt(),
            "region_points": o.region.points,
        },
    })
}

fn phase_name(p: Phase) -> &'static str {
    match p {
        Phase::Design => "design",
        Phase::Replicate => "replicate",
        Phase::Search => "search",
        Phase::Verify => "verify",
    }
}

/// inverse.csv: every simulation with its parameters, seed and misfit.
pub fn csv(o: &Outcome) -> String {
    let mut s = String::from("index,id,phase,seed,gamma_n,mu_k,mu_s,tan_theta_r,misfit_rmse,at_rest,wall_seconds\n");
    let t = o.comparison.target_values(&o.target);
    for (k, sim) in o.simulations.iter().enumerate() {
        let r = &sim.result;
        let m = rmse(&o.comparison.curve(&o.target, r), &t).map_or(String::new(), |v| format!("{v}"));
        let at_rest = r.curve.iter().filter(|c| c.quasi_static).count();
        s.push_str(&format!(
            "{k},{},{},{},{},{},{},{},{m},{at_rest}/{},{}\n",
            r.id,
            phase_name(sim.phase),
            r.seed,
            r.values[0],
            r.values[1],
            r.values[2],
            r.values[3],
            r.curve.len(),
            r.wall_seconds
        ));
    }
    s
}

/// inverse.svg: the target, the verification seeds' curves and their mean,
/// and the surrogate's prediction at the optimum with its 2σ band.
pub fn svg(o: &Outcome, path: &Path) -> Result<()> {
    let root = SVGBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let p = o.comparison.pressures(&o.target);
    let pred = o.surrogate.predict(&o.verification.unit);
    let seeds: Vec<Vec<Option<f64>>> = o
        .verification
        .runs
        .iter()
        .map(|&k| o.comparison.curve(&o.target, &o.simulations[k].result))
        .collect();
    let mut all: Vec<f64> = o.target.e.clone();
    all.extend(seeds.iter().flatten().flatten());
    all.extend(
        pred.curve
            .iter()
            .zip(&pred.sd)
            .flat_map(|(c, s)| [c - 2.0 * s, c + 2.0 * s]),
    );
    let (emin, emax) = all
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    let pad = 0.08 * (emax - emin).max(1e-3);
    let (pmin, pmax) = (
        o.target.p_pa[0].min(p[0]),
        o.target.p_pa[o.target.p_pa.len() - 1].max(p[p.len() - 1]),
    );
    let mut chart = void_ratio_chart(
        &root,
        &format!("Inverse calibration against {}", o.target.file),
        (pmin * 0.8, pmax * 1.25),
        (emin - pad, emax + pad),
        3,
    )?;
    let orange = RGBColor(230, 120, 20);
    let band: Vec<(f64, f64)> = p
        .iter()
        .zip(pred.curve.iter().zip(&pred.sd))
        .map(|(&x, (c, s))| (x, c + 2.0 * s))
        .chain(
            p.iter()
                .zip(pred.curve.iter().zip(&pred.sd))
                .rev()
                .map(|(&x, (c, s))| (x, c - 2.0 * s)),
        )
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(band, orange.mix(0.2).filled())))
        .map_err(plot_err)?
        .label("surrogate at the optimum, ±2σ")
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], orange.mix(0.3).filled()));
    chart
        .draw_series(LineSeries::new(
            p.iter().copied().zip(pred.curve.iter().copied()),
            orange.stroke_width(2),
        ))
        .map_err(plot_err)?;
    let known =
        |c: &[Option<f64>]| -> Vec<(f64, f64)> { p.iter().zip(c).filter_map(|(&x, y)| y.map(|y| (x, y))).collect() };
    for (k, c) in seeds.iter().enumerate() {
        let s = chart
            .draw_series(LineSeries::new(known(c), BLUE.mix(0.35).stroke_width(1)))
            .map_err(plot_err)?;
        if k == 0 {
            s.label("verification seeds")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.mix(0.35).stroke_width(1)));
        }
    }
    {
        chart
            .draw_series(LineSeries::new(known(&o.verification.mean_curve), BLUE.stroke_width(2)))
            .map_err(plot_err)?
            .label(format!("their mean (RMSE {:.4})", o.verification.misfit_rmse))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    }
    let compared: Vec<usize> = o.comparison.compared.clone();
    chart
        .draw_series(
            (0..o.target.p_pa.len())
                .filter(|i| compared.contains(i))
                .map(|i| Circle::new((o.target.p_pa[i], o.target.e[i]), 4, BLACK.filled())),
        )
        .map_err(plot_err)?
        .label("target (compared)")
        .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.filled()));
    if !o.comparison.dropped.is_empty() {
        chart
            .draw_series(
                o.comparison
                    .dropped
                    .iter()
                    .map(|&i| Circle::new((o.target.p_pa[i], o.target.e[i]), 4, BLACK.stroke_width(1))),
            )
            .map_err(plot_err)?
            .label("target (not compared: records not at rest)")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.stroke_width(1)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(plot_err)?;
    root.present().map_err(plot_err)
}

/// report.md: the answer in sentences and a table.
pub fn markdown(o: &Outcome) -> String {
    let a = answers(o);
    let mut s = format!(
        "# Inverse calibration: {} against {}\n\n{}\n\n",
        o.exp.name,
        o.target.file,
        message(o)
    );
    s.push_str("| parameter | value | 95 % range (fits as well) | identifiable | box |\n|---|---|---|---|---|\n");
    for x in &a {
        let sym = PARAMETERS
            .iter()
            .position(|p| *p == x.name)
            .map_or(x.name, |k| SYMBOLS[k]);
        s.push_str(&format!(
            "| {sym} | {} | {} – {} | {} | {} – {} |\n",
            short3(x.value),
            short3(x.ci95.0),
            short3(x.ci95.1),
            if x.identifiable { "yes" } else { "**no**" },
            short(x.bounds.0),
            short(x.bounds.1)
        ));
    }
    let held: Vec<String> = (0..4)
        .filter(|k| !o.search_box.free.contains(k))
        .map(|k| format!("{} = {}", SYMBOLS[k], short(o.search_box.held[k])))
        .collect();
    if !held.is_empty() {
        s.push_str(&format!("\nHeld: {}.\n", held.join(", ")));
    }
    if let Some(f) = flat_direction(o) {
        s.push_str(&format!("\nFlat direction: {f}.\n"));
    }
    let dropped: Vec<String> = o
        .comparison
        .dropped
        .iter()
        .map(|&i| pressure_label(o.target.p_pa[i]))
        .collect();
    s.push_str(&format!(
        "\n## How sure\n\n- Verified at the optimum with {} seeds: RMSE of their mean curve {:.4}; each seed's is in inverse.json.\n\
         - Realisation noise ({}): {:.4}; with the target's own e_sd: {:.4}. \
         Reached means the verified RMSE is at most twice that.\n\
         - A point fits as well as the optimum if its squared misfit, less four times the surrogate's variance there, \
         is within the optimum's plus four times the noise variance; a parameter whose range spans more \
         than {:.0} % of its box is not identifiable.\n\
         - Surrogate: a Gaussian process of e at each level; its leave-one-out RMS error is {:.4} (the noise it sees: {:.4}).\n\
         - Compared at {} target pressures{}.\n\
         - {} simulations, {:.0} s; the search ended because {}.\n",
        o.verification.runs.len(),
        o.verification.misfit_rmse,
        match o.noise_source {
            super::NoiseSource::Replicates => "RMS spread of same-point simulations with different seeds",
            super::NoiseSource::Surrogate => "the surrogate's white-noise term: no pressure had two replicates at rest",
        },
        o.noise_rmse,
        o.combined_sd,
        100.0 * IDENTIFIABLE_SHARE,
        o.surrogate.leave_one_out_rmse(),
        o.surrogate.gp.noise_sd().iter().sum::<f64>() / o.surrogate.gp.noise_sd().len().max(1) as f64,
        o.comparison.compared.len(),
        if dropped.is_empty() {
            String::new()
        } else {
            format!("; not at {} (records there not at rest in half the initial simulations)", dropped.join(", "))
        },
        o.simulations.len(),
        o.wall_seconds,
        o.ended
    ));
    s
}

/// Writes inverse.json, inverse.csv, inverse.svg and report.md into `out`,
/// and prints the message.
pub fn write(o: &Outcome, out: &Path, quiet: bool) -> Result<()> {
    let j = serde_json::to_string_pretty(&json_answer(o)).map_err(|e| Error::Failed(e.to_string()))?;
    write_atomic(&out.join("inverse.json"), j.as_bytes())?;
    write_atomic(&out.join("inverse.csv"), csv(o).as_bytes())?;
    write_atomic(&out.join("report.md"), markdown(o).as_bytes())?;
    svg(o, &out.join("inverse.svg"))?;
    if !quiet {
        println!("{}", message(o));
        for x in answers(o) {
            println!(
                "  {:<12} {:>12}  95 % {:>11} – {:<11} {}",
                x.name,
                short3(x.value),
                short3(x.ci95.0),
                short3(x.ci95.1),
                if x.identifiable { "" } else { "not identifiable" }
            );
        }
        println!("wrote {}", out.join("inverse.json").display());
    }
    Ok(())
}
