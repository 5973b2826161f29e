//! The Herle & Gudehus (1999) two-point estimate of h_s and n, the
//! cross-check of the least-squares fit.
//!
//! Herle, I. & Gudehus, G. (1999) *Determination of parameters of a
//! hypoplastic constitutive model from properties of grain assemblies*,
//! Mech. Cohes.-Frict. Mater. 4(5):461–486. Differentiating Bauer's law
//! e = e0 exp(−(3p/h_s)^n) gives C_c/e = n (3p/h_s)^n with the compression
//! index in the **natural** log, C_c = −de/d ln p. Two points (p1, e1, C_c1)
//! and (p2, e2, C_c2) then give
//!
//! ```text
//! n   = ln(e1·C_c2 / (e2·C_c1)) / ln(p2/p1)
//! h_s = 3 p1 · (n e1 / C_c1)^(1/n)
//! ```
//!
//! The inputs are **mean** pressures p. Herle & Gudehus (and miniSoilLAB)
//! start from an oedometer curve and convert the vertical stress first,
//! p = σ1(1 + 2K0)/3 with K0 = 1 − sin φ_c; the curves of this crate are
//! already in mean pressure, so no conversion is done here. A C_c quoted
//! per log10 must be divided by ln 10 before the h_s formula.
//!
//! Choice of the points: C_c at a data point by the three-point finite
//! difference in ln p (second order on uneven spacing, the central
//! difference on even spacing), at the interior data points nearest 1/4 and
//! 3/4 of the log-pressure range: far enough apart for ln(p2/p1) to be
//! large, and both with neighbours on each side. The truncation error of the
//! difference is O(h²) in the log-spacing h, so it shrinks 4× when the
//! number of points per decade doubles.

use serde::Serialize;

use super::curve::{Curve, Source};
use crate::{Error, Result};

/// The two-point estimate and the points it used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TwoPoint {
    /// n, the exponent.
    pub n: f64,
    /// h_s, granular hardness, Pa (from the first point).
    pub h_s_pa: f64,
    /// Mean pressure of the first point, Pa.
    pub p1_pa: f64,
    /// Mean pressure of the second point, Pa.
    pub p2_pa: f64,
    /// Void ratio at p1.
    pub e1: f64,
    /// Void ratio at p2.
    pub e2: f64,
    /// C_c = −de/d ln p at p1.
    pub cc1: f64,
    /// C_c = −de/d ln p at p2.
    pub cc2: f64,
}

/// Largest ratio of the two-point h_s to the least-squares h_s (either way)
/// before the two are said to disagree.
pub const DISAGREE_H_S_RATIO: f64 = 1.5;
/// Largest difference in n before the two are said to disagree.
pub const DISAGREE_N: f64 = 0.05;

/// Whether a two-point estimate and a least-squares fit disagree: h_s apart
/// by more than ×[`DISAGREE_H_S_RATIO`] or n by more than [`DISAGREE_N`].
/// The two read the same curve; where they differ that much the curve is
/// not Bauer-shaped over its range, or its ends are noisy.
pub fn two_point_disagrees(fit_h_s_pa: f64, fit_n: f64, tp_h_s_pa: f64, tp_n: f64) -> bool {
    let ratio = (tp_h_s_pa / fit_h_s_pa).ln().abs();
    !(ratio <= DISAGREE_H_S_RATIO.ln() && (tp_n - fit_n).abs() <= DISAGREE_N)
}

/// The Herle & Gudehus two-point estimate on a curve of mean pressures `p_pa`
/// (Pa) and void ratios `e`, in any order. Repeated pressures are merged
/// (mean e). Needs 4 distinct pressures; refuses ([`Error::Input`]) curves
/// whose C_c is not positive at both points or whose C_c/e does not grow
/// with p (then n ≤ 0).
pub fn two_point_estimate(p_pa: &[f64], e: &[f64]) -> Result<TwoPoint> {
    let curve = Curve::checked(p_pa, e, &Source::Slices)?;
    estimate_checked(&curve, &Source::Slices)
}

pub(crate) fn estimate_checked(curve: &Curve, source: &Source) -> Result<TwoPoint> {
    // Merge repeated pressures (the curve is sorted by p).
    let mut p: Vec<f64> = Vec::with_capacity(curve.p_pa.len());
    let mut e: Vec<f64> = Vec::with_capacity(curve.e.len());
    let mut count: Vec<f64> = Vec::new();
    for (&pi, &ei) in curve.p_pa.iter().zip(&curve.e) {
        if p.last() == Some(&pi) {
            *e.last_mut().unwrap() += ei;
            *count.last_mut().unwrap() += 1.0;
        } else {
            p.push(pi);
            e.push(ei);
            count.push(1.0);
        }
    }
    for (ei, c) in e.iter_mut().zip(&count) {
        *ei /= c;
    }
    let m = p.len();
    if m < 4 {
        return Err(Error::input(
            source.column("p_pa"),
            format!("{m} distinct pressures"),
            "the two-point estimate needs at least 4 distinct pressures (two interior points \
             with a neighbour on each side)",
        ));
    }

    let s: Vec<f64> = p.iter().map(|p| p.ln()).collect();
    let range = s[m - 1] - s[0];
    let nearest = |target: f64| -> usize {
        (1..m - 1)
            .min_by(|&a, &b| (s[a] - target).abs().total_cmp(&(s[b] - target).abs()))
            .unwrap_or(1)
    };
    let i1 = nearest(s[0] + 0.25 * range);
    let mut i2 = nearest(s[0] + 0.75 * range);
    if i2 == i1 {
        i2 = if i1 + 1 < m - 1 { i1 + 1 } else { i1 - 1 };
    }
    let (i1, i2) = (i1.min(i2), i1.max(i2));

    let cc = |i: usize| -> f64 {
        let (h1, h2) = (s[i] - s[i - 1], s[i + 1] - s[i]);
        let de_ds = -h2 / (h1 * (h1 + h2)) * e[i - 1] + (h2 - h1) / (h1 * h2) * e[i] + h1 / (h2 * (h1 + h2)) * e[i + 1];
        -de_ds
    };
    let (cc1, cc2) = (cc(i1), cc(i2));
    for (cc_i, i) in [(cc1, i1), (cc2, i2)] {
        if cc_i.is_nan() || cc_i <= 0.0 {
            return Err(Error::input(
                source.column("e"),
                format!("C_c = {cc_i:.4e} at p = {:.4e} Pa", p[i]),
                "the compression index −de/d ln p must be > 0 at both points of the two-point \
                 estimate (e must decrease there)",
            ));
        }
    }
    let (p1, p2, e1, e2) = (p[i1], p[i2], e[i1], e[i2]);
    let n = (e1 * cc2 / (e2 * cc1)).ln() / (p2 / p1).ln();
    if !(n > 0.0 && n.is_finite()) {
        return Err(Error::input(
            source.column("e"),
            format!(
                "n = {n:.4e} from C_c/e = {:.4e} at p1, {:.4e} at p2",
                cc1 / e1,
                cc2 / e2
            ),
            "C_c/e must grow with p for the two-point estimate (Bauer's law has \
             C_c/e = n (3p/h_s)^n)",
        ));
    }
    let h_s_pa = 3.0 * p1 * (n * e1 / cc1).powf(1.0 / n);
    if !(h_s_pa.is_finite() && h_s_pa > 0.0) {
        return Err(Error::Failed(format!(
            "two-point estimate: h_s = {h_s_pa} is not finite (n = {n:.4e}, p1 = {p1:.4e} Pa)"
        )));
    }
    Ok(TwoPoint {
        n,
        h_s_pa,
        p1_pa: p1,
        p2_pa: p2,
        e1,
        e2,
        cc1,
        cc2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::bauer_void_ratio;

    fn curve(n_points: usize, e0: f64, h_s: f64, n: f64) -> (Vec<f64>, Vec<f64>) {
        let p: Vec<f64> = (0..n_points)
            .map(|i| 1e4 * 1e3f64.powf(i as f64 / (n_points - 1) as f64))
            .collect();
        let e = p.iter().map(|&p| bauer_void_ratio(p, e0, h_s, n)).collect();
        (p, e)
    }

    #[test]
    fn exact_derivatives_give_exact_parameters() {
        // With the analytic C_c the formulas are exact identities.
        let (e0, h_s, n) = (0.9, 2.6e9, 0.27);
        let cc = |p: f64| {
            let t = (3.0 * p / h_s).powf(n);
            bauer_void_ratio(p, e0, h_s, n) * n * t
        };
        let (p1, p2) = (1e5, 3e6);
        let (e1, e2) = (bauer_void_ratio(p1, e0, h_s, n), bauer_void_ratio(p2, e0, h_s, n));
        let n_est = (e1 * cc(p2) / (e2 * cc(p1))).ln() / (p2 / p1).ln();
        let h_est = 3.0 * p1 * (n_est * e1 / cc(p1)).powf(1.0 / n_est);
        assert!((n_est - n).abs() < 1e-12, "{n_est}");
        assert!((h_est / h_s - 1.0).abs() < 1e-10, "{h_est}");
    }

    #[test]
    fn picks_points_at_quarter_and_three_quarter_of_log_range() {
        let (p, e) = curve(13, 0.9, 1e9, 0.25);
        let tp = two_point_estimate(&p, &e).unwrap();
        assert!((tp.p1_pa / p[3] - 1.0).abs() < 1e-12, "{}", tp.p1_pa);
        assert!((tp.p2_pa / p[9] - 1.0).abs() < 1e-12, "{}", tp.p2_pa);
    }

    #[test]
    fn uneven_spacing_is_second_order() {
        // Drop every other point of the upper half: spacing changes at p1's
        // neighbourhood only through the three-point formula.
        let (p, e) = curve(49, 0.9, 1e9, 0.25);
        let keep: Vec<usize> = (0..49).filter(|i| *i < 24 || i % 2 == 0).collect();
        let p2: Vec<f64> = keep.iter().map(|&i| p[i]).collect();
        let e2: Vec<f64> = keep.iter().map(|&i| e[i]).collect();
        let tp = two_point_estimate(&p2, &e2).unwrap();
        assert!((tp.n / 0.25 - 1.0).abs() < 2e-3, "n = {}", tp.n);
        assert!((tp.h_s_pa / 1e9 - 1.0).abs() < 2e-2, "h_s = {}", tp.h_s_pa);
    }

    #[test]
    fn repeated_pressures_are_merged() {
        let (mut p, mut e) = curve(13, 0.9, 1e9, 0.25);
        let a = two_point_estimate(&p, &e).unwrap();
        p.push(p[5]);
        e.push(e[5]);
        let b = two_point_estimate(&p, &e).unwrap();
        assert_eq!(a, b);
    }
}
