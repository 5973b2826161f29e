//! Searching the surrogate: its optimum, the next simulations, and the
//! region that fits as well as the optimum.
//!
//! - **Optimum.** argmin's Nelder–Mead minimises S(x) (`misfit`) in the unit
//!   cube (a quadratic penalty outside it), from the best points of a
//!   Halton scan and of the simulations.
//! - **Next simulations** (sequential design). The lower confidence bound
//!   √S(x) − 2√U(x) is minimised over the scan and the optimum: small where
//!   the curve may fit, smaller where the surrogate is unsure. A batch of b
//!   is chosen one at a time, the surrogate believing its own prediction at
//!   each chosen point (Ginsbourger et al. 2010's kriging believer), so that
//!   the batch spreads over the uncertain part of the low-misfit region.
//! - **Region that fits equally well.** A point fits as well as the optimum
//!   if S(x) − 4 U(x) ≤ S(x*) + 4 σ², σ² the realisation noise plus the
//!   target's own variance: a curve two noise deviations from the optimum's
//!   cannot be told from it by one packing, and two of the surrogate's own
//!   deviations are what it cannot rule out. A packing's noise is nearly
//!   the same at every pressure (a looser packing is looser throughout), so
//!   the curve counts as one observation of it, not one per pressure. Each parameter's interval is that
//!   region's extent along it, scanned on a Halton cover and extended along
//!   the parameter from the extreme points by bisection.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::misfit::{CurveSurrogate, Predicted};
use super::search_box::halton;
use crate::error::Result;

struct OnSurrogate<'a>(&'a CurveSurrogate);

impl CostFunction for OnSurrogate<'_> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, x: &DVector<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let inside: Vec<f64> = x.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        let outside: f64 = x.iter().zip(&inside).map(|(a, b)| (a - b).powi(2)).sum();
        Ok(self.0.predict(&inside).squared_misfit + outside)
    }
}

/// The scan on which the surrogate is searched: a Halton cover of the cube.
pub fn scan(d: usize) -> Vec<Vec<f64>> {
    halton(if d <= 2 { 4096 } else { 16384 }, d)
}

/// The surrogate's minimum of S over the cube: (x*, S(x*)).
pub fn minimise(s: &CurveSurrogate, cover: &[Vec<f64>], simulated: &[Vec<f64>]) -> (Vec<f64>, f64) {
    let d = cover.first().map_or(0, |x| x.len());
    let mut ranked: Vec<(f64, &Vec<f64>)> = cover
        .iter()
        .chain(simulated)
        .map(|x| (s.predict(x).squared_misfit, x))
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut best = (ranked[0].1.clone(), ranked[0].0);
    for (_, start) in ranked.iter().take(4) {
        let x0 = DVector::from_column_slice(start);
        let simplex: Vec<DVector<f64>> = std::iter::once(x0.clone())
            .chain((0..d).map(|k| {
                let mut v = x0.clone();
                v[k] += if v[k] > 0.5 { -0.05 } else { 0.05 };
                v
            }))
            .collect();
        let Ok(solver) = NelderMead::new(simplex).with_sd_tolerance(1e-12) else {
            continue;
        };
        let Ok(res) = Executor::new(OnSurrogate(s), solver)
            .configure(|st| st.max_iters(300))
            .timer(false)
            .run()
        else {
            continue;
        };
        if let Some(p) = res.state().get_best_param() {
            let x: Vec<f64> = p.iter().map(|v| v.clamp(0.0, 1.0)).collect();
            let c = s.predict(&x).squared_misfit;
            if c < best.1 {
                best = (x, c);
            }
        }
    }
    best
}

/// The lower confidence bound √S − 2√U.
fn lower_bound(p: &Predicted) -> f64 {
    p.squared_misfit.sqrt() - 2.0 * p.uncertainty.sqrt()
}

/// Candidates closer than this (unit coordinates) to a simulation that
/// taught nothing (failed, or never at rest) are not proposed: the
/// surrogate knows nothing there and would keep asking.
const AVOID_RADIUS: f64 = 0.05;

/// The next `count` simulations of the sequential design, away from the
/// `failed` simulations' points.
pub fn acquire(
    s: &CurveSurrogate,
    cover: &[Vec<f64>],
    optimum: &[f64],
    count: usize,
    failed: &[Vec<f64>],
) -> Result<Vec<Vec<f64>>> {
    let allowed = |x: &[f64]| failed.iter().all(|f| super::search_box::distance(f, x) >= AVOID_RADIUS);
    let mut believed = s.clone();
    let mut chosen = Vec::with_capacity(count);
    // A coarser cover is enough to place the batch; the optimum is always a
    // candidate.
    let step = (cover.len() / 2048).max(1);
    for _ in 0..count {
        let best = std::iter::once(optimum)
            .chain(cover.iter().step_by(step).map(|x| x.as_slice()))
            .filter(|x| allowed(x))
            .map(|x| (lower_bound(&believed.predict(x)), x))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, x)| x.to_vec())
            .unwrap_or_else(|| optimum.to_vec());
        believed = believed.with_believed(&best)?;
        chosen.push(best);
    }
    Ok(chosen)
}

/// S(x) less four times U(x): the squared misfit the surrogate cannot rule
/// out at two of its standard deviations (the surrogate's variance and the
/// misfit's add as independent errors do).
pub fn optimistic_squared_misfit(p: &Predicted) -> f64 {
    p.squared_misfit - 4.0 * p.uncertainty
}

/// The region that fits as well as the optimum.
pub struct Region {
    /// Each unit coordinate's extent [lo, hi] over the region.
    pub extent: Vec<(f64, f64)>,
    /// The threshold on the optimistic squared misfit.
    pub threshold: f64,
    /// Points of the cover inside the region.
    pub points: usize,
    /// The region's longest principal axis (unit coordinates) and its
    /// standard deviation, and the shortest's standard deviation.
    pub axis: Option<(Vec<f64>, f64, f64)>,
}

/// The region where the optimistic squared misfit is at most `threshold`.
pub fn region(s: &CurveSurrogate, cover: &[Vec<f64>], optimum: &[f64], threshold: f64) -> Region {
    let d = optimum.len();
    let fits = |x: &[f64]| optimistic_squared_misfit(&s.predict(x)) <= threshold;
    let inside: Vec<&Vec<f64>> = cover.iter().filter(|x| fits(x)).collect();
    let mut extent: Vec<(f64, f64)> = optimum.iter().map(|&u| (u, u)).collect();
    // The extreme points along each coordinate, then bisection outwards.
    for k in 0..d {
        let opt = optimum.to_vec();
        let candidates = || inside.iter().copied().chain(std::iter::once(&opt));
        let lowest = candidates()
            .min_by(|a, b| a[k].total_cmp(&b[k]))
            .unwrap_or(&opt)
            .clone();
        let highest = candidates()
            .max_by(|a, b| a[k].total_cmp(&b[k]))
            .unwrap_or(&opt)
            .clone();
        let edge = |from: &Vec<f64>, towards: f64| {
            // Largest move along k from `from` that still fits.
            let at = |t: f64| {
                let mut x = from.clone();
                x[k] = from[k] + t * (towards - from[k]);
                x
            };
            if fits(&at(1.0)) {
                return towards;
            }
            let (mut a, mut b) = (0.0, 1.0);
            for _ in 0..20 {
                let m = 0.5 * (a + b);
                if fits(&at(m)) {
                    a = m;
                } else {
                    b = m;
                }
            }
            at(a)[k]
        };
        extent[k] = (edge(&lowest, 0.0).min(optimum[k]), edge(&highest, 1.0).max(optimum[k]));
    }
    let axis = (inside.len() > d + 1).then(|| {
        let n = inside.len() as f64;
        let mean: Vec<f64> = (0..d).map(|k| inside.iter().map(|x| x[k]).sum::<f64>() / n).collect();
        let cov = DMatrix::from_fn(d, d, |i, j| {
            inside.iter().map(|x| (x[i] - mean[i]) * (x[j] - mean[j])).sum::<f64>() / n
        });
        let eig = SymmetricEigen::new(cov);
        let (imax, imin) = (eig.eigenvalues.imax(), eig.eigenvalues.imin());
        let v: Vec<f64> = eig.eigenvectors.column(imax).iter().copied().collect();
        (
            v,
            eig.eigenvalues[imax].max(0.0).sqrt(),
            eig.eigenvalues[imin].max(0.0).sqrt(),
        )
    });
    Region {
        extent,
        threshold,
        points: inside.len(),
        axis,
    }
}
