//! A sweep run as separate point tasks, without a scheduler: `calibrate
//! --plan`, `--point K` for each point, `--collect` give the local run's
//! calibration.csv bit for bit; a missing point is named with the sbatch
//! line that reruns it; a point of another experiment is refused; a local
//! sweep killed with SIGKILL keeps every point it had finished.
//! (`tests/slurm.rs` runs the same through a real Slurm.)

mod common;

use common::{granudem, read, tiny_fixture as fixture};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root(name: &str) -> PathBuf {
    let r = std::env::temp_dir().join(format!("granudem-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&r);
    r
}

/// The plan's point ids, in index order.
fn plan_ids(dir: &Path) -> Vec<String> {
    read(&dir.join("plan.csv"))
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().to_string())
        .collect()
}

#[test]
fn planned_points_collected_equal_the_local_run() {
    let r = root("cluster");
    let (local, planned) = (r.join("local"), r.join("planned"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (c, _, e) = granudem(&["--quiet", "calibrate", &fixture(), "--out", &s(&local)]);
    assert_eq!(c, 0, "{e}");

    let (c, o, e) = granudem(&[
        "calibrate",
        &fixture(),
        "--plan",
        "--out",
        &s(&planned),
        "--array-limit",
        "2",
        "--time-per-point",
        "7.5",
    ]);
    assert_eq!(c, 0, "{e}");
    assert!(o.contains("sbatch"), "--plan says how to submit: {o}");
    let ids = plan_ids(&planned);
    let n = ids.len();
    assert!(n >= 4, "the fixture's sweep has {n} points");
    let script = read(&planned.join("sweep.sbatch"));
    for line in [
        format!("#SBATCH --array=0-{}%2", n - 1),
        "#SBATCH --cpus-per-task=1".to_string(),
        "#SBATCH --time=00:08:00".to_string(),
        "#SBATCH --mem=1000M".to_string(),
        "calibrate --point \"$SLURM_ARRAY_TASK_ID\"".to_string(),
        "--threads \"${SLURM_CPUS_PER_TASK:-1}\"".to_string(),
    ] {
        assert!(script.contains(&line), "sweep.sbatch lacks `{line}`:\n{script}");
    }
    assert!(!planned.join("calibration.csv").exists(), "--plan runs nothing");
    // Bad resource flags name themselves and write nothing.
    for (flag, value) in [
        ("--time-per-point", "-1"),
        ("--array-limit", "0"),
        ("--cpus-per-task", "0"),
    ] {
        let bad = r.join(format!("bad{}", flag.len()));
        let arg = format!("{flag}={value}");
        let (c, _, e) = granudem(&["calibrate", &fixture(), "--plan", "--out", &s(&bad), &arg]);
        assert_eq!(c, 2, "{flag} {value}: {e}");
        assert!(e.contains(flag), "the error names {flag}: {e}");
        assert!(!bad.exists(), "{flag} {value} wrote a folder");
    }

    // Every point but the last; a task killed mid-write leaves a `.partial`.
    for k in 0..n - 1 {
        let (c, _, e) = granudem(&["--quiet", "calibrate", "--point", &k.to_string(), "--out", &s(&planned)]);
        assert_eq!(c, 0, "point {k}: {e}");
    }
    let last = &ids[n - 1];
    std::fs::write(planned.join("points").join(format!("{last}.partial")), "{\"id\":").unwrap();
    let (c, _, e) = granudem(&["--quiet", "calibrate", "--collect", "--out", &s(&planned)]);
    assert_eq!(c, 1, "an incomplete sweep exits 1: {e}");
    assert!(e.contains(last.as_str()), "--collect names the missing point: {e}");
    assert!(
        e.contains(&format!("sbatch --array={}%2 ", n - 1)),
        "--collect prints the line that reruns exactly it, with the plan's limit: {e}"
    );
    assert!(
        planned.join("calibration.csv").exists(),
        "the finished points are collected"
    );

    // A point out of the plan's range.
    let (c, _, e) = granudem(&["--quiet", "calibrate", "--point", &n.to_string(), "--out", &s(&planned)]);
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("--point") && e.contains(&n.to_string()), "{e}");

    // The rerun completes the sweep: the local run's tables, bit for bit.
    let (c, _, e) = granudem(&[
        "--quiet",
        "calibrate",
        "--point",
        &(n - 1).to_string(),
        "--out",
        &s(&planned),
    ]);
    assert_eq!(c, 0, "{e}");
    let (c, _, e) = granudem(&["--quiet", "calibrate", "--collect", "--out", &s(&planned)]);
    assert_eq!(c, 0, "{e}");
    for f in ["calibration.csv", "curves.csv", "sensitivity.csv"] {
        assert!(
            read(&local.join(f)) == read(&planned.join(f)),
            "{f} of the collected sweep differs from the local run's"
        );
    }
    assert!(read(&planned.join("report.md")).contains("run as separate tasks"));

    // A local calibrate into the planned folder is refused, the folder kept.
    let before = read(&planned.join("calibration.csv"));
    let (c, _, e) = granudem(&["--quiet", "calibrate", &fixture(), "--out", &s(&planned)]);
    assert_eq!(c, 2, "{e}");
    assert!(e.contains("--collect"), "{e}");
    assert_eq!(before, read(&planned.join("calibration.csv")));

    // A point computed for another experiment (other μk levels: the same
    // ids, other values) is refused, naming its file.
    let mut other: serde_json::Value = serde_json::from_str(&read(Path::new(&fixture()))).unwrap();
    other["sweep"]["parameters"]["mu_k"] = serde_json::json!([0.25, 0.3]);
    let other_file = r.join("other.json");
    std::fs::write(&other_file, other.to_string()).unwrap();
    let foreign = r.join("foreign");
    let (c, _, e) = granudem(&["--quiet", "calibrate", &s(&other_file), "--plan", "--out", &s(&foreign)]);
    assert_eq!(c, 0, "{e}");
    let moved = (0..n)
        .find(|&k| {
            let a = read(&planned.join("plan.csv")).lines().nth(k + 1).unwrap().to_string();
            let b = read(&foreign.join("plan.csv")).lines().nth(k + 1).unwrap().to_string();
            a.split(',').nth(1) == b.split(',').nth(1) && a != b
        })
        .expect("a point with the same id and other values");
    let (c, _, e) = granudem(&[
        "--quiet",
        "calibrate",
        "--point",
        &moved.to_string(),
        "--out",
        &s(&foreign),
    ]);
    assert_eq!(c, 0, "{e}");
    let name = format!("{}.json", ids[moved]);
    std::fs::copy(foreign.join("points").join(&name), planned.join("points").join(&name)).unwrap();
    let (c, _, e) = granudem(&["--quiet", "calibrate", "--collect", "--out", &s(&planned)]);
    assert_eq!(c, 2, "a foreign point must be refused: {e}");
    assert!(e.contains(&name) && e.contains("different experiment"), "{e}");
    let _ = std::fs::remove_dir_all(&r);
}

#[test]
fn killed_local_sweep_keeps_its_finished_points() {
    let r = root("sigkill");
    let (straight, killed) = (r.join("straight"), r.join("killed"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (c, _, e) = granudem(&["--quiet", "calibrate", &fixture(), "--out", &s(&straight)]);
    assert_eq!(c, 0, "{e}");
    let mut child = Command::new(env!("CARGO_BIN_EXE_granudem"))
        .args([
            "--quiet",
            "--threads",
            "1",
            "calibrate",
            &fixture(),
            "--out",
            &s(&killed),
        ])
        .spawn()
        .unwrap();
    let journal = killed.join("points.jsonl");
    // Whole journal lines: newline-terminated, each a JSON point.
    let whole = |text: &str| -> Vec<String> {
        let complete = match text.rfind('\n') {
            Some(end) => &text[..end],
            None => "",
        };
        complete
            .lines()
            .filter(|l| serde_json::from_str::<serde_json::Value>(l).is_ok())
            .map(str::to_string)
            .collect()
    };
    let t0 = std::time::Instant::now();
    loop {
        let text = std::fs::read_to_string(&journal).unwrap_or_default();
        if whole(&text).len() >= 2 {
            break;
        }
        let ended = child.try_wait().unwrap().is_some();
        if ended || t0.elapsed().as_secs() >= 300 {
            let _ = child.kill();
            panic!("the sweep ended ({ended}) or finished no two points within 300 s before it could be killed");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let kept_lines = whole(&read(&journal));
    assert!(
        kept_lines.len() >= 2 && kept_lines.len() < plan_len(&straight),
        "{} kept",
        kept_lines.len()
    );
    let (c, _, e) = granudem(&["--quiet", "calibrate", &fixture(), "--out", &s(&killed), "--resume"]);
    assert_eq!(c, 0, "{e}");
    let resumed = read(&journal);
    for l in &kept_lines {
        assert!(
            resumed.lines().any(|m| m == l),
            "a finished point was lost or rewritten by the resume"
        );
    }
    assert!(
        read(&straight.join("calibration.csv")) == read(&killed.join("calibration.csv")),
        "the resumed sweep's calibration.csv differs from the straight run's"
    );
    let _ = std::fs::remove_dir_all(&r);
}

/// Points of a finished local sweep (rows of its calibration.csv).
fn plan_len(dir: &Path) -> usize {
    read(&dir.join("calibration.csv")).lines().count() - 1
}
