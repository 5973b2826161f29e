//! Rolling friction for deformable bodies (paper, eqs. 5–6).
//!
//! While a sphere rolls on a plane without sliding, the paper applies
//!
//! F^t_ROL = |F^n| tanθr /(1 + I/(m R'²)) opposing the motion,        (5)
//! τ = I R' |F^n| tanθr /(I + m R'²) (t̂ × n̂),                         (6)
//!
//! so that it decelerates at g tanθr/(1 + I/(m R'²)) (= (5/7) g tanθr for
//! R' = R) and keeps rolling. Written as a contact law, eqs. 5–6 are a
//! rolling-resistance moment M = −tanθr R' |F^n| ω̂_roll on the sphere plus
//! the static friction (eq. 7) that keeps the contact from slipping under
//! it: eq. 6 is the sum of M and the lever torque −R' n̂ × F^t_ROL. We
//! implement that decomposition, which reproduces eqs. 5–6 exactly for a
//! sphere on a plane (tested below) and generalises to two moving grains:
//! the roll is the relative angular velocity ω_i − ω_j in the tangent plane,
//! the moment (−M on j) has lever R'* = R'_i R'_j/(R'_i + R'_j) (R'_i for a
//! wall), and the no-slip force is the two-body solution of
//! [`super::static_friction`].
//!
//! The moment never reverses the roll: when the moment that would stop the
//! roll within one kick is below the cap tanθr R'* |F^n|, the contact goes
//! static (no jitter at rest, a known defect of plain constant-torque
//! models).

use crate::particles::Vec3;

/// Largest rolling-resistance moment tanθr R'* |F^n|, N m.
#[inline]
pub fn rolling_moment_cap(tan_theta_r: f64, lever: f64, normal_force: f64) -> f64 {
    tan_theta_r * lever * normal_force
}

/// Eq. 5: magnitude of the rolling-friction force on a sphere (mass m,
/// inertia I, lever R') rolling on a plane, N.
pub fn paper_rolling_force(tan_theta_r: f64, normal_force: f64, mass: f64, inertia: f64, lever: f64) -> f64 {
    normal_force * tan_theta_r / (1.0 + inertia / (mass * lever * lever))
}

/// Eq. 6: magnitude of the torque on a sphere rolling on a plane, N m.
pub fn paper_rolling_torque(tan_theta_r: f64, normal_force: f64, mass: f64, inertia: f64, lever: f64) -> f64 {
    inertia * lever * normal_force * tan_theta_r / (inertia + mass * lever * lever)
}

/// Direction of a moment that opposes the roll `roll` (unit, or zero).
#[inline]
pub fn opposing(v: &Vec3) -> Vec3 {
    let n = v.norm();
    if n > 0.0 {
        -v / n
    } else {
        Vec3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::super::sliding_friction::lever_torque;
    use super::super::static_friction::TangentialCompliance;
    use super::*;

    /// The moment + no-slip decomposition gives eqs. 5 and 6 for a sphere
    /// rolling along +x on a plane with normal +z.
    #[test]
    fn decomposition_reproduces_eqs_5_and_6() {
        let (m, r, h) = (0.3, 0.01, 1e-5);
        let inertia = 0.4 * m * r * r;
        let lever = r - h;
        let (fnorm, tan) = (m * 9.81, 0.05);
        let n = Vec3::z();
        let roll = Vec3::new(0.0, 1.0, 0.0); // ω along +y rolls towards +x
        let moment = rolling_moment_cap(tan, lever, fnorm) * opposing(&roll);
        let c = TangentialCompliance::new(1.0 / m, 1.0 / inertia, lever, 0.0, 0.0, 0.0);
        let force = c.stick_force_given_moment(&n, &Vec3::zeros(), &moment);
        let eq5 = paper_rolling_force(tan, fnorm, m, inertia, lever);
        assert!(
            (force - Vec3::new(-eq5, 0.0, 0.0)).norm() < 1e-12 * eq5,
            "{force} vs {eq5}"
        );
        let torque = moment + lever_torque(lever, &n, &force);
        let eq6 = paper_rolling_torque(tan, fnorm, m, inertia, lever);
        // t̂ × n̂ = x̂ × ẑ = −ŷ
        assert!(
            (torque - Vec3::new(0.0, -eq6, 0.0)).norm() < 1e-12 * eq6,
            "{torque} vs {eq6}"
        );
    }
}
