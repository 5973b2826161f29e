//! Student's t distribution: the quantile used for the 95% intervals.
//!
//! The CDF for ν degrees of freedom is, for t ≥ 0,
//! F(t) = 1 − ½ I_x(ν/2, ½) with x = ν/(ν + t²), where I_x(a, b) is the
//! regularised incomplete beta function (Abramowitz & Stegun 26.7.1,
//! 26.5.27). I_x is evaluated by its continued fraction with the modified
//! Lentz method (Press et al., Numerical Recipes, §6.4) and ln Γ by the
//! Lanczos approximation (g = 7, 9 terms). The quantile is found by
//! bisection on t, to a relative 1e-13: far tighter than the 1e-4 needed.

/// The p-quantile of Student's t with `dof` degrees of freedom (dof > 0,
/// need not be an integer), e.g. `student_t_quantile(0.975, 10.0)` ≈ 2.228139.
/// `None` when p ∉ (0, 1) or dof is not a finite positive number.
pub fn student_t_quantile(p: f64, dof: f64) -> Option<f64> {
    if !(p > 0.0 && p < 1.0 && dof.is_finite() && dof > 0.0) {
        return None;
    }
    if p == 0.5 {
        return Some(0.0);
    }
    if p < 0.5 {
        return student_t_quantile(1.0 - p, dof).map(|t| -t);
    }
    // Bracket, then bisect: F is increasing in t.
    let mut lo = 0.0;
    let mut hi = 1.0;
    while student_t_cdf(hi, dof) < p {
        lo = hi;
        hi *= 2.0;
        if !hi.is_finite() {
            return None;
        }
    }
    for _ in 0..400 {
        let mid = 0.5 * (lo + hi);
        if student_t_cdf(mid, dof) < p {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-13 * hi {
            break;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The CDF of Student's t with `dof` degrees of freedom.
pub fn student_t_cdf(t: f64, dof: f64) -> f64 {
    if t.is_nan() || dof.is_nan() || dof <= 0.0 {
        return f64::NAN;
    }
    if t.is_infinite() {
        return if t > 0.0 { 1.0 } else { 0.0 };
    }
    let x = dof / (dof + t * t);
    let tail = 0.5 * regularized_incomplete_beta(0.5 * dof, 0.5, x);
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

/// I_x(a, b) for a, b > 0 and x ∈ [0, 1].
pub(crate) fn regularized_incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (-x).ln_1p();
    let front = ln_front.exp();
    // The continued fraction converges fast for x < (a+1)/(a+b+2); use the
    // symmetry I_x(a,b) = 1 − I_{1−x}(b,a) on the other side.
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_continued_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_continued_fraction(b, a, 1.0 - x) / b
    }
}

/// Continued fraction for I_x(a, b) (Numerical Recipes `betacf`), modified Lentz.
fn beta_continued_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    const EPS: f64 = 1e-16;
    let qab = a + b;
    let qap = a + 1.0;
    let qam = a - 1.0;
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=20_000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < EPS {
            break;
        }
    }
    h
}

/// ln Γ(x) for x > 0: Lanczos approximation, g = 7, n = 9 (relative error ~1e-15),
/// with the reflection formula below ½.
pub(crate) fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEF: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Γ(x)Γ(1−x) = π / sin(πx)
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).abs().ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = COEF[0];
    for (i, &c) in COEF.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_matches_factorials_and_half_integers() {
        let mut fact = 1.0_f64;
        for k in 1..20 {
            // Γ(k+1) = k!
            fact *= k as f64;
            let got = ln_gamma(k as f64 + 1.0);
            assert!((got - fact.ln()).abs() < 1e-12 * fact.ln().max(1.0), "k = {k}");
        }
        // Γ(1/2) = √π
        let sqrt_pi_ln = 0.5 * std::f64::consts::PI.ln();
        assert!((ln_gamma(0.5) - sqrt_pi_ln).abs() < 1e-14);
        // Γ(1/4) = 3.625609908221908...
        assert!((ln_gamma(0.25) - 3.625_609_908_221_908_f64.ln()).abs() < 1e-13);
    }

    #[test]
    fn closed_forms_for_one_and_two_degrees_of_freedom() {
        for &p in &[0.6, 0.75, 0.9, 0.95, 0.975, 0.995, 0.9995] {
            // ν = 1 is Cauchy: t = tan(π(p − ½)).
            let cauchy = (std::f64::consts::PI * (p - 0.5)).tan();
            let got = student_t_quantile(p, 1.0).unwrap();
            assert!((got - cauchy).abs() < 1e-10 * cauchy, "ν=1 p={p}: {got} vs {cauchy}");
            // ν = 2: t = (2p − 1)/√(2p(1 − p)).
            let two = (2.0 * p - 1.0) / (2.0 * p * (1.0 - p)).sqrt();
            let got = student_t_quantile(p, 2.0).unwrap();
            assert!((got - two).abs() < 1e-10 * two, "ν=2 p={p}: {got} vs {two}");
        }
    }

    #[test]
    fn tabulated_975_quantiles() {
        // Standard tables (e.g. NIST/SEMATECH e-Handbook 1.3.6.7.2), 6 decimals.
        let table = [
            (3.0, 3.182446),
            (5.0, 2.570582),
            (9.0, 2.262157),
            (10.0, 2.228139),
            (13.0, 2.160369),
            (30.0, 2.042272),
            (100.0, 1.983972),
        ];
        for (dof, expected) in table {
            let got = student_t_quantile(0.975, dof).unwrap();
            assert!(
                (got - expected).abs() < 2e-6,
                "t_0.975({dof}) = {got}, table {expected}"
            );
        }
        // Large ν tends to the normal quantile 1.959964.
        let got = student_t_quantile(0.975, 1e6).unwrap();
        assert!((got - 1.959_964).abs() < 1e-5, "{got}");
    }

    #[test]
    fn quantile_inverts_cdf_and_is_antisymmetric() {
        for &dof in &[0.5, 1.0, 3.0, 7.5, 40.0] {
            for &p in &[0.01, 0.2, 0.5, 0.8, 0.975] {
                let t = student_t_quantile(p, dof).unwrap();
                assert!((student_t_cdf(t, dof) - p).abs() < 1e-12, "dof {dof} p {p}");
                let neg = student_t_quantile(1.0 - p, dof).unwrap();
                assert!((t + neg).abs() < 1e-12 * t.abs().max(1.0));
            }
        }
        assert_eq!(student_t_quantile(1.0, 3.0), None);
        assert_eq!(student_t_quantile(0.5, 0.0), None);
        assert_eq!(student_t_quantile(f64::NAN, 3.0), None);
    }
}
