//! The contact law of Oquendo & Muñoz (Rev. Col. Fís. 40, 2008), eqs. 1–7,
//! composed from one file per term:
//!
//! - normal force, Hertz + √h damping, eq. 1: [`super::normal_force`];
//! - normal (twisting) torque, eq. 2: [`super::normal_torque`];
//! - sliding friction and its torque, eqs. 3–4: [`super::sliding_friction`];
//! - rolling friction for deformable bodies, eqs. 5–6: [`super::rolling_friction`];
//! - static friction, eq. 7: [`super::static_friction`].
//!
//! Each contact is in one of three explicit states, chosen every force
//! evaluation:
//!
//! - **static**: the force F and moment M that hold the contact (no slip,
//!   no roll) are within |F| ≤ μ|F^n| and |M| ≤ tanθr R'* |F^n|;
//! - **rolling**: the moment needed exceeds its cap, so the rolling moment
//!   is the cap, opposing the roll, while the no-slip force still holds;
//! - **sliding**: the no-slip force exceeds μ|F^n|; kinetic friction
//!   −μk|F^n| t̂ acts (and no rolling friction, as in the paper's draw shot).
//!
//! μ is μs for a contact that was holding (static or rolling) and μk for
//! one that was sliding: a sliding contact sticks again only when kinetic
//! friction would stop the slip within one kick, which gives the static /
//! kinetic hysteresis without any extra parameter.

use super::normal_force::{hertz_energy, oquendo_munoz_normal, NormalForce};
use super::normal_torque::{capped_twisting_torque, torsional_friction_bound, Twist, TwistInput};
use super::rolling_friction::rolling_moment_cap;
use super::sliding_friction::kinetic_friction;
use super::state::ContactState;
use super::static_friction::TangentialCompliance;
use crate::particles::Vec3;

/// Parameters of the law; see the scene documentation for units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OquendoMunoz2008 {
    /// γn, m^{-1/2} s^{-1} (eq. 1, 2).
    pub gamma_n: f64,
    /// μk (eq. 3).
    pub mu_k: f64,
    /// μs (eq. 7).
    pub mu_s: f64,
    /// tanθr (eqs. 5–6).
    pub tan_theta_r: f64,
    /// Apply eq. 2.
    pub normal_torque: bool,
    /// Bound eq. 2 by the torsional friction of the contact disc
    /// ([`super::normal_torque::torsional_friction_bound`] with μk).
    pub torsional_friction: bool,
    /// Clamp the total normal force at zero.
    pub clamp: bool,
}

/// What eq. 1 gives for one contact.
#[derive(Debug, Clone, Copy)]
pub struct NormalPart {
    pub force: NormalForce,
    /// Elastic energy (2/5) k h^{5/2}, J.
    pub energy: f64,
}

/// What the tangential terms give for one contact.
#[derive(Debug, Clone, Copy)]
pub struct TangentialPart {
    /// Tangential force on i, applied at i's contact point, N.
    pub force: Vec3,
    /// Pure moment on i (−moment on j), N m.
    pub moment: Vec3,
    pub state: ContactState,
}

/// The tangential kinematics and loads of one contact at one evaluation.
///
/// The contact's tangential force and moment are solved incrementally from
/// their values at the previous evaluation (warm start): `b_slip` and
/// `b_roll` are the slip and roll rates still to be removed, −(ṡ + s/τ)
/// and −(ṙ + r/τ), computed with every contact's warm-started force in
/// place (this one's included). A single contact is solved exactly in one
/// evaluation; in a packing, the per-step increments form a Jacobi
/// iteration (with mass splitting) that converges over steps to forces
/// that hold the packing, as the warm start carries them from step to step.
#[derive(Debug, Clone, Copy)]
pub struct TangentialInput {
    pub normal: Vec3,
    /// |F^n|, N.
    pub normal_force: f64,
    /// Contact-point relative velocity in the tangent plane, m/s.
    pub slip: Vec3,
    /// Slip rate to add, m/s².
    pub b_slip: Vec3,
    /// Roll rate to add, rad/s².
    pub b_roll: Vec3,
    /// Tangential force on i at the previous evaluation (in this tangent plane), N.
    pub warm_force: Vec3,
    /// Moment on i at the previous evaluation, N m.
    pub warm_moment: Vec3,
    /// Lever of the rolling moment, R'* (R' for a wall), m.
    pub roll_lever: f64,
    pub compliance: TangentialCompliance,
    pub previous: ContactState,
}

impl OquendoMunoz2008 {
    /// Eq. 1 (the twisting torque of eq. 2 is [`Self::twist`]).
    #[inline]
    pub fn normal(&self, stiffness: f64, overlap: f64, reduced_mass: f64, normal_velocity: f64) -> NormalPart {
        let force = oquendo_munoz_normal(
            stiffness,
            overlap,
            reduced_mass,
            self.gamma_n,
            normal_velocity,
            self.clamp,
        );
        NormalPart {
            force,
            energy: hertz_energy(stiffness, overlap),
        }
    }

    /// Whether eq. 2 is active.
    pub fn has_twist(&self) -> bool {
        self.normal_torque && self.gamma_n != 0.0
    }

    /// Eq. 2 on i, capped so that it never reverses the relative spin
    /// (see [`super::normal_torque`]); |F^n| = `normal_force` bounds it
    /// with torsional friction.
    #[inline]
    pub fn twist(&self, c: &TwistInput, normal_force: f64) -> Twist {
        if !self.has_twist() {
            return Twist::default();
        }
        let bound = if self.torsional_friction {
            torsional_friction_bound(self.mu_k, c.reduced_radius, c.overlap, normal_force)
        } else {
            f64::INFINITY
        };
        capped_twisting_torque(self.gamma_n, c, bound)
    }

    /// Whether the law has any tangential term at all.
    pub fn has_friction(&self) -> bool {
        self.mu_k > 0.0 || self.mu_s > 0.0
    }

    /// Eqs. 3–7: the state machine static / rolling / sliding.
    ///
    /// Written as selects, without branches: every case is computed and
    /// the contact's is chosen, so that a loop of contacts compiles to SIMD
    /// code (`forces/paper.rs`); each case's arithmetic is its own, so
    /// the choice gives the same numbers as a branch to it would.
    #[inline(always)]
    pub fn tangential(&self, t: &TangentialInput) -> TangentialPart {
        let fnorm = t.normal_force;
        let holding = t.previous != ContactState::Sliding;
        let force_cap = if holding { self.mu_s } else { self.mu_k } * fnorm;
        let moment_cap = rolling_moment_cap(self.tan_theta_r, t.roll_lever, fnorm);
        // Static: the force and moment that hold the contact, within caps.
        let (df, dm) = t.compliance.stick(&t.normal, &t.b_slip, &t.b_roll);
        let (f_stick, m_stick) = (t.warm_force + df, t.warm_moment + dm);
        let m_stick_norm = m_stick.norm();
        let stays = f_stick.norm() <= force_cap && m_stick_norm <= moment_cap;
        // Rolling: the moment saturates (at the cap, along the one that
        // would stop the roll) while the no-slip force still holds. A
        // moment within its cap is kept as it is: the contact fails by its
        // force alone, and f_roll = f_stick below sends it to sliding.
        let moment = if m_stick_norm > moment_cap {
            m_stick * (moment_cap / m_stick_norm)
        } else {
            m_stick
        };
        let f_roll = t.warm_force
            + t.compliance
                .stick_force_given_moment(&t.normal, &t.b_slip, &(moment - t.warm_moment));
        let rolls = f_roll.norm() <= force_cap;
        // Sliding, with no rolling moment. A contact that was sliding keeps
        // opposing its slip (eq. 3). A contact that was holding breaks along
        // the force it could not supply in the state it goes to: the no-slip
        // force with the moment removed (implicit Coulomb friction, the
        // projection of that force onto the disc μ|F^n|). Not along f_stick,
        // which for a rolling contact is dominated by the moment-coupled part
        // that would stop the roll and can point along the slip: friction
        // would then push the slip it should resist (negative dissipation,
        // docs/validation.md).
        let slip_speed = t.slip.norm();
        let along_slip = t.slip / slip_speed;
        let f_free = t.warm_force
            + t.compliance
                .stick_force_given_moment(&t.normal, &t.b_slip, &(-t.warm_moment));
        let f_free_norm = f_free.norm();
        let against_free = -f_free / f_free_norm;
        let direction = if !holding && slip_speed > 0.0 {
            along_slip
        } else if f_free_norm > 0.0 {
            against_free
        } else if slip_speed > 0.0 {
            along_slip
        } else {
            Vec3::zeros()
        };
        let sliding = kinetic_friction(self.mu_k, fnorm, &direction);
        // No load, or no friction: nothing, and the contact slides.
        let free = fnorm <= 0.0 || !self.has_friction();
        let (force, moment, state) = if free {
            (Vec3::zeros(), Vec3::zeros(), ContactState::Sliding)
        } else if stays {
            (f_stick, m_stick, ContactState::Static)
        } else if rolls {
            (f_roll, moment, ContactState::Rolling)
        } else {
            (sliding, Vec3::zeros(), ContactState::Sliding)
        };
        TangentialPart { force, moment, state }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sphere spinning about a tangent axis touches a plane (contact
    /// opened at the previous evaluation): the slip is all roll, so the
    /// static solution f_stick (stop the slip *and* the roll) is a
    /// cancellation of two large terms, zero or round-off. The contact must
    /// still break into kinetic friction opposing the slip, finite
    /// (chung_ooi/6: f_stick was exactly 0 for the Al alloy, giving 0/0 = NaN,
    /// and 3e-11 N along the slip for nylon, a first kick of friction the
    /// wrong way).
    #[test]
    fn spinning_onset_breaks_against_the_slip() {
        let (m, r, tau) = (11.3, 0.1, 1e-6);
        let inertia = 0.4 * m * r * r;
        let n = Vec3::z();
        let omega = Vec3::new(0.0, 10.0, 0.0);
        let slip = -r * omega.cross(&n);
        let law = OquendoMunoz2008 {
            gamma_n: 0.0,
            mu_k: 0.4,
            mu_s: 0.4,
            tan_theta_r: 0.0,
            normal_torque: false,
            torsional_friction: false,
            clamp: true,
        };
        let t = law.tangential(&TangentialInput {
            normal: n,
            normal_force: 50.0,
            slip,
            b_slip: -slip / tau,
            b_roll: -omega / tau,
            warm_force: Vec3::zeros(),
            warm_moment: Vec3::zeros(),
            roll_lever: r,
            compliance: TangentialCompliance::new(1.0 / m, 1.0 / inertia, r, 0.0, 0.0, 0.0),
            previous: ContactState::Open,
        });
        assert_eq!(t.state, ContactState::Sliding);
        let expected = -0.4 * 50.0 * slip / slip.norm();
        assert!((t.force - expected).norm() < 1e-12 * expected.norm(), "{:?}", t.force);
    }

    /// A rolling contact whose slip is not yet removed breaks into sliding
    /// opposing that slip when the load grows past μs|F^n|: friction never
    /// pushes the slip it resists (the negative sliding dissipation of
    /// invariant/floor_cloud came from breaking along f_stick instead).
    #[test]
    fn rolling_contact_breaks_against_the_needed_force() {
        let (m, r, tau) = (1e-5, 1e-3, 1e-6);
        let inertia = 0.4 * m * r * r;
        let n = Vec3::z();
        // Rolls towards −x while its contact point slips towards +x: the
        // static solution's moment-coupled part (stop the roll) points along
        // +x, the slip, and dominates f_stick.
        let omega = Vec3::new(0.0, -300.0, 0.0);
        let slip = Vec3::new(1e-4, 0.0, 0.0);
        let load = Vec3::new(-50.0, 0.0, 0.0); // decelerates the centre hard
        let law = OquendoMunoz2008 {
            gamma_n: 0.0,
            mu_k: 0.3,
            mu_s: 0.4,
            tan_theta_r: 0.05,
            normal_torque: false,
            torsional_friction: false,
            clamp: true,
        };
        let c = TangentialCompliance::new(1.0 / m, 1.0 / inertia, r, 0.0, 0.0, 0.0);
        let t = law.tangential(&TangentialInput {
            normal: n,
            normal_force: m * 9.81,
            slip,
            b_slip: -load - slip / tau,
            b_roll: -omega / tau,
            warm_force: Vec3::zeros(),
            warm_moment: Vec3::zeros(),
            roll_lever: r,
            compliance: c,
            previous: ContactState::Rolling,
        });
        assert_eq!(t.state, ContactState::Sliding);
        let (f_stick, _) = c.stick(&n, &(-load - slip / tau), &(-omega / tau));
        assert!(f_stick.dot(&slip) > 0.0, "the case must discriminate: {f_stick:?}");
        // The force that would stop the slip with no moment points along −x.
        assert!(t.force.x < 0.0 && t.force.y == 0.0, "{:?}", t.force);
        assert!(t.force.dot(&slip) < 0.0);
    }
}
