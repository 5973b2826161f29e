//! Elastic Hertz impact (§E2): for k = (4/3) E* √R*, reduced mass m*,
//! impact speed v0, the maximum overlap h_max = (15 m* v0²/(16 E* √R*))^{2/5}
//! and the contact time t_c = 2.9432 h_max/v0 (the constant is
//! 2 ∫0^1 dx/√(1 − x^{5/2}) = 2.94320…); the rebound speed equals v0.

pub use crate::timestep::hertz_impact;

/// 2 ∫0^1 dx/√(1 − x^{5/2}), computed (not quoted): Gauss–Chebyshev-like
/// substitution x = 1 − s², which removes the endpoint singularity.
pub fn contact_time_constant() -> f64 {
    // x = 1 − s² ⇒ dx = −2s ds; 1 − x^{5/2} ≈ (5/2)(1−x) near x = 1.
    let n = 200_000;
    let mut sum = 0.0;
    for k in 0..n {
        let s = (k as f64 + 0.5) / n as f64;
        let x: f64 = 1.0 - s * s;
        sum += 2.0 * s / (1.0 - x.powf(2.5)).sqrt();
    }
    2.0 * sum / n as f64
}

#[cfg(test)]
mod tests {
    #[test]
    fn constant_is_2_9432() {
        let c = super::contact_time_constant();
        assert!((c - 2.9432).abs() < 1e-4, "{c}");
    }
}
