//! Bauer's compression law and its least-squares fit.
//!
//! ```text
//! e = e0 · exp(−(3p / h_s)^n)
//! ```
//!
//! Bauer, E. (1996) *Calibration of a comprehensive hypoplastic model for
//! granular materials*, Soils and Foundations 36(1):13–26; Gudehus, G. (1996)
//! *A comprehensive constitutive equation for granular materials*, Soils and
//! Foundations 36(1):1–12. 3p = −tr T is the trace of the (compressive)
//! stress, p the mean pressure in Pa; e0 is the void ratio at p → 0, h_s the
//! granular hardness (Pa), n the exponent.
//!
//! The fit minimises Σ (e_i − e(p_i))² over θ = (ln e0, ln h_s, ln n), which
//! keeps all three positive:
//!
//! 1. initial guess from the linearisation ln ln(e0/e) = n ln(3p) − n ln h_s,
//!    a weighted straight line for each of a ladder of e0 slightly above
//!    max e, keeping the one with the least residual in e;
//! 2. argmin's Nelder–Mead from there (the cost returns a finite penalty
//!    outside a wide box and wherever the model overflows, never NaN/inf);
//! 3. a Levenberg–Marquardt refinement with the analytic Jacobian, converged
//!    when the Bates–Watts relative offset (the share of the residual that
//!    the Jacobian can still explain) is below 1e-8 or the step is at
//!    rounding level.
//!
//! 95% intervals: with s² = SSR/(N − 3), cov θ = s²(JᵀJ)⁻¹, the interval on
//! each log-parameter is θ_k ± t_{0.975, N−3}·se_k, then exponentiated (so it
//! is asymmetric in e0, h_s, n and always positive).
//!
//! What the data identify. Over a pressure range where (3p/h_s)^n stays
//! small, h_s and n move together along one ridge of the misfit (their
//! correlation is near −1), so each fit also reports the linearised
//! correlation matrix of (e0, ln h_s, n) and quantities that a curve pins
//! down whatever the ridge: e at 100 kPa and the tangent compressibility
//! λ(p) = −de/d ln p = e n (3p/h_s)^n at 100 kPa and 1 MPa, each with its
//! standard error from the same covariance (delta method).

use argmin::core::{CostFunction, Executor, State, TerminationReason};
use argmin::solver::neldermead::NelderMead;
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;

use super::curve::{Curve, Source};
use super::student_t::student_t_quantile;
use crate::{Error, Result};

/// Fewest points [`fit_bauer`] accepts: 3 parameters and one degree of freedom.
pub const MIN_POINTS: usize = 4;

/// Bauer's law: e = e0 · exp(−(3p/h_s)^n), p the mean pressure in Pa.
#[inline]
pub fn bauer_void_ratio(p_pa: f64, e0: f64, h_s_pa: f64, n: f64) -> f64 {
    e0 * (-(3.0 * p_pa / h_s_pa).powf(n)).exp()
}

/// The result of [`fit_bauer`]. All numbers are finite; intervals that could
/// not be computed (fit not converged, singular Jacobian) are `None`.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct BauerFit {
    /// e0, void ratio at p → 0.
    pub e0: f64,
    /// h_s, granular hardness, Pa.
    pub h_s_pa: f64,
    /// n, exponent (dimensionless).
    pub n: f64,
    /// 95% interval of e0, (low, high).
    pub e0_ci95: Option<(f64, f64)>,
    /// 95% interval of h_s, Pa.
    #[serde(rename = "h_s_pa_ci95")]
    pub h_s_ci95: Option<(f64, f64)>,
    /// 95% interval of n.
    pub n_ci95: Option<(f64, f64)>,
    /// Root-mean-square residual in e, √(SSR/N).
    pub rmse: f64,
    /// Number of points fitted.
    pub points: usize,
    /// Whether the least-squares iteration converged (and no parameter sits
    /// on its search bound).
    pub converged: bool,
    /// How the fit ended, or why it failed.
    pub message: String,
    /// Standard error of e0 (linearised), if the covariance exists.
    pub e0_se: Option<f64>,
    /// Linearised correlation matrix of (e0, ln h_s, n), rows and columns
    /// in that order (the same as that of the log-parameters).
    pub correlation: Option<[[f64; 3]; 3]>,
    /// The fitted curve's void ratio at 100 kPa, with its standard error.
    pub e_100kpa: Identified,
    /// λ = −de/d ln p at 100 kPa, with its standard error.
    pub lambda_100kpa: Identified,
    /// λ = −de/d ln p at 1 MPa, with its standard error.
    pub lambda_1mpa: Identified,
}

/// A quantity derived from the fit, with its linearised standard error
/// (`None` where the covariance could not be computed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Identified {
    pub value: f64,
    pub se: Option<f64>,
}

/// Tangent compressibility of Bauer's law, λ(p) = −de/d ln p = e n (3p/h_s)^n.
#[inline]
pub fn compressibility(p_pa: f64, e0: f64, h_s_pa: f64, n: f64) -> f64 {
    let t = (3.0 * p_pa / h_s_pa).powf(n);
    e0 * (-t).exp() * n * t
}

/// e(p) and λ(p) at θ = (ln e0, ln h_s, ln n), each with the gradient of
/// its logarithm with respect to θ.
fn identified_gradients(theta: &Vector3<f64>, p_pa: f64) -> [(f64, Vector3<f64>); 2] {
    let x = (3.0 * p_pa).ln();
    let n = theta[2].exp();
    let u = x - theta[1];
    let t = (n * u).exp();
    let e = (theta[0] - t).exp();
    // ln e = θ0 − t, ∂t/∂θ1 = −n t, ∂t/∂θ2 = n u t.
    let grad_e = Vector3::new(1.0, n * t, -n * u * t);
    // ln λ = θ0 − t + θ2 + n u.
    let grad_lambda = Vector3::new(1.0, n * (t - 1.0), 1.0 + n * u * (1.0 - t));
    [(e, grad_e), (e * n * t, grad_lambda)]
}

/// The linearised covariance s²(JᵀJ)⁻¹ of θ, if it exists.
fn covariance(jtj: &Matrix3<f64>, ssr: f64, points: usize) -> Option<Matrix3<f64>> {
    let dof = points.checked_sub(3).filter(|&d| d > 0)? as f64;
    let c = jtj.cholesky()?.inverse() * (ssr / dof);
    c.iter().all(|v| v.is_finite()).then_some(c)
}

/// Fits Bauer's law to a compression curve: `p_pa` mean pressures in Pa
/// (compression positive, any order), `e` the void ratios.
///
/// Errors ([`Error::Input`], naming e.g. `curve.e[3]`): fewer than
/// [`MIN_POINTS`] points, lengths differ, p ≤ 0 or e ≤ 0 or non-finite, fewer
/// than 3 distinct pressures, all e equal, e not decreasing with p overall.
/// A fit that does not converge is `Ok` with `converged: false`.
pub fn fit_bauer(p_pa: &[f64], e: &[f64]) -> Result<BauerFit> {
    let curve = Curve::checked(p_pa, e, &Source::Slices)?;
    fit_checked(&curve)
}

/// The least-squares problem in θ = (ln e0, ln h_s, ln n), with x = ln 3p.
#[derive(Clone, Copy)]
struct Problem<'a> {
    x: &'a [f64],
    e: &'a [f64],
    lower: Vector3<f64>,
    upper: Vector3<f64>,
    /// Cost returned outside the box or on overflow; above any cost inside.
    penalty: f64,
}

/// Names of the components of θ, for messages.
const NAMES: [&str; 3] = ["e0", "h_s", "n"];

impl Problem<'_> {
    /// e(x; θ) and t = (3p/h_s)^n.
    #[inline]
    fn model(theta: &Vector3<f64>, x: f64) -> (f64, f64) {
        let n = theta[2].exp();
        let t = (n * (x - theta[1])).exp();
        ((theta[0] - t).exp(), t)
    }

    fn ssr(&self, theta: &Vector3<f64>) -> f64 {
        self.x
            .iter()
            .zip(self.e)
            .map(|(&x, &e)| (e - Self::model(theta, x).0).powi(2))
            .sum()
    }

    fn outside(&self, theta: &Vector3<f64>) -> f64 {
        (0..3)
            .map(|k| {
                let below = (self.lower[k] - theta[k]).max(0.0);
                let above = (theta[k] - self.upper[k]).max(0.0);
                (below + above).powi(2)
            })
            .sum()
    }

    fn inside(&self, theta: &Vector3<f64>) -> bool {
        theta.iter().all(|v| v.is_finite()) && self.outside(theta) == 0.0
    }

    /// The cost Nelder–Mead sees: finite for every θ.
    fn penalised(&self, theta: &Vector3<f64>) -> f64 {
        if !theta.iter().all(|v| v.is_finite()) {
            return self.penalty * 1e3;
        }
        let d2 = self.outside(theta);
        if d2 > 0.0 {
            return self.penalty * (1.0 + d2.min(1e6));
        }
        let s = self.ssr(theta);
        if s.is_finite() {
            s.min(self.penalty)
        } else {
            self.penalty
        }
    }

    /// JᵀJ, Jᵀr and SSR at θ, with r = e − e(θ) and J = ∂e(θ)/∂θ.
    fn normal_equations(&self, theta: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>, f64) {
        let n = theta[2].exp();
        let mut jtj = Matrix3::zeros();
        let mut jtr = Vector3::zeros();
        let mut ssr = 0.0;
        for (&x, &e) in self.x.iter().zip(self.e) {
            let (m, t) = Self::model(theta, x);
            // ∂e/∂ln e0 = e, ∂e/∂ln h_s = e n t, ∂e/∂ln n = −e n t (x − ln h_s).
            let row = Vector3::new(m, m * n * t, -m * n * t * (x - theta[1]));
            let r = e - m;
            jtj += row * row.transpose();
            jtr += row * r;
            ssr += r * r;
        }
        (jtj, jtr, ssr)
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vector3<f64>;
    type Output = f64;

    fn cost(&self, theta: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.penalised(theta))
    }
}

/// The fit proper, on a checked curve.
pub(crate) fn fit_checked(curve: &Curve) -> Result<BauerFit> {
    let x: Vec<f64> = curve.p_pa.iter().map(|p| (3.0 * p).ln()).collect();
    let e = &curve.e;
    let points = e.len();
    let e_max = e.iter().copied().fold(f64::MIN, f64::max);
    let (x_min, x_max) = (x[0], x[points - 1]);
    let sum_e2: f64 = e.iter().map(|v| v * v).sum();
    let problem = Problem {
        x: &x,
        e,
        // e0 within [e_max/2, 10 e_max], h_s within e^±50 of the pressures,
        // n within [0.01, 20]: far outside anything granular, only a guard.
        lower: Vector3::new((0.5 * e_max).ln(), x_min - 50.0, 0.01_f64.ln()),
        upper: Vector3::new((10.0 * e_max).ln(), x_max + 50.0, 20.0_f64.ln()),
        penalty: 1e6 * (1.0 + 121.0 * sum_e2),
    };

    let guess = initial_guess(&problem, e_max);
    let (nm_theta, nm_note) = nelder_mead(problem, guess);
    let lm = levenberg_marquardt(&problem, nm_theta);

    let theta = lm.theta;
    let (jtj, _, ssr) = problem.normal_equations(&theta);
    let rmse = (ssr / points as f64).sqrt();
    let (e0, h_s_pa, n) = (theta[0].exp(), theta[1].exp(), theta[2].exp());

    let mut converged = lm.converged;
    let mut message = format!("{}; {}", nm_note, lm.note);
    let tol = 1e-6;
    for k in 0..3 {
        let at_bound = (theta[k] - problem.lower[k]).abs() < tol * (1.0 + theta[k].abs())
            || (theta[k] - problem.upper[k]).abs() < tol * (1.0 + theta[k].abs());
        if at_bound {
            converged = false;
            message = format!(
                "{} reached its search bound ({} = {:.4e}): the curve is not Bauer-shaped \
                 over this pressure range; {message}",
                NAMES[k],
                NAMES[k],
                theta[k].exp()
            );
        }
    }

    let cov = if converged { covariance(&jtj, ssr, points) } else { None };
    let mut intervals = [None, None, None];
    if converged {
        match cov.and_then(|c| log_parameter_intervals(&theta, &c, points)) {
            Some(ci) => intervals = ci.map(Some),
            None => {
                message.push_str("; intervals not computed: JᵀJ is singular at the optimum");
            }
        }
    } else {
        message.push_str("; intervals not computed because the fit did not converge");
    }

    let correlation = cov.and_then(|c| {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = c[(i, j)] / (c[(i, i)] * c[(j, j)]).sqrt();
            }
        }
        r.iter().flatten().all(|v| v.is_finite()).then_some(r)
    });
    let derived = |p_pa: f64, k: usize| {
        let (value, grad) = identified_gradients(&theta, p_pa)[k];
        Identified {
            value,
            se: cov.map(|c| value * (grad.transpose() * c * grad)[0].max(0.0).sqrt()),
        }
    };

    if ![e0, h_s_pa, n, rmse].iter().all(|v| v.is_finite()) {
        return Err(Error::Failed(format!(
            "Bauer fit produced non-finite values (e0 = {e0}, h_s = {h_s_pa}, n = {n}, \
             rmse = {rmse}): {message}"
        )));
    }
    Ok(BauerFit {
        e0,
        h_s_pa,
        n,
        e0_ci95: intervals[0],
        h_s_ci95: intervals[1],
        n_ci95: intervals[2],
        rmse,
        points,
        converged,
        message,
        e0_se: cov.map(|c| e0 * c[(0, 0)].max(0.0).sqrt()),
        correlation,
        e_100kpa: derived(1e5, 0),
        lambda_100kpa: derived(1e5, 1),
        lambda_1mpa: derived(1e6, 1),
    })
}

/// θ0 from the linearisation ln ln(e0/e) = n·ln 3p − n·ln h_s, weighted by
/// (e·ln(e0/e))² so that its residuals approximate residuals in e, for a
/// ladder of e0 = e_max(1 + δ), δ from 1e-4 to 10; the best in SSR wins.
fn initial_guess(problem: &Problem, e_max: f64) -> Vector3<f64> {
    let mut best: Option<(f64, Vector3<f64>)> = None;
    let steps = 60;
    for k in 0..steps {
        let delta = 1e-4 * 10f64.powf(5.0 * k as f64 / (steps - 1) as f64);
        let e0 = e_max * (1.0 + delta);
        let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (&x, &e) in problem.x.iter().zip(problem.e) {
            let l = (e0 / e).ln();
            let y = l.ln();
            let w = (e * l).powi(2);
            sw += w;
            sx += w * x;
            sy += w * y;
            sxx += w * x * x;
            sxy += w * x * y;
        }
        let det = sw * sxx - sx * sx;
        let slope = (sw * sxy - sx * sy) / det;
        let intercept = (sy - slope * sx) / sw;
        if !(slope.is_finite() && intercept.is_finite() && slope > 0.0) {
            continue;
        }
        let mut theta = Vector3::new(e0.ln(), -intercept / slope, slope.ln());
        for i in 0..3 {
            theta[i] = theta[i].clamp(problem.lower[i], problem.upper[i]);
        }
        let cost = problem.penalised(&theta);
        if best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, theta));
        }
    }
    best.map(|(_, t)| t).unwrap_or_else(|| {
        // Nothing usable: e0 a little above max e, h_s at 10× the top
        // pressure, n = 0.5; Nelder–Mead starts from there.
        Vector3::new(
            (1.05 * e_max).ln(),
            problem.x[problem.x.len() - 1] + 10f64.ln(),
            0.5f64.ln(),
        )
    })
}

/// Nelder–Mead (argmin) from θ0; returns the best vertex and a note.
fn nelder_mead(problem: Problem, theta0: Vector3<f64>) -> (Vector3<f64>, String) {
    let steps = [0.02, 0.3, 0.1];
    let mut simplex = vec![theta0];
    for (k, step) in steps.iter().enumerate() {
        let mut v = theta0;
        v[k] += step;
        simplex.push(v);
    }
    // Nelder–Mead only has to bring θ into the basin where Levenberg–Marquardt
    // converges quadratically: stop when the spread of the vertex costs is
    // 1e-14 of the data's own sum of squares (rounding level would take
    // thousands of iterations on noisy data, for nothing).
    let scale: f64 = problem.e.iter().map(|v| v * v).sum();
    let solver = match NelderMead::new(simplex).with_sd_tolerance(1e-14 * scale) {
        Ok(s) => s,
        Err(err) => return (theta0, format!("Nelder–Mead not run ({err})")),
    };
    let run = Executor::new(problem, solver)
        .configure(|state| state.max_iters(2000))
        .timer(false)
        .run();
    match run {
        Ok(result) => {
            let state = result.state();
            let best = state.get_best_param().copied().unwrap_or(theta0);
            let why = match state.get_termination_reason() {
                Some(TerminationReason::SolverConverged) => "converged".to_string(),
                Some(other) => other.text().to_lowercase(),
                None => "stopped".to_string(),
            };
            let best = if problem.penalised(&best) <= problem.penalised(&theta0) {
                best
            } else {
                theta0
            };
            (best, format!("Nelder–Mead {why} after {} iterations", state.get_iter()))
        }
        Err(err) => (theta0, format!("Nelder–Mead failed ({err})")),
    }
}

struct LmOutcome {
    theta: Vector3<f64>,
    converged: bool,
    note: String,
}

/// Levenberg–Marquardt with Marquardt's diagonal scaling, staying in the box.
fn levenberg_marquardt(problem: &Problem, theta0: Vector3<f64>) -> LmOutcome {
    let scale: f64 = problem.e.iter().map(|v| v * v).sum();
    let mut theta = theta0;
    let mut lambda = 1e-3;
    let max_iters = 200;
    for iter in 0..max_iters {
        let (jtj, jtr, ssr) = problem.normal_equations(&theta);
        if ssr <= 1e-30 * scale {
            return LmOutcome {
                theta,
                converged: true,
                note: format!("Levenberg–Marquardt: exact fit after {iter} iterations"),
            };
        }
        // Bates & Watts (1981) relative offset: √(rᵀPr / rᵀ(I−P)r), P the
        // projection on the columns of J.
        let offset = jtj
            .cholesky()
            .map(|ch| {
                let explained = jtr.dot(&ch.solve(&jtr)).max(0.0);
                (explained / (ssr - explained).max(f64::MIN_POSITIVE)).sqrt()
            })
            .unwrap_or(f64::INFINITY);
        if offset < 1e-8 {
            return LmOutcome {
                theta,
                converged: true,
                note: format!(
                    "Levenberg–Marquardt converged after {iter} iterations \
                     (relative offset {offset:.1e})"
                ),
            };
        }
        let diag_max = jtj.diagonal().max();
        let mut accepted = false;
        while lambda < 1e16 {
            let mut a = jtj;
            for k in 0..3 {
                a[(k, k)] += lambda * (jtj[(k, k)] + 1e-12 * diag_max);
            }
            let Some(step) = a.cholesky().map(|ch| ch.solve(&jtr)) else {
                lambda *= 4.0;
                continue;
            };
            let trial = theta + step;
            if problem.inside(&trial) {
                let trial_ssr = problem.ssr(&trial);
                if trial_ssr.is_finite() && trial_ssr < ssr {
                    theta = trial;
                    lambda = (lambda / 3.0).max(1e-12);
                    accepted = true;
                    if step.amax() < 1e-14 * (1.0 + theta.amax()) {
                        return LmOutcome {
                            theta,
                            converged: true,
                            note: format!(
                                "Levenberg–Marquardt converged after {} iterations \
                                 (step at rounding level)",
                                iter + 1
                            ),
                        };
                    }
                    break;
                }
            }
            lambda *= 4.0;
        }
        if !accepted {
            // No step decreases the SSR: a minimum to rounding, if the
            // residual is (nearly) orthogonal to the Jacobian.
            let converged = offset < 1e-4;
            return LmOutcome {
                theta,
                converged,
                note: format!(
                    "Levenberg–Marquardt {} after {iter} iterations: no step decreases the \
                     residual (relative offset {offset:.1e})",
                    if converged { "converged" } else { "stalled" }
                ),
            };
        }
    }
    LmOutcome {
        theta,
        converged: false,
        note: format!("Levenberg–Marquardt did not converge in {max_iters} iterations"),
    }
}

/// 95% intervals of (e0, h_s, n) from the covariance of the log-parameters.
fn log_parameter_intervals(theta: &Vector3<f64>, cov: &Matrix3<f64>, points: usize) -> Option<[(f64, f64); 3]> {
    let dof = points.checked_sub(3).filter(|&d| d > 0)? as f64;
    let t = student_t_quantile(0.975, dof)?;
    let mut out = [(0.0, 0.0); 3];
    for k in 0..3 {
        let var = cov[(k, k)];
        if !(var.is_finite() && var >= 0.0) {
            return None;
        }
        let half = t * var.sqrt();
        let (lo, hi) = ((theta[k] - half).exp(), (theta[k] + half).exp());
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0) {
            return None;
        }
        out[k] = (lo, hi);
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log_spaced(n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64)).collect()
    }

    #[test]
    fn law_reproduces_the_notes_table() {
        // bauer-and-compression.md §1: h_s = 1000 MPa, n = 0.25 gives e/e0 =
        // 0.877, 0.791, 0.660 at 0.1, 1, 10 MPa.
        for (p, ratio) in [(1e5, 0.877), (1e6, 0.791), (1e7, 0.660)] {
            let got = bauer_void_ratio(p, 1.0, 1e9, 0.25);
            assert!((got - ratio).abs() < 5e-4, "p = {p}: {got} vs {ratio}");
        }
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let p = log_spaced(8, 1e4, 1e7);
        let x: Vec<f64> = p.iter().map(|p| (3.0 * p).ln()).collect();
        let e: Vec<f64> = p.iter().map(|&p| bauer_void_ratio(p, 0.9, 2e9, 0.3)).collect();
        let problem = Problem {
            x: &x,
            e: &e,
            lower: Vector3::repeat(-1e3),
            upper: Vector3::repeat(1e3),
            penalty: 1e30,
        };
        let theta = Vector3::new(0.95f64.ln(), 1.5e9f64.ln(), 0.35f64.ln());
        let (_, jtr, _) = problem.normal_equations(&theta);
        // ∇SSR = −2 Jᵀr.
        for k in 0..3 {
            let h = 1e-6;
            let mut tp = theta;
            let mut tm = theta;
            tp[k] += h;
            tm[k] -= h;
            let fd = (problem.ssr(&tp) - problem.ssr(&tm)) / (2.0 * h);
            let analytic = -2.0 * jtr[k];
            assert!(
                (fd - analytic).abs() < 1e-6 * analytic.abs().max(1e-8),
                "component {k}: fd {fd}, analytic {analytic}"
            );
        }
    }

    #[test]
    fn identified_quantities_match_the_law_and_its_derivative() {
        let (e0, h_s, n): (f64, f64, f64) = (0.92, 3e9, 0.41);
        let theta = Vector3::new(e0.ln(), h_s.ln(), n.ln());
        for p in [1e4, 1e5, 1e6, 1e7] {
            let [(e, ge), (lambda, gl)] = identified_gradients(&theta, p);
            assert!((e - bauer_void_ratio(p, e0, h_s, n)).abs() < 1e-14);
            // λ = −de/d ln p by central differences in ln p.
            let dl: f64 = 1e-5;
            let fd = -(bauer_void_ratio(p * dl.exp(), e0, h_s, n) - bauer_void_ratio(p * (-dl).exp(), e0, h_s, n))
                / (2.0 * dl);
            assert!(
                (lambda - fd).abs() < 1e-8 * lambda.max(1e-12),
                "λ {lambda} against {fd}"
            );
            assert!((lambda - compressibility(p, e0, h_s, n)).abs() < 1e-15);
            // The log-gradients against central differences in θ.
            for k in 0..3 {
                let h = 1e-6;
                let (mut up, mut down) = (theta, theta);
                up[k] += h;
                down[k] -= h;
                let [(eu, _), (lu, _)] = identified_gradients(&up, p);
                let [(ed, _), (ld, _)] = identified_gradients(&down, p);
                assert!(
                    (ge[k] - (eu.ln() - ed.ln()) / (2.0 * h)).abs() < 1e-6,
                    "∂ln e/∂θ{k} at {p}"
                );
                assert!(
                    (gl[k] - (lu.ln() - ld.ln()) / (2.0 * h)).abs() < 1e-6,
                    "∂ln λ/∂θ{k} at {p}"
                );
            }
        }
    }

    #[test]
    fn cost_is_finite_everywhere() {
        let p = log_spaced(6, 1e4, 1e7);
        let e: Vec<f64> = p.iter().map(|&p| bauer_void_ratio(p, 0.8, 1e9, 0.5)).collect();
        let x: Vec<f64> = p.iter().map(|p| (3.0 * p).ln()).collect();
        let problem = Problem {
            x: &x,
            e: &e,
            lower: Vector3::new(-1.0, x[0] - 50.0, -4.6),
            upper: Vector3::new(2.0, x[5] + 50.0, 3.0),
            penalty: 1e9,
        };
        for theta in [
            Vector3::new(1e308, 0.0, 0.0),
            Vector3::new(0.0, -1e308, 800.0),
            Vector3::new(f64::NAN, 1.0, 1.0),
            Vector3::new(1.9, x[0] - 49.0, 2.9),
            Vector3::new(-0.9, x[5] + 49.0, -4.5),
        ] {
            let c = problem.cost(&theta).unwrap();
            assert!(c.is_finite() && c >= 0.0, "θ = {theta:?}: cost {c}");
        }
    }

    #[test]
    fn order_of_points_does_not_matter() {
        let p = log_spaced(12, 1e4, 1e7);
        let e: Vec<f64> = p
            .iter()
            .enumerate()
            .map(|(i, &p)| bauer_void_ratio(p, 0.7, 1e8, 0.6) * (1.0 + 0.003 * ((i * 7 % 5) as f64 - 2.0)))
            .collect();
        let a = fit_bauer(&p, &e).unwrap();
        let (mut pr, mut er) = (p.clone(), e.clone());
        pr.reverse();
        er.reverse();
        let b = fit_bauer(&pr, &er).unwrap();
        assert!(a.converged && b.converged, "{} / {}", a.message, b.message);
        for (u, v) in [(a.e0, b.e0), (a.h_s_pa, b.h_s_pa), (a.n, b.n)] {
            assert!((u - v).abs() < 1e-9 * u, "{u} vs {v}");
        }
    }
}
