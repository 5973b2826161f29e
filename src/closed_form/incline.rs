//! Sphere on an incline of slope α (§E4), rigid limit R' = R:
//!
//! - at rest while tanα ≤ tanθr (the definition of the rolling angle);
//! - rolling without slip above it, at a = (5/7) g (sinα − cosα tanθr),
//!   as long as the static friction needed, (2/7) m g sinα + (5/7) m g cosα
//!   tanθr, stays below μs m g cosα (tanα ≤ 3.5 μs for θr = 0);
//! - sliding otherwise, at a = g (sinα − μk cosα).

/// Regime of a sphere released at rest on an incline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Regime {
    Rest,
    Rolling,
    Sliding,
}

/// The regime and acceleration along the slope, m/s².
pub fn motion(alpha: f64, g: f64, mu_s: f64, mu_k: f64, tan_theta_r: f64) -> (Regime, f64) {
    let (s, c) = alpha.sin_cos();
    if s / c <= tan_theta_r {
        return (Regime::Rest, 0.0);
    }
    let needed = 2.0 / 7.0 * s + 5.0 / 7.0 * c * tan_theta_r;
    if needed <= mu_s * c {
        (Regime::Rolling, 5.0 / 7.0 * g * (s - c * tan_theta_r))
    } else {
        (Regime::Sliding, g * (s - mu_k * c))
    }
}
