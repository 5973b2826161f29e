//! Compression and calibration (§E5–§E9): packing, oedometric compression,
//! Bauer fit, sweeps over the micro-parameters, sensitivity tables.
//! The harness depends on the core; the core knows nothing of it.

pub mod billiard_check;
pub mod experiment;
pub mod oedometer;
pub mod report;
pub mod sensitivity;
pub mod sweep;

use std::path::Path;

use crate::error::{Error, Result};
use crate::run::{check_output_dir, prepare_output_dir, write_atomic};
use experiment::Experiment;

/// The embedded default experiment (`experiments/calibration_default.json`).
pub const DEFAULT_EXPERIMENT: &str = include_str!("../../experiments/calibration_default.json");

/// The `calibrate` command. `stop_after` stops after that many new points
/// (for testing the resume path).
pub fn command(
    experiment: Option<&Path>,
    out: &Path,
    resume: bool,
    quiet: bool,
    stop_after: Option<usize>,
) -> Result<()> {
    let (exp, text) = match experiment {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| Error::unreadable("EXPERIMENT", p, e))?;
            (Experiment::from_json(&text)?, text)
        }
        None => (
            Experiment::from_json(DEFAULT_EXPERIMENT)?,
            DEFAULT_EXPERIMENT.to_string(),
        ),
    };
    let journal = out.join("points.jsonl");
    let saved = out.join("experiment.json");
    if journal.exists() {
        if !resume {
            return Err(Error::input(
                "--out",
                out.display(),
                "holds a sweep already (points.jsonl); pass --resume to continue it, or choose another --out",
            ));
        }
        let before = std::fs::read_to_string(&saved).map_err(|e| Error::io(&saved, e))?;
        let same = serde_json::from_str::<serde_json::Value>(&before).ok()
            == serde_json::from_str::<serde_json::Value>(&text).ok();
        if !same {
            return Err(Error::input(
                "--resume",
                out.display(),
                "the experiment differs from the one this sweep was started with (experiment.json)",
            ));
        }
    } else {
        check_output_dir(out)?;
    }
    prepare_output_dir(out, quiet || resume)?;
    write_atomic(&saved, text.as_bytes())?;
    if !journal.exists() {
        write_atomic(&journal, b"")?;
    }
    let started = std::time::Instant::now();
    let results = sweep::run(&exp, &journal, !quiet, stop_after)?;
    let total = exp.points()?.len();
    if results.len() < total {
        if !quiet {
            eprintln!(
                "stopped after {} of {total} points; `--resume` continues",
                results.len()
            );
        }
        return Ok(());
    }
    write_outputs(&exp, &results, out, started.elapsed().as_secs_f64(), quiet)
}

/// Writes the tables, plots and report of a finished sweep.
pub fn write_outputs(
    exp: &Experiment,
    results: &[sweep::PointResult],
    out: &Path,
    seconds: f64,
    quiet: bool,
) -> Result<()> {
    write_atomic(
        &out.join("calibration.csv"),
        report::calibration_csv(results).as_bytes(),
    )?;
    write_atomic(&out.join("curves.csv"), report::curves_csv(results).as_bytes())?;
    let points = sensitivity::points_frame(results)?;
    let design = sensitivity::design_frame(&points)?;
    let rows = sensitivity::table(&design, exp.base_values()?)?;
    let mut frame = sensitivity::table_frame(&rows)?;
    sensitivity::write_csv(&mut frame, &out.join("sensitivity.csv"))?;
    let md = sensitivity::markdown(&rows);
    write_atomic(&out.join("sensitivity.md"), md.as_bytes())?;
    report::void_ratio_svg(results, &out.join("void_ratio.svg"))?;
    report::sensitivity_svg(&rows, &out.join("sensitivity.svg"))?;
    report::hs_n_svg(results, &out.join("hs_n.svg"))?;
    let text = report_md(exp, results, &rows, &md, seconds);
    write_atomic(&out.join("report.md"), text.as_bytes())?;
    if !quiet {
        println!("{}", summary_table(results));
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn summary_table(results: &[sweep::PointResult]) -> String {
    let mut s = String::from(
        "point          γn        μk     μs     tanθr   e0      h_s (MPa)   n       rmse     quasi-static\n",
    );
    for r in results {
        let f = r.fit.as_ref();
        let qs = r.curve.iter().filter(|c| c.quasi_static).count();
        s.push_str(&format!(
            "{:<14} {:<9.3e} {:<6.3} {:<6.3} {:<7.3} {:<7} {:<11} {:<7} {:<8} {}/{}\n",
            r.id,
            r.values[0],
            r.values[1],
            r.values[2],
            r.values[3],
            f.map(|f| format!("{:.4}", f.e0)).unwrap_or("-".into()),
            f.map(|f| format!("{:.4}", f.h_s_pa / 1e6)).unwrap_or("-".into()),
            f.map(|f| format!("{:.4}", f.n)).unwrap_or("-".into()),
            f.map(|f| format!("{:.2e}", f.rmse)).unwrap_or("-".into()),
            qs,
            r.curve.len()
        ));
    }
    s
}

fn report_md(
    exp: &Experiment,
    results: &[sweep::PointResult],
    _rows: &[sensitivity::Sensitivity],
    md: &str,
    seconds: f64,
) -> String {
    let mut s = format!("# Calibration report: {}\n\n{}\n\n", exp.name, exp.description);
    let base: Vec<&sweep::PointResult> = results.iter().filter(|r| r.base).collect();
    s.push_str(&format!(
        "{} points ({} at the base point) in {:.0} s of wall time. Stress scale s = E_real/E_model = {:.3e}: \
         pressures are real (model pressure × s), h_s is reported for the real grains.\n\n",
        results.len(),
        base.len(),
        seconds,
        results.first().map(|r| r.stress_scale).unwrap_or(1.0)
    ));
    s.push_str("## Bauer fit at the base point\n\n| seed | e0 [95%] | h_s MPa [95%] | n [95%] | rmse | h_s/E* | two-point n, h_s MPa |\n|---|---|---|---|---|---|---|\n");
    for r in &base {
        if let Some(f) = &r.fit {
            let ci = |c: Option<(f64, f64)>, k: f64| {
                c.map(|(a, b)| format!("[{:.4}, {:.4}]", a / k, b / k))
                    .unwrap_or("–".into())
            };
            s.push_str(&format!(
                "| {} | {:.4} {} | {:.2} {} | {:.4} {} | {:.2e} | {:.3e} | {}, {} |\n",
                r.seed,
                f.e0,
                ci(f.e0_ci95, 1.0),
                f.h_s_pa / 1e6,
                ci(f.h_s_ci95, 1e6),
                f.n,
                ci(f.n_ci95, 1.0),
                f.rmse,
                f.h_s_pa / r.e_star_real,
                r.two_point_n.map(|x| format!("{x:.3}")).unwrap_or("–".into()),
                r.two_point_h_s_pa
                    .map(|x| format!("{:.1}", x / 1e6))
                    .unwrap_or("–".into())
            ));
        } else {
            s.push_str(&format!("| {} | no fit: {} | | | | | |\n", r.seed, r.fit_message));
        }
    }
    let qs: usize = results
        .iter()
        .map(|r| r.curve.iter().filter(|c| c.quasi_static).count())
        .sum();
    let levels: usize = results.iter().map(|r| r.curve.len()).sum();
    s.push_str(&format!(
        "\nQuasi-static levels (I < 1e-3, wall and Love–Weber pressures within 5%, background drag below 1% of p; only these are fitted): {qs} of {levels}; per level in curves.csv.\n\n"
    ));
    s.push_str("## Sensitivity\n\n");
    s.push_str(md);
    s.push_str("\n![sensitivity](sensitivity.svg)\n\n## Void-ratio curves\n\n![void ratio](void_ratio.svg)\n\n## The h_s–n relation\n\n");
    match report::hs_n_line(results) {
        Some((a, b, k)) => s.push_str(&format!(
            "Over the {k} converged fits, ln h_s = ln a + b ln n gives h_s = {a:.3e} Pa · n^{b:.2}. Oquendo, Muñoz & Lizcano (2009) \
             found all their runs on h_s ≈ 0.068 n^9.88 (units as stated in their abstract); the exponent here is {b:.2} against 9.88.\n\n"
        )),
        None => s.push_str("Fewer than three converged fits: no line.\n\n"),
    }
    s.push_str("![h_s against n](hs_n.svg)\n");
    s
}
