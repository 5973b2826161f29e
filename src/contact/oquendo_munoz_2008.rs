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
use super::normal_torque::twisting_torque;
use super::rolling_friction::rolling_moment_cap;
use super::sliding_friction::kinetic_friction;
use super::static_friction::TangentialCompliance;
use super::ContactState;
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
    /// Clamp the total normal force at zero.
    pub clamp: bool,
}

/// What eq. 1 (and 2) give for one contact.
#[derive(Debug, Clone, Copy)]
pub struct NormalPart {
    pub force: NormalForce,
    /// Twisting torque on i, N m.
    pub twist: Vec3,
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
#[derive(Debug, Clone, Copy)]
pub struct TangentialInput {
    pub normal: Vec3,
    /// |F^n|, N.
    pub normal_force: f64,
    /// Contact-point relative velocity in the tangent plane, m/s.
    pub slip: Vec3,
    /// Relative angular velocity in the tangent plane, rad/s.
    pub roll: Vec3,
    /// Slip acceleration without this contact's tangential force, m/s².
    pub free_slip_rate: Vec3,
    /// Roll acceleration without this contact's moment, rad/s².
    pub free_roll_rate: Vec3,
    /// Lever of the rolling moment, R'* (R' for a wall), m.
    pub roll_lever: f64,
    pub compliance: TangentialCompliance,
    /// Duration of the velocity kick that follows this evaluation, s.
    pub kick: f64,
    pub previous: ContactState,
}

impl OquendoMunoz2008 {
    /// Eqs. 1 and 2.
    #[inline]
    pub fn normal(
        &self,
        stiffness: f64,
        overlap: f64,
        reduced_mass: f64,
        reduced_radius: f64,
        normal_velocity: f64,
        spin: &Vec3,
        normal: &Vec3,
    ) -> NormalPart {
        let force = oquendo_munoz_normal(
            stiffness,
            overlap,
            reduced_mass,
            self.gamma_n,
            normal_velocity,
            self.clamp,
        );
        let twist = if self.normal_torque && self.gamma_n != 0.0 {
            twisting_torque(
                self.gamma_n,
                reduced_mass,
                overlap,
                reduced_radius,
                spin,
                normal,
            )
        } else {
            Vec3::zeros()
        };
        NormalPart {
            force,
            twist,
            energy: hertz_energy(stiffness, overlap),
        }
    }

    /// Whether the law has any tangential term at all.
    pub fn has_friction(&self) -> bool {
        self.mu_k > 0.0 || self.mu_s > 0.0
    }

    /// Eqs. 3–7: the state machine static / rolling / sliding.
    #[inline]
    pub fn tangential(&self, t: &TangentialInput) -> TangentialPart {
        let fnorm = t.normal_force;
        if fnorm <= 0.0 || !self.has_friction() {
            return TangentialPart {
                force: Vec3::zeros(),
                moment: Vec3::zeros(),
                state: ContactState::Sliding,
            };
        }
        let inv_kick = 1.0 / t.kick;
        let b_slip = -t.free_slip_rate - t.slip * inv_kick;
        let b_roll = -t.free_roll_rate - t.roll * inv_kick;
        let holding = t.previous != ContactState::Sliding;
        let force_cap = if holding { self.mu_s } else { self.mu_k } * fnorm;
        let moment_cap = rolling_moment_cap(self.tan_theta_r, t.roll_lever, fnorm);
        let (f_stick, m_stick) = t.compliance.stick(&t.normal, &b_slip, &b_roll);
        let m_stick_norm = m_stick.norm();
        if f_stick.norm() <= force_cap && m_stick_norm <= moment_cap {
            return TangentialPart {
                force: f_stick,
                moment: m_stick,
                state: ContactState::Static,
            };
        }
        // Rolling: the moment saturates along the one that would stop the roll.
        let moment = if m_stick_norm > 0.0 {
            m_stick * (moment_cap / m_stick_norm)
        } else {
            Vec3::zeros()
        };
        let f_roll = t
            .compliance
            .stick_force_given_moment(&t.normal, &b_slip, &moment);
        if f_roll.norm() <= force_cap {
            return TangentialPart {
                force: f_roll,
                moment,
                state: ContactState::Rolling,
            };
        }
        // Sliding: oppose the slip if it is already sliding; a contact that
        // was holding breaks along the force it could not supply.
        let slip_speed = t.slip.norm();
        let direction = if !holding && slip_speed > 0.0 {
            t.slip / slip_speed
        } else {
            -f_stick / f_stick.norm()
        };
        TangentialPart {
            force: kinetic_friction(self.mu_k, fnorm, &direction),
            moment: Vec3::zeros(),
            state: ContactState::Sliding,
        }
    }
}
