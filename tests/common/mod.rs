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
