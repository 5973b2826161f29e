//! Fitting compression curves e(p) to Bauer's law (SPEC §E7, command `fit`).
//!
//! Bauer (1996) and Gudehus (1996) write the limiting void ratios of a
//! granular material under isotropic compression as
//!
//! ```text
//! e = e0 · exp(−(3p / h_s)^n),      3p = −tr T
//! ```
//!
//! with p the mean effective pressure in Pa (compression positive), h_s the
//! granular hardness (Pa) and n the exponent (dimensionless). The bracket holds
//! **3p**, not p: a fit with p would return an h_s three times too small.
//!
//! - [`bauer`]: the least-squares fit of (e0, h_s, n) with argmin
//!   (Nelder–Mead on log-parameters, then a Levenberg–Marquardt refinement)
//!   and 95% intervals from the Jacobian ([`fit_bauer`], [`BauerFit`]).
//! - [`herle_gudehus`]: the Herle & Gudehus (1999) two-point estimate, the
//!   cross-check ([`two_point_estimate`], [`TwoPoint`]).
//! - [`report`]: the `fit` command: read `CURVE.csv` (columns `p_pa,e`), fit,
//!   write `fit.json` atomically ([`fit_curve_file`], [`FitReport`]).
//! - [`student_t`]: the Student t quantile used for the intervals.
//!
//! Bad curves (fewer than 4 points, p ≤ 0, e ≤ 0 or non-finite, a flat or
//! increasing curve) are refused with [`crate::Error::Input`] naming the
//! field and the value. A fit that does not converge is returned with
//! `converged: false` and a message; it never panics and never reports NaN.

pub mod bauer;
mod curve;
pub mod herle_gudehus;
pub mod report;
pub mod student_t;

pub use bauer::{bauer_void_ratio, compressibility, fit_bauer, BauerFit, Identified, MIN_POINTS};
pub use curve::{read_curve_csv, CsvCurve};
pub use herle_gudehus::{two_point_disagrees, two_point_estimate, TwoPoint};
pub use report::{fit_curve_file, FitReport, TwoPointReport};
pub use student_t::student_t_quantile;
