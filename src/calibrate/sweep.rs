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
use super::experiment::{Experiment, Point};
use super::oedometer::{compress, log_schedule, CurvePoint, Protocol};
use crate::error::{Error, Result};
use crate::fit::{fit_bauer, two_point_estimate, BauerFit};
use crate::scene::Scene;

/// Everything one sweep point produced (one line of the journal).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointResult {
    pub id: String,
    pub values: [f64; 4],
    pub seed: u64,
    pub base: bool,
    /// Effective modulus E* of the real grains the model stands for, Pa.
    pub e_star_real: f64,
    pub stress_scale: f64,
    pub particles: usize,
    /// Global void ratio of the packing after the pour.
    #[serde(with = "nan_as_null")]
    pub e_poured: f64,
    /// Weight per area of the poured packing, real Pa (levels below it
    /// reload a sample that carried it at its bottom).
    #[serde(default)]
    pub preparation_stress_pa: f64,
    pub curve: Vec<CurveRow>,
    /// Bauer fit of e(p) (global void ratio), if it could be made.
    pub fit: Option<FitSummary>,
    /// Why there is no fit, or what went wrong in it.
    pub fit_message: String,
    pub two_point_n: Option<f64>,
    pub two_point_h_s_pa: Option<f64>,
    pub billiard: Option<BilliardErrors>,
    pub wall_seconds: f64,
}

/// A curve point as journaled (serde round trip of `CurvePoint`).
pub type CurveRow = CurvePointSer;

/// f64 fields that may be NaN: JSON has no NaN, so it is written as null
/// and read back as NaN.
mod nan_as_null {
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

/// `CurvePoint` with Deserialize.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CurvePointSer {
    #[serde(with = "nan_as_null")]
    pub target_pa: f64,
    #[serde(with = "nan_as_null")]
    pub p_pa: f64,
    #[serde(with = "nan_as_null")]
    pub sigma_v_pa: f64,
    #[serde(with = "nan_as_null")]
    pub sigma_h_pa: f64,
    #[serde(with = "nan_as_null")]
    pub p_love_weber_pa: f64,
    #[serde(with = "nan_as_null")]
    pub e: f64,
    pub e_interior: Option<f64>,
    #[serde(with = "nan_as_null")]
    pub coordination: f64,
    #[serde(with = "nan_as_null")]
    pub inertial_number: f64,
    #[serde(with = "nan_as_null")]
    pub unbalanced_force: f64,
    #[serde(default)]
    pub drag_stress_pa: f64,
    pub converged: bool,
    pub quasi_static: bool,
}

impl From<&CurvePoint> for CurvePointSer {
    fn from(c: &CurvePoint) -> Self {
        CurvePointSer {
            target_pa: c.target_pa,
            p_pa: c.p_pa,
            sigma_v_pa: c.sigma_v_pa,
            sigma_h_pa: c.sigma_h_pa,
            p_love_weber_pa: c.p_love_weber_pa,
            e: c.e,
            e_interior: c.e_interior,
            coordination: c.coordination,
            inertial_number: c.inertial_number,
            unbalanced_force: c.unbalanced_force,
            drag_stress_pa: c.drag_stress_pa,
            converged: c.converged,
            quasi_static: c.quasi_static,
        }
    }
}

/// The parts of a Bauer fit the tables need.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct FitSummary {
    pub e0: f64,
    pub h_s_pa: f64,
    pub n: f64,
    pub e0_ci95: Option<(f64, f64)>,
    pub h_s_ci95: Option<(f64, f64)>,
    pub n_ci95: Option<(f64, f64)>,
    pub rmse: f64,
    pub converged: bool,
}

impl From<&BauerFit> for FitSummary {
    fn from(f: &BauerFit) -> Self {
        FitSummary {
            e0: f.e0,
            h_s_pa: f.h_s_pa,
            n: f.n,
            e0_ci95: f.e0_ci95,
            h_s_ci95: f.h_s_ci95,
            n_ci95: f.n_ci95,
            rmse: f.rmse,
            converged: f.converged,
        }
    }
}

/// Runs one point: pack (the scene's pour), compress, fit, billiard check.
pub fn run_point(exp: &Experiment, point: &Point) -> Result<PointResult> {
    let started = Instant::now();
    let scene_json = exp.scene_for(point);
    let scene = Scene::from_json(&scene_json.to_string(), &format!("point {}", point.id))?;
    let built = scene.build()?;
    let mut world = built.world;
    world.ledger_enabled = false;
    // The point reads void ratios and wall loads, never an orientation.
    world.track_orientation = false;
    let e_model = world.materials[world.particles.material[0] as usize].youngs_modulus;
    let nu = world.materials[world.particles.material[0] as usize].poisson_ratio;
    let c = &exp.compression;
    let e_real = c.real_youngs_modulus.unwrap_or(e_model);
    let s = e_real / e_model;
    let e_poured = {
        let stepper = crate::step::Stepper::new();
        let mut st = stepper;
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
        level_inertial_times: c.level_inertial_times,
    };
    let compression = compress(&mut world, &protocol)?;
    let curve = compression.curve;
    // The fit takes the quasi-static records only (I < 1e-3, wall and
    // Love–Weber pressures agreeing, drag negligible): the others are not
    // points of e(p).
    let (p, e): (Vec<f64>, Vec<f64>) = curve.iter().filter(|c| c.quasi_static).map(|c| (c.p_pa, c.e)).unzip();
    let (fit, fit_message) = match fit_bauer(&p, &e) {
        Ok(f) => (Some(FitSummary::from(&f)), f.message.clone()),
        Err(err) => (None, err.to_string()),
    };
    let (two_point_n, two_point_h_s_pa) = match two_point_estimate(&p, &e) {
        Ok(t) => (Some(t.n), Some(t.h_s_pa)),
        Err(_) => (None, None),
    };
    let [_, mu_k, mu_s, tan_theta_r] = point.values;
    let billiard = billiard_check::check(mu_k, mu_s, tan_theta_r).ok();
    Ok(PointResult {
        id: point.id.clone(),
        values: point.values,
        seed: point.seed,
        base: point.base,
        e_star_real: e_real / (2.0 * (1.0 - nu * nu)),
        stress_scale: s,
        particles: world.particles.len(),
        e_poured,
        preparation_stress_pa: compression.preparation_stress_pa,
        curve: curve.iter().map(CurvePointSer::from).collect(),
        fit,
        fit_message,
        two_point_n,
        two_point_h_s_pa,
        billiard,
        wall_seconds: started.elapsed().as_secs_f64(),
    })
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

/// Runs every point not yet in the journal, appending each as it finishes.
/// Returns all results (journaled and new), sorted by point id.
pub fn run(exp: &Experiment, journal: &Path, progress: bool, stop_after: Option<usize>) -> Result<Vec<PointResult>> {
    let points = exp.points()?;
    let done = read_journal(journal)?;
    // A torn line is dropped by rewriting the journal with the whole lines only.
    {
        let mut text = String::new();
        for r in &done {
            text.push_str(&serde_json::to_string(r).map_err(|e| Error::Failed(e.to_string()))?);
            text.push('\n');
        }
        crate::run::write_atomic(journal, text.as_bytes())?;
    }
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
    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(journal)
        .map_err(|e| Error::io(journal, e))?;
    let file = Mutex::new(file);
    let results: Vec<Result<PointResult>> = todo
        .par_iter()
        .map(|p| {
            let r = run_point(exp, p)?;
            let line = serde_json::to_string(&r).map_err(|e| Error::Failed(e.to_string()))? + "\n";
            let mut f = file.lock().expect("journal lock");
            f.write_all(line.as_bytes())
                .and_then(|_| f.flush())
                .map_err(|e| Error::io(journal, e))?;
            if let Some(b) = &bar {
                b.inc(1);
            }
            Ok(r)
        })
        .collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut all = done;
    for r in results {
        all.push(r?);
    }
    all.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(all)
}
