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

/// Lanes of [`advance_all`].
const L: usize = 8;

/// [`advance`] on plain numbers, written out as nalgebra evaluates it (the
/// product (0, ω) ⊗ q term by term, |q|² as (q_i² + q_k²) + (q_j² + q_w²)),
/// so that a loop of it over independent lanes compiles to SIMD code with
/// the scalar call's bits. `q` = (i, j, k, w).
#[inline(always)]
fn advance_lane(q: [f64; 4], w: [f64; 3], h: f64) -> [f64; 4] {
    let s2 = h * h * ((w[0] * w[0] + w[1] * w[1]) + w[2] * w[2]) / 16.0;
    let c = 1.0 - s2;
    let hh = 0.5 * h;
    let [qi, qj, qk, qw] = q;
    let (wi, wj, wk, ww) = (w[0], w[1], w[2], 0.0);
    // (0, ω) ⊗ q, nalgebra's order of terms.
    let p = [
        ww * qi + wi * qw + wj * qk - wk * qj,
        ww * qj - wi * qk + wj * qw + wk * qi,
        ww * qk + wi * qj - wj * qi + wk * qw,
        ww * qw - wi * qi - wj * qj - wk * qk,
    ];
    let q1 = [
        qi * c + p[0] * hh,
        qj * c + p[1] * hh,
        qk * c + p[2] * hh,
        qw * c + p[3] * hh,
    ];
    let inv = 1.0 / ((q1[0] * q1[0] + q1[2] * q1[2]) + (q1[1] * q1[1] + q1[3] * q1[3])).sqrt();
    [q1[0] * inv, q1[1] * inv, q1[2] * inv, q1[3] * inv]
}

#[inline(always)]
fn advance_lanes(q: &mut [Quaternion<f64>], omega: &[Vec3], h: f64) {
    let mut qs = q.chunks_exact_mut(L);
    let mut ws = omega.chunks_exact(L);
    for (qc, wc) in (&mut qs).zip(&mut ws) {
        let mut out = [[0.0; 4]; L];
        for l in 0..L {
            let c = &qc[l].coords;
            out[l] = advance_lane([c[0], c[1], c[2], c[3]], [wc[l].x, wc[l].y, wc[l].z], h);
        }
        for l in 0..L {
            qc[l].coords = out[l].into();
        }
    }
    for (q, w) in qs.into_remainder().iter_mut().zip(ws.remainder()) {
        *q = advance(q, w, h);
    }
}

crate::simd::simd_versions! {
    /// [`advance_lanes`] at the CPU's widest SIMD width.
    fn advance_simd, versions(q: &mut [Quaternion<f64>], omega: &[Vec3], h: f64) = advance_lanes;
}

/// [`advance`] of every `q[i]` by `omega[i]`, eight at a time in SIMD
/// lanes (the width picked at run time, [`crate::simd`]); the same bits as
/// the scalar call (unit test below).
pub fn advance_all(q: &mut [Quaternion<f64>], omega: &[Vec3], h: f64) {
    assert_eq!(q.len(), omega.len(), "one angular velocity per orientation");
    advance_simd(q, omega, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every SIMD width gives the scalar call's bits, lanes and remainder.
    #[test]
    fn lanes_equal_the_scalar_update() {
        let n = 3 * L + 5;
        let q0: Vec<Quaternion<f64>> = (0..n)
            .map(|i| {
                let t = 0.37 * i as f64;
                let q = Quaternion::new(t.cos(), (2.0 * t).sin(), -0.3 * t, 0.1 + t.sin());
                q * (1.0 / q.norm())
            })
            .collect();
        let omega: Vec<Vec3> = (0..n)
            .map(|i| {
                let x = i as f64 - 10.0;
                Vec3::new(40.0 * x, -3.0 * x * x, if i % 3 == 0 { 0.0 } else { 1e3 / x })
            })
            .collect();
        let h = 1e-3;
        let expect: Vec<_> = q0.iter().zip(&omega).map(|(q, w)| advance(q, w, h)).collect();
        for run in versions::all() {
            let mut q = q0.clone();
            run(&mut q, &omega, h);
            for i in 0..n {
                for c in 0..4 {
                    assert_eq!(q[i].coords[c].to_bits(), expect[i].coords[c].to_bits(), "particle {i}");
                }
            }
        }
    }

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
