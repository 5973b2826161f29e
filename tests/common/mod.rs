//! Helpers shared by the integration tests.
#![allow(dead_code)]

use granudem::scene::{Built, Scene};
use serde_json::Value;

/// The JSON of an example scene under `experiments/`.
pub fn example(name: &str) -> Value {
    let path = format!("{}/experiments/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

/// Parses and builds a scene from JSON.
pub fn build(v: &Value) -> Built {
    let scene = Scene::from_json(&v.to_string(), "test").unwrap_or_else(|e| panic!("scene does not parse: {e}"));
    scene.build().unwrap_or_else(|e| panic!("scene does not build: {e}"))
}

/// Builds a scene and steps it through its whole duration: the world and
/// the stepper at the end.
pub fn run_to_end(v: &Value) -> (granudem::world::World, granudem::step::Stepper) {
    let built = build(v);
    let mut world = built.world;
    let mut stepper = granudem::step::Stepper::new();
    stepper.prime(&mut world).unwrap();
    for _ in 0..built.timing.steps {
        stepper.step(&mut world).unwrap();
    }
    (world, stepper)
}

/// Relative error |a − b|/|b|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Prints a peer-comparison table, asserts every row passes (the message
/// names the row, both values and the metric), and returns the rounded
/// table for the snapshot.
pub fn check_comparisons(rows: &[granudem::reference::ComparisonRow]) -> String {
    let table = granudem::reference::table(rows);
    println!("{table}");
    for r in rows {
        assert!(
            r.pass,
            "{} {} vs {}: granudem {:.6e}, peer {:.6e}, difference ({}) {:.3e} beyond tolerance {:.1e}",
            r.scene, r.quantity, r.peer, r.granudem, r.peer_value, r.metric, r.difference, r.tolerance
        );
    }
    table
}

/// Runs the built `granudem` binary: exit code, standard output, standard error.
pub fn granudem(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_granudem"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A file's text; fails naming the file.
pub fn read(p: &std::path::Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The tiny calibration fixture (`tests/fixtures/calibration_tiny.json`).
pub fn tiny_fixture() -> String {
    format!("{}/tests/fixtures/calibration_tiny.json", env!("CARGO_MANIFEST_DIR"))
}

/// A CSV file's lines without their last column (a wall time, which is the
/// one thing two runs of the same search may differ in).
pub fn without_last_column(p: &std::path::Path) -> Vec<String> {
    read(p)
        .lines()
        .map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string())
        .collect()
}

/// Each dissipation mechanism's energy and the walls' work, J, by name.
pub fn ledger_parts(l: &granudem::world::Ledger) -> [(&'static str, f64); 6] {
    [
        ("normal damping", l.normal_damping),
        ("static friction", l.static_friction),
        ("rolling", l.rolling),
        ("sliding", l.sliding),
        ("twist", l.twist),
        ("wall work", l.wall_work),
    ]
}

/// Two energy ledgers that book the same work in another order (the work
/// rates against each body's booking): each mechanism's work and the moving
/// walls' within 1e-9 of the largest of them (each is printed). `what`
/// names the comparison.
pub fn assert_ledgers_close(a: &granudem::world::Ledger, b: &granudem::world::Ledger, what: &str) {
    let (pa, pb) = (ledger_parts(a), ledger_parts(b));
    let scale = pa.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    for ((name, x), (_, y)) in pa.into_iter().zip(pb) {
        eprintln!("{what}: {name} {x:.12e} J against {y:.12e} J");
        assert!(
            (x - y).abs() <= 1e-9 * scale,
            "{what}: {name} {x:.12e} J against {y:.12e} J (scale {scale:.3e} J)"
        );
    }
}
