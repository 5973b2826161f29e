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
