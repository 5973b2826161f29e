//! A sweep on a cluster: the points of a calibration as a Slurm job array.
//!
//! - `calibrate --plan --out DIR` writes the experiment, the point list
//!   (`plan.csv`) and `sweep.sbatch`, an array job of one task per point;
//! - each task runs `calibrate --point K --out DIR`, which writes its
//!   point's result as `DIR/points/ID.json` by an atomic rename (a killed
//!   task leaves no result, at most an ignored `.partial` file), or
//!   `DIR/points/ID.failed` with the error;
//! - `calibrate --collect --out DIR` builds the tables, plots and report
//!   from the finished points, and names the missing and failed ones with
//!   the `sbatch --array=…` line that reruns exactly them.
//!
//! DIR is on a filesystem that every task sees. A point's result does not
//! depend on where it ran (the journal's numbers read back exactly), so a
//! collected sweep's `calibration.csv` is the local run's, bit for bit.

use std::path::{Path, PathBuf};

use super::experiment::{Experiment, Point};
use super::sweep::{self, PointResult};
use crate::error::{Error, Result};
use crate::output_dir::{check_output_dir, prepare_output_dir, write_atomic};

/// The resource lines of the array job.
#[derive(Debug, Clone)]
pub struct PlanOptions {
    /// At most this many tasks at once (`%K`); `None`: no limit.
    pub limit: Option<usize>,
    /// Time limit of one task, minutes; `None`: from the points already
    /// finished in DIR (twice the slowest), else 120.
    pub minutes: Option<f64>,
    /// CPUs of one task (a point of a few thousand grains runs on one).
    pub cpus: usize,
    /// Memory of one task, MB.
    pub mem_mb: u64,
}

/// The folder of per-point results.
fn points_dir(out: &Path) -> PathBuf {
    out.join("points")
}

/// The experiment a planned folder holds (`DIR/experiment.json`, beside
/// `DIR/sweep.sbatch`).
fn planned(out: &Path, flag: &str) -> Result<(Experiment, Vec<Point>, String)> {
    let saved = out.join("experiment.json");
    if !out.join("sweep.sbatch").exists() {
        return Err(Error::input(
            flag,
            out.display(),
            "holds no planned sweep (no sweep.sbatch); run `granudem calibrate [EXPERIMENT.json] --plan --out DIR` first",
        ));
    }
    let text = std::fs::read_to_string(&saved).map_err(|e| Error::io(&saved, e))?;
    let exp = Experiment::from_json(&text)?;
    let points = exp.points()?;
    Ok((exp, points, fingerprint(&text)?))
}

/// A fingerprint of an experiment's contents (its parsed JSON, so that
/// layout and key order do not count): FNV-1a of the canonical text.
fn fingerprint(text: &str) -> Result<String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| Error::Failed(e.to_string()))?;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in v.to_string().bytes() {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    Ok(format!("{h:016x}"))
}

/// One point's result file: the result and the experiment it belongs to.
#[derive(serde::Serialize, serde::Deserialize)]
struct PointFile {
    experiment: String,
    result: PointResult,
}

/// `calibrate --plan`: writes `experiment.json`, `plan.csv` and
/// `sweep.sbatch` into `out` (created, or a granudem folder of the same
/// experiment).
pub fn plan(exp: &Experiment, text: &str, out: &Path, opts: &PlanOptions, quiet: bool) -> Result<()> {
    if opts.cpus == 0 {
        return Err(Error::input("--cpus-per-task", 0, "at least one CPU"));
    }
    if opts.mem_mb == 0 {
        return Err(Error::input("--mem-mb", 0, "at least 1 MB"));
    }
    if let Some(m) = opts.minutes {
        if !(m > 0.0 && m.is_finite()) {
            return Err(Error::input("--time-per-point", m, "a positive number of minutes"));
        }
    }
    if opts.limit == Some(0) {
        return Err(Error::input("--array-limit", 0, "at least one task at once"));
    }
    check_output_dir(out)?;
    directive_path(out)?;
    let saved = out.join("experiment.json");
    if saved.exists() {
        if !super::same_experiment(&saved, text)? {
            return Err(Error::input(
                "--out",
                out.display(),
                "holds a sweep of another experiment (experiment.json); choose another --out",
            ));
        }
    }
    prepare_output_dir(out, true)?;
    write_atomic(&saved, text.as_bytes())?;
    let points = exp.points()?;
    let mut csv = String::from("index,id,seed,base,gamma_n,mu_k,mu_s,tan_theta_r\n");
    for (k, p) in points.iter().enumerate() {
        let v = p.values;
        csv.push_str(&format!(
            "{k},{},{},{},{},{},{},{}\n",
            p.id, p.seed, p.base, v[0], v[1], v[2], v[3]
        ));
    }
    write_atomic(&out.join("plan.csv"), csv.as_bytes())?;
    for dir in [points_dir(out), out.join("slurm")] {
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    }
    // The time limit: the flag, else twice the slowest point already done here.
    let done = finished(out, &points, &fingerprint(text)?)?.done;
    let slowest = done.iter().map(|r| r.wall_seconds).fold(0.0f64, f64::max);
    let (minutes, source) = match opts.minutes {
        Some(m) => (m, "--time-per-point".to_string()),
        None if slowest > 0.0 => (
            (2.0 * slowest / 60.0).max(5.0),
            format!("twice the slowest of the {} points already finished here", done.len()),
        ),
        None => (120.0, "no point measured yet: pass --time-per-point".to_string()),
    };
    let script = sbatch_script(exp, out, points.len(), minutes, opts)?;
    let path = out.join("sweep.sbatch");
    write_atomic(&path, script.as_bytes())?;
    if !quiet {
        println!(
            "planned {} points into {}; each task {} CPU, {} MB, {} ({source})",
            points.len(),
            out.display(),
            opts.cpus,
            opts.mem_mb,
            hms(minutes)
        );
        if points.len() > 1001 {
            println!(
                "note: {} tasks exceed Slurm's default MaxArraySize (1001); ask your administrators, or split the sweep",
                points.len()
            );
        }
        println!("submit with: sbatch {}", path.display());
        println!("then: granudem calibrate --collect --out {}", out.display());
    }
    Ok(())
}

/// The folder's absolute path, as the script's `#SBATCH --output`
/// directive takes it. sbatch reads a directive's value up to the first
/// white space and treats quotes, backslashes and `#` in it as its own
/// syntax, unlike the shell lines below it, which are quoted: a folder
/// whose path holds any of those is refused before anything is written.
fn directive_path(out: &Path) -> Result<String> {
    let abs = std::path::absolute(out).map_err(|e| Error::io(out, e))?;
    let text = abs.display().to_string();
    match text
        .chars()
        .find(|c| c.is_whitespace() || matches!(c, '"' | '\'' | '\\' | '#'))
    {
        Some(c) => Err(Error::input(
            "--out",
            out.display(),
            format!(
                "its absolute path {text} holds {c:?}, which an #SBATCH directive cannot carry; \
                 choose a folder whose path has no white space, quotes, backslash or '#'"
            ),
        )),
        None => Ok(text),
    }
}

/// Minutes as Slurm's `HH:MM:SS`, rounded up to the minute.
fn hms(minutes: f64) -> String {
    let m = minutes.ceil() as u64;
    format!("{:02}:{:02}:00", m / 60, m % 60)
}

/// The array job: one task per point, each running `--point` with the CPUs
/// Slurm gave it, its log under `DIR/slurm/`.
fn sbatch_script(exp: &Experiment, out: &Path, n: usize, minutes: f64, opts: &PlanOptions) -> Result<String> {
    let abs = std::path::absolute(out).map_err(|e| Error::io(out, e))?;
    let exe = std::env::current_exe().map_err(|e| Error::Failed(format!("cannot find the granudem binary: {e}")))?;
    let quote = |p: &Path| format!("'{}'", p.display().to_string().replace('\'', r"'\''"));
    let limit = opts.limit.map(|k| format!("%{k}")).unwrap_or_default();
    let name: String = exp
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    Ok(format!(
        "#!/bin/bash\n\
         # granudem calibration `{name}`: {n} points, one array task each.\n\
         # Submit: sbatch {script}; afterwards: granudem calibrate --collect --out {dir}\n\
         #SBATCH --job-name=granudem-{name}\n\
         #SBATCH --array=0-{last}{limit}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --time={time}\n\
         #SBATCH --mem={mem}M\n\
         #SBATCH --output={dir_raw}/slurm/%A_%a.out\n\
         set -euo pipefail\n\
         exec {exe} --quiet --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" calibrate --point \"$SLURM_ARRAY_TASK_ID\" --out {dir}\n",
        script = quote(&abs.join("sweep.sbatch")),
        dir = quote(&abs),
        dir_raw = directive_path(out)?,
        last = n.saturating_sub(1),
        cpus = opts.cpus,
        time = hms(minutes),
        mem = opts.mem_mb,
        exe = quote(&exe),
    ))
}

/// `calibrate --point K`: runs point K of the folder's plan and writes its
/// result (or its failure) into `DIR/points/`.
pub fn point(out: &Path, k: usize, quiet: bool) -> Result<()> {
    let (exp, points, experiment) = planned(out, "--out")?;
    let p = points.get(k).ok_or_else(|| {
        Error::input(
            "--point",
            k,
            format!(
                "the plan in this folder has {} points, 0 to {}",
                points.len(),
                points.len().saturating_sub(1)
            ),
        )
    })?;
    let dir = points_dir(out);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let failed = dir.join(format!("{}.failed", p.id));
    if failed.exists() {
        std::fs::remove_file(&failed).map_err(|e| Error::io(&failed, e))?;
    }
    match sweep::run_point(&exp, p) {
        Ok(result) => {
            let file = PointFile { experiment, result };
            let line = serde_json::to_string(&file).map_err(|e| Error::Failed(e.to_string()))?;
            write_atomic(&dir.join(format!("{}.json", p.id)), line.as_bytes())?;
            let r = &file.result;
            if !quiet {
                println!("point {k} ({}) done in {:.1} s", p.id, r.wall_seconds);
            }
            Ok(())
        }
        Err(e) => {
            write_atomic(&failed, format!("{e}\n").as_bytes())?;
            Err(e)
        }
    }
}

/// The points of a planned folder: finished, failed (with the error) and
/// missing (never finished; a task killed mid-point is one).
pub struct Finished {
    pub done: Vec<PointResult>,
    pub failed: Vec<(usize, String)>,
    pub missing: Vec<usize>,
}

/// Reads the finished points of `out`: `points/ID.json` and the local
/// journal `points.jsonl`. A result that is not the plan's point (another
/// experiment's, or another seed's) is refused, naming its file;
/// `experiment` is the fingerprint of the folder's experiment.
pub fn finished(out: &Path, points: &[Point], experiment: &str) -> Result<Finished> {
    let dir = points_dir(out);
    let mut journal = sweep::read_journal(&out.join("points.jsonl"))?;
    let mut found: Vec<(PointResult, PathBuf)> = journal.drain(..).map(|r| (r, out.join("points.jsonl"))).collect();
    if dir.is_dir() {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map_err(|e| Error::io(&dir, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        for f in files {
            let text = std::fs::read_to_string(&f).map_err(|e| Error::io(&f, e))?;
            let pf: PointFile = serde_json::from_str(&text)
                .map_err(|e| Error::input("--out", f.display(), format!("is not a point result: {e}")))?;
            if pf.experiment != experiment {
                return Err(Error::input(
                    "--out",
                    f.display(),
                    format!(
                        "holds point `{}` computed for a different experiment (fingerprint {}) than this folder's \
                         experiment.json ({experiment}); remove it or collect it in its own folder",
                        pf.result.id, pf.experiment
                    ),
                ));
            }
            found.push((pf.result, f));
        }
    }
    let mut done = Vec::new();
    for (r, file) in found {
        let Some(p) = points.iter().find(|p| p.id == r.id) else {
            return Err(Error::input(
                "--out",
                file.display(),
                format!("holds point `{}`, which is not in this folder's experiment.json", r.id),
            ));
        };
        if p.values != r.values || p.seed != r.seed || p.base != r.base {
            return Err(Error::input(
                "--out",
                file.display(),
                format!(
                    "holds point `{}` with parameters {:?} and seed {}, but this folder's experiment.json gives it {:?} and seed {}: \
                     it was computed for a different experiment",
                    r.id, r.values, r.seed, p.values, p.seed
                ),
            ));
        }
        if !done.iter().any(|d: &PointResult| d.id == r.id) {
            done.push(r);
        }
    }
    let mut failed = Vec::new();
    let mut missing = Vec::new();
    for (k, p) in points.iter().enumerate() {
        if done.iter().any(|r| r.id == p.id) {
            continue;
        }
        let f = dir.join(format!("{}.failed", p.id));
        match std::fs::read_to_string(&f) {
            Ok(msg) => failed.push((k, msg.trim().to_string())),
            Err(_) => missing.push(k),
        }
    }
    done.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(Finished { done, failed, missing })
}

/// `calibrate --collect`: the outputs from the finished points. Returns
/// whether every point of the plan is among them; if not, names the others
/// and prints the `sbatch` line that reruns exactly them.
pub fn collect(out: &Path, quiet: bool) -> Result<bool> {
    let (exp, points, experiment) = planned(out, "--out")?;
    let f = finished(out, &points, &experiment)?;
    if f.done.is_empty() {
        return Err(Error::input(
            "--out",
            out.display(),
            format!(
                "holds no finished point of its {} points (run the array job first)",
                points.len()
            ),
        ));
    }
    let point_seconds: f64 = f.done.iter().map(|r| r.wall_seconds).sum();
    let named: Vec<String> = f
        .failed
        .iter()
        .map(|(k, msg)| super::failed_point(&points[*k].id, &points[*k].values, &format!("task {k}: {msg}")))
        .collect();
    super::write_outputs(&exp, &f.done, &named, out, super::Timing::Points(point_seconds), quiet)?;
    let rerun: Vec<usize> = {
        let mut v: Vec<usize> = f
            .failed
            .iter()
            .map(|(k, _)| *k)
            .chain(f.missing.iter().copied())
            .collect();
        v.sort_unstable();
        v
    };
    if rerun.is_empty() {
        return Ok(true);
    }
    for (k, msg) in &f.failed {
        eprintln!(
            "point {k} ({}) failed: {msg} (a rerun fails again unless the cause is fixed)",
            points[*k].id
        );
    }
    if !f.missing.is_empty() {
        let ids: Vec<String> = f.missing.iter().map(|&k| format!("{k} ({})", points[k].id)).collect();
        eprintln!("points not finished (or still running): {}", ids.join(", "));
    }
    // The plan's limit of tasks at once, if any (`--array=0-N%K`).
    let script_text = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap_or_default();
    let limit = script_text
        .lines()
        .find_map(|l| l.strip_prefix("#SBATCH --array="))
        .and_then(|a| a.split_once('%'))
        .map(|(_, k)| format!("%{}", k.trim()))
        .unwrap_or_default();
    let script = std::path::absolute(out.join("sweep.sbatch")).unwrap_or_else(|_| out.join("sweep.sbatch"));
    let shown = script.display().to_string();
    let shown = if shown.contains(char::is_whitespace) {
        format!("'{shown}'")
    } else {
        shown
    };
    eprintln!(
        "{} of {} points are in the outputs; rerun the others with:\n  sbatch --array={}{limit} {shown}",
        f.done.len(),
        points.len(),
        ranges(&rerun),
    );
    Ok(false)
}

/// Runs a planned folder's missing points as one Slurm job array and waits
/// for it with Slurm's own `sbatch --wait`; returns what is finished then.
/// Points already finished (a resumed run) are not resubmitted. The array's
/// own exit status is not an error: a failed point leaves `ID.failed`, a
/// cancelled one is missing, and the caller decides.
pub fn run_array(out: &Path, points: &[Point], text: &str, quiet: bool) -> Result<Finished> {
    let experiment = fingerprint(text)?;
    let before = finished(out, points, &experiment)?;
    let mut todo: Vec<usize> = before.missing.clone();
    todo.extend(before.failed.iter().map(|(k, _)| *k));
    todo.sort();
    if todo.is_empty() {
        return Ok(before);
    }
    let script = out.join("sweep.sbatch");
    let status = std::process::Command::new("sbatch")
        .arg("--wait")
        .arg("--quiet")
        .arg(format!("--array={}", ranges(&todo)))
        .arg(&script)
        .stdout(if quiet {
            std::process::Stdio::null()
        } else {
            std::process::Stdio::inherit()
        })
        .status()
        .map_err(|e| {
            Error::Failed(format!(
                "cannot run `sbatch` for {} ({e}); --slurm needs Slurm's commands on the PATH",
                script.display()
            ))
        })?;
    let after = finished(out, points, &experiment)?;
    if !status.success() && after.done.is_empty() && after.failed.is_empty() {
        return Err(Error::Failed(format!(
            "`sbatch --wait {}` ended with {status} and no point finished; see {}",
            script.display(),
            out.join("slurm").display()
        )));
    }
    Ok(after)
}

/// Sorted indices as Slurm's array list: runs of consecutive ones as
/// ranges (`0-3,7,9-10`).
fn ranges(ks: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < ks.len() {
        let mut j = i;
        while j + 1 < ks.len() && ks[j + 1] == ks[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", ks[i], ks[j])
        } else {
            ks[i].to_string()
        });
        i = j + 1;
    }
    parts.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_an_sbatch_directive_cannot_carry_are_refused() {
        for bad in ["sweep one", "it's", "a\"b", "back\\slash", "no#1", "tab\there"] {
            let e = directive_path(Path::new(bad)).unwrap_err().to_string();
            assert!(e.contains("--out") && e.contains("#SBATCH"), "{bad}: {e}");
        }
        let ok = directive_path(Path::new("sweeps/gamma_n-1e6.v2")).unwrap();
        assert!(
            ok.ends_with("sweeps/gamma_n-1e6.v2") && Path::new(&ok).is_absolute(),
            "{ok}"
        );
    }

    #[test]
    fn array_lists_are_ranges() {
        assert_eq!(ranges(&[0, 1, 2, 3, 7, 9, 10]), "0-3,7,9-10");
        assert_eq!(ranges(&[4]), "4");
        assert_eq!(ranges(&[]), "");
    }

    #[test]
    fn the_fingerprint_ignores_layout_not_content() {
        let a = fingerprint(r#"{"a": 1, "b": [2, 3]}"#).unwrap();
        assert_eq!(a, fingerprint("{\"b\":[2,3],\n \"a\":1}").unwrap());
        assert_ne!(a, fingerprint(r#"{"a": 1, "b": [2, 4]}"#).unwrap());
    }
}
