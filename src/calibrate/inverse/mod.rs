//! The inverse calibration (`calibrate --target`): from a sand's compression
//! curve to the grain parameters that reproduce it, with intervals, the
//! parameters the curve cannot pin down, and whether these grains can reach
//! it at all.
//!
//! The search, in order:
//!
//! 1. a maximin Latin hypercube in the search box (`search_box`), and
//!    `replicates` packings at the box's centre with different seeds: their
//!    spread is the realisation noise;
//! 2. the target pressures to compare are fixed: those whose simulated
//!    records are at rest in at least half of these simulations (`misfit`);
//! 3. then, until the budget is spent: a Gaussian-process surrogate of the
//!    curve (`gaussian_process`) is fitted to every simulation so far, its
//!    optimum found with argmin (`search`), and either the optimum is
//!    verified with `replicates` new seeds — when the surrogate predicts a
//!    fit within the noise there and is sure of it, or the budget allows no
//!    more — or `batch` simulations are added where the surrogate may fit
//!    and is unsure (`search::acquire`);
//! 4. a verification whose mean curve is within twice the noise of the
//!    target ends the search (`reachable`); otherwise its simulations join
//!    the surrogate's data and the search goes on. The last verification
//!    is always within the budget.
//!
//! Every simulation has its own seed and is a point of the journal
//! (`points.jsonl`, as the sweep's): the sequence of simulations depends
//! only on the results before it, so a resumed run takes the same path and
//! reruns only what was running when it stopped.

pub mod gaussian_process;
pub mod misfit;
pub mod report;
pub mod search;
pub mod search_box;
pub mod target;

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::experiment::{Experiment, Point};
use super::oedometer::log_schedule;
use super::sweep::{self, PointResult};
use crate::error::{Error, Result};
use crate::output_dir::{check_output_dir, prepare_output_dir, write_atomic};
use misfit::{Comparison, CurveSurrogate};
use search_box::SearchBox;
use target::Target;

/// The file that marks a folder as an inverse calibration's.
pub const TARGET_FILE: &str = "inverse_target.json";
/// The wall time of earlier invocations of a resumed run.
const ELAPSED_FILE: &str = "inverse_elapsed.json";

/// What a simulation was for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The initial Latin hypercube.
    Design,
    /// A replicate at the box's centre (the realisation noise).
    Replicate,
    /// Added by the sequential design.
    Search,
    /// A seed of a verification at the surrogate's optimum.
    Verify,
}

/// One simulation of the search.
#[derive(Debug, Clone)]
pub struct Simulation {
    pub phase: Phase,
    /// Its unit-cube point.
    pub unit: Vec<f64>,
    pub result: PointResult,
}

/// A verification: its point and the seeds' curves and misfits.
#[derive(Debug, Clone)]
pub struct Verification {
    pub unit: Vec<f64>,
    pub values: [f64; 4],
    /// Indices into the simulations.
    pub runs: Vec<usize>,
    /// The mean of the seeds' curves at the compared pressures (`None`
    /// where no seed came to rest).
    pub mean_curve: Vec<Option<f64>>,
    /// RMSE of the mean curve against the target where it is known (NaN if
    /// nowhere).
    pub misfit_rmse: f64,
}

/// Where the realisation noise was measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseSource {
    /// The spread of same-point simulations with different seeds.
    Replicates,
    /// The surrogate's white-noise term (no pressure had two replicates at rest).
    Surrogate,
}

/// Everything the outputs are written from.
pub struct Outcome {
    pub exp: Experiment,
    pub search_box: SearchBox,
    pub target: Target,
    pub comparison: Comparison,
    pub simulations: Vec<Simulation>,
    pub surrogate: CurveSurrogate,
    pub verification: Verification,
    pub noise_rmse: f64,
    pub noise_source: NoiseSource,
    /// √(noise² + the target's mean variance).
    pub combined_sd: f64,
    pub region: search::Region,
    /// The surrogate's minimum of S.
    pub surrogate_optimum: (Vec<f64>, f64),
    pub wall_seconds: f64,
    /// Why the search ended.
    pub ended: String,
}

/// The `calibrate --target` command. `stop_after` stops after that many new
/// simulations (for testing the resume path).
pub fn command(
    experiment: Option<&Path>,
    target_path: &Path,
    out: &Path,
    resume: bool,
    quiet: bool,
    stop_after: Option<usize>,
    slurm: Option<super::cluster::PlanOptions>,
) -> Result<()> {
    let (exp, text) = super::load_experiment(experiment)?;
    let search_box = SearchBox::of(&exp)?;
    let target = Target::load(target_path, &exp, search_box.dim())?;
    let spec = &exp.inverse;
    let initial = spec.initial.unwrap_or(MIN_DESIGN_PER_PARAMETER * search_box.dim());
    let least = initial + 2 * spec.replicates;
    if spec.simulations < least {
        return Err(Error::input(
            "inverse.simulations",
            spec.simulations,
            format!(
                "the initial design ({initial}{}), the noise replicates and one verification ({} each) need at least {least}",
                if spec.initial.is_none() { " at least" } else { "" },
                spec.replicates
            ),
        ));
    }
    let journal = out.join("points.jsonl");
    let saved = out.join("experiment.json");
    let saved_target = out.join(TARGET_FILE);
    let target_json = serde_json::to_string_pretty(&target).map_err(|e| Error::Failed(e.to_string()))?;
    if out.join("sweep.sbatch").exists() || (journal.exists() && !saved_target.exists()) {
        return Err(Error::input(
            "--out",
            out.display(),
            "holds a forward sweep (points.jsonl without inverse_target.json); choose another --out",
        ));
    }
    let mut elapsed_before = 0.0;
    if journal.exists() {
        if !resume {
            return Err(Error::input(
                "--out",
                out.display(),
                "holds an inverse calibration already; pass --resume to continue it, or choose another --out",
            ));
        }
        let same_exp = super::same_experiment(&saved, &text).unwrap_or(false);
        let same_target = std::fs::read_to_string(&saved_target).ok().as_deref() == Some(target_json.as_str());
        if !same_exp || !same_target {
            return Err(Error::input(
                "--resume",
                out.display(),
                format!(
                    "the {} differs from the one this calibration was started with ({})",
                    if same_exp { "target" } else { "experiment" },
                    if same_exp { TARGET_FILE } else { "experiment.json" }
                ),
            ));
        }
        elapsed_before = std::fs::read_to_string(out.join(ELAPSED_FILE))
            .ok()
            .and_then(|t| serde_json::from_str::<f64>(&t).ok())
            .unwrap_or(0.0);
    } else {
        check_output_dir(out)?;
    }
    prepare_output_dir(out, quiet || resume)?;
    write_atomic(&saved, text.as_bytes())?;
    write_atomic(&saved_target, target_json.as_bytes())?;
    if !journal.exists() {
        write_atomic(&journal, b"")?;
    }
    let mut runner = Runner {
        exp: &exp,
        journal: &journal,
        done: sweep::reopen_journal(&journal)?,
        started: Instant::now(),
        elapsed_before,
        elapsed_file: out.join(ELAPSED_FILE),
        new_runs: 0,
        stop_after,
        bar: (!quiet).then(|| progress_bar(spec.simulations)),
        count: 0,
        slurm,
        out: out.to_path_buf(),
    };
    let outcome = match search(&exp, &search_box, &target, spec.initial, &mut runner) {
        Ok(o) => o,
        Err(Stop::Stopped) => {
            runner.finish();
            if !quiet {
                eprintln!(
                    "stopped after {} of at most {} simulations; `--resume` continues",
                    runner.count, spec.simulations
                );
            }
            return Ok(());
        }
        Err(Stop::Error(e)) => {
            runner.finish();
            return Err(e);
        }
    };
    runner.finish();
    report::write(&outcome, out, quiet)
}

fn progress_bar(len: usize) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(len as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} calibrate --target [{bar:30}] {pos}/{len} simulations (at most), {msg}, elapsed {elapsed}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    b.enable_steady_tick(std::time::Duration::from_millis(500));
    b
}

/// Why the search did not produce an outcome.
enum Stop {
    /// `--stop-after` was reached.
    Stopped,
    Error(Error),
}

impl From<Error> for Stop {
    fn from(e: Error) -> Self {
        Stop::Error(e)
    }
}

/// Runs simulations through the journal.
struct Runner<'a> {
    exp: &'a Experiment,
    journal: &'a Path,
    /// The journal's results.
    done: Vec<PointResult>,
    started: Instant,
    elapsed_before: f64,
    elapsed_file: std::path::PathBuf,
    new_runs: usize,
    stop_after: Option<usize>,
    bar: Option<indicatif::ProgressBar>,
    /// Simulations in the search so far.
    count: usize,
    /// Run each batch as a Slurm job array with these resources.
    slurm: Option<super::cluster::PlanOptions>,
    /// The calibration's folder.
    out: std::path::PathBuf,
}

impl Runner<'_> {
    /// Simulations that run at once: the threads, or on Slurm the array's
    /// limit (unlimited: every one).
    fn parallel(&self) -> usize {
        match &self.slurm {
            Some(opts) => opts.limit.unwrap_or(usize::MAX),
            None => rayon::current_num_threads(),
        }
    }

    /// Wall time of the whole calibration so far (earlier invocations included), s.
    fn elapsed(&self) -> f64 {
        self.elapsed_before + self.started.elapsed().as_secs_f64()
    }

    /// The simulations of `points` (journaled or run now, in parallel).
    fn run(&mut self, points: &[Point], phase: &str) -> std::result::Result<Vec<PointResult>, Stop> {
        if let Some(b) = &self.bar {
            b.set_message(phase.to_string());
        }
        let mut todo = Vec::new();
        for p in points {
            match self.done.iter().find(|r| r.id == p.id) {
                Some(r) if r.values == p.values && r.seed == p.seed => {}
                Some(r) => {
                    return Err(Stop::Error(Error::input(
                        "--resume",
                        self.journal.display(),
                        format!(
                            "journal entry {} has parameters {:?}, but this search asks {:?} there: the journal belongs to another search",
                            r.id, r.values, p.values
                        ),
                    )))
                }
                None => todo.push(p.clone()),
            }
        }
        // `--stop-after`: the batch cut to the runs left, run where the
        // others run (on Slurm with `--slurm`), then the search stops.
        let stopping = match self.stop_after {
            Some(k) if self.new_runs + todo.len() > k => {
                todo.truncate(k.saturating_sub(self.new_runs));
                true
            }
            _ => false,
        };
        let new = match &self.slurm {
            Some(opts) if !todo.is_empty() => self.run_array(&todo, opts)?,
            _ => sweep::run_batch(self.exp, &todo, self.journal, true, || self.tick())?,
        };
        self.new_runs += new.len();
        if stopping {
            return Err(Stop::Stopped);
        }
        self.done.extend(new);
        let _ = write_atomic(&self.elapsed_file, format!("{}", self.elapsed()).as_bytes());
        self.count += points.len();
        if let Some(b) = &self.bar {
            b.set_position(self.count as u64);
        }
        Ok(points
            .iter()
            .map(|p| {
                self.done
                    .iter()
                    .find(|r| r.id == p.id)
                    .cloned()
                    .expect("every point was journaled or run")
            })
            .collect())
    }

    /// A batch as a job array: the batch's points as an experiment of its
    /// own (`points` design) in `DIR/batches/<first id>/`, planned, run with
    /// `sbatch --wait`, read back and appended to the journal. A point that
    /// failed is journaled as failed; one that did not finish (cancelled,
    /// timed out) stops the search with the folder to look at, and
    /// `--resume` resubmits it.
    fn run_array(&self, todo: &[Point], opts: &super::cluster::PlanOptions) -> Result<Vec<PointResult>> {
        let dir = self.out.join("batches").join(&todo[0].id);
        let mut batch = self.exp.clone();
        batch.name = format!("{}-{}", self.exp.name, todo[0].id);
        batch.sweep.design = super::experiment::Design::Points;
        batch.sweep.points = todo.to_vec();
        batch.sweep.parameters.clear();
        let text = serde_json::to_string_pretty(&batch).map_err(|e| Error::Failed(e.to_string()))?;
        if !dir.join("sweep.sbatch").exists() {
            // A task's time limit: the flag, else twice the slowest
            // simulation of the search so far (the plan's own default).
            let slowest = self.done.iter().map(|r| r.wall_seconds).fold(0.0f64, f64::max);
            let mut opts = opts.clone();
            if opts.minutes.is_none() && slowest > 0.0 {
                opts.minutes = Some((2.0 * slowest / 60.0).max(5.0));
            }
            super::cluster::plan(&batch, &text, &dir, &opts, true)?;
        }
        let f = super::cluster::run_array(&dir, todo, &text, true)?;
        if !f.missing.is_empty() {
            let ids: Vec<&str> = f.missing.iter().map(|&k| todo[k].id.as_str()).collect();
            return Err(Error::Failed(format!(
                "simulations {} of the job array in {} did not finish (cancelled, or past their time limit); `--resume` resubmits them",
                ids.join(", "),
                dir.display()
            )));
        }
        let mut results = Vec::with_capacity(todo.len());
        let mut lines = String::new();
        for (k, p) in todo.iter().enumerate() {
            let r = match f.done.iter().find(|r| r.id == p.id) {
                Some(r) => r.clone(),
                None => {
                    let msg = f.failed.iter().find(|(j, _)| *j == k).map_or("", |(_, m)| m.as_str());
                    PointResult::failed(p, msg.to_string(), 0.0)
                }
            };
            lines.push_str(&serde_json::to_string(&r).map_err(|e| Error::Failed(e.to_string()))?);
            lines.push('\n');
            results.push(r);
            self.tick();
        }
        use std::io::Write;
        std::fs::OpenOptions::new()
            .append(true)
            .open(self.journal)
            .and_then(|mut f| f.write_all(lines.as_bytes()).and_then(|_| f.flush()))
            .map_err(|e| Error::io(self.journal, e))?;
        Ok(results)
    }

    fn tick(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
    }

    fn finish(&mut self) {
        let _ = write_atomic(&self.elapsed_file, format!("{}", self.elapsed()).as_bytes());
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

/// The point of the search's simulation number `index`, with its own seed.
fn point(exp: &Experiment, b: &SearchBox, unit: &[f64], index: usize) -> Point {
    let seed = exp.inverse.seed * 1_000_000 + index as u64 + 1;
    Point {
        id: format!("i{index:03}-s{seed}"),
        values: b.values(unit),
        seed,
        base: false,
    }
}

/// The realisation noise: the RMS over the compared pressures of the pooled
/// sample variance of every group of simulations at one point with
/// different seeds (the centre's replicates and each verification), so
/// that every verification sharpens it; at each pressure only the records
/// at rest count. `None` where no pressure has a degree of freedom.
fn pooled_noise(groups: &[Vec<Vec<Option<f64>>>], len: usize) -> Option<f64> {
    let mut per_pressure = Vec::new();
    for i in 0..len {
        let (mut ss, mut dof) = (0.0, 0.0);
        for g in groups {
            let v: Vec<f64> = g.iter().filter_map(|c| c[i]).collect();
            if v.len() >= 2 {
                let mean = v.iter().sum::<f64>() / v.len() as f64;
                ss += v.iter().map(|x| (x - mean).powi(2)).sum::<f64>();
                dof += v.len() as f64 - 1.0;
            }
        }
        if dof >= 1.0 {
            per_pressure.push(ss / dof);
        }
    }
    (!per_pressure.is_empty()).then(|| (per_pressure.iter().sum::<f64>() / per_pressure.len() as f64).sqrt())
}

/// The curves of each group of same-point simulations (replicates, each
/// verification) at the compared pressures.
fn noise_groups(sims: &[Simulation], cmp: &Comparison, target: &Target) -> Vec<Vec<Vec<Option<f64>>>> {
    let mut groups: Vec<(Phase, Vec<f64>, Vec<Vec<Option<f64>>>)> = Vec::new();
    for s in sims
        .iter()
        .filter(|s| matches!(s.phase, Phase::Replicate | Phase::Verify))
    {
        let c = cmp.curve(target, &s.result);
        match groups.iter_mut().find(|(p, u, _)| *p == s.phase && *u == s.unit) {
            Some(g) => g.2.push(c),
            None => groups.push((s.phase, s.unit.clone(), vec![c])),
        }
    }
    groups.into_iter().map(|(_, _, g)| g).collect()
}

/// Points per searched parameter of an initial design sized to the
/// wall-time budget: at least this many…
const MIN_DESIGN_PER_PARAMETER: usize = 2;
/// …and at most this many (Loeppky et al. 2009 find about ten per input
/// enough for a Gaussian process; the sequential design adds the rest
/// where the optimum is).
const MAX_DESIGN_PER_PARAMETER: usize = 5;

/// The initial design's size when the experiment does not set it: as many
/// points as fit in the wall-time budget, between
/// [`MIN_DESIGN_PER_PARAMETER`] and [`MAX_DESIGN_PER_PARAMETER`] per
/// parameter, with the replicates already run, one sequential batch and
/// one verification still to come, at the replicates' pace (`pace`: the
/// slowest of them, s) on `parallel` simulations at a time. It depends on
/// journaled times only, so a resumed run (with the same threads) sizes it
/// the same.
fn design_size(spec: &super::experiment::InverseSpec, dim: usize, pace: f64, parallel: usize) -> usize {
    let parallel = parallel.max(1);
    let rounds = |k: usize| k.div_ceil(parallel) as f64;
    let left = spec.wall_seconds - (rounds(spec.replicates) + rounds(spec.batch) + rounds(spec.replicates)) * pace;
    let fits = if pace > 0.0 {
        ((left.max(0.0) / pace).floor() as usize).saturating_mul(parallel)
    } else {
        usize::MAX
    };
    let room = spec.simulations.saturating_sub(2 * spec.replicates + spec.batch);
    fits.min(room)
        .min(MAX_DESIGN_PER_PARAMETER * dim)
        .max(MIN_DESIGN_PER_PARAMETER * dim)
}

fn search(
    exp: &Experiment,
    b: &SearchBox,
    target: &Target,
    initial: Option<usize>,
    runner: &mut Runner,
) -> std::result::Result<Outcome, Stop> {
    let spec = &exp.inverse;
    let d = b.dim();
    let levels = log_schedule(
        exp.compression.p_min_pa,
        exp.compression.p_max_pa,
        exp.compression.levels,
    );
    let mut sims: Vec<Simulation> = Vec::new();
    // Runs one batch: each unit-cube point with its phase, as the next
    // simulations of the search; returns their indices.
    let add = |runner: &mut Runner, sims: &mut Vec<Simulation>, batch: Vec<(Vec<f64>, Phase)>, label: &str| {
        let start = sims.len();
        let points: Vec<Point> = batch
            .iter()
            .enumerate()
            .map(|(j, (u, _))| point(exp, b, u, start + j))
            .collect();
        let results = runner.run(&points, label)?;
        for ((unit, phase), result) in batch.into_iter().zip(results) {
            sims.push(Simulation { phase, unit, result });
        }
        Ok::<_, Stop>(start..sims.len())
    };

    // 1. The initial design and the noise replicates: as one batch when the
    // experiment sizes the design; else the replicates first, and a design
    // of the size that fits the wall-time budget at their pace.
    let design = |n: usize| {
        search_box::latin_hypercube(n, d, spec.seed)
            .into_iter()
            .map(|u| (u, Phase::Design))
    };
    let replicates = || std::iter::repeat_n((vec![0.5; d], Phase::Replicate), spec.replicates);
    match initial {
        Some(n) => {
            add(
                runner,
                &mut sims,
                design(n).chain(replicates()).collect(),
                "initial design and noise replicates",
            )?;
        }
        None => {
            add(runner, &mut sims, replicates().collect(), "noise replicates")?;
            let pace = sims.iter().map(|s| s.result.wall_seconds).fold(0.0, f64::max);
            let n = design_size(spec, d, pace, runner.parallel());
            add(runner, &mut sims, design(n).collect(), "initial design")?;
        }
    }
    let first: Vec<&PointResult> = sims.iter().map(|s| &s.result).collect();
    let comparison = Comparison::choose(target, &levels, &first, spec.void_ratio)?;
    // The realisation noise: from the same-point groups where they came to
    // rest, else the surrogate's white-noise term (the scatter between
    // seeds it sees in every simulation), said in the outputs.
    let noise_of = |sims: &[Simulation], surrogate: &CurveSurrogate| match pooled_noise(
        &noise_groups(sims, &comparison, target),
        comparison.compared.len(),
    ) {
        Some(n) => (n, NoiseSource::Replicates),
        None => {
            let sd = surrogate.gp.noise_sd();
            (sd.iter().sum::<f64>() / sd.len().max(1) as f64, NoiseSource::Surrogate)
        }
    };
    let combine = |noise: f64| (noise * noise + target.mean_variance()).sqrt();
    let target_values = comparison.target_values(target);
    let cover = search::scan(d);
    let fit_surrogate = |sims: &[Simulation]| {
        let data: Vec<(Vec<f64>, &PointResult)> = sims.iter().map(|s| (s.unit.clone(), &s.result)).collect();
        CurveSurrogate::fit(&comparison, target, &data, None)
    };

    // 2. The sequential design and the verifications.
    let mut batch_seconds: f64 = sims.iter().map(|s| s.result.wall_seconds).fold(0.0, f64::max);
    let ended;
    let (mut noise_rmse, mut noise_source, mut combined_sd);
    let verification = loop {
        let surrogate = fit_surrogate(&sims)?;
        (noise_rmse, noise_source) = noise_of(&sims, &surrogate);
        combined_sd = combine(noise_rmse);
        let simulated: Vec<Vec<f64>> = sims.iter().map(|s| s.unit.clone()).collect();
        let (optimum, s_opt) = search::minimise(&surrogate, &cover, &simulated);
        let predicted = surrogate.predict(&optimum);
        let remaining = spec.simulations - sims.len();
        let time_left = spec.wall_seconds - runner.elapsed();
        let room = remaining >= spec.replicates + spec.batch && time_left > 3.0 * batch_seconds;
        let confident = s_opt.sqrt() <= 2.0 * combined_sd && predicted.uncertainty.sqrt() <= 0.5 * combined_sd;
        if confident || !room {
            let runs = add(
                runner,
                &mut sims,
                vec![(optimum.clone(), Phase::Verify); spec.replicates],
                "verifying the optimum",
            )?;
            let curves: Vec<Vec<Option<f64>>> = runs
                .clone()
                .map(|k| comparison.curve(target, &sims[k].result))
                .collect();
            let mean_curve = misfit::mean_curve(&curves, target_values.len());
            let misfit_rmse = misfit::rmse(&mean_curve, &target_values).unwrap_or(f64::NAN);
            let v = Verification {
                values: b.values(&optimum),
                unit: optimum,
                runs: runs.collect(),
                mean_curve,
                misfit_rmse,
            };
            if let (n, NoiseSource::Replicates) = noise_of(&sims, &surrogate) {
                (noise_rmse, noise_source, combined_sd) = (n, NoiseSource::Replicates, combine(n));
            }
            let remaining = spec.simulations - sims.len();
            let time_left = spec.wall_seconds - runner.elapsed();
            if misfit_rmse <= 2.0 * combined_sd {
                ended = "the verified misfit is within twice the noise".to_string();
                break v;
            }
            if !(remaining >= spec.replicates + spec.batch && time_left > 3.0 * batch_seconds) {
                ended = if remaining < spec.replicates + spec.batch {
                    format!("the budget of {} simulations is spent", spec.simulations)
                } else {
                    format!("the wall-time budget of {} s is spent", spec.wall_seconds)
                };
                break v;
            }
            continue;
        }
        let failed: Vec<Vec<f64>> = sims
            .iter()
            .filter(|s| s.result.is_failure())
            .map(|s| s.unit.clone())
            .collect();
        let next = search::acquire(&surrogate, &cover, &optimum, spec.batch, &failed)?;
        let next = next.into_iter().map(|u| (u, Phase::Search)).collect();
        add(runner, &mut sims, next, "sequential design")?;
        batch_seconds = sims[sims.len() - spec.batch..]
            .iter()
            .map(|s| s.result.wall_seconds)
            .fold(0.0, f64::max);
    };

    // 3. The answer's region, on the surrogate of every simulation.
    let surrogate = fit_surrogate(&sims)?;
    let simulated: Vec<Vec<f64>> = sims.iter().map(|s| s.unit.clone()).collect();
    let surrogate_optimum = search::minimise(&surrogate, &cover, &simulated);
    let threshold = surrogate_optimum.1 + 4.0 * combined_sd * combined_sd;
    let region = search::region(&surrogate, &cover, &verification.unit, threshold);
    Ok(Outcome {
        exp: exp.clone(),
        search_box: b.clone(),
        target: target.clone(),
        comparison,
        simulations: sims,
        surrogate,
        verification,
        noise_rmse,
        noise_source,
        combined_sd,
        region,
        surrogate_optimum,
        wall_seconds: runner.elapsed(),
        ended,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::experiment::InverseSpec;

    /// The default budget (1800 s, 60 simulations, 3 replicates, batches of
    /// 2) on four parameters: a design that fits the time left after the
    /// replicates, one batch and a verification, within 2–5 per parameter.
    #[test]
    fn the_design_fills_the_wall_time_budget_within_its_bounds() {
        let spec = InverseSpec::default();
        // 140 s a simulation, two at a time: (1800 − 5 rounds) / 140 s = 7
        // rounds of two.
        assert_eq!(design_size(&spec, 4, 140.0, 2), 14);
        // Fast simulations: the most per parameter.
        assert_eq!(design_size(&spec, 4, 30.0, 2), 20);
        // Slower than the budget allows: the least per parameter.
        assert_eq!(design_size(&spec, 4, 1000.0, 2), 8);
        // A cluster without an array limit runs every simulation at once:
        // one round of 400 s is left after three…
        assert_eq!(design_size(&spec, 4, 400.0, usize::MAX), 20);
        // …and none after three of 600 s.
        assert_eq!(design_size(&spec, 4, 600.0, usize::MAX), 8);
        // The simulations' budget bounds it too: 24 − 2·3 − 2 = 16 of 20.
        let small = InverseSpec {
            simulations: 24,
            ..InverseSpec::default()
        };
        assert_eq!(design_size(&small, 4, 30.0, 2), 16);
        assert_eq!(design_size(&spec, 4, 0.0, 2), 20);
    }
}
