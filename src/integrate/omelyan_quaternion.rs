//! Orientation by Omelyan's quaternion leap-frog (Phys. Rev. E 58, 1169,
//! 1998; paper ref. [4]).
//!
//! dq/dt = ½ (0, ω) ⊗ q with ω in the space frame. Over a drift of length h
//! with the mid-step angular velocity ω (leap-frog),
//!
//! q(t + h) = [(1 − s²) q + (h/2) (0, ω) ⊗ q] / (1 + s²),  s = h|ω|/4,
//!
//! an orthogonal map: |q| is preserved exactly (up to round-off), and the
//! rotation angle 4 atan(s) agrees with the exact h|ω| to third order.

use nalgebra::Quaternion;

use crate::particles::Vec3;

/// Advances `q` by a drift of `h` seconds at angular velocity `omega`.
#[inline]
pub fn advance(q: &Quaternion<f64>, omega: &Vec3, h: f64) -> Quaternion<f64> {
    let s2 = h * h * omega.norm_squared() / 16.0;
    let w = Quaternion::new(0.0, omega.x, omega.y, omega.z);
    let q1 = q * (1.0 - s2) + (w * q) * (0.5 * h);
    // |q1| = (1 + s²)|q| exactly, so dividing by |q1| applies the 1/(1 + s²)
    // and removes the round-off drift of |q| at once (one division, not two).
    q1 * (1.0 / q1.norm())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_spin_rotates_by_omega_t() {
        let omega = Vec3::new(0.0, 0.0, 2.0);
        let mut q = Quaternion::identity();
        let h = 1e-3;
        for _ in 0..1000 {
            q = advance(&q, &omega, h);
        }
        // After t = 1 s about z at 2 rad/s: angle 2 rad, q = (cos 1, 0, 0, sin 1).
        assert!((q.w - 1f64.cos()).abs() < 1e-6, "{q:?}");
        assert!((q.k - 1f64.sin()).abs() < 1e-6, "{q:?}");
        assert!((q.norm() - 1.0).abs() < 1e-14);
    }
}
