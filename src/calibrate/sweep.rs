//! Sweeps (§E8): every point packs, compresses and fits, independently and
//! deterministically given its seed; points run in parallel (rayon) and each
//! is appended to a journal (`points.jsonl`) as soon as it finishes, so that
//! an interrupted sweep resumes without redoing or losing finished points.

use std::io::Write;
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::billiard_check::{self, BilliardErrors};
use super::experiment::{Experiment, Point, Preparation};
use super::oedometer::{compress, log_schedule, CurvePoint, Protocol};
use crate::error::{Error, Result};
use crate::fit::{fit_bauer, two_point_disagrees, two_point_estimate, BauerFit};
use crate::particles::Vec3;
use crate::scene::Scene;

/// Everything one sweep point produced (one line of the journal).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointResult {
    pub id: String,
    pub values: [f64; 4],
    pub seed: u64,
    pub base: bool,
    /// Effective modulus E* of the real grains the model stands for, Pa
    /// (NaN, written null, for a failed simulation).
    #[serde(with = "super::nan_as_null")]
    pub e_star_real: f64,
    #[serde(with = "super::nan_as_null")]
    pub stress_scale: f64,
    pub particles: usize,
    /// Global void ratio of the packing after the pour.
    #[serde(with = "super::nan_as_null")]
    pub e_poured: f64,
    /// Weight per area of the poured packing, real Pa (levels below it
    /// reload a sample that carried it at its bottom).
    #[serde(default)]
    pub preparation_stress_pa: f64,
    pub curve: Vec<CurvePoint>,
    /// Bauer fit of e(p) (global void ratio) on the quasi-static records
    /// within `fit_window_pa`, if it could be made.
    pub fit: Option<BauerFit>,
    /// Why there is no fit, or what went wrong in it.
    pub fit_message: String,
    /// The targets (real Pa) the fit's records lie within: the point's own
    /// quasi-static range as run, the sweep's common window in the tables.
    pub fit_window_pa: Option<(f64, f64)>,
    pub two_point_n: Option<f64>,
    pub two_point_h_s_pa: Option<f64>,
    /// The two-point estimate and the fit disagree (h_s beyond ×1.5 or n
    /// beyond 0.05: `fit::two_point_disagrees`).
    pub two_point_disagrees: Option<bool>,
    /// The fitted e0 lies below the lowest fitted record's e by more than
    /// two standard errors of e0: the data do not support it.
    pub e0_below_data: Option<bool>,
    pub billiard: Option<BilliardErrors>,
    pub wall_seconds: f64,
}

/// Runs one point: pack (the scene's pour), compress, fit, billiard check.
pub fn run_point(exp: &Experiment, point: &Point) -> Result<PointResult> {
    let started = Instant::now();
    let mut scene_json = exp.scene_for(point);
    let scene = Scene::from_json(&scene_json.to_string(), &format!("point {}", point.id))?;
    let c = &exp.compression;
    // The grains' material: that of the first particle group.
    let material = scene
        .particles
        .first()
        .and_then(|g| scene.materials.get(&g.material))
        .map(|m| (m.youngs_modulus, m.poisson_ratio));
    let (e_model, nu) = material.ok_or_else(|| {
        Error::input(
            "base.particles",
            "(none)",
            "the base scene needs a particle group with a material",
        )
    })?;
    let e_real = c.real_youngs_modulus.unwrap_or(e_model);
    let s = e_real / e_model;
    // The compression runs at g/s (ρ g d/p keeps its real value); a pour at
    // that gravity leaves the sample at its own weight only, so the first
    // level is reached by first loading (§E6).
    let g_real = Vec3::from(scene.gravity);
    let g_compression = g_real / s;
    if c.preparation == Preparation::ScaledGravity {
        scene_json["gravity"] = serde_json::json!([g_compression.x, g_compression.y, g_compression.z]);
        // The pour at g/s is the pour at g slowed by √s (the same fall and
        // settling, in time √(d/g) units): its time limit follows.
        if let Some(groups) = scene_json["particles"].as_array_mut() {
            for g in groups {
                if let Some(t) = g["source"]["max_time"].as_f64() {
                    g["source"]["max_time"] = (t * s.sqrt()).into();
                }
            }
        }
    }
    let scene = Scene::from_json(&scene_json.to_string(), &format!("point {}", point.id))?;
    let built = scene.build()?;
    let mut world = built.world;
    world.ledger_enabled = false;
    // The point reads void ratios and wall loads, never an orientation.
    world.track_orientation = false;
    let e_poured = {
        let mut st = crate::step::Stepper::new();
        st.prime(&mut world)?;
        crate::observe::observe(&world, &st, 0).void_ratio.unwrap_or(f64::NAN)
    };
    let protocol = Protocol {
        schedule_real: log_schedule(c.p_min_pa, c.p_max_pa, c.levels),
        stress_scale: s,
        inertial_number: c.inertial_number,
        pressure_tolerance: 0.01,
        unbalanced_force: c.unbalanced_force,
        max_time_per_level: c.max_time_per_level,
        interior_samples: c.interior_samples,
        drag_time: c.drag_time,
        drag_inertial_times: c.drag_inertial_times,
        level_inertial_times: c.level_inertial_times,
        gravity: g_compression,
        window_inertial_times: c.record_window_inertial_times,
        level_time_bound: c.level_time_bound,
        drift_fraction: c.drift_fraction,
    };
    let compression = compress(&mut world, &protocol)?;
    let fitted = fit_records(&compression.curve, None);
    let [_, mu_k, mu_s, tan_theta_r] = point.values;
    let billiard = billiard_check::check(mu_k, mu_s, tan_theta_r).ok();
    let mut result = PointResult {
        id: point.id.clone(),
        values: point.values,
        seed: point.seed,
        base: point.base,
        e_star_real: e_real / (2.0 * (1.0 - nu * nu)),
        stress_scale: s,
        particles: world.particles.len(),
        e_poured,
        preparation_stress_pa: compression.preparation_stress_pa,
        curve: compression.curve,
        fit: None,
        fit_message: String::new(),
        fit_window_pa: None,
        two_point_n: None,
        two_point_h_s_pa: None,
        two_point_disagrees: None,
        e0_below_data: None,
        billiard,
        wall_seconds: started.elapsed().as_secs_f64(),
    };
    result.set_fit(fitted);
    Ok(result)
}

impl PointResult {
    /// The record of a point whose simulation failed (an instability, or a
    /// compression that could not proceed): no curve, the reason in
    /// `fit_message`.
    pub fn failed(point: &Point, reason: String, wall_seconds: f64) -> PointResult {
        PointResult {
            id: point.id.clone(),
            values: point.values,
            seed: point.seed,
            base: point.base,
            e_star_real: f64::NAN,
            stress_scale: f64::NAN,
            particles: 0,
            e_poured: f64::NAN,
            preparation_stress_pa: 0.0,
            curve: Vec::new(),
            fit: None,
            fit_message: format!("simulation failed: {reason}"),
            fit_window_pa: None,
            two_point_n: None,
            two_point_h_s_pa: None,
            two_point_disagrees: None,
            e0_below_data: None,
            billiard: None,
            wall_seconds,
        }
    }

    /// Whether the simulation failed ([`PointResult::failed`]).
    pub fn is_failure(&self) -> bool {
        self.curve.is_empty() && self.fit_message.starts_with("simulation failed")
    }

    /// Stores a fit of the point's records and its cross-checks.
    pub fn set_fit(&mut self, f: Fitted) {
        self.fit = f.fit;
        self.fit_message = f.message;
        self.fit_window_pa = f.window_pa;
        self.two_point_n = f.two_point_n;
        self.two_point_h_s_pa = f.two_point_h_s_pa;
        self.two_point_disagrees = f.two_point_disagrees;
        self.e0_below_data = f.e0_below_data;
    }
}

/// A Bauer fit of a point's records and its cross-checks.
pub struct Fitted {
    pub fit: Option<BauerFit>,
    pub message: String,
    pub window_pa: Option<(f64, f64)>,
    pub two_point_n: Option<f64>,
    pub two_point_h_s_pa: Option<f64>,
    pub two_point_disagrees: Option<bool>,
    pub e0_below_data: Option<bool>,
}

/// Fits Bauer's law to the quasi-static records whose target lies within
/// `window` (real Pa, inclusive; `None`: all of them): the others are not
/// points of e(p).
pub fn fit_records(curve: &[CurvePoint], window: Option<(f64, f64)>) -> Fitted {
    let inside = |c: &&CurvePoint| window.is_none_or(|(lo, hi)| c.target_pa >= lo && c.target_pa <= hi);
    let kept: Vec<&CurvePoint> = curve.iter().filter(|c| c.quasi_static).filter(inside).collect();
    let (p, e): (Vec<f64>, Vec<f64>) = kept.iter().map(|c| (c.p_pa, c.e)).unzip();
    let window_pa = window.or_else(|| Some((kept.first()?.target_pa, kept.last()?.target_pa)));
    let (fit, message) = match fit_bauer(&p, &e) {
        Ok(f) => {
            let m = f.message.clone();
            (Some(f), m)
        }
        Err(err) => (None, err.to_string()),
    };
    let two_point = two_point_estimate(&p, &e).ok();
    let two_point_disagrees = fit
        .as_ref()
        .zip(two_point.as_ref())
        .map(|(f, t)| two_point_disagrees(f.h_s_pa, f.n, t.h_s_pa, t.n));
    // e0 against the lowest fitted record (the records are in rising p).
    let e0_below_data = fit
        .as_ref()
        .zip(kept.first())
        .and_then(|(f, low)| Some(f.e0 < low.e - 2.0 * f.e0_se?));
    Fitted {
        fit,
        message,
        window_pa,
        two_point_n: two_point.as_ref().map(|t| t.n),
        two_point_h_s_pa: two_point.as_ref().map(|t| t.h_s_pa),
        two_point_disagrees,
        e0_below_data,
    }
}

/// The sweep's common fitting window: from the lowest to the highest target
/// at which every point's record is quasi-static, so that every point is
/// fitted over the same pressures (records inside it that are not at rest
/// are left out of their point's fit). `None` if no level is at rest at
/// every point.
pub fn common_window(results: &[PointResult]) -> Option<(f64, f64)> {
    let first = results.first()?;
    let everywhere = |k: usize| {
        results.iter().all(|r| {
            r.curve
                .get(k)
                .is_some_and(|c| c.quasi_static && c.target_pa == first.curve[k].target_pa)
        })
    };
    let levels: Vec<usize> = (0..first.curve.len()).filter(|&k| everywhere(k)).collect();
    Some((
        first.curve[*levels.first()?].target_pa,
        first.curve[*levels.last()?].target_pa,
    ))
}

/// Refits every point on the sweep's common window ([`common_window`]).
pub fn refit_on_common_window(results: &mut [PointResult]) -> Option<(f64, f64)> {
    let window = common_window(results)?;
    for r in results.iter_mut() {
        let f = fit_records(&r.curve, Some(window));
        r.set_fit(f);
    }
    Some(window)
}

/// Reads the journal, ignoring a torn last line (a kill mid-write).
pub fn read_journal(path: &Path) -> Result<Vec<PointResult>> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let mut out = Vec::new();
    for (k, line) in lines.iter().enumerate() {
        match serde_json::from_str::<PointResult>(line) {
            Ok(r) => out.push(r),
            Err(e) if k + 1 == lines.len() && !text.ends_with('\n') => {
                let _ = e; // torn final line: that point is simply redone
            }
            Err(e) => return Err(Error::Failed(format!("{}: line {}: {e}", path.display(), k + 1))),
        }
    }
    Ok(out)
}

/// Reads the journal and rewrites it with its whole lines only, so that a
/// torn last line (a kill mid-write) is dropped before new lines follow.
pub fn reopen_journal(journal: &Path) -> Result<Vec<PointResult>> {
    let done = read_journal(journal)?;
    let mut text = String::new();
    for r in &done {
        text.push_str(&serde_json::to_string(r).map_err(|e| Error::Failed(e.to_string()))?);
        text.push('\n');
    }
    crate::output_dir::write_atomic(journal, text.as_bytes())?;
    Ok(done)
}

/// Runs every point not yet in the journal, appending each as it finishes.
/// Returns all results (journaled and new), sorted by point id.
pub fn run(exp: &Experiment, journal: &Path, progress: bool, stop_after: Option<usize>) -> Result<Vec<PointResult>> {
    let points = exp.points()?;
    let done = reopen_journal(journal)?;
    let todo: Vec<Point> = points
        .iter()
        .filter(|p| !done.iter().any(|r| r.id == p.id))
        .cloned()
        .collect();
    let todo: Vec<Point> = match stop_after {
        Some(k) => todo.into_iter().take(k).collect(),
        None => todo,
    };
    let bar = progress.then(|| {
        let b = indicatif::ProgressBar::new(points.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} calibrate [{bar:30}] {pos}/{len} points, elapsed {elapsed}, eta {eta}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b.set_position(done.len() as u64);
        b.enable_steady_tick(std::time::Duration::from_millis(500));
        b
    });
    let results = run_batch(exp, &todo, journal, true, || {
        if let Some(b) = &bar {
            b.inc(1);
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut all = done;
    all.extend(results?);
    all.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(all)
}

/// Runs `points` in parallel, appending each result to the journal (an
/// existing file) as soon as it finishes and calling `done` after each.
/// Returns the results in the order of `points`; the first error, if any,
/// after every point has ended (finished points stay in the journal). With
/// `keep_failures`, a point whose simulation fails (not bad input) is
/// journaled as [`PointResult::failed`] instead.
pub fn run_batch(
    exp: &Experiment,
    points: &[Point],
    journal: &Path,
    keep_failures: bool,
    done: impl Fn() + Sync,
) -> Result<Vec<PointResult>> {
    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(journal)
        .map_err(|e| Error::io(journal, e))?;
    let file = Mutex::new(file);
    let results: Vec<Result<PointResult>> = points
        .par_iter()
        .map(|p| {
            let started = Instant::now();
            let r = match run_point(exp, p) {
                Err(e) if keep_failures && !matches!(e, Error::Input { .. }) => {
                    PointResult::failed(p, e.to_string(), started.elapsed().as_secs_f64())
                }
                other => other?,
            };
            let line = serde_json::to_string(&r).map_err(|e| Error::Failed(e.to_string()))? + "\n";
            let mut f = file.lock().expect("journal lock");
            f.write_all(line.as_bytes())
                .and_then(|_| f.flush())
                .map_err(|e| Error::io(journal, e))?;
            done();
            Ok(r)
        })
        .collect();
    results.into_iter().collect()
}
