//! Compression and calibration (§E5–§E9): packing, oedometric compression,
//! Bauer fit, sweeps over the micro-parameters, sensitivity tables.
//! The harness depends on the core; the core knows nothing of it.

pub mod billiard_check;
pub mod cluster;
pub mod experiment;
pub mod inverse;
pub mod oedometer;
pub mod report;
pub mod sensitivity;
pub mod sweep;

use std::path::Path;

use crate::error::{Error, Result};
use crate::output_dir::{check_output_dir, prepare_output_dir, write_atomic};
use experiment::Experiment;

/// The embedded default experiment (`experiments/calibration_default.json`).
pub const DEFAULT_EXPERIMENT: &str = include_str!("../../experiments/calibration_default.json");

/// The experiment file's contents, or the embedded default's.
pub fn load_experiment(experiment: Option<&Path>) -> Result<(Experiment, String)> {
    match experiment {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| Error::unreadable("EXPERIMENT", p, e))?;
            Ok((Experiment::from_json(&text)?, text))
        }
        None => Ok((
            Experiment::from_json(DEFAULT_EXPERIMENT)?,
            DEFAULT_EXPERIMENT.to_string(),
        )),
    }
}

/// Whether the experiment saved in `saved` (a folder's `experiment.json`)
/// is `text`'s: the same parsed JSON, layout and key order aside.
pub fn same_experiment(saved: &Path, text: &str) -> Result<bool> {
    let before = std::fs::read_to_string(saved).map_err(|e| Error::io(saved, e))?;
    Ok(serde_json::from_str::<serde_json::Value>(&before).ok() == serde_json::from_str::<serde_json::Value>(text).ok())
}

/// The `calibrate` command. `stop_after` stops after that many new points
/// (for testing the resume path).
pub fn command(
    experiment: Option<&Path>,
    out: &Path,
    resume: bool,
    quiet: bool,
    stop_after: Option<usize>,
) -> Result<()> {
    let (exp, text) = load_experiment(experiment)?;
    if out.join("sweep.sbatch").exists() {
        return Err(Error::input(
            "--out",
            out.display(),
            "holds a sweep planned for a cluster (sweep.sbatch): run its points with `--point K`, build its outputs with `--collect`, or choose another --out",
        ));
    }
    if out.join(inverse::TARGET_FILE).exists() {
        return Err(Error::input(
            "--out",
            out.display(),
            "holds an inverse calibration (inverse_target.json): continue it with --target and --resume, or choose another --out",
        ));
    }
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
        if !same_experiment(&saved, &text)? {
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
    // A point whose simulation failed (unstable, say) is kept in the
    // journal as failed: the other points' tables, plots and report are
    // written, and the failed ones named, as `--collect` does.
    let (failed, done): (Vec<_>, Vec<_>) = results.into_iter().partition(|r| r.is_failure());
    let named: Vec<String> = failed
        .iter()
        .map(|r| failed_point(&r.id, &r.values, &r.fit_message))
        .collect();
    if done.is_empty() {
        return Err(Error::Failed(format!(
            "every point of the sweep failed, so no table is written: {}",
            named.join("; ")
        )));
    }
    write_outputs(
        &exp,
        &done,
        &named,
        out,
        Timing::Wall(started.elapsed().as_secs_f64()),
        quiet,
    )?;
    if failed.is_empty() {
        return Ok(());
    }
    for line in &named {
        eprintln!("{line}");
    }
    Err(Error::Failed(format!(
        "{} of {total} points failed (named above; a rerun fails again unless the experiment changes): the tables, plots and report in {} hold the other {}",
        failed.len(),
        out.display(),
        done.len()
    )))
}

/// A failed point as `report.md` and standard error name it: its id, its
/// parameters' values and its error.
pub fn failed_point(id: &str, values: &[f64; 4], error: &str) -> String {
    let values: Vec<String> = experiment::PARAMETERS
        .iter()
        .zip(values)
        .map(|(p, v)| format!("{p} = {v}"))
        .collect();
    format!("point {id} ({}): {error}", values.join(", "))
}

/// How long a sweep took, as the report states it.
#[derive(Debug, Clone, Copy)]
pub enum Timing {
    /// The wall time of a sweep run here, s.
    Wall(f64),
    /// The sum of the points' own wall times (points run as separate
    /// tasks, `--collect`), s.
    Points(f64),
}

/// Writes the tables, plots and report of a finished sweep: of the points
/// in `results`; the report also names those that `failed` (a line each,
/// the point and its error).
pub fn write_outputs(
    exp: &Experiment,
    results: &[sweep::PointResult],
    failed: &[String],
    out: &Path,
    timing: Timing,
    quiet: bool,
) -> Result<()> {
    // Every point is fitted over the same pressures.
    let mut results = results.to_vec();
    let window = sweep::refit_on_common_window(&mut results);
    let results = &results[..];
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
    let text = report_md(exp, results, failed, window, &md, timing);
    write_atomic(&out.join("report.md"), text.as_bytes())?;
    if !quiet {
        println!("{}", summary_table(results));
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// The records' verdicts: how many are at rest, which criteria failed,
/// where a level's time bound was hit, and the common fitting window.
fn records_section(results: &[sweep::PointResult], window: Option<(f64, f64)>, exp: &Experiment) -> String {
    let levels: usize = results.iter().map(|r| r.curve.len()).sum();
    let qs: usize = results
        .iter()
        .map(|r| r.curve.iter().filter(|c| c.quasi_static).count())
        .sum();
    let mut s = format!(
        "\n## Records at rest\n\n{qs} of {levels} records are quasi-static: on its own window (the last {} inertial \
         times d √(ρ/p) of its hold) the target pressure held within 1 %, the unbalanced force at most {:.0e} at the record \
         and on average, wall and Love–Weber pressures within 5 %, e's drift under {:.0} % of the level's step, the \
         window's inertial number below 1e-3 and the background drag below 1 % of p. Only these are fitted; \
         curves.csv names the criteria each other record fails (`not_at_rest`).\n\n",
        exp.compression.record_window_inertial_times,
        exp.compression.unbalanced_force,
        100.0 * exp.compression.drift_fraction,
    );
    let mut failures: std::collections::BTreeMap<&str, usize> = Default::default();
    for c in results.iter().flat_map(|r| &r.curve) {
        for f in c.not_at_rest.split(';').filter(|f| !f.is_empty()) {
            *failures.entry(f).or_default() += 1;
        }
    }
    if !failures.is_empty() {
        let list: Vec<String> = failures.iter().map(|(k, v)| format!("{k} {v}")).collect();
        s.push_str(&format!("Criteria failed (records): {}.\n\n", list.join(", ")));
    }
    let bound: Vec<String> = results
        .iter()
        .flat_map(|r| {
            r.curve
                .iter()
                .filter(|c| c.bound_hit)
                .map(move |c| format!("{} at {:.3e} Pa", r.id, c.target_pa))
        })
        .collect();
    s.push_str(&if bound.is_empty() {
        format!(
            "No level reached its time bound ({} × its budget).\n\n",
            exp.compression.level_time_bound
        )
    } else {
        format!(
            "Levels that reached their time bound ({} × the budget) without coming to rest: {}.\n\n",
            exp.compression.level_time_bound,
            bound.join("; ")
        )
    });
    let retaken: usize = results
        .iter()
        .map(|r| r.curve.iter().filter(|c| c.retakes > 0).count())
        .sum();
    let retakes: usize = results.iter().flat_map(|r| r.curve.iter().map(|c| c.retakes)).sum();
    if retaken > 0 {
        s.push_str(&format!(
            "{retaken} levels were held again from their record ({retakes} times in all): their drift failed \
             against the measured step to the next level, which was then approached anew (`retakes` in curves.csv).\n\n"
        ));
    }
    let prep = results.iter().map(|r| r.preparation_stress_pa).fold(0.0, f64::max);
    s.push_str(&format!(
        "Preparation (`{}`): the largest own-weight stress of a sample before loading is {prep:.3e} Pa, {:.3} of the first level.\n\n",
        exp.compression.preparation.name(),
        prep / exp.compression.p_min_pa
    ));
    match window {
        Some((lo, hi)) => s.push_str(&format!(
            "Every point is fitted on the same window, {lo:.4e}–{hi:.4e} Pa: the lowest and highest levels at rest at every point.\n\n"
        )),
        None => s.push_str("No level is at rest at every point: each point is fitted on its own records.\n\n"),
    }
    let flagged = |pick: fn(&sweep::PointResult) -> Option<bool>| -> Vec<&str> {
        results
            .iter()
            .filter(|r| pick(r) == Some(true))
            .map(|r| r.id.as_str())
            .collect()
    };
    let disagree = flagged(|r| r.two_point_disagrees);
    let below = flagged(|r| r.e0_below_data);
    s.push_str(&format!(
        "Two-point estimate against the fit (flagged beyond ×1.5 in h_s or 0.05 in n): {}.\n\n\
         Fitted e0 below the lowest record's e by more than two standard errors: {}.\n\n",
        if disagree.is_empty() {
            "none flagged".to_string()
        } else {
            disagree.join(", ")
        },
        if below.is_empty() {
            "none".to_string()
        } else {
            below.join(", ")
        },
    ));
    s
}

/// What the base point's curves identify: the correlation of the fit's
/// parameters and the quantities the data pin down, with standard errors.
fn identified_section(base: &[&sweep::PointResult]) -> String {
    let mut s = String::from(
        "## What the curves identify (base point)\n\n| seed | corr(e0, ln h_s) | corr(e0, n) | corr(ln h_s, n) | e(100 kPa) | λ(100 kPa) | λ(1 MPa) |\n|---|---|---|---|---|---|---|\n",
    );
    let q = |x: crate::fit::Identified| match x.se {
        Some(se) => format!("{:.4} ± {:.1e}", x.value, se),
        None => format!("{:.4}", x.value),
    };
    for r in base {
        let Some(f) = &r.fit else { continue };
        let c = |i: usize, j: usize| f.correlation.map(|c| format!("{:+.3}", c[i][j])).unwrap_or("–".into());
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            r.seed,
            c(0, 1),
            c(0, 2),
            c(1, 2),
            q(f.e_100kpa),
            q(f.lambda_100kpa),
            q(f.lambda_1mpa)
        ));
    }
    s.push_str(
        "\nλ(p) = −de/d ln p of the fitted law; ± one standard error (linearised). Where corr(ln h_s, n) is near −1 \
         the curve fixes a combination of h_s and n, not each: read e(100 kPa) and λ first.\n\n",
    );
    s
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
    failed: &[String],
    window: Option<(f64, f64)>,
    md: &str,
    timing: Timing,
) -> String {
    let mut s = format!("# Calibration report: {}\n\n{}\n\n", exp.name, exp.description);
    let base: Vec<&sweep::PointResult> = results.iter().filter(|r| r.base).collect();
    let (fastest, slowest) = results.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
        (a.min(r.wall_seconds), b.max(r.wall_seconds))
    });
    let time = match timing {
        Timing::Wall(t) => format!("in {t:.0} s of wall time ({fastest:.0}–{slowest:.0} s a point)"),
        Timing::Points(t) => {
            format!(
                "run as separate tasks, {t:.0} s of the points' wall time in all ({fastest:.0}–{slowest:.0} s a point)"
            )
        }
    };
    s.push_str(&format!(
        "{} points ({} at the base point) {time}. Stress scale s = E_real/E_model = {:.3e}: \
         pressures are real (model pressure × s), h_s is reported for the real grains.\n\n",
        results.len(),
        base.len(),
        results.first().map(|r| r.stress_scale).unwrap_or(1.0)
    ));
    if !failed.is_empty() {
        s.push_str(&format!(
            "## Points that failed\n\n{} points failed and are in no table, plot or sensitivity below (a rerun \
             fails again unless the experiment changes):\n\n",
            failed.len()
        ));
        for f in failed {
            s.push_str(&format!("- {f}\n"));
        }
        s.push('\n');
    }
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
    s.push_str(&records_section(results, window, exp));
    s.push_str(&identified_section(&base));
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

/// f64 fields that may be NaN: JSON has no NaN, so it is written as null
/// and read back as NaN.
pub(crate) mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_none()
        }
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}
