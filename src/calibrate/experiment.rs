//! Calibration experiment files (`experiments/*.json` with
//! `"experiment": "calibration"`): the base scene of the packing, the
//! compression protocol, and the sweep design. Adding a sweep needs no Rust.

use std::collections::BTreeMap;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A calibration experiment.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Experiment {
    /// Format version; must be 1.
    pub version: u32,
    /// Must be "calibration".
    pub experiment: String,
    /// Short name, used in outputs.
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// The packing scene (§E5): container, grains, pour source, contact law
    /// at the base point. Its `time.duration` is ignored.
    pub base: serde_json::Value,
    pub compression: CompressionSpec,
    pub sweep: SweepSpec,
    /// The inverse calibration's budget and design (`calibrate --target`);
    /// its search box is `sweep.parameters`.
    #[serde(default)]
    pub inverse: InverseSpec,
}

/// Budget and design of the inverse calibration (`calibrate --target`).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct InverseSpec {
    /// Most simulations, the verification included. Default 60.
    #[serde(default = "default_simulations")]
    pub simulations: usize,
    /// Wall-time budget, s: no new batch starts that would end after it
    /// (the final verification excepted). Default 1800.
    #[serde(default = "default_wall_seconds")]
    pub wall_seconds: f64,
    /// Points of the initial Latin hypercube. Default: as many as fit the
    /// wall-time budget at the pace of the noise replicates (run first), 2
    /// to 5 per searched parameter.
    #[serde(default)]
    pub initial: Option<usize>,
    /// Seeds of the replicates at the box's centre (the realisation noise)
    /// and of the verification at the optimum. Default 3.
    #[serde(default = "default_replicates")]
    pub replicates: usize,
    /// Simulations added per step of the sequential design. Default 2 (a
    /// fixed number, so that the answer does not depend on the threads).
    #[serde(default = "default_batch")]
    pub batch: usize,
    /// Seed of the design and first seed of the packings. Default 1.
    #[serde(default = "default_design_seed")]
    pub seed: u64,
    /// The void ratio compared with the target: `interior` (at least 2 d
    /// from every wall: the material's, as a laboratory sample hundreds of
    /// grains across measures it; the default) or `global` (the whole
    /// cylinder's, wall layers included).
    #[serde(default)]
    pub void_ratio: VoidRatio,
}

/// Which void ratio an inverse calibration compares.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum VoidRatio {
    #[default]
    Interior,
    Global,
}

impl Default for InverseSpec {
    fn default() -> Self {
        InverseSpec {
            simulations: default_simulations(),
            wall_seconds: default_wall_seconds(),
            initial: None,
            replicates: default_replicates(),
            batch: default_batch(),
            seed: default_design_seed(),
            void_ratio: VoidRatio::default(),
        }
    }
}

fn default_simulations() -> usize {
    60
}
fn default_wall_seconds() -> f64 {
    1800.0
}
fn default_replicates() -> usize {
    3
}
fn default_batch() -> usize {
    2
}

/// The oedometric compression (§E6).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct CompressionSpec {
    /// Lowest recorded mean pressure, real Pa. Default 1e4.
    #[serde(default = "default_p_min")]
    pub p_min_pa: f64,
    /// Highest recorded mean pressure, real Pa. Default 1e7.
    #[serde(default = "default_p_max")]
    pub p_max_pa: f64,
    /// Number of log-spaced levels (≥ 12). Default 13.
    #[serde(default = "default_levels")]
    pub levels: usize,
    /// Young's modulus of the real grains the softened model stands for, Pa:
    /// stresses are scaled by s = E_real/E_model. Default: the model's own E (s = 1).
    #[serde(default)]
    pub real_youngs_modulus: Option<f64>,
    /// Inertial number of the loading between levels. Default 5e-4.
    #[serde(default = "default_inertial")]
    pub inertial_number: f64,
    /// Unbalanced-force ratio a level relaxes to before it is recorded. Default 1e-2.
    #[serde(default = "default_unbalanced")]
    pub unbalanced_force: f64,
    /// Longest simulated time for loading, and for relaxing, one level, s. Default 0.1.
    #[serde(default = "default_level_time")]
    pub max_time_per_level: f64,
    /// Samples of the interior void ratio at each level. Default 20000.
    #[serde(default = "default_samples")]
    pub interior_samples: usize,
    /// Relaxation time τ of the background drag on the grains' velocities
    /// during compression, s, the same at every stage (see
    /// `calibrate::oedometer::compress`). Default: none, τ follows
    /// `drag_inertial_times`.
    #[serde(default)]
    pub drag_time: Option<f64>,
    /// τ of the background drag in inertial times t_i = d √(ρ/p) at each
    /// stage's target pressure (model units), when `drag_time` is not set:
    /// the drag then carries the same share of p at every level for the
    /// same inertial number. Default `oedometer::DRAG_INERTIAL_TIMES`.
    #[serde(default = "default_drag_inertial_times")]
    pub drag_inertial_times: f64,
    /// A level's time budget in inertial times t_i = d √(ρ/p) at its target
    /// pressure (model units): a level gets max(`max_time_per_level`,
    /// `level_inertial_times` · t_i), so the low levels, where a grain needs
    /// longest to move, get as many inertial times to relax as the others
    /// allow. Default: none (every level gets `max_time_per_level`).
    #[serde(default)]
    pub level_inertial_times: Option<f64>,
    /// How the sample is prepared before the first level. Default
    /// `scaled_gravity`: poured at the compression's gravity g/s, so that
    /// its own weight stresses it to a fraction of the first level and the
    /// first level is reached by first (virgin) loading. `real_gravity`:
    /// poured at the scene's g, a sample prestressed by its own weight
    /// (about 55 kPa-real at the bottom of the default's 600 grains at
    /// s = 200), then unloaded to the first level.
    #[serde(default)]
    pub preparation: Preparation,
    /// Length of a record's window in inertial times d √(ρ/p) at the
    /// level's target: a record is quasi-static only if the window meets
    /// every criterion (`calibrate::oedometer::AtRest`). Default 2.
    #[serde(default = "default_window")]
    pub record_window_inertial_times: f64,
    /// A level holds past its budget until its record is at rest, up to this
    /// many budgets in all; a record taken at the bound is named in the
    /// report and in curves.csv (`bound_hit`). Default 10.
    #[serde(default = "default_level_bound")]
    pub level_time_bound: f64,
    /// Largest net drift of e over a record's window, as a fraction of the
    /// level's step in e (to the next level). Default 0.02.
    #[serde(default = "default_drift")]
    pub drift_fraction: f64,
}

/// How a calibration sample is prepared (§E6).
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Preparation {
    /// Poured at the compression's gravity g/s: virgin loading from the first level.
    #[default]
    ScaledGravity,
    /// Poured at the scene's gravity: prestressed by its own weight.
    RealGravity,
}

impl Preparation {
    /// The name an experiment file gives it.
    pub fn name(self) -> &'static str {
        match self {
            Preparation::ScaledGravity => "scaled_gravity",
            Preparation::RealGravity => "real_gravity",
        }
    }
}

fn default_drag_inertial_times() -> f64 {
    super::oedometer::DRAG_INERTIAL_TIMES
}
fn default_window() -> f64 {
    2.0
}
fn default_level_bound() -> f64 {
    10.0
}
fn default_drift() -> f64 {
    0.02
}

fn default_p_min() -> f64 {
    1e4
}
fn default_p_max() -> f64 {
    1e7
}
fn default_levels() -> usize {
    13
}
fn default_inertial() -> f64 {
    5e-4
}
fn default_unbalanced() -> f64 {
    1e-2
}
fn default_level_time() -> f64 {
    0.1
}
fn default_samples() -> usize {
    20000
}

/// Sweep design (§E8).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// `one_at_a_time` (each parameter through its levels, the others at
    /// the base), `full_factorial`, or `latin_hypercube`.
    pub design: Design,
    /// Levels of each swept contact parameter (`gamma_n`, `mu_k`, `mu_s`,
    /// `tan_theta_r`); for `latin_hypercube`, [min, max].
    pub parameters: BTreeMap<String, Vec<f64>>,
    /// Sample size of a Latin hypercube.
    #[serde(default)]
    pub samples: Option<usize>,
    /// Seeds of the replicates at the base point (one-at-a-time) or at every
    /// point (other designs). Default [1].
    #[serde(default = "default_seeds")]
    pub seeds: Vec<u64>,
    /// Replicate every point, not only the base point (one-at-a-time). Default false.
    #[serde(default)]
    pub replicate_all: bool,
    /// Seed of the Latin hypercube draw. Default 1.
    #[serde(default = "default_design_seed")]
    pub design_seed: u64,
    /// The points of a `points` design, each with its id, the four values
    /// of `gamma_n`, `mu_k`, `mu_s`, `tan_theta_r`, and its seed (the
    /// inverse calibration hands its batches to a cluster this way).
    #[serde(default)]
    pub points: Vec<Point>,
}

fn default_seeds() -> Vec<u64> {
    vec![1]
}
fn default_design_seed() -> u64 {
    1
}

/// Sweep designs.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, JsonSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Design {
    OneAtATime,
    FullFactorial,
    LatinHypercube,
    /// The points listed in `sweep.points`.
    Points,
}

/// The swept contact parameters, in table order.
pub const PARAMETERS: [&str; 4] = ["gamma_n", "mu_k", "mu_s", "tan_theta_r"];

/// One point of a sweep: its parameter values and seed.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Point {
    /// Stable identifier (index in the design, then seed).
    pub id: String,
    /// Values of `PARAMETERS`.
    pub values: [f64; 4],
    pub seed: u64,
    /// Whether this is the base point.
    #[serde(default)]
    pub base: bool,
}

impl Experiment {
    pub fn load(path: &std::path::Path) -> Result<Experiment> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable("EXPERIMENT", path, e))?;
        Self::from_json(&text)
    }

    pub fn from_json(text: &str) -> Result<Experiment> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let e: Experiment = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            Error::input(
                if path == "." { "experiment".to_string() } else { path },
                "(as written)",
                e.into_inner().to_string(),
            )
        })?;
        e.validate()?;
        Ok(e)
    }

    fn validate(&self) -> Result<()> {
        if self.version != 1 {
            return Err(Error::input(
                "version",
                self.version,
                "this granudem reads experiment version 1",
            ));
        }
        if self.experiment != "calibration" {
            return Err(Error::input("experiment", &self.experiment, "must be \"calibration\""));
        }
        let c = &self.compression;
        if !(c.p_min_pa > 0.0 && c.p_max_pa > c.p_min_pa && c.p_max_pa.is_finite()) {
            return Err(Error::input(
                "compression.p_max_pa",
                c.p_max_pa,
                format!("must exceed p_min_pa = {} > 0", c.p_min_pa),
            ));
        }
        if c.levels < 12 {
            return Err(Error::input(
                "compression.levels",
                c.levels,
                "at least 12 levels are needed to fit Bauer's law",
            ));
        }
        if let Some(e) = c.real_youngs_modulus {
            if !(e.is_finite() && e > 0.0) {
                return Err(Error::input(
                    "compression.real_youngs_modulus",
                    e,
                    "must be a positive modulus in Pa",
                ));
            }
        }
        for (k, v) in [
            ("inertial_number", c.inertial_number),
            ("unbalanced_force", c.unbalanced_force),
            ("max_time_per_level", c.max_time_per_level),
            ("record_window_inertial_times", c.record_window_inertial_times),
            ("drift_fraction", c.drift_fraction),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::input(format!("compression.{k}"), v, "must be > 0"));
            }
        }
        if !(c.level_time_bound.is_finite() && c.level_time_bound >= 1.0) {
            return Err(Error::input(
                "compression.level_time_bound",
                c.level_time_bound,
                "must be >= 1 (a multiple of the level's budget)",
            ));
        }
        if !(c.drag_inertial_times.is_finite() && c.drag_inertial_times > 0.0) {
            return Err(Error::input(
                "compression.drag_inertial_times",
                c.drag_inertial_times,
                "must be > 0 (inertial times d sqrt(rho/p))",
            ));
        }
        if let Some(t) = c.drag_time {
            if !(t.is_finite() && t > 0.0) {
                return Err(Error::input("compression.drag_time", t, "must be > 0 (seconds)"));
            }
        }
        if let Some(k) = c.level_inertial_times {
            if !(k.is_finite() && k > 0.0) {
                return Err(Error::input(
                    "compression.level_inertial_times",
                    k,
                    "must be > 0 (a number of inertial times d sqrt(rho/p))",
                ));
            }
        }
        let inv = &self.inverse;
        if inv.replicates < 3 {
            return Err(Error::input(
                "inverse.replicates",
                inv.replicates,
                "at least 3 seeds: they measure the realisation noise and verify the optimum",
            ));
        }
        if inv.batch == 0 {
            return Err(Error::input("inverse.batch", 0, "at least one simulation per step"));
        }
        if !(inv.wall_seconds.is_finite() && inv.wall_seconds > 0.0) {
            return Err(Error::input(
                "inverse.wall_seconds",
                inv.wall_seconds,
                "must be > 0 (seconds)",
            ));
        }
        if inv.initial.is_some_and(|n| n < 2) {
            return Err(Error::input(
                "inverse.initial",
                format!("{:?}", inv.initial),
                "the initial design needs at least 2 points",
            ));
        }
        if self.sweep.seeds.is_empty() {
            return Err(Error::input("sweep.seeds", "[]", "at least one seed"));
        }
        for (name, levels) in &self.sweep.parameters {
            if !PARAMETERS.contains(&name.as_str()) {
                return Err(Error::input(
                    format!("sweep.parameters.{name}"),
                    name,
                    format!("can sweep only {}", PARAMETERS.join(", ")),
                ));
            }
            if levels.is_empty() || levels.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                return Err(Error::input(
                    format!("sweep.parameters.{name}"),
                    format!("{levels:?}"),
                    "levels must be finite and >= 0",
                ));
            }
            if self.sweep.design == Design::LatinHypercube && (levels.len() != 2 || levels[1] <= levels[0]) {
                return Err(Error::input(
                    format!("sweep.parameters.{name}"),
                    format!("{levels:?}"),
                    "a Latin hypercube takes [min, max]",
                ));
            }
        }
        if self.sweep.design == Design::Points {
            if self.sweep.points.is_empty() {
                return Err(Error::input(
                    "sweep.points",
                    "[]",
                    "a `points` design lists at least one point",
                ));
            }
            for (k, p) in self.sweep.points.iter().enumerate() {
                if p.values.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                    return Err(Error::input(
                        format!("sweep.points[{k}].values"),
                        format!("{:?}", p.values),
                        "values must be finite and >= 0",
                    ));
                }
                if self.sweep.points[..k].iter().any(|q| q.id == p.id) {
                    return Err(Error::input(
                        format!("sweep.points[{k}].id"),
                        &p.id,
                        "ids must be distinct",
                    ));
                }
            }
        } else if !self.sweep.points.is_empty() {
            return Err(Error::input(
                "sweep.points",
                format!("{} points", self.sweep.points.len()),
                "only a `points` design lists its points",
            ));
        }
        if self.sweep.design == Design::LatinHypercube && !self.sweep.samples.is_some_and(|s| s >= 2) {
            return Err(Error::input(
                "sweep.samples",
                format!("{:?}", self.sweep.samples),
                "a Latin hypercube needs samples >= 2",
            ));
        }
        Ok(())
    }

    /// The base values of the swept parameters, from the base scene's contact.
    pub fn base_values(&self) -> Result<[f64; 4]> {
        let c = self
            .base
            .get("contact")
            .ok_or_else(|| Error::input("base.contact", "(missing)", "the base scene needs a contact law"))?;
        let mut v = [0.0; 4];
        for (k, name) in PARAMETERS.iter().enumerate() {
            v[k] = c.get(*name).and_then(|x| x.as_f64()).unwrap_or(0.0);
        }
        Ok(v)
    }

    /// All points of the design, in a fixed order.
    pub fn points(&self) -> Result<Vec<Point>> {
        let base = self.base_values()?;
        let sw = &self.sweep;
        let index = |name: &str| PARAMETERS.iter().position(|p| *p == name).unwrap();
        let mut designs: Vec<([f64; 4], bool)> = Vec::new();
        match sw.design {
            Design::OneAtATime => {
                designs.push((base, true));
                for (name, levels) in &sw.parameters {
                    for &x in levels {
                        let mut v = base;
                        v[index(name)] = x;
                        if !designs.iter().any(|(d, _)| *d == v) {
                            designs.push((v, false));
                        }
                    }
                }
            }
            Design::FullFactorial => {
                let mut all = vec![base];
                for (name, levels) in &sw.parameters {
                    let k = index(name);
                    all = all
                        .iter()
                        .flat_map(|v| {
                            levels.iter().map(move |&x| {
                                let mut w = *v;
                                w[k] = x;
                                w
                            })
                        })
                        .collect();
                }
                designs.extend(all.into_iter().map(|v| (v, v == base)));
            }
            Design::Points => {}
            Design::LatinHypercube => {
                let n = sw.samples.unwrap_or(2);
                let mut rng = crate::rng::SplitMix64::new(sw.design_seed);
                let mut columns: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
                for (name, range) in &sw.parameters {
                    let mut strata: Vec<usize> = (0..n).collect();
                    for i in (1..n).rev() {
                        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                        strata.swap(i, j);
                    }
                    let col = strata
                        .iter()
                        .map(|&s| range[0] + (range[1] - range[0]) * (s as f64 + rng.uniform()) / n as f64)
                        .collect();
                    columns.insert(index(name), col);
                }
                for s in 0..n {
                    let mut v = base;
                    for (k, col) in &columns {
                        v[*k] = col[s];
                    }
                    designs.push((v, false));
                }
            }
        }
        let mut points = Vec::new();
        if sw.design == Design::Points {
            points = sw.points.clone();
        }
        for (d, (values, is_base)) in designs.into_iter().enumerate() {
            let seeds: &[u64] = if is_base || sw.replicate_all || sw.design != Design::OneAtATime {
                &sw.seeds
            } else {
                &sw.seeds[..1]
            };
            for &seed in seeds {
                points.push(Point {
                    id: format!("p{d:03}-s{seed}"),
                    values,
                    seed,
                    base: is_base,
                });
            }
        }
        // μs ≥ μk is the law's own constraint: say which point breaks it.
        for p in &points {
            if p.values[2] < p.values[1] {
                return Err(Error::input(
                    "sweep.parameters",
                    format!("point {} with mu_k = {} and mu_s = {}", p.id, p.values[1], p.values[2]),
                    "every point needs mu_s >= mu_k; choose levels that respect it",
                ));
            }
        }
        Ok(points)
    }

    /// The base scene with a point's parameters and seed.
    pub fn scene_for(&self, point: &Point) -> serde_json::Value {
        let mut s = self.base.clone();
        for (k, name) in PARAMETERS.iter().enumerate() {
            s["contact"][*name] = point.values[k].into();
        }
        s["seed"] = point.seed.into();
        s
    }
}
