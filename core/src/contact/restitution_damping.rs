//! Viscous damping from a coefficient of restitution, as LIGGGHTS-PUBLIC
//! 3.8.0 writes it for its Hertz and Mindlin springs
//! (`src/normal_model_hertz.h`, `src/tangential_model_history.h`):
//!
//! γ = −2 √(5/6) β √(S m*),   β = ln e / √(ln²e + π²)   (β ≤ 0, γ ≥ 0),
//!
//! with S the spring's stiffness (S_n = 2E*√(R*h) normal, S_t = 8G*√(R*h)
//! tangential). β is the linear spring's: on a Hertz spring the
//! restitution is close to e and nearly independent of the impact speed,
//! not exactly e (Kloss et al., Prog. Comput. Fluid Dyn. 12 (2012) 140).

/// √(5/6), the factor LIGGGHTS writes as `sqrtFiveOverSix`.
pub const SQRT_FIVE_OVER_SIX: f64 = 0.912_870_929_175_276_9;

/// β = ln e / √(ln²e + π²) of a restitution coefficient e ∈ (0, 1] (β = 0 at e = 1).
#[inline]
pub fn beta_from_restitution(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// The restitution coefficient e = exp(π β / √(1 − β²)) of a β (the
/// inverse of [`beta_from_restitution`], to round-off), β ∈ (−1, 0].
#[inline]
pub fn restitution_from_beta(beta: f64) -> f64 {
    (std::f64::consts::PI * beta / (1.0 - beta * beta).sqrt()).exp()
}

/// LIGGGHTS damping coefficient −2√(5/6) β √(S m*) for a stiffness S, kg/s.
#[inline(always)]
pub fn liggghts_damping(beta: f64, stiffness: f64, reduced_mass: f64) -> f64 {
    -2.0 * SQRT_FIVE_OVER_SIX * beta * (stiffness * reduced_mass).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_of_half_and_one() {
        assert_eq!(beta_from_restitution(1.0), 0.0);
        // √5 |β(0.5)| = 0.48177 (reference/settle_cylinder/README.md).
        let b = beta_from_restitution(0.5);
        assert!((5f64.sqrt() * b.abs() - 0.48177).abs() < 1e-5, "{b}");
    }

    #[test]
    fn restitution_from_beta_inverts_beta() {
        assert_eq!(restitution_from_beta(0.0), 1.0);
        for e in [0.05, 0.3, 0.5, 0.9, 0.999] {
            let back = restitution_from_beta(beta_from_restitution(e));
            assert!((back - e).abs() <= 1e-14, "{e}: {back}");
        }
    }
}
