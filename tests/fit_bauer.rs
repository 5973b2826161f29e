//! Validation of the Bauer fit (SPEC §E7) and of the `fit` command's output.
//!
//! (a) recovery of (e0, h_s, n) from noise-free Bauer curves of real sands
//!     and of a DEM-like elastic packing;
//! (b) coverage of the 95% intervals under 1% relative noise in e;
//! (c) the Herle & Gudehus two-point estimate and its finite-difference error;
//! (d) degenerate curves: clean errors, never a panic or a NaN;
//! (e) `fit_curve_file` writes a complete `fit.json`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use granudem::fit::{bauer_void_ratio, fit_bauer, fit_curve_file, two_point_estimate, BauerFit};
use granudem::Error;

/// A material on Bauer's law.
#[derive(Clone, Copy, Debug)]
struct Material {
    name: &'static str,
    e0: f64,
    h_s_pa: f64,
    n: f64,
}

/// Hochstetten sand (Herle & Gudehus 1999): h_s = 1000 MPa, n = 0.25.
const HOCHSTETTEN: Material = Material {
    name: "Hochstetten sand",
    e0: 0.95,
    h_s_pa: 1000e6,
    n: 0.25,
};
/// Karlsruhe sand (von Wolffersdorff 1996): h_s = 5800 MPa, n = 0.28.
const KARLSRUHE: Material = Material {
    name: "Karlsruhe sand",
    e0: 0.84,
    h_s_pa: 5800e6,
    n: 0.28,
};
/// Elastic Hertzian spheres (notes §3 effective-medium estimate): n → 2/3,
/// h_s ≈ 0.1 E*; here E* = 1 GPa, n = 0.6.
const DEM_SPHERES: Material = Material {
    name: "elastic DEM spheres",
    e0: 0.7,
    h_s_pa: 0.1 * 1e9,
    n: 0.6,
};

/// `count` pressures log-spaced from 10 kPa to 10 MPa (SPEC §E6 default).
fn pressures(count: usize) -> Vec<f64> {
    (0..count)
        .map(|i| 1e4 * 1e3f64.powf(i as f64 / (count - 1) as f64))
        .collect()
}

fn curve(m: Material, p: &[f64]) -> Vec<f64> {
    p.iter().map(|&p| bauer_void_ratio(p, m.e0, m.h_s_pa, m.n)).collect()
}

fn rel(measured: f64, expected: f64) -> f64 {
    (measured / expected - 1.0).abs()
}

fn contains(ci: Option<(f64, f64)>, truth: f64) -> bool {
    ci.is_some_and(|(lo, hi)| lo <= truth && truth <= hi)
}

/// SplitMix64 (Steele, Lea & Flood 2014) with Box–Muller normals.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// A fresh, empty directory under the system temp dir.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("granudem-fit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_csv(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("curve.csv");
    std::fs::write(&path, text).unwrap();
    path
}

fn assert_all_finite(fit: &BauerFit) {
    let mut values = vec![fit.e0, fit.h_s_pa, fit.n, fit.rmse];
    for (lo, hi) in [fit.e0_ci95, fit.h_s_ci95, fit.n_ci95].into_iter().flatten() {
        values.extend([lo, hi]);
    }
    assert!(values.iter().all(|v| v.is_finite()), "non-finite value in {fit:?}");
}

// (a) ------------------------------------------------------------------------

#[test]
fn recovers_parameters_from_noise_free_curves() {
    for m in [HOCHSTETTEN, KARLSRUHE, DEM_SPHERES] {
        for count in [12, 14, 16] {
            let p = pressures(count);
            let fit = fit_bauer(&p, &curve(m, &p)).unwrap();
            let errors = [rel(fit.e0, m.e0), rel(fit.h_s_pa, m.h_s_pa), rel(fit.n, m.n)];
            println!(
                "{} ({count} points): rel. errors e0 {:.1e}, h_s {:.1e}, n {:.1e}, rmse {:.1e}; {}",
                m.name, errors[0], errors[1], errors[2], fit.rmse, fit.message
            );
            assert!(fit.converged, "{}: not converged: {}", m.name, fit.message);
            assert_all_finite(&fit);
            assert_eq!(fit.points, count);
            for (k, (measured, expected)) in [(fit.e0, m.e0), (fit.h_s_pa, m.h_s_pa), (fit.n, m.n)]
                .into_iter()
                .enumerate()
            {
                assert!(
                    errors[k] < 1e-4,
                    "{} ({count} points), {}: measured {measured:.8e}, expected {expected:.8e}, \
                     rel. error {:.2e} > 1e-4",
                    m.name,
                    ["e0", "h_s", "n"][k],
                    errors[k]
                );
            }
            assert!(fit.rmse < 1e-10, "{}: rmse {:.2e} on exact data", m.name, fit.rmse);
        }
    }
}

// (b) ------------------------------------------------------------------------

/// How the synthetic noise scales.
#[derive(Clone, Copy, Debug)]
enum Noise {
    /// e_i (1 + σ z_i): relative, as the brief specifies.
    Relative(f64),
    /// e_i + σ z_i: homoscedastic, what unweighted least squares assumes.
    Absolute(f64),
}

struct Coverage {
    converged: u32,
    e0: f64,
    h_s: f64,
    n: f64,
}

const SEEDS: u64 = 1000;

/// Fits `SEEDS` noisy copies of a 14-point curve of `m`; the fraction of
/// 95% intervals that contain the truth.
fn coverage(m: Material, noise: Noise) -> Coverage {
    let p = pressures(14);
    let exact = curve(m, &p);
    let (mut converged, mut e0, mut h_s, mut n) = (0, 0, 0, 0);
    for seed in 0..SEEDS {
        let mut rng = SplitMix64(seed ^ 0x5EED_0000);
        let e: Vec<f64> = exact
            .iter()
            .map(|&e| match noise {
                Noise::Relative(s) => e * (1.0 + s * rng.normal()),
                Noise::Absolute(s) => e + s * rng.normal(),
            })
            .collect();
        let fit = fit_bauer(&p, &e).unwrap();
        assert_all_finite(&fit);
        converged += fit.converged as u32;
        e0 += contains(fit.e0_ci95, m.e0) as u32;
        h_s += contains(fit.h_s_ci95, m.h_s_pa) as u32;
        n += contains(fit.n_ci95, m.n) as u32;
    }
    let frac = |c: u32| c as f64 / SEEDS as f64;
    let c = Coverage {
        converged,
        e0: frac(e0),
        h_s: frac(h_s),
        n: frac(n),
    };
    println!(
        "{} with {noise:?} noise, {SEEDS} seeds: converged {}, coverage e0 {:.3}, h_s {:.3}, n {:.3}",
        m.name, c.converged, c.e0, c.h_s, c.n
    );
    c
}

/// Binomial σ of a 95% coverage measured on `SEEDS` trials (0.0069 for 1000).
///
/// Resolution: with 8000 seeds (measured once, not run in CI) the coverages
/// of the linearised intervals were 0.940–0.961 over the three materials and
/// both noise models (e.g. Hochstetten, relative: e0 0.944, h_s 0.961,
/// n 0.957; DEM, absolute: 0.948, 0.950, 0.951). Wald intervals of a
/// nonlinear fit on 14 points are exact only to about ±1 point of coverage,
/// so 1000 seeds and ±3σ = ±2.1 points is the resolution at which "95%" is
/// a claim this method meets; a gross error (z instead of t: ≈ 0.924 on
/// 11 dof, variance off by 2×) still falls outside the band.
fn coverage_sigma() -> f64 {
    (0.95 * 0.05 / SEEDS as f64).sqrt()
}

#[test]
fn intervals_cover_the_truth_under_one_percent_noise() {
    let started = Instant::now();
    let band = 3.0 * coverage_sigma();
    let cases = [
        (HOCHSTETTEN, Noise::Relative(0.01)),
        (KARLSRUHE, Noise::Relative(0.01)),
        // 1% of e0, homoscedastic.
        (DEM_SPHERES, Noise::Absolute(0.01 * DEM_SPHERES.e0)),
    ];
    for (m, noise) in cases {
        let c = coverage(m, noise);
        assert_eq!(
            c.converged, SEEDS as u32,
            "{}: some noisy fits did not converge",
            m.name
        );
        for (what, measured) in [("h_s", c.h_s), ("n", c.n), ("e0", c.e0)] {
            assert!(
                (measured - 0.95).abs() <= band,
                "{} ({noise:?}): coverage of the 95% interval of {what} is {measured:.3}, \
                 expected 0.950 ± {band:.3} (3 binomial σ)",
                m.name
            );
        }
    }
    println!("coverage test: {:.2} s", started.elapsed().as_secs_f64());
}

/// With relative noise the variance is not constant, and on the DEM curve e
/// falls by 40% (sands: 20–30%), so the pooled s² overstates the noise at
/// high p, where h_s is decided: the h_s interval is conservative (measured
/// coverage ≈ 0.98). Assert only that it never under-covers.
#[test]
fn intervals_are_conservative_under_relative_noise_on_a_steep_curve() {
    let band = 3.0 * coverage_sigma();
    let c = coverage(DEM_SPHERES, Noise::Relative(0.01));
    assert_eq!(c.converged, SEEDS as u32);
    for (what, measured) in [("h_s", c.h_s), ("n", c.n), ("e0", c.e0)] {
        assert!(
            measured >= 0.95 - band,
            "{}: coverage of {what} is {measured:.3} < {:.3}",
            DEM_SPHERES.name,
            0.95 - band
        );
    }
}

// (c) ------------------------------------------------------------------------

/// The two-point estimate with C_c replaced by its central difference to
/// leading order, C_c,h = C_c − (h²/6)·d³e/ds³ (s = ln p), where for Bauer's
/// law d³e/ds³ = −e n³ t (1 − 3t + t²), t = (3p/h_s)^n. Returns (n, h_s).
fn two_point_leading_order(m: Material, p1: f64, p2: f64, h: f64) -> (f64, f64) {
    let at = |p: f64| {
        let t = (3.0 * p / m.h_s_pa).powf(m.n);
        let e = bauer_void_ratio(p, m.e0, m.h_s_pa, m.n);
        let cc = e * m.n * t;
        let e3 = -e * m.n.powi(3) * t * (1.0 - 3.0 * t + t * t);
        (e, cc - h * h / 6.0 * e3)
    };
    let ((e1, cc1), (e2, cc2)) = (at(p1), at(p2));
    let n = (e1 * cc2 / (e2 * cc1)).ln() / (p2 / p1).ln();
    (n, 3.0 * p1 * (n * e1 / cc1).powf(1.0 / n))
}

#[test]
fn two_point_estimate_recovers_n_and_h_s() {
    // Counts 13, 25, 49 put data points exactly at 1/4 and 3/4 of the log
    // range, so the estimate uses the same pressures and only the spacing
    // h = ln(1000)/(count − 1) of the finite difference changes.
    let (p1, p2) = (1e4 * 1e3f64.powf(0.25), 1e4 * 1e3f64.powf(0.75));
    for m in [HOCHSTETTEN, KARLSRUHE, DEM_SPHERES] {
        let mut previous: Option<(f64, f64)> = None;
        for count in [13, 25, 49] {
            let p = pressures(count);
            let tp = two_point_estimate(&p, &curve(m, &p)).unwrap();
            assert!((tp.p1_pa / p1 - 1.0).abs() < 1e-12, "p1 = {}", tp.p1_pa);
            assert!((tp.p2_pa / p2 - 1.0).abs() < 1e-12, "p2 = {}", tp.p2_pa);
            let h = 1e3f64.ln() / (count - 1) as f64;
            let (lead_n, lead_h) = two_point_leading_order(m, p1, p2, h);
            let (err_n, err_h) = (rel(tp.n, m.n), rel(tp.h_s_pa, m.h_s_pa));
            let (pred_n, pred_h) = (rel(lead_n, m.n), rel(lead_h, m.h_s_pa));
            println!(
                "{} ({count} points): two-point n = {:.6} (rel. error {err_n:.3e}, leading-order \
                 prediction {pred_n:.3e}), h_s = {:.6e} Pa (rel. error {err_h:.3e}, prediction \
                 {pred_h:.3e})",
                m.name, tp.n, tp.h_s_pa
            );
            // The error is the finite-difference truncation error: it matches
            // the h² term to within the O(h⁴) remainder.
            for (what, err, pred) in [("n", err_n, pred_n), ("h_s", err_h, pred_h)] {
                assert!(
                    (err / pred - 1.0).abs() < TWO_POINT_PREDICTION_TOLERANCE,
                    "{} ({count} points): two-point {what} rel. error {err:.3e}, leading-order \
                     truncation predicts {pred:.3e}",
                    m.name
                );
            }
            if count == 13 {
                let (tol_n, tol_h) = TWO_POINT_TOLERANCE_13;
                assert!(
                    err_n < tol_n && err_h < tol_h,
                    "{} (13 points): two-point n = {} (expected {}, rel. error {err_n:.2e}, \
                     tolerance {tol_n:.0e}), h_s = {:.4e} (expected {:.4e}, rel. error \
                     {err_h:.2e}, tolerance {tol_h:.0e})",
                    m.name,
                    tp.n,
                    m.n,
                    tp.h_s_pa,
                    m.h_s_pa
                );
            }
            // Second order: halving h divides the error by about 4.
            if let Some((prev_n, prev_h)) = previous {
                let (ratio_n, ratio_h) = (prev_n / err_n, prev_h / err_h);
                println!("  error ratio on halving h: n {ratio_n:.3}, h_s {ratio_h:.3}");
                for (what, ratio) in [("n", ratio_n), ("h_s", ratio_h)] {
                    assert!(
                        (3.8..4.2).contains(&ratio),
                        "{}: {what} error ratio {ratio:.3} on halving h, expected ≈ 4 (O(h²))",
                        m.name
                    );
                }
            }
            previous = Some((err_n, err_h));
        }
    }
}

/// Relative mismatch allowed between the measured two-point error and its
/// leading-order (h²) prediction.
/// Measured: at most 2.4% at 13 points (DEM spheres, h_s), falling as h².
const TWO_POINT_PREDICTION_TOLERANCE: f64 = 0.05;

/// Tolerance (rel. n, rel. h_s) of the two-point estimate on 13 points
/// (h = 0.576): the largest leading-order truncation errors of the three
/// materials, 4.0e-3 in n and 1.18e-2 in h_s (DEM spheres: the largest n,
/// so the largest d³e/ds³), plus the 5% O(h⁴) margin, rounded up. Measured:
/// Hochstetten 1.6e-3 / 1.6e-3, Karlsruhe 1.1e-3 / 5.4e-3, DEM 4.1e-3 /
/// 1.16e-2. h_s errs more than n because h_s = 3p1 (n e1/C_c1)^(1/n)
/// amplifies relative errors by 1/n.
const TWO_POINT_TOLERANCE_13: (f64, f64) = (5e-3, 1.5e-2);

// (d) ------------------------------------------------------------------------

#[test]
fn degenerate_curves_fail_cleanly() {
    let p = pressures(12);
    let good = curve(HOCHSTETTEN, &p);
    let mut negative_p = p.clone();
    negative_p[4] = -5e4;
    let mut nan_e = good.clone();
    nan_e[3] = f64::NAN;
    let increasing: Vec<f64> = good.iter().rev().copied().collect();
    let flat = vec![0.8; 12];

    let cases: [(&str, Vec<f64>, Vec<f64>, &str); 5] = [
        ("three points", p[..3].to_vec(), good[..3].to_vec(), "curve"),
        ("negative pressure", negative_p, good.clone(), "curve.p_pa[4]"),
        ("NaN void ratio", p.clone(), nan_e, "curve.e[3]"),
        ("increasing curve", p.clone(), increasing, "curve.e"),
        ("flat curve", p.clone(), flat, "curve.e"),
    ];
    for (name, p, e, expected_field) in cases {
        match fit_bauer(&p, &e) {
            Err(Error::Input { field, value, reason }) => {
                println!("{name}: `{field}` = {value}: {reason}");
                assert_eq!(field, expected_field, "{name}: wrong field named");
            }
            Err(other) => panic!("{name}: expected Error::Input, got {other}"),
            Ok(fit) => panic!("{name}: expected an error, got {fit:?}"),
        }
        assert!(two_point_estimate(&p, &e).is_err(), "{name}: two-point accepted it");
    }

    // Decreasing but not Bauer-shaped: flat, then a cliff at the last point.
    // The least squares wants n → ∞; the fit must say it did not converge.
    let mut cliff = vec![0.8; 12];
    cliff[11] = 0.05;
    let fit = fit_bauer(&p, &cliff).unwrap();
    println!("cliff: converged {}, message: {}", fit.converged, fit.message);
    assert!(!fit.converged, "cliff curve reported as converged: {fit:?}");
    assert!(!fit.message.is_empty());
    assert_all_finite(&fit);
    assert_eq!(fit.n_ci95, None);
}

#[test]
fn degenerate_files_write_no_nan_and_no_partial_output() {
    let p = pressures(12);
    let good = curve(HOCHSTETTEN, &p);
    let rows = |p: &[f64], e: &[String]| -> String {
        let mut text = String::from("p_pa,e\n");
        for (p, e) in p.iter().zip(e) {
            text.push_str(&format!("{p:e},{e}\n"));
        }
        text
    };
    let fmt = |e: &[f64]| -> Vec<String> { e.iter().map(|v| format!("{v}")).collect() };
    let mut nan = fmt(&good);
    nan[3] = "NaN".into();
    let mut negative = p.clone();
    negative[4] = -5e4;
    let mut cliff = vec![0.8; 12];
    cliff[11] = 0.05;
    let cases = [
        ("three-points", rows(&p[..3], &fmt(&good[..3])), Some("curve.csv")),
        (
            "negative-p",
            rows(&negative, &fmt(&good)),
            Some("curve.csv line 6 column p_pa"),
        ),
        ("nan-e", rows(&p, &nan), Some("curve.csv line 5 column e")),
        (
            "increasing",
            rows(&p, &fmt(&good.iter().rev().copied().collect::<Vec<_>>())),
            Some("curve.csv column e"),
        ),
        ("flat", rows(&p, &fmt(&[0.8; 12])), Some("curve.csv column e")),
        ("cliff", rows(&p, &fmt(&cliff)), None),
    ];
    for (name, text, expected_field) in cases {
        let dir = temp_dir(name);
        let out = dir.join("out");
        let result = fit_curve_file(&write_csv(&dir, &text), &out, true);
        match (result, expected_field) {
            (Err(Error::Input { field, value, .. }), Some(expected)) => {
                println!("{name}: `{field}` = {value}");
                assert_eq!(field, expected, "{name}");
                assert!(!out.join("fit.json").exists(), "{name}: fit.json written on error");
            }
            (Ok(report), None) => {
                assert!(!report.bauer.converged, "{name}: {report:?}");
                let json = std::fs::read_to_string(out.join("fit.json")).unwrap();
                let value: serde_json::Value = serde_json::from_str(&json).unwrap();
                assert!(!json.contains("NaN") && !json.contains("inf"), "{name}: {json}");
                for key in ["e0", "h_s_pa", "n", "rmse"] {
                    assert!(value[key].as_f64().is_some_and(f64::is_finite), "{name}: {key}");
                }
                assert_eq!(value["converged"], false);
                assert!(!value["message"].as_str().unwrap().is_empty());
            }
            (other, expected) => panic!("{name}: got {other:?}, expected field {expected:?}"),
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

// (e) ------------------------------------------------------------------------

#[test]
fn fit_curve_file_writes_every_key() {
    let dir = temp_dir("full");
    let p = pressures(14);
    let mut rng = SplitMix64(7);
    let mut text = String::from("step,e,p_pa,coordination\n");
    for (i, (&p, e)) in p.iter().zip(curve(DEM_SPHERES, &p)).enumerate() {
        let e = e * (1.0 + 0.002 * rng.normal());
        text.push_str(&format!("{i},{e},{p},{}\n", 4.0 + 0.1 * i as f64));
    }
    let out = dir.join("results").join("fit");
    let report = fit_curve_file(&write_csv(&dir, &text), &out, true).unwrap();
    println!("{report}");

    let json = std::fs::read_to_string(out.join("fit.json")).unwrap();
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    for key in ["e0", "h_s_pa", "n", "rmse"] {
        assert!(
            value[key].as_f64().is_some_and(|v| v.is_finite() && v > 0.0),
            "{key} in {json}"
        );
    }
    for key in ["e0_ci95", "h_s_pa_ci95", "n_ci95"] {
        let ci = value[key].as_array().unwrap_or_else(|| panic!("{key} in {json}"));
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo < hi, "{key}: {ci:?}");
    }
    assert_eq!(value["points"], 14);
    assert_eq!(value["converged"], true);
    assert!(value["message"].is_string());
    let two_point = &value["two_point"];
    for key in ["n", "h_s_pa", "p1_pa", "p2_pa"] {
        assert!(
            two_point[key].as_f64().is_some_and(|v| v.is_finite() && v > 0.0),
            "two_point.{key} in {json}"
        );
    }
    // Within 0.2% noise the fit must be close to the truth.
    assert!(rel(report.bauer.n, DEM_SPHERES.n) < 0.1, "{report:?}");
    // The temporary file was renamed away; the folder is marked as granudem's.
    let mut leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    leftovers.sort();
    assert_eq!(
        leftovers,
        vec![
            std::ffi::OsString::from(granudem::output_dir::MARKER),
            std::ffi::OsString::from("fit.json")
        ]
    );

    // A second run replaces the file, still complete.
    fit_curve_file(&dir.join("curve.csv"), &out, true).unwrap();
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert_eq!(again, value);

    // Missing column and unparsable cell.
    let missing = fit_curve_file(&write_csv(&dir, "p_pa,void\n1e4,0.9\n"), &dir.join("o2"), true);
    assert!(
        matches!(&missing, Err(Error::Input { field, .. }) if field == "curve.csv column e"),
        "{missing:?}"
    );
    let bad = fit_curve_file(&write_csv(&dir, "p_pa,e\n1e4,0.9\n1e5,0.8x\n"), &dir.join("o3"), true);
    match bad {
        Err(Error::Input { field, value, .. }) => {
            assert_eq!(field, "curve.csv line 3 column e");
            assert_eq!(value, "`0.8x`");
        }
        other => panic!("{other:?}"),
    }
    assert!(!dir.join("o3").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
