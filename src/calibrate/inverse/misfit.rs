//! The misfit between a simulated compression curve and the target, and the
//! surrogate of the curve over the search box.
//!
//! A simulation's curve is its records at the experiment's levels; only a
//! record at rest (`quasi_static`) is a point of e(p). The target is
//! compared at its own pressures, the simulated curve interpolated there in
//! ln p between the two levels around each (`target::interpolate`). A
//! target pressure is compared only if both its levels are at rest in at
//! least half of the initial simulations; the others are named in the
//! outputs, never silently fitted.
//!
//! The misfit is the root mean square, over the compared pressures, of
//! e_sim − e_target (in e). The surrogate predicts e at each needed level by
//! a Gaussian process (`gaussian_process`), so that at any point x of the box
//!
//! ```text
//! S(x) = mean_i (μ_i(x) − e_i)²      predicted squared misfit of the mean curve
//! U(x) = mean_i σ_i²(x)              its uncertainty (latent variance)
//! ```
//!
//! with μ_i, σ_i² interpolated from the levels' predictions.

use super::gaussian_process::GaussianProcess;
use super::target::{interpolate, level_bracket, Target};
use crate::calibrate::experiment::VoidRatio;
use crate::calibrate::sweep::PointResult;
use crate::error::{Error, Result};

/// Which target pressures are compared, and how each reads the levels.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The experiment's level targets, Pa.
    pub levels: Vec<f64>,
    /// Indices into the target of the compared pressures.
    pub compared: Vec<usize>,
    /// Indices into the target of the pressures left out (their levels are
    /// not at rest often enough).
    pub dropped: Vec<usize>,
    /// The levels the compared pressures need, increasing.
    pub needed: Vec<usize>,
    /// Which void ratio is compared.
    pub void_ratio: VoidRatio,
}

/// The levels (indices) a pressure p needs: its bracket, one or two levels.
fn levels_for(levels: &[f64], p: f64) -> Vec<usize> {
    match level_bracket(levels, p) {
        Some(k) if k + 1 < levels.len() && p > levels[k] * (1.0 + 1e-9) => vec![k, k + 1],
        Some(k) => vec![k],
        None => vec![],
    }
}

/// A simulation's void ratio at each level (the interior one, ≥ 2 d from
/// every wall, or the global one), `None` where its record is not at rest.
pub fn level_values(r: &PointResult, levels: &[f64], void_ratio: VoidRatio) -> Vec<Option<f64>> {
    levels
        .iter()
        .map(|&p| {
            r.curve
                .iter()
                .find(|c| (c.target_pa / p - 1.0).abs() < 1e-9)
                .filter(|c| c.quasi_static)
                .and_then(|c| match void_ratio {
                    VoidRatio::Global => Some(c.e),
                    VoidRatio::Interior => c.e_interior,
                })
                .filter(|e| e.is_finite())
        })
        .collect()
}

impl Comparison {
    /// Chooses the compared pressures from the initial simulations.
    pub fn choose(target: &Target, levels: &[f64], sims: &[&PointResult], void_ratio: VoidRatio) -> Result<Comparison> {
        if void_ratio == VoidRatio::Interior && sims.iter().all(|r| r.curve.iter().all(|c| c.e_interior.is_none())) {
            return Err(Error::input(
                "inverse.void_ratio",
                "interior",
                "no simulation has an interior region (2 d from every wall) in its container; compare the global void ratio (\"global\") or widen the container",
            ));
        }
        let level_values = |r: &PointResult, levels: &[f64]| level_values(r, levels, void_ratio);
        let at_rest: Vec<usize> = (0..levels.len())
            .map(|k| sims.iter().filter(|r| level_values(r, levels)[k].is_some()).count())
            .collect();
        let often = |k: usize| 2 * at_rest[k] >= sims.len() && at_rest[k] >= 2;
        let (mut compared, mut dropped) = (Vec::new(), Vec::new());
        for (i, &p) in target.p_pa.iter().enumerate() {
            let need = levels_for(levels, p);
            if !need.is_empty() && need.iter().all(|&k| often(k)) {
                compared.push(i);
            } else {
                dropped.push(i);
            }
        }
        let mut needed: Vec<usize> = compared
            .iter()
            .flat_map(|&i| levels_for(levels, target.p_pa[i]))
            .collect();
        needed.sort();
        needed.dedup();
        if compared.len() < 2 {
            let rest: Vec<String> = levels
                .iter()
                .zip(&at_rest)
                .map(|(p, n)| format!("{p:.3e} Pa: {n}"))
                .collect();
            return Err(Error::Failed(format!(
                "only {} of the target's {} pressures have simulated records at rest in at least half of the {} initial simulations (records at rest by level: {}); raise compression.level_time_bound or give the target where the compression comes to rest",
                compared.len(),
                target.p_pa.len(),
                sims.len(),
                rest.join(", ")
            )));
        }
        Ok(Comparison {
            levels: levels.to_vec(),
            compared,
            dropped,
            needed,
            void_ratio,
        })
    }

    /// The simulated curve at the compared pressures, `None` at a pressure
    /// whose records are not both at rest.
    pub fn curve(&self, target: &Target, r: &PointResult) -> Vec<Option<f64>> {
        let v = level_values(r, &self.levels, self.void_ratio);
        let vals: Vec<f64> = v.iter().map(|x| x.unwrap_or(f64::NAN)).collect();
        self.compared
            .iter()
            .map(|&i| {
                let p = target.p_pa[i];
                let need = levels_for(&self.levels, p);
                need.iter()
                    .all(|&k| v[k].is_some())
                    .then(|| interpolate(&self.levels, &vals, p))
                    .flatten()
            })
            .collect()
    }

    /// The compared target values.
    pub fn target_values(&self, target: &Target) -> Vec<f64> {
        self.compared.iter().map(|&i| target.e[i]).collect()
    }

    /// The compared pressures, Pa.
    pub fn pressures(&self, target: &Target) -> Vec<f64> {
        self.compared.iter().map(|&i| target.p_pa[i]).collect()
    }
}

/// Root mean square of a − b over the pressures where a is known; `None`
/// where it is known nowhere.
pub fn rmse(a: &[Option<f64>], b: &[f64]) -> Option<f64> {
    let d: Vec<f64> = a
        .iter()
        .zip(b)
        .filter_map(|(x, y)| x.map(|x| (x - y).powi(2)))
        .collect();
    (!d.is_empty()).then(|| (d.iter().sum::<f64>() / d.len() as f64).sqrt())
}

/// The mean of several partial curves, pressure by pressure.
pub fn mean_curve(curves: &[Vec<Option<f64>>], len: usize) -> Vec<Option<f64>> {
    (0..len)
        .map(|i| {
            let v: Vec<f64> = curves.iter().filter_map(|c| c[i]).collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        })
        .collect()
}

/// The surrogate of the curve over the box.
#[derive(Debug, Clone)]
pub struct CurveSurrogate {
    pub gp: GaussianProcess,
    /// The level index of each of the process's outputs.
    pub outputs: Vec<usize>,
    /// The compared target values.
    target: Vec<f64>,
    /// For each compared pressure: (output of its lower level, weight of the
    /// upper one, output of the upper level).
    weights: Vec<(usize, f64, usize)>,
}

/// What the surrogate says at a point.
#[derive(Debug, Clone, PartialEq)]
pub struct Predicted {
    /// The mean curve at the compared pressures.
    pub curve: Vec<f64>,
    /// Its latent standard deviation there.
    pub sd: Vec<f64>,
    /// S(x): the mean squared misfit of the mean curve.
    pub squared_misfit: f64,
    /// U(x): the mean latent variance.
    pub uncertainty: f64,
}

impl CurveSurrogate {
    /// Fits the surrogate to simulations at unit-cube points.
    pub fn fit(
        cmp: &Comparison,
        target: &Target,
        sims: &[(Vec<f64>, &PointResult)],
        hyper: Option<super::gaussian_process::Hyper>,
    ) -> Result<CurveSurrogate> {
        let inputs: Vec<Vec<f64>> = sims.iter().map(|(x, _)| x.clone()).collect();
        let values: Vec<Vec<Option<f64>>> = sims
            .iter()
            .map(|(_, r)| level_values(r, &cmp.levels, cmp.void_ratio))
            .collect();
        let columns: Vec<(Vec<usize>, Vec<f64>)> = cmp
            .needed
            .iter()
            .map(|&k| {
                let rows: Vec<usize> = (0..sims.len()).filter(|&s| values[s][k].is_some()).collect();
                let y = rows.iter().map(|&s| values[s][k].unwrap_or(f64::NAN)).collect();
                (rows, y)
            })
            .collect();
        let gp = match hyper {
            Some(h) => GaussianProcess::with_hyper(inputs, columns, h)?,
            None => GaussianProcess::fit(inputs, columns)?,
        };
        Ok(Self::around(gp, cmp, target))
    }

    /// A surrogate around an already fitted process (with the outputs of
    /// `cmp.needed`).
    pub fn around(gp: GaussianProcess, cmp: &Comparison, target: &Target) -> CurveSurrogate {
        let out = |k: usize| cmp.needed.iter().position(|&n| n == k).unwrap_or(0);
        let weights = cmp
            .compared
            .iter()
            .map(|&i| {
                let p = target.p_pa[i];
                let need = levels_for(&cmp.levels, p);
                match need.as_slice() {
                    [a, b] => {
                        let w = (p / cmp.levels[*a]).ln() / (cmp.levels[*b] / cmp.levels[*a]).ln();
                        (out(*a), w, out(*b))
                    }
                    [a] => (out(*a), 0.0, out(*a)),
                    _ => (0, 0.0, 0),
                }
            })
            .collect();
        CurveSurrogate {
            gp,
            outputs: cmp.needed.clone(),
            target: cmp.target_values(target),
            weights,
        }
    }

    /// The prediction at a unit-cube point.
    pub fn predict(&self, x: &[f64]) -> Predicted {
        let levels = self.gp.predict(x);
        let mut curve = Vec::with_capacity(self.weights.len());
        let mut sd = Vec::with_capacity(self.weights.len());
        for &(a, w, b) in &self.weights {
            curve.push((1.0 - w) * levels[a].mean + w * levels[b].mean);
            sd.push(((1.0 - w).powi(2) * levels[a].variance + w * w * levels[b].variance).sqrt());
        }
        let n = curve.len() as f64;
        let squared_misfit = curve
            .iter()
            .zip(&self.target)
            .map(|(c, t)| (c - t).powi(2))
            .sum::<f64>()
            / n;
        let uncertainty = sd.iter().map(|s| s * s).sum::<f64>() / n;
        Predicted {
            curve,
            sd,
            squared_misfit,
            uncertainty,
        }
    }

    /// The surrogate believing its own prediction at x (a batch design's
    /// pending simulation).
    pub fn with_believed(&self, x: &[f64]) -> Result<CurveSurrogate> {
        Ok(CurveSurrogate {
            gp: self.gp.with_believed(x)?,
            ..self.clone()
        })
    }

    /// Leave-one-out RMS error of the levels' predictions, in e.
    pub fn leave_one_out_rmse(&self) -> f64 {
        let r: Vec<f64> = self.gp.leave_one_out().into_iter().flatten().collect();
        (r.iter().map(|v| v * v).sum::<f64>() / r.len().max(1) as f64).sqrt()
    }
}
