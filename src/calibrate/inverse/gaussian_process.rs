//! Gaussian-process regression, the surrogate of the inverse calibration.
//!
//! Rasmussen, C. E. & Williams, C. K. I. (2006) *Gaussian Processes for
//! Machine Learning*, MIT Press: the predictive mean and variance by
//! Cholesky factorisation (Algorithm 2.1), the log marginal likelihood
//! (eq. 2.30) and the leave-one-out residuals (eqs. 5.10–5.12).
//!
//! Inputs are points of the unit cube (the search box, `search_box`). The
//! kernel is the squared exponential with one length per input (automatic
//! relevance determination) plus a white-noise term, which here is the
//! realisation noise of a packing (each simulation has its own seed):
//!
//! ```text
//! k(x, x') = σf² exp(−½ Σ_d ((x_d − x'_d)/ℓ_d)²) + σn² δ(x, x')
//! ```
//!
//! Several outputs (the void ratio at each pressure level) share the
//! hyperparameters (ℓ, σf², σn²), each standardised to zero mean and unit
//! variance over its own training values, and each with its own training
//! set (a record that was not at rest is no observation of e(p)). The
//! hyperparameters maximise the sum of the outputs' log marginal
//! likelihoods, by argmin's Nelder–Mead in log coordinates within bounds.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

use crate::error::{Error, Result};

/// Bounds of the hyperparameters, natural logarithms: lengths (unit-cube
/// units), signal and noise variance (standardised units).
const LN_LENGTH: (f64, f64) = (-3.5, 3.0);
const LN_SIGNAL: (f64, f64) = (-4.0, 4.0);
const LN_NOISE: (f64, f64) = (-12.0, 1.0);

/// Shared hyperparameters of the kernel.
#[derive(Debug, Clone, PartialEq)]
pub struct Hyper {
    /// ℓ_d, one per input, in unit-cube units.
    pub lengths: Vec<f64>,
    /// σf², the signal variance (standardised outputs).
    pub signal: f64,
    /// σn², the noise variance (standardised outputs).
    pub noise: f64,
}

impl Hyper {
    fn from_ln(theta: &[f64]) -> Hyper {
        let d = theta.len() - 2;
        Hyper {
            lengths: theta[..d].iter().map(|t| t.exp()).collect(),
            signal: theta[d].exp(),
            noise: theta[d + 1].exp(),
        }
    }

    fn kernel(&self, a: &[f64], b: &[f64]) -> f64 {
        let r2: f64 = a
            .iter()
            .zip(b)
            .zip(&self.lengths)
            .map(|((x, y), l)| ((x - y) / l).powi(2))
            .sum();
        self.signal * (-0.5 * r2).exp()
    }
}

/// One output's training data and factorisation.
#[derive(Debug, Clone)]
struct Output {
    /// Rows of the training inputs this output was observed at.
    rows: Vec<usize>,
    /// The observed values (own units).
    y: Vec<f64>,
    mean: f64,
    scale: f64,
    chol: Cholesky<f64, Dyn>,
    /// α = K⁻¹ y (standardised y).
    alpha: DVector<f64>,
}

/// A fitted multi-output Gaussian process.
#[derive(Debug, Clone)]
pub struct GaussianProcess {
    inputs: Vec<Vec<f64>>,
    pub hyper: Hyper,
    outputs: Vec<Output>,
}

/// A prediction of one output: the mean and the variance of the latent
/// function (the mean curve, without the realisation noise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    pub mean: f64,
    pub variance: f64,
}

/// Standardisation of a training column: (mean, scale), scale > 0.
fn standardise(y: &[f64]) -> (f64, f64) {
    let n = y.len() as f64;
    let mean = y.iter().sum::<f64>() / n;
    let var = y.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    // A column with no spread (or one value) keeps unit scale in its units
    // of 1e-6: the noise term then carries it.
    (mean, if var > 0.0 { var.sqrt() } else { 1e-6 })
}

/// The factorised kernel matrix of `rows` and the standardised targets.
fn factor(
    inputs: &[Vec<f64>],
    rows: &[usize],
    y: &[f64],
    hyper: &Hyper,
) -> Option<(Cholesky<f64, Dyn>, DVector<f64>, f64, f64)> {
    let n = rows.len();
    let (mean, scale) = standardise(y);
    let k = DMatrix::from_fn(n, n, |i, j| {
        hyper.kernel(&inputs[rows[i]], &inputs[rows[j]]) + if i == j { hyper.noise } else { 0.0 }
    });
    let chol = Cholesky::new(k)?;
    let ys = DVector::from_iterator(n, y.iter().map(|v| (v - mean) / scale));
    Some((chol, ys, mean, scale))
}

/// −Σ log marginal likelihoods (eq. 2.30) of every output, or `None` where
/// a kernel matrix is not positive definite.
fn negative_log_likelihood(inputs: &[Vec<f64>], columns: &[(Vec<usize>, Vec<f64>)], hyper: &Hyper) -> Option<f64> {
    let mut total = 0.0;
    for (rows, y) in columns {
        let (chol, ys, _, _) = factor(inputs, rows, y, hyper)?;
        let alpha = chol.solve(&ys);
        let log_det: f64 = chol.l_dirty().diagonal().iter().map(|d| d.ln()).sum::<f64>() * 2.0;
        total += 0.5 * ys.dot(&alpha) + 0.5 * log_det + 0.5 * rows.len() as f64 * (2.0 * std::f64::consts::PI).ln();
    }
    total.is_finite().then_some(total)
}

struct Likelihood<'a> {
    inputs: &'a [Vec<f64>],
    columns: &'a [(Vec<usize>, Vec<f64>)],
}

impl CostFunction for Likelihood<'_> {
    type Param = DVector<f64>;
    type Output = f64;

    fn cost(&self, theta: &DVector<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let theta = theta.as_slice();
        // Outside the bounds, or where K is singular: a finite penalty that
        // grows with the distance, so that the simplex walks back.
        let d = theta.len() - 2;
        let bound = |t: f64, (lo, hi): (f64, f64)| (lo - t).max(0.0) + (t - hi).max(0.0);
        let excess: f64 = theta[..d].iter().map(|&t| bound(t, LN_LENGTH)).sum::<f64>()
            + bound(theta[d], LN_SIGNAL)
            + bound(theta[d + 1], LN_NOISE);
        let clamped: Vec<f64> = theta
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                let (lo, hi) = if k < d {
                    LN_LENGTH
                } else if k == d {
                    LN_SIGNAL
                } else {
                    LN_NOISE
                };
                t.clamp(lo, hi)
            })
            .collect();
        let value = negative_log_likelihood(self.inputs, self.columns, &Hyper::from_ln(&clamped)).unwrap_or(1e12);
        Ok(value + 1e6 * excess)
    }
}

impl GaussianProcess {
    /// Fits the hyperparameters and factorises. `inputs` are unit-cube
    /// points; `columns[j]` holds output j's training rows and values.
    pub fn fit(inputs: Vec<Vec<f64>>, columns: Vec<(Vec<usize>, Vec<f64>)>) -> Result<GaussianProcess> {
        let d = inputs.first().map_or(0, |x| x.len());
        if d == 0 || columns.is_empty() {
            return Err(Error::Failed("a Gaussian process needs inputs and outputs".into()));
        }
        if let Some((j, _)) = columns.iter().enumerate().find(|(_, (rows, _))| rows.len() < 2) {
            return Err(Error::Failed(format!(
                "output {j} has fewer than 2 observations; a surrogate cannot be fitted"
            )));
        }
        let problem = Likelihood {
            inputs: &inputs,
            columns: &columns,
        };
        // Starts: lengths of 0.3 and of 1 box, noise at 10 % and 1 % of the
        // signal; the best end wins.
        let mut best: Option<(f64, Vec<f64>)> = None;
        for (ln_l, ln_noise) in [
            (0.3f64.ln(), 0.1f64.ln()),
            (0.0, 0.01f64.ln()),
            (0.3f64.ln(), 0.01f64.ln()),
        ] {
            let start = DVector::from_iterator(d + 2, std::iter::repeat_n(ln_l, d).chain([0.0, ln_noise]));
            let simplex: Vec<DVector<f64>> = std::iter::once(start.clone())
                .chain((0..d + 2).map(|k| {
                    let mut v = start.clone();
                    v[k] += 0.7;
                    v
                }))
                .collect();
            let solver = NelderMead::new(simplex)
                .with_sd_tolerance(1e-6)
                .map_err(|e| Error::Failed(e.to_string()))?;
            let res = Executor::new(
                Likelihood {
                    inputs: problem.inputs,
                    columns: problem.columns,
                },
                solver,
            )
            .configure(|s| s.max_iters(600))
            .timer(false)
            .run()
            .map_err(|e| Error::Failed(format!("surrogate hyperparameters: {e}")))?;
            let state = res.state();
            if let Some(p) = state.get_best_param() {
                let c = state.get_best_cost();
                if best.as_ref().is_none_or(|(bc, _)| c < *bc) {
                    best = Some((c, p.iter().copied().collect::<Vec<f64>>()));
                }
            }
        }
        let (_, theta) = best.ok_or_else(|| Error::Failed("surrogate hyperparameters: no estimate".into()))?;
        let d2 = theta.len() - 2;
        let clamped: Vec<f64> = theta
            .iter()
            .enumerate()
            .map(|(k, &t)| match k {
                k if k < d2 => t.clamp(LN_LENGTH.0, LN_LENGTH.1),
                k if k == d2 => t.clamp(LN_SIGNAL.0, LN_SIGNAL.1),
                _ => t.clamp(LN_NOISE.0, LN_NOISE.1),
            })
            .collect();
        Self::with_hyper(inputs, columns, Hyper::from_ln(&clamped))
    }

    /// Factorises with given hyperparameters (no fit).
    pub fn with_hyper(
        inputs: Vec<Vec<f64>>,
        columns: Vec<(Vec<usize>, Vec<f64>)>,
        hyper: Hyper,
    ) -> Result<GaussianProcess> {
        let mut outputs = Vec::with_capacity(columns.len());
        for (j, (rows, y)) in columns.into_iter().enumerate() {
            let (chol, ys, mean, scale) = factor(&inputs, &rows, &y, &hyper).ok_or_else(|| {
                Error::Failed(format!(
                    "surrogate: the kernel matrix of output {j} is not positive definite"
                ))
            })?;
            let alpha = chol.solve(&ys);
            outputs.push(Output {
                rows,
                y,
                mean,
                scale,
                chol,
                alpha,
            });
        }
        Ok(GaussianProcess { inputs, hyper, outputs })
    }

    /// The process with one more observation of every output at `x`, equal
    /// to its own prediction there (the "kriging believer" of a batch
    /// design: the mean is unchanged, the variance near x falls as if it had
    /// been simulated). Hyperparameters are kept.
    pub fn with_believed(&self, x: &[f64]) -> Result<GaussianProcess> {
        let predicted = self.predict(x);
        let row = self.inputs.len();
        let mut inputs = self.inputs.clone();
        inputs.push(x.to_vec());
        let columns = self
            .outputs
            .iter()
            .zip(&predicted)
            .map(|(o, p)| {
                let mut rows = o.rows.clone();
                let mut y = o.y.clone();
                rows.push(row);
                y.push(p.mean);
                (rows, y)
            })
            .collect();
        Self::with_hyper(inputs, columns, self.hyper.clone())
    }

    /// Number of outputs.
    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Predicts every output at `x` (a unit-cube point).
    pub fn predict(&self, x: &[f64]) -> Vec<Prediction> {
        self.outputs
            .iter()
            .map(|o| {
                let k = DVector::from_iterator(
                    o.rows.len(),
                    o.rows.iter().map(|&r| self.hyper.kernel(x, &self.inputs[r])),
                );
                let mean = k.dot(&o.alpha);
                let v = o
                    .chol
                    .l_dirty()
                    .solve_lower_triangular(&k)
                    .unwrap_or_else(|| DVector::zeros(k.len()));
                let var = (self.hyper.signal - v.norm_squared()).max(0.0);
                Prediction {
                    mean: o.mean + o.scale * mean,
                    variance: o.scale * o.scale * var,
                }
            })
            .collect()
    }

    /// The noise standard deviation of each output in its own units (the
    /// realisation scatter the surrogate attributes to the data).
    pub fn noise_sd(&self) -> Vec<f64> {
        self.outputs.iter().map(|o| o.scale * self.hyper.noise.sqrt()).collect()
    }

    /// Leave-one-out residuals y_i − μ_{−i} of each output, in its units
    /// (R&W eq. 5.12: α_i / [K⁻¹]_ii).
    pub fn leave_one_out(&self) -> Vec<Vec<f64>> {
        self.outputs
            .iter()
            .map(|o| {
                let inv = o.chol.inverse();
                (0..o.rows.len()).map(|i| o.scale * o.alpha[i] / inv[(i, i)]).collect()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth function of two inputs plus known noise: the fitted process
    /// predicts it at new points within a few noise standard deviations,
    /// estimates the noise, and its variance shrinks at the data.
    #[test]
    fn recovers_a_smooth_function_and_its_noise() {
        let mut rng = crate::rng::SplitMix64::new(7);
        let f = |x: &[f64]| 0.8 - 0.2 * x[0] + 0.05 * (3.0 * x[1]).sin();
        let sd = 0.004;
        let inputs: Vec<Vec<f64>> = (0..40).map(|_| vec![rng.uniform(), rng.uniform()]).collect();
        let y: Vec<f64> = inputs.iter().map(|x| f(x) + sd * rng.normal()).collect();
        let gp = GaussianProcess::fit(inputs.clone(), vec![((0..40).collect(), y)]).unwrap();
        let noise = gp.noise_sd()[0];
        assert!(noise > 0.5 * sd && noise < 2.0 * sd, "noise sd {noise:e}, true {sd:e}");
        let mut worst: f64 = 0.0;
        for _ in 0..50 {
            let x = [0.1 + 0.8 * rng.uniform(), 0.1 + 0.8 * rng.uniform()];
            let p = gp.predict(&x)[0];
            worst = worst.max((p.mean - f(&x)).abs());
        }
        assert!(worst < 3.0 * sd, "worst prediction error {worst:e}");
        // The latent variance is small at the data and grows away from it.
        let at = gp.predict(&inputs[0])[0].variance;
        let far = gp.predict(&[3.0, 3.0])[0].variance;
        assert!(at < sd * sd && far > 100.0 * at, "variance at data {at:e}, far {far:e}");
        // Leave-one-out residuals are of the size of the noise.
        let loo = &gp.leave_one_out()[0];
        let rms = (loo.iter().map(|r| r * r).sum::<f64>() / loo.len() as f64).sqrt();
        assert!(rms < 3.0 * sd, "leave-one-out rms {rms:e}");
    }

    /// The length of an input the output does not depend on grows to its
    /// bound: the process says the input is irrelevant.
    #[test]
    fn an_irrelevant_input_gets_a_long_length() {
        let mut rng = crate::rng::SplitMix64::new(3);
        let inputs: Vec<Vec<f64>> = (0..30).map(|_| vec![rng.uniform(), rng.uniform()]).collect();
        let y: Vec<f64> = inputs.iter().map(|x| x[0] * x[0] + 0.001 * rng.normal()).collect();
        let gp = GaussianProcess::fit(inputs, vec![((0..30).collect(), y)]).unwrap();
        assert!(
            gp.hyper.lengths[1] > 5.0 * gp.hyper.lengths[0],
            "lengths {:?}",
            gp.hyper.lengths
        );
    }
}
