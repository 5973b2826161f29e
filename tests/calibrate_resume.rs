//! §E8/§S: a sweep killed after some points and resumed gives the same
//! table as one run straight through.

use std::process::Command;

fn calibrate(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_granudem"))
        .arg("calibrate")
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// calibration.csv, which holds no wall time: it must be the same bit for bit.
fn table(dir: &std::path::Path) -> String {
    std::fs::read_to_string(dir.join("calibration.csv")).unwrap()
}

#[test]
fn resumed_sweep_equals_straight_run() {
    let exp = format!("{}/tests/fixtures/calibration_tiny.json", env!("CARGO_MANIFEST_DIR"));
    let root = std::env::temp_dir().join(format!("granudem-resume-{}", std::process::id()));
    let (straight, resumed) = (root.join("straight"), root.join("resumed"));
    let (c, e) = calibrate(&[&exp, "--out", straight.to_str().unwrap(), "--quiet"]);
    assert_eq!(c, 0, "{e}");
    // "Kill" after two points: the journal holds them, the tables do not exist yet.
    let (c, e) = calibrate(&[&exp, "--out", resumed.to_str().unwrap(), "--quiet", "--stop-after", "2"]);
    assert_eq!(c, 0, "{e}");
    assert!(!resumed.join("calibration.csv").exists());
    // Without --resume the folder is refused, not overwritten.
    let (c, e) = calibrate(&[&exp, "--out", resumed.to_str().unwrap(), "--quiet"]);
    assert_eq!(c, 2, "a second run without --resume must be refused: {e}");
    // A torn last line (killed mid-write) is dropped and that point redone.
    let journal = resumed.join("points.jsonl");
    let mut j = std::fs::read_to_string(&journal).unwrap();
    assert_eq!(j.lines().count(), 2);
    j.push_str("{\"id\":\"p00");
    std::fs::write(&journal, j).unwrap();
    let (c, e) = calibrate(&[&exp, "--out", resumed.to_str().unwrap(), "--quiet", "--resume"]);
    assert_eq!(c, 0, "{e}");
    assert_eq!(
        table(&straight),
        table(&resumed),
        "resumed sweep differs from the straight run"
    );
    for f in [
        "calibration.csv",
        "sensitivity.csv",
        "sensitivity.md",
        "curves.csv",
        "report.md",
        "void_ratio.svg",
        "sensitivity.svg",
    ] {
        assert!(straight.join(f).exists(), "missing {f}");
    }
}

/// A point whose simulation blows up (γn far too large for the time step)
/// does not stop the sweep: the other points' tables, plots and report are
/// written, the failed point is journaled, named on standard error and in
/// the report, and the exit code says that not every point finished; a
/// resumed sweep does not run it again and says the same.
#[test]
fn an_unstable_point_leaves_the_other_points_tables() {
    let fixture = format!("{}/tests/fixtures/calibration_tiny.json", env!("CARGO_MANIFEST_DIR"));
    let mut exp: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(fixture).unwrap()).unwrap();
    exp["sweep"] = serde_json::json!({"design": "one_at_a_time", "parameters": {"gamma_n": [1e10]}, "seeds": [1]});
    let root = std::env::temp_dir().join(format!("granudem-unstable-point-{}", std::process::id()));
    std::fs::create_dir_all(&root).unwrap();
    let path = root.join("experiment.json");
    std::fs::write(&path, exp.to_string()).unwrap();
    let out = root.join("out");
    let (c, e) = calibrate(&[path.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    println!("exit {c}: {e}");
    assert_eq!(c, 1, "{e}");
    assert!(
        e.contains("p001-s1") && e.contains("gamma_n = 10000000000") && e.contains("unstable"),
        "the failed point, its values and its error must be named: {e}"
    );
    assert!(e.contains("1 of 2 points failed"), "{e}");
    let csv = table(&out);
    assert!(csv.contains("\np000-s1,"), "the base point's row is missing: {csv}");
    assert!(!csv.contains("p001-s1"), "the failed point has a row: {csv}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("## Points that failed") && report.contains("p001-s1"),
        "{report}"
    );
    for f in [
        "sensitivity.csv",
        "curves.csv",
        "void_ratio.svg",
        "sensitivity.svg",
        "hs_n.svg",
    ] {
        assert!(out.join(f).exists(), "missing {f}");
    }
    let journal = std::fs::read_to_string(out.join("points.jsonl")).unwrap();
    assert_eq!(journal.lines().count(), 2, "both points are journaled: {journal}");
    let (c2, e2) = calibrate(&[
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--resume",
    ]);
    assert_eq!((c2, table(&out)), (1, csv), "a resumed sweep must give the same: {e2}");
    let _ = std::fs::remove_dir_all(&root);
}
