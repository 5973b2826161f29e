//! The `fit` command: a curve file in, `fit.json` out.

use std::fmt;
use std::path::Path;

use serde::Serialize;

use super::bauer::{fit_checked, BauerFit};
use super::curve::{read_curve_csv, Curve};
use super::herle_gudehus::{estimate_checked, TwoPoint};
use crate::{Error, Result};

/// The two-point cross-check as written in `fit.json`: the estimate, or
/// `null` values and the reason it could not be made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TwoPointReport {
    /// n from the two-point estimate.
    pub n: Option<f64>,
    /// h_s from the two-point estimate, Pa.
    pub h_s_pa: Option<f64>,
    /// Mean pressure of the first point, Pa.
    pub p1_pa: Option<f64>,
    /// Mean pressure of the second point, Pa.
    pub p2_pa: Option<f64>,
    /// `"ok"` or why the estimate failed.
    pub message: String,
    /// Whether it disagrees with the least-squares fit (h_s beyond ×1.5 or
    /// n beyond 0.05: [`super::two_point_disagrees`]); `None` without an estimate.
    pub disagrees: Option<bool>,
}

impl From<Result<TwoPoint>> for TwoPointReport {
    fn from(estimate: Result<TwoPoint>) -> Self {
        match estimate {
            Ok(tp) => TwoPointReport {
                n: Some(tp.n),
                h_s_pa: Some(tp.h_s_pa),
                p1_pa: Some(tp.p1_pa),
                p2_pa: Some(tp.p2_pa),
                message: "ok".to_string(),
                disagrees: None,
            },
            Err(err) => TwoPointReport {
                n: None,
                h_s_pa: None,
                p1_pa: None,
                p2_pa: None,
                message: err.to_string(),
                disagrees: None,
            },
        }
    }
}

/// What `granudem fit CURVE.csv` computes and writes to `fit.json`: the keys
/// of [`BauerFit`] (`e0`, `h_s_pa`, `n`, `e0_ci95`, `h_s_pa_ci95`, `n_ci95`,
/// `rmse`, `points`, `converged`, `message`) and `two_point`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The least-squares Bauer fit.
    #[serde(flatten)]
    pub bauer: BauerFit,
    /// The Herle & Gudehus two-point cross-check.
    pub two_point: TwoPointReport,
}

/// Reads `curve` (CSV with header columns `p_pa,e`, other columns ignored),
/// fits Bauer's law and the two-point estimate, and writes
/// `out_dir/fit.json`. The folder follows the `--out` rules of every
/// command ([`crate::output_dir::prepare_output_dir`]): a fresh or granudem-written
/// folder is used, a foreign non-empty one is refused before any work.
/// Bad input gives [`Error::Input`] naming file, line and column, and
/// writes nothing; `fit.json` is written to a temporary name and renamed,
/// so it is either complete or absent.
pub fn fit_curve_file(curve: &Path, out_dir: &Path, quiet: bool) -> Result<FitReport> {
    crate::output_dir::check_output_dir(out_dir)?;
    let csv = read_curve_csv(curve)?;
    let source = csv.source();
    let checked = Curve::checked(&csv.p_pa, &csv.e, &source)?;
    let bauer = fit_checked(&checked)?;
    let mut two_point: TwoPointReport = estimate_checked(&checked, &source).into();
    if let (Some(n), Some(h_s)) = (two_point.n, two_point.h_s_pa) {
        two_point.disagrees = Some(super::two_point_disagrees(bauer.h_s_pa, bauer.n, h_s, n));
    }
    let report = FitReport { bauer, two_point };
    let mut json =
        serde_json::to_string_pretty(&report).map_err(|err| Error::Failed(format!("serialising fit.json: {err}")))?;
    json.push('\n');
    crate::output_dir::prepare_output_dir(out_dir, quiet)?;
    crate::output_dir::write_atomic(&out_dir.join("fit.json"), json.as_bytes())?;
    Ok(report)
}

fn interval(ci: Option<(f64, f64)>, scale: f64) -> String {
    match ci {
        Some((lo, hi)) => format!("[{:.4}, {:.4}]", lo / scale, hi / scale),
        None => "n/a".to_string(),
    }
}

/// The short table the command prints at the end.
impl fmt::Display for FitReport {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        let b = &self.bauer;
        writeln!(f, "Bauer fit e = e0 exp(-(3p/h_s)^n), {} points", b.points)?;
        writeln!(f, "  quantity    value         95% interval")?;
        writeln!(f, "  e0          {:<12.5} {}", b.e0, interval(b.e0_ci95, 1.0))?;
        writeln!(
            f,
            "  h_s [MPa]   {:<12.5} {}",
            b.h_s_pa / 1e6,
            interval(b.h_s_ci95, 1e6)
        )?;
        writeln!(f, "  n           {:<12.5} {}", b.n, interval(b.n_ci95, 1.0))?;
        writeln!(f, "  rmse(e)     {:<12.3e}", b.rmse)?;
        writeln!(f, "  converged   {} ({})", b.converged, b.message)?;
        let se = |q: &super::Identified| q.se.map(|v| format!("± {v:.2e}")).unwrap_or_default();
        writeln!(f, "what the curve identifies (± standard error):")?;
        writeln!(f, "  e(100 kPa)          {:.5} {}", b.e_100kpa.value, se(&b.e_100kpa))?;
        writeln!(
            f,
            "  -de/dln p (100 kPa) {:.5} {}",
            b.lambda_100kpa.value,
            se(&b.lambda_100kpa)
        )?;
        writeln!(
            f,
            "  -de/dln p (1 MPa)   {:.5} {}",
            b.lambda_1mpa.value,
            se(&b.lambda_1mpa)
        )?;
        if let Some(r) = b.correlation {
            writeln!(
                f,
                "  correlation: (e0, ln h_s) {:+.3}, (e0, n) {:+.3}, (ln h_s, n) {:+.3}",
                r[0][1], r[0][2], r[1][2]
            )?;
        }
        match (self.two_point.n, self.two_point.h_s_pa) {
            (Some(n), Some(h_s)) => write!(
                f,
                "Herle-Gudehus two-point: n = {n:.5}, h_s = {:.5} MPa (p1 = {:.4e} Pa, p2 = {:.4e} Pa)",
                h_s / 1e6,
                self.two_point.p1_pa.unwrap_or(f64::NAN),
                self.two_point.p2_pa.unwrap_or(f64::NAN)
            ),
            _ => write!(f, "Herle-Gudehus two-point: {}", self.two_point.message),
        }?;
        if self.two_point.disagrees == Some(true) {
            write!(
                f,
                "\n  warning: the two-point estimate and the fit disagree (h_s beyond x1.5 or n beyond 0.05): \
                 the curve is not Bauer-shaped over its range, or its ends are noisy"
            )?;
        }
        Ok(())
    }
}
