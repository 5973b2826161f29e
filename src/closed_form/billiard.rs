//! The billiard draw shot (§E1, the paper's Fig. 1): a sphere on a plane
//! with forward velocity v0 and spin ω0 about the axis of rolling (ω > 0
//! rolls forward). With the modified radius R' = R − h (h the static
//! overlap) and κ = 1 + m R'²/I:
//!
//! - slip u0 = v0 − R' ω0; sliding with μk until t1 = |u0|/(μk g κ);
//! - then v1 = v0 − u0/κ (= (5 v0 + 2 R ω0)/7 for R' = R), ω1 = v1/R';
//! - rolling decelerates at a = g tanθr/(1 + I/(m R'²)) until rest at
//!   t_rest = t1 + |v1|/a; then static.

/// The closed-form draw shot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawShot {
    pub v0: f64,
    pub omega0: f64,
    /// Modified radius R' (lever arm), m.
    pub lever: f64,
    pub mass: f64,
    pub inertia: f64,
    pub mu_k: f64,
    pub tan_theta_r: f64,
    pub g: f64,
}

impl DrawShot {
    fn kappa(&self) -> f64 {
        1.0 + self.mass * self.lever * self.lever / self.inertia
    }
    /// Initial slip u0 = v0 − R' ω0, m/s.
    pub fn slip0(&self) -> f64 {
        self.v0 - self.lever * self.omega0
    }
    /// End of sliding t1, s.
    pub fn t1(&self) -> f64 {
        self.slip0().abs() / (self.mu_k * self.g * self.kappa())
    }
    /// Velocity when rolling starts, m/s.
    pub fn v1(&self) -> f64 {
        self.v0 - self.slip0() / self.kappa()
    }
    /// Angular velocity when rolling starts, rad/s.
    pub fn omega1(&self) -> f64 {
        self.v1() / self.lever
    }
    /// Rolling deceleration, m/s².
    pub fn rolling_deceleration(&self) -> f64 {
        self.g * self.tan_theta_r / (1.0 + self.inertia / (self.mass * self.lever * self.lever))
    }
    /// Time of rest, s (infinite without rolling friction).
    pub fn t_rest(&self) -> f64 {
        let a = self.rolling_deceleration();
        if a > 0.0 {
            self.t1() + self.v1().abs() / a
        } else {
            f64::INFINITY
        }
    }
    /// (v, ω) at time t.
    pub fn state(&self, t: f64) -> (f64, f64) {
        let s = self.slip0().signum();
        let t1 = self.t1();
        if t < t1 {
            let v = self.v0 - s * self.mu_k * self.g * t;
            let w = self.omega0 + s * self.mu_k * self.mass * self.g * self.lever * t / self.inertia;
            return (v, w);
        }
        let v1 = self.v1();
        let dv = self.rolling_deceleration() * (t - t1);
        let v = if dv >= v1.abs() { 0.0 } else { v1 - v1.signum() * dv };
        (v, v / self.lever)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_limit_gives_five_sevenths() {
        let r = 0.01;
        let m = 1.0;
        let d = DrawShot {
            v0: 1.0,
            omega0: -50.0,
            lever: r,
            mass: m,
            inertia: 0.4 * m * r * r,
            mu_k: 0.2,
            tan_theta_r: 0.0,
            g: 9.81,
        };
        assert!((d.v1() - (5.0 * 1.0 + 2.0 * r * -50.0) / 7.0).abs() < 1e-14);
        assert!((d.t1() - 2.0 * (1.0 + 0.5) / (7.0 * 0.2 * 9.81)).abs() < 1e-14);
        // Continuity at t1.
        let (v, w) = d.state(d.t1() - 1e-12);
        assert!((v - d.v1()).abs() < 1e-9 && (w - d.omega1()).abs() < 1e-6);
    }
}
