//! Contact laws composed from terms, as LIGGGHTS composes its models from
//! normal, tangential and rolling sub-models: a law is a [`Terms`] of one
//! [`NormalTerm`], one [`TangentialTerm`] and one [`RollingTerm`], chosen
//! once at start-up (`contact::TermsLaw`) and compiled for that
//! combination (the force stage is generic over it). Each term reads its
//! contact through [`Geometry`], so it is written once for pairs and
//! walls; each lives in the file of its source, with its equation:
//!
//! - normal: the paper's Hertz force with √h damping, eq. 1
//!   ([`super::normal_force::OquendoMunozNormal`]); LIGGGHTS' Hertz force
//!   with restitution damping ([`super::hertz_mindlin_liggghts::LiggghtsHertz`]);
//! - tangential: the Cundall–Strack spring with history and Coulomb cap
//!   ([`super::cundall_strack_1979::CundallStrack`]), or none;
//! - rolling: the constant directional torque
//!   ([`super::rolling_cdt_ai_2011::Cdt`]), the spring–dashpot–slider
//!   ([`super::rolling_sds_luding_2008::Sds`]), or none.
//!
//! These are the laws whose tangential force depends on the contact alone.
//! The paper's own tangential terms (eqs. 3–7) are not among them: their
//! static and rolling states need each body's total load, so that law is
//! composed in [`super::oquendo_munoz_2008`] and has stages of its own.

use super::geometry::Geometry;
use crate::particles::Vec3;

/// The normal force of one contact, as its two terms (scalars along n̂).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalForce {
    /// Elastic (Hertz) part, N.
    pub elastic: f64,
    /// Damping part as applied (after any clamp), N.
    pub damping: f64,
}

impl NormalForce {
    /// F^n = elastic + damping (≥ 0 when clamped), N.
    #[inline]
    pub fn total(&self) -> f64 {
        self.elastic + self.damping
    }
}

/// A tangential term's result for one contact.
#[derive(Debug, Clone, Copy)]
pub struct Spring {
    /// Tangential force on i, N.
    pub force: Vec3,
    /// Damping part of `force`, N.
    pub damping: Vec3,
    /// New history (spring displacement ξ, world frame), m.
    pub history: Vec3,
    /// Whether the contact slides (else it sticks).
    pub sliding: bool,
}

impl Spring {
    /// No tangential force: a contact without friction slides freely.
    pub const NONE: Spring = Spring {
        force: Vec3::new(0.0, 0.0, 0.0),
        damping: Vec3::new(0.0, 0.0, 0.0),
        history: Vec3::new(0.0, 0.0, 0.0),
        sliding: true,
    };
}

/// A normal force model.
pub trait NormalTerm: Copy + Send + Sync {
    /// The normal force and the elastic energy stored in the contact, J.
    fn force(&self, g: &Geometry) -> (NormalForce, f64);
    /// The levers [R'_i, R'_j] from each centre to the contact point, m
    /// (R'_j = 0 against a wall): where this model puts the contact.
    fn levers(&self, g: &Geometry) -> [f64; 2];
}

/// A tangential force model with a history kept per contact.
pub trait TangentialTerm: Copy + Send + Sync {
    /// Whether any contact (pair or wall) can have a tangential force.
    fn active(&self) -> bool;
    /// The tangential force of a contact with normal force `f`, contact-
    /// point slip `slip`, the history kept at the last evaluation and the
    /// time `advance` drifted since then (0 at the first evaluation).
    fn force(&self, g: &Geometry, f: &NormalForce, slip: &Vec3, history: &Vec3, advance: f64) -> Spring;
}

/// A rolling term's result for one contact.
#[derive(Debug, Clone, Copy)]
pub struct Rolling {
    /// Rolling torque on i (−on j), N m.
    pub torque: Vec3,
    /// New rolling history (world frame; zero for a model without one).
    pub history: Vec3,
}

impl Rolling {
    /// No rolling torque.
    pub const NONE: Rolling = Rolling {
        torque: Vec3::new(0.0, 0.0, 0.0),
        history: Vec3::new(0.0, 0.0, 0.0),
    };
}

/// A rolling resistance model, with a history kept per contact if it needs one.
pub trait RollingTerm: Copy + Send + Sync {
    /// Whether any contact can have a rolling torque.
    fn active(&self) -> bool;
    /// The rolling torque of a contact with normal force `f`, the history
    /// kept at the last evaluation and the time `advance` drifted since.
    fn torque(&self, g: &Geometry, f: &NormalForce, history: &Vec3, advance: f64) -> Rolling;
}

/// No tangential force.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoTangential;

impl TangentialTerm for NoTangential {
    fn active(&self) -> bool {
        false
    }
    #[inline(always)]
    fn force(&self, _: &Geometry, _: &NormalForce, _: &Vec3, _: &Vec3, _: f64) -> Spring {
        Spring::NONE
    }
}

/// No rolling resistance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct NoRolling;

impl RollingTerm for NoRolling {
    fn active(&self) -> bool {
        false
    }
    #[inline(always)]
    fn torque(&self, _: &Geometry, _: &NormalForce, _: &Vec3, _: f64) -> Rolling {
        Rolling::NONE
    }
}

/// A contact law composed of a normal, a tangential and a rolling term.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terms<N, T, R> {
    pub normal: N,
    pub tangential: T,
    pub rolling: R,
}

/// One contact of a composed law.
#[derive(Debug, Clone, Copy)]
pub struct Contact {
    pub normal: NormalForce,
    /// Elastic energy, J.
    pub energy: f64,
    /// [R'_i, R'_j], m.
    pub levers: [f64; 2],
}

impl<N: NormalTerm, T: TangentialTerm, R: RollingTerm> Terms<N, T, R> {
    /// The normal term of a contact, and where it puts the contact point.
    #[inline(always)]
    pub fn normal_part(&self, g: &Geometry) -> Contact {
        let (normal, energy) = self.normal.force(g);
        Contact {
            normal,
            energy,
            levers: self.normal.levers(g),
        }
    }

    /// The tangential and rolling terms of a contact whose normal part is
    /// `c`, from the histories kept at the last evaluation ([tangential,
    /// rolling]): the spring and the rolling torque on i.
    #[inline(always)]
    pub fn tangential_part(&self, g: &Geometry, c: &Contact, history: &[Vec3; 2], advance: f64) -> (Spring, Rolling) {
        let spring = self
            .tangential
            .force(g, &c.normal, &g.slip(c.levers), &history[0], advance);
        (spring, self.rolling.torque(g, &c.normal, &history[1], advance))
    }
}
