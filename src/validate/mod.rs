//! `granudem validate [--quick]`: the catalogue of checks against closed
//! forms (§E1, §E2, §E4), the Chung & Ooi (2011) benchmarks (§E3), the
//! invariants of the model and, in the full run, the stability stress tests
//! (§S). Each check is one row of `validation.csv`:
//! `check,quantity,measured,expected,rel_error,tolerance,pass`.
//!
//! Every tolerance is stated next to its check with the reason for it, and
//! summarised in `docs/validation.md`. A row that a family cannot compute
//! (a run that stopped with an error) is a failing row, never a panic; a
//! benchmark the paper's law cannot express is a row with pass `n/a`.

pub mod billiard;
pub mod chung_ooi;
pub mod impacts;
pub mod incline;
pub mod invariants;
pub mod peers;
pub mod scenes;
pub mod stability;

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Outcome of one check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Pass,
    Fail,
    /// The benchmark cannot be expressed by the law (see the row's quantity).
    NotApplicable,
}

impl Verdict {
    pub fn as_str(&self) -> &'static str {
        match self {
            Verdict::Pass => "true",
            Verdict::Fail => "false",
            Verdict::NotApplicable => "n/a",
        }
    }
}

/// One row of `validation.csv`.
#[derive(Debug, Clone)]
pub struct Row {
    /// Family and case, e.g. `billiard/v0=1,w0=-400`.
    pub check: String,
    /// What is compared, e.g. `t1_s`.
    pub quantity: String,
    pub measured: f64,
    pub expected: f64,
    /// The error compared with the tolerance (relative unless the quantity
    /// says otherwise, e.g. `max|dv|/v_scale`).
    pub rel_error: f64,
    pub tolerance: f64,
    pub pass: Verdict,
}

impl Row {
    /// A row whose error is given; it passes when `rel_error <= tolerance`
    /// (a NaN error fails).
    pub fn new(
        check: impl Into<String>,
        quantity: impl Into<String>,
        measured: f64,
        expected: f64,
        rel_error: f64,
        tolerance: f64,
    ) -> Row {
        let pass = if rel_error <= tolerance {
            Verdict::Pass
        } else {
            Verdict::Fail
        };
        Row {
            check: check.into(),
            quantity: quantity.into(),
            measured,
            expected,
            rel_error,
            tolerance,
            pass,
        }
    }

    /// Relative error |measured − expected| / |expected|.
    pub fn rel(check: impl Into<String>, quantity: impl Into<String>, measured: f64, expected: f64, tol: f64) -> Row {
        let e = (measured - expected).abs() / expected.abs();
        Row::new(check, quantity, measured, expected, e, tol)
    }

    /// Error |measured − expected| / scale (for expected values near zero).
    pub fn scaled(
        check: impl Into<String>,
        quantity: impl Into<String>,
        measured: f64,
        expected: f64,
        scale: f64,
        tol: f64,
    ) -> Row {
        let e = (measured - expected).abs() / scale;
        Row::new(check, quantity, measured, expected, e, tol)
    }

    /// A benchmark the law cannot express: `n/a`, with the reason.
    pub fn not_expressible(check: impl Into<String>, reason: &str) -> Row {
        Row {
            check: check.into(),
            quantity: format!("not expressible (needs {reason})"),
            measured: f64::NAN,
            expected: f64::NAN,
            rel_error: f64::NAN,
            tolerance: f64::NAN,
            pass: Verdict::NotApplicable,
        }
    }

    /// A check that could not be computed: it fails and says why.
    pub fn error(check: impl Into<String>, err: &crate::Error) -> Row {
        let msg = err.to_string().replace([',', '\n'], ";");
        Row {
            check: check.into(),
            quantity: format!("error: {msg}"),
            measured: f64::NAN,
            expected: f64::NAN,
            rel_error: f64::NAN,
            tolerance: f64::NAN,
            pass: Verdict::Fail,
        }
    }

    /// The family: the part of `check` before the first `/`.
    pub fn family(&self) -> &str {
        self.check.split('/').next().unwrap_or(&self.check)
    }
}

fn num(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x:.9e}")
    }
}

/// A CSV field, quoted when it holds a comma or a quote (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `validation.csv`.
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from("check,quantity,measured,expected,rel_error,tolerance,pass\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            field(&r.check),
            field(&r.quantity),
            num(r.measured),
            num(r.expected),
            num(r.rel_error),
            num(r.tolerance),
            r.pass.as_str()
        );
    }
    s
}

/// `x` to 3 significant figures (empty for NaN).
pub fn sig3(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else if x == 0.0 {
        "0".into()
    } else {
        format!("{x:.2e}")
    }
}

/// The table rounded for a snapshot: 3 significant figures, and errors
/// below 1e-9 written as `<1e-9` (round-off, which moves with any harmless
/// reordering of floating-point sums, is not a change worth reviewing).
pub fn rounded_table(rows: &[Row]) -> String {
    let mut s = String::from("check | quantity | measured | expected | rel_error | tolerance | pass\n");
    for r in rows {
        let err = if r.rel_error.is_finite() && r.rel_error < 1e-9 {
            "<1e-9".to_string()
        } else {
            sig3(r.rel_error)
        };
        let small = |x: f64| {
            if x.is_finite() && x.abs() < 1e-9 && r.expected == 0.0 {
                "<1e-9".to_string()
            } else {
                sig3(x)
            }
        };
        let _ = writeln!(
            s,
            "{} | {} | {} | {} | {} | {} | {}",
            r.check,
            r.quantity,
            small(r.measured),
            sig3(r.expected),
            err,
            sig3(r.tolerance),
            r.pass.as_str()
        );
    }
    s
}

/// The compact table printed at the end of a run.
pub fn print_table(rows: &[Row]) -> String {
    let w = rows.iter().map(|r| r.check.len()).max().unwrap_or(5).min(44);
    let q = rows.iter().map(|r| r.quantity.len()).max().unwrap_or(8).min(34);
    let mut s = format!(
        "{:<w$} {:<q$} {:>11} {:>11} {:>9} {:>9} {}\n",
        "check", "quantity", "measured", "expected", "error", "tol", "pass"
    );
    for r in rows {
        let mut quantity = r.quantity.clone();
        if quantity.chars().count() > q {
            quantity = quantity.chars().take(q - 1).collect::<String>() + "…";
        }
        let _ = writeln!(
            s,
            "{:<w$} {:<q$} {:>11} {:>11} {:>9} {:>9} {}",
            r.check,
            quantity,
            sig3(r.measured),
            sig3(r.expected),
            sig3(r.rel_error),
            sig3(r.tolerance),
            match r.pass {
                Verdict::Pass => "ok",
                Verdict::Fail => "FAIL",
                Verdict::NotApplicable => "n/a",
            }
        );
    }
    s
}

/// Pass counts and the worst error per family.
pub fn summary(rows: &[Row]) -> String {
    let mut families: Vec<&str> = Vec::new();
    for r in rows {
        if !families.contains(&r.family()) {
            families.push(r.family());
        }
    }
    let mut s = String::new();
    for f in families {
        let of: Vec<&Row> = rows.iter().filter(|r| r.family() == f).collect();
        let pass = of.iter().filter(|r| r.pass == Verdict::Pass).count();
        let na = of.iter().filter(|r| r.pass == Verdict::NotApplicable).count();
        let worst = of
            .iter()
            .filter(|r| r.rel_error.is_finite() && r.tolerance > 0.0)
            .max_by(|a, b| (a.rel_error / a.tolerance).total_cmp(&(b.rel_error / b.tolerance)));
        let _ = write!(s, "{f}: {pass}/{} pass", of.len() - na);
        if na > 0 {
            let _ = write!(s, " ({na} n/a)");
        }
        if let Some(w) = worst {
            let _ = write!(
                s,
                "; worst error/tolerance: {} {} error {:.2e} (tol {:.1e})",
                w.check, w.quantity, w.rel_error, w.tolerance
            );
        }
        s.push('\n');
    }
    let total = rows.iter().filter(|r| r.pass != Verdict::NotApplicable).count();
    let pass = rows.iter().filter(|r| r.pass == Verdict::Pass).count();
    let _ = writeln!(s, "total: {pass}/{total} pass");
    s
}

/// Whether every applicable row passes.
pub fn all_pass(rows: &[Row]) -> bool {
    rows.iter().all(|r| r.pass != Verdict::Fail)
}

/// Runs the catalogue (the quick subset when `quick`), families in order.
/// `log` receives one line per family as it finishes.
pub fn catalogue(quick: bool, mut log: impl FnMut(&str)) -> Vec<Row> {
    type Family = fn(bool) -> Vec<Row>;
    let mut families: Vec<(&str, Family)> = vec![
        ("billiard", billiard::rows),
        ("impact", impacts::rows),
        ("incline", incline::rows),
        ("chung_ooi", chung_ooi::rows),
        ("invariant", invariants::rows),
        ("reference", peers::rows),
    ];
    if !quick {
        families.push(("stability", stability::rows));
    }
    let mut rows = Vec::new();
    for (name, f) in families {
        let t = Instant::now();
        let mut r = f(quick);
        let fails = r.iter().filter(|x| x.pass == Verdict::Fail).count();
        log(&format!(
            "{name}: {} checks, {fails} failing, {:.1} s",
            r.len(),
            t.elapsed().as_secs_f64()
        ));
        rows.append(&mut r);
    }
    rows
}

/// `granudem validate`: runs the catalogue, writes `validation.csv` (and
/// `billiard.svg`) under `out`, prints the table; returns whether all pass.
pub fn command(quick: bool, out: &Path, quiet: bool) -> crate::Result<bool> {
    crate::output_dir::check_output_dir(out)?;
    let t = Instant::now();
    let rows = catalogue(quick, |line| {
        if !quiet {
            eprintln!("validate: {line}");
        }
    });
    crate::output_dir::prepare_output_dir(out, quiet)?;
    crate::output_dir::write_atomic(&out.join("validation.csv"), csv(&rows).as_bytes())?;
    if !quick {
        let sweep = stability::LAST_CSV.lock().unwrap_or_else(|e| e.into_inner()).take();
        if let Some(sweep) = sweep {
            crate::output_dir::write_atomic(&out.join("stability.csv"), sweep.as_bytes())?;
        }
    }
    let svg = billiard::figure()?;
    crate::output_dir::write_atomic(&out.join("billiard.svg"), svg.as_bytes())?;
    if !quiet {
        println!("{}", print_table(&rows));
        println!("{}", summary(&rows));
        println!(
            "wrote {} and {} ({:.1} s)",
            out.join("validation.csv").display(),
            out.join("billiard.svg").display(),
            t.elapsed().as_secs_f64()
        );
    }
    Ok(all_pass(&rows))
}
