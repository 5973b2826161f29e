//! Throughput benchmark (§P1): particle-steps per second on the
//! settle-cylinder scene of `reference/settle_cylinder/` (LIGGGHTS `model
//! hertz tangential history` and its LAMMPS equivalent), with the peers run
//! on the same N, dt, skin and steps in the same session when installed.
//!
//! The initial positions are the peers' own: [`positions`] is
//! `gen_positions.py` (simple-cubic lattice 2.1 mm, 233 columns within
//! 18 mm, layers from z = 1 mm, x/y jitter from Python's Mersenne Twister)
//! reimplemented bit for bit, checked against the stored
//! `positions_N4893_seed1.csv`.

use serde_json::{json, Value};

use super::python_random::PythonRandom;
use crate::error::Result;
use crate::scene::Scene;
use crate::world::World;

/// The scene file of the peers' settle runs (law, materials, walls, dt, skin).
pub const SCENE_JSON: &str = include_str!("../../reference/settle_cylinder/scene.json");

/// Lattice spacing, fill radius, first layer height, jitter and radius of
/// `gen_positions.py`, m.
const SPACING: f64 = 2.1e-3;
const RFILL: f64 = 18.0e-3;
const Z0: f64 = 1.0e-3;
const JITTER: f64 = 4.0e-5;
const RADIUS: f64 = 1.0e-3;

/// Columns (i, j) of the lattice inside the fill radius, in the order of
/// `gen_positions.py` (233 of them).
pub fn columns() -> Vec<(i32, i32)> {
    let mut c = Vec::new();
    for i in -9..=9 {
        for j in -9..=9 {
            if ((i as f64) * SPACING).hypot((j as f64) * SPACING) <= RFILL + 1e-12 {
                c.push((i, j));
            }
        }
    }
    c
}

/// `gen_positions.py SEED LAYERS`: centres (x, y, z) and radius, m.
pub fn positions(seed: u32, layers: usize) -> Vec<[f64; 4]> {
    let mut rng = PythonRandom::new(seed);
    let cols = columns();
    let mut out = Vec::with_capacity(layers * cols.len());
    for k in 0..layers {
        let z = Z0 + k as f64 * SPACING;
        for &(i, j) in &cols {
            let dx = rng.uniform(-JITTER, JITTER);
            let dy = rng.uniform(-JITTER, JITTER);
            out.push([i as f64 * SPACING + dx, j as f64 * SPACING + dy, z, RADIUS]);
        }
    }
    out
}

/// Layers giving the N closest to `n` (233 particles a layer).
pub fn layers_for(n: usize) -> usize {
    ((n as f64 / columns().len() as f64).round() as usize).max(1)
}

/// The settle scene with these particles, `steps` long, with or without the
/// energy ledger.
pub fn scene(particles: &[[f64; 4]], steps: u64, ledger: bool) -> Result<Scene> {
    let mut s: Value = serde_json::from_str(SCENE_JSON).expect("the embedded scene.json is JSON");
    let list: Vec<Value> = particles
        .iter()
        .map(|p| json!({"position": [p[0], p[1], p[2]], "radius": p[3]}))
        .collect();
    s["particles"] =
        json!([{"material": "grain", "source": {"kind": "explicit", "particles": list, "allow_overlap": true}}]);
    s["time"]["duration"] = json!(steps as f64 * 1e-5);
    s["output"]["ledger"] = json!(ledger);
    Scene::from_json(&s.to_string(), "settle_cylinder/scene.json")
}

/// The world of [`scene`], built.
pub fn world(particles: &[[f64; 4]], steps: u64, ledger: bool) -> Result<World> {
    Ok(scene(particles, steps, ledger)?.build()?.world)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_are_the_peers_bit_for_bit() {
        assert_eq!(columns().len(), 233);
        let ours = positions(1, 21);
        let path = crate::reference::reference_dir().join("settle_cylinder/positions_N4893_seed1.csv");
        let text = std::fs::read_to_string(path).unwrap();
        let stored: Vec<[f64; 4]> = text
            .lines()
            .skip(1)
            .filter(|l| !l.is_empty())
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
                [v[0], v[1], v[2], v[3]]
            })
            .collect();
        assert_eq!(ours.len(), 4893);
        assert_eq!(ours, stored);
        assert_eq!(layers_for(20000), 86);
    }
}
