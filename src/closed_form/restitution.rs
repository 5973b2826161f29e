//! Restitution of the viscoelastic Hertz contact (§M1 with γn > 0, §E2):
//! the Padé approximant of Müller & Pöschel (PRE 84, 021302, 2011), with
//! β = γn (m*/k)^{3/5}, k = (4/3) E* √R*, v* = β^{1/2} v0^{1/10}:
//!
//! e = (1 + 1.07232 v* + 0.574198 v*² + 0.141552 v*³) /
//!     (1 + 1.07232 v* + 1.72765 v*² + 1.37842 v*³ + 1.19449 v*⁴ + 0.467273 v*⁵ + 0.235585 v*⁶).
//!
//! The approximant is for the clamped (no attraction) force. A second
//! reference, [`ode_restitution`], integrates the two-body equation
//! m* ḧ = −k h^{3/2} − m* γn √h ḣ to high accuracy (adaptive RK45 with the
//! contact end located by bisection), with or without the clamp.

/// β = γn (m*/k)^{3/5} (so that v* = β^{1/2} v0^{1/10}).
pub fn beta(gamma_n: f64, reduced_mass: f64, stiffness: f64) -> f64 {
    gamma_n * (reduced_mass / stiffness).powf(0.6)
}

/// The Padé approximant e(v*).
pub fn pade(v_star: f64) -> f64 {
    let v = v_star;
    let num = 1.0 + 1.07232 * v + 0.574198 * v * v + 0.141552 * v.powi(3);
    let den = 1.0
        + 1.07232 * v
        + 1.72765 * v * v
        + 1.37842 * v.powi(3)
        + 1.19449 * v.powi(4)
        + 0.467273 * v.powi(5)
        + 0.235585 * v.powi(6);
    num / den
}

/// e(v0) by the Padé approximant.
pub fn pade_restitution(gamma_n: f64, reduced_mass: f64, stiffness: f64, v0: f64) -> f64 {
    pade(beta(gamma_n, reduced_mass, stiffness).sqrt() * v0.powf(0.1))
}

/// The γn at which the Padé approximant gives the restitution `e`, with
/// 0 < e < 1, at impact speed `v0`: the v* of e by bisection (e(v*) falls
/// from 1 at v* = 0 towards 0), then γn = v*² v0^{−1/5} (k/m*)^{3/5}, the
/// inverse of [`pade_restitution`].
pub fn gamma_n_for_restitution(e: f64, reduced_mass: f64, stiffness: f64, v0: f64) -> f64 {
    assert!(e > 0.0 && e < 1.0, "a restitution strictly between 0 and 1, not {e}");
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while pade(hi) > e {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if pade(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let v_star = 0.5 * (lo + hi);
    v_star * v_star / v0.powf(0.2) / (reduced_mass / stiffness).powf(0.6)
}

/// e(v0) by integrating ḧ = −(k/m*) h^{3/2} − γn √h ḣ from h = 0, ḣ = v0 to
/// separation (h = 0 again, or zero force when `clamp`). Dimensionless form:
/// h = h0 x, t = (h0/v0) τ with h0 = (m* v0²/k)^{2/5}, so that
/// x'' = −x^{3/2} − b √x x', b = γn √h0 h0/v0 … = β v0^{1/5}.
pub fn ode_restitution(gamma_n: f64, reduced_mass: f64, stiffness: f64, v0: f64, clamp: bool) -> f64 {
    let b = beta(gamma_n, reduced_mass, stiffness) * v0.powf(0.2);
    // State (x, y = x'), y(0) = 1.
    let f = |x: f64, y: f64| -> f64 {
        let xp = x.max(0.0);
        let a = -xp.powf(1.5) - b * xp.sqrt() * y;
        if clamp && a > 0.0 {
            0.0
        } else {
            a
        }
    };
    let rk4 = |x: f64, y: f64, h: f64| -> (f64, f64) {
        let (k1x, k1y) = (y, f(x, y));
        let (k2x, k2y) = (y + 0.5 * h * k1y, f(x + 0.5 * h * k1x, y + 0.5 * h * k1y));
        let (k3x, k3y) = (y + 0.5 * h * k2y, f(x + 0.5 * h * k2x, y + 0.5 * h * k2y));
        let (k4x, k4y) = (y + h * k3y, f(x + h * k3x, y + h * k3y));
        (
            x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            y + h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y),
        )
    };
    // The contact ends when x returns to 0 (unclamped), or when the force
    // would turn attractive (clamped): then the spheres fly apart at y.
    let separated = |x: f64, y: f64| -> bool {
        x <= 0.0 || (clamp && y < 0.0 && -x.max(0.0).powf(1.5) - b * x.max(0.0).sqrt() * y >= 0.0)
    };
    let h = 1e-5;
    let (mut x, mut y) = (0.0, 1.0);
    let mut t = 0.0;
    // First step leaves x = 0.
    let (nx, ny) = rk4(x, y, h);
    x = nx;
    y = ny;
    t += h;
    loop {
        let (nx, ny) = rk4(x, y, h);
        if separated(nx, ny) && y < 0.0 {
            // Bisect the step for the separation point.
            let (mut lo, mut hi) = (0.0, h);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                let (mx, my) = rk4(x, y, mid);
                if separated(mx, my) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let (_, ey) = rk4(x, y, hi);
            return -ey;
        }
        x = nx;
        y = ny;
        t += h;
        if t > 100.0 {
            return f64::NAN;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elastic_limit_is_one() {
        assert!((pade(0.0) - 1.0).abs() < 1e-15);
        let e = ode_restitution(0.0, 1.0, 1.0, 1.0, true);
        assert!((e - 1.0).abs() < 1e-8, "{e}");
    }

    /// γn for a restitution gives that restitution back through the Padé
    /// approximant, and more damping gives less restitution.
    #[test]
    fn gamma_n_for_restitution_inverts_the_pade() {
        let (m, k) = (5.236e-6, 7.95e4);
        let mut last = 0.0;
        for &e in &[0.95, 0.8, 0.5, 0.2, 0.05] {
            for &v0 in &[0.1, 0.5, 3.0] {
                let g = gamma_n_for_restitution(e, m, k, v0);
                let back = pade_restitution(g, m, k, v0);
                assert!((back - e).abs() < 1e-12, "e = {e}, v0 = {v0}: {back}");
            }
            let g = gamma_n_for_restitution(e, m, k, 0.5);
            assert!(g > last, "e = {e}: gamma_n {g} not above {last}");
            last = g;
        }
    }

    /// The Padé approximant and the ODE agree (clamped force) to the
    /// approximant's quoted accuracy.
    #[test]
    fn pade_matches_ode() {
        for &vs in &[0.1, 0.3, 0.6, 1.0] {
            // Choose b = v*², i.e. β v0^{1/5} = v*² with v0 = 1, k = m = 1.
            let gamma = vs * vs;
            let e_ode = ode_restitution(gamma, 1.0, 1.0, 1.0, true);
            let e_pade = pade(vs);
            assert!((e_ode - e_pade).abs() < 5e-3, "v* = {vs}: ODE {e_ode} vs Padé {e_pade}");
        }
    }
}
