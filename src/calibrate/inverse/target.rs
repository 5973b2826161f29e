//! The target of an inverse calibration: a sand's compression curve.
//!
//! Either a CSV file with columns `p_pa,e` and optionally `e_sd` (the
//! measurement's standard deviation), or a JSON file `{"e0", "h_s_pa",
//! "n"}` whose Bauer curve e = e0 exp(−(3p/h_s)^n) is taken at the
//! experiment's pressure levels. Every target pressure must lie within the
//! experiment's compression range: the simulator's curve is interpolated
//! there (in ln p, between its levels), never extrapolated.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::calibrate::experiment::Experiment;
use crate::calibrate::oedometer::log_schedule;
use crate::error::{Error, Result};
use crate::fit::{bauer_void_ratio, read_curve_csv};

/// A checked target curve, in increasing pressure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Mean pressure, Pa.
    pub p_pa: Vec<f64>,
    /// Void ratio.
    pub e: Vec<f64>,
    /// Standard deviation of each e, if the target gives one.
    pub e_sd: Option<Vec<f64>>,
    /// Bauer's parameters, when the target was given as (e0, h_s, n).
    pub bauer: Option<BauerTarget>,
    /// The file's name, for the report.
    pub file: String,
}

/// A target given by Bauer's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BauerTarget {
    pub e0: f64,
    pub h_s_pa: f64,
    pub n: f64,
}

impl Target {
    /// Reads and checks a target for an experiment with `free` searched
    /// parameters; errors name the field and value.
    pub fn load(path: &Path, exp: &Experiment, free: usize) -> Result<Target> {
        let file = path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_else(|| path.display().to_string());
        let is_json = path.extension().is_some_and(|x| x.eq_ignore_ascii_case("json"));
        let c = &exp.compression;
        let target = if is_json {
            let text = std::fs::read_to_string(path).map_err(|e| Error::unreadable("--target", path, e))?;
            let b: BauerTarget = serde_json::from_str(&text).map_err(|e| {
                Error::input(
                    format!("{file}"),
                    "(as written)",
                    format!("a Bauer target is {{\"e0\": …, \"h_s_pa\": …, \"n\": …}}: {e}"),
                )
            })?;
            for (name, v) in [("e0", b.e0), ("h_s_pa", b.h_s_pa), ("n", b.n)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::input(format!("{file} {name}"), v, "must be finite and > 0"));
                }
            }
            let p = log_schedule(c.p_min_pa, c.p_max_pa, c.levels);
            let e = p.iter().map(|&p| bauer_void_ratio(p, b.e0, b.h_s_pa, b.n)).collect();
            Target {
                p_pa: p,
                e,
                e_sd: None,
                bauer: Some(b),
                file,
            }
        } else {
            let csv = read_curve_csv(path).map_err(|e| match e {
                Error::Input { field, value, reason } if field == "CURVE" => Error::Input {
                    field: "--target".into(),
                    value,
                    reason,
                },
                other => other,
            })?;
            let cell = |col: &str, i: usize| format!("{file} line {} column {col}", csv.lines[i]);
            for (i, &p) in csv.p_pa.iter().enumerate() {
                if !(p.is_finite() && p > 0.0) {
                    return Err(Error::input(
                        cell("p_pa", i),
                        p,
                        "the mean pressure must be finite and > 0 in Pa (compression positive)",
                    ));
                }
                let (lo, hi) = (c.p_min_pa * (1.0 - 1e-9), c.p_max_pa * (1.0 + 1e-9));
                if p < lo || p > hi {
                    return Err(Error::input(
                        cell("p_pa", i),
                        p,
                        format!(
                            "outside the experiment's compression range {:e}–{:e} Pa (compression.p_min_pa, p_max_pa); the simulated curve is not extrapolated",
                            c.p_min_pa, c.p_max_pa
                        ),
                    ));
                }
                if let Some(j) = csv.p_pa[..i].iter().position(|&q| q == p) {
                    return Err(Error::input(
                        cell("p_pa", i),
                        p,
                        format!(
                            "repeats line {}'s pressure; give one void ratio per pressure (their mean, with e_sd)",
                            csv.lines[j]
                        ),
                    ));
                }
            }
            for (i, &e) in csv.e.iter().enumerate() {
                if !(e.is_finite() && e > 0.0) {
                    return Err(Error::input(cell("e", i), e, "the void ratio must be finite and > 0"));
                }
            }
            if let Some(sd) = &csv.e_sd {
                for (i, &s) in sd.iter().enumerate() {
                    if !(s.is_finite() && s >= 0.0) {
                        return Err(Error::input(
                            cell("e_sd", i),
                            s,
                            "a standard deviation must be finite and >= 0",
                        ));
                    }
                }
            }
            let mut order: Vec<usize> = (0..csv.p_pa.len()).collect();
            order.sort_by(|&a, &b| csv.p_pa[a].total_cmp(&csv.p_pa[b]));
            Target {
                p_pa: order.iter().map(|&i| csv.p_pa[i]).collect(),
                e: order.iter().map(|&i| csv.e[i]).collect(),
                e_sd: csv.e_sd.as_ref().map(|sd| order.iter().map(|&i| sd[i]).collect()),
                bauer: None,
                file,
            }
        };
        if target.p_pa.len() < free.max(2) {
            return Err(Error::input(
                format!("{} (--target)", target.file),
                format!("{} points", target.p_pa.len()),
                format!(
                    "fewer points than the {free} searched parameters (and at least 2 are needed); give more of the curve or hold parameters fixed"
                ),
            ));
        }
        Ok(target)
    }

    /// The mean variance of the target's own e, 0 without `e_sd`.
    pub fn mean_variance(&self) -> f64 {
        self.e_sd
            .as_ref()
            .map_or(0.0, |sd| sd.iter().map(|s| s * s).sum::<f64>() / sd.len() as f64)
    }
}

/// Linear interpolation in ln p of a curve given at increasing `levels`
/// (Pa), at pressure `p` within them; `None` outside.
pub fn interpolate(levels: &[f64], values: &[f64], p: f64) -> Option<f64> {
    let k = level_bracket(levels, p)?;
    if k + 1 == levels.len() {
        return Some(values[k]);
    }
    let w = (p / levels[k]).ln() / (levels[k + 1] / levels[k]).ln();
    // At a level itself only that level's value is read (its neighbour may
    // be unknown, NaN).
    if w <= 1e-9 {
        return Some(values[k]);
    }
    Some(values[k] * (1.0 - w) + values[k + 1] * w)
}

/// The index k of the level at or below p such that p ∈ [levels[k],
/// levels[k+1]] (the last level if p equals it, to rounding), `None`
/// outside the levels.
pub fn level_bracket(levels: &[f64], p: f64) -> Option<usize> {
    let n = levels.len();
    let tol = 1e-9;
    if n == 0 || p < levels[0] * (1.0 - tol) || p > levels[n - 1] * (1.0 + tol) {
        return None;
    }
    if p >= levels[n - 1] * (1.0 - tol) {
        return Some(n - 1);
    }
    Some((0..n - 1).rfind(|&k| levels[k] <= p * (1.0 + tol)).unwrap_or(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_in_ln_p_and_never_extrapolates() {
        let levels = [1e4, 1e5, 1e6];
        let e = [0.9, 0.8, 0.6];
        assert_eq!(interpolate(&levels, &e, 1e4), Some(0.9));
        assert_eq!(interpolate(&levels, &e, 1e6), Some(0.6));
        let mid = interpolate(&levels, &e, 10f64.powf(5.5)).unwrap();
        assert!((mid - 0.7).abs() < 1e-12);
        assert_eq!(interpolate(&levels, &[0.9, 0.8, f64::NAN], 1e5), Some(0.8));
        assert_eq!(interpolate(&levels, &e, 9e3), None);
        assert_eq!(interpolate(&levels, &e, 1.1e6), None);
    }
}
