//! Contact laws. One file per term, named after what it is, with the
//! paper's equation numbers in the doc comments; the law of the paper is
//! composed in [`oquendo_munoz_2008`], the peer-compatible law of SPEC §M9
//! (LIGGGHTS `model hertz tangential history rolling_friction cdt`) in
//! [`hertz_mindlin_liggghts`] from [`cundall_strack_1979`] and
//! [`rolling_cdt_ai_2011`]. [`lammps_viscoelastic`] is the §M10 mapping of
//! the paper's damping onto LAMMPS `damping viscoelastic`.
//!
//! Laws whose tangential force depends on the contact alone are also
//! composed at run time from their terms ([`terms`]: a normal, a
//! tangential and a rolling term, each read through one [`geometry`] for
//! pairs and walls); `hertz_history` is one such combination
//! ([`hertz_mindlin_liggghts::HertzHistory::terms`]).

pub mod cundall_strack_1979;
pub mod geometry;
pub mod hertz_mindlin_liggghts;
pub mod lammps_viscoelastic;
pub mod normal_force;
pub mod normal_torque;
pub mod oquendo_munoz_2008;
pub mod restitution_damping;
pub mod rolling_cdt_ai_2011;
pub mod rolling_friction;
pub mod rolling_sds_luding_2008;
pub mod sliding_friction;
pub mod state;
pub mod static_friction;
pub mod terms;

pub use hertz_mindlin_liggghts::HertzHistory;
pub use oquendo_munoz_2008::OquendoMunoz2008;
pub use state::ContactState;

use cundall_strack_1979::CundallStrack;
use hertz_mindlin_liggghts::LiggghtsHertz;
use normal_force::OquendoMunozNormal;
use rolling_cdt_ai_2011::Cdt;
use rolling_sds_luding_2008::Sds;
use terms::{NoRolling, NoTangential, NormalTerm, RollingTerm, TangentialTerm, Terms};

/// The contact law of a scene, chosen once per run (the force stage
/// matches on it once per evaluation and runs a routine monomorphised for
/// the law).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLaw {
    /// The paper's law, eqs. 1–7.
    OquendoMunoz2008(OquendoMunoz2008),
    /// Hertz + Cundall–Strack history + cdt rolling, as LIGGGHTS (§M9).
    HertzHistory(HertzHistory),
    /// A combination of terms ([`terms`]).
    Terms(TermsLaw),
}

/// A law composed of terms (scene `law = "terms"`): one choice per role.
/// Adding a term is its file, a variant here and its arm in
/// [`TermsLaw::visit`], which compiles the force stage for every
/// combination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TermsLaw {
    pub normal: NormalChoice,
    pub tangential: TangentialChoice,
    pub rolling: RollingChoice,
}

/// The normal terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NormalChoice {
    /// The paper's eq. 1.
    OquendoMunoz2008(OquendoMunozNormal),
    /// LIGGGHTS `model hertz`.
    LiggghtsHertz(LiggghtsHertz),
}

/// The tangential terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TangentialChoice {
    None,
    CundallStrack1979(CundallStrack),
}

/// The rolling terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RollingChoice {
    None,
    CdtAi2011(Cdt),
    SdsLuding2008(Sds),
}

/// Something done with a composed law, compiled for its combination.
pub trait LawVisitor {
    type Output;
    fn visit<N: NormalTerm, T: TangentialTerm, R: RollingTerm>(self, law: Terms<N, T, R>) -> Self::Output;
}

impl TermsLaw {
    /// The combination as `hertz_history`, where it is that law: LIGGGHTS'
    /// Hertz force, the Cundall–Strack spring (or none) undamped or damped
    /// with the normal force's β, and the cdt torque or none. The forces
    /// then take the stages of `hertz_history` (the fused one among them).
    pub fn as_hertz_history(&self) -> Option<HertzHistory> {
        let NormalChoice::LiggghtsHertz(normal) = self.normal else {
            return None;
        };
        let (mu, mu_wall, tangential_damping) = match self.tangential {
            TangentialChoice::None => (0.0, 0.0, false),
            TangentialChoice::CundallStrack1979(t) => match t.damping_beta {
                None => (t.mu, t.mu_wall, false),
                Some(b) if b.to_bits() == normal.beta.to_bits() => (t.mu, t.mu_wall, true),
                Some(_) => return None,
            },
        };
        let (mu_r, mu_r_wall) = match self.rolling {
            RollingChoice::None => (0.0, 0.0),
            RollingChoice::CdtAi2011(r) => (r.mu_r, r.mu_r_wall),
            RollingChoice::SdsLuding2008(_) => return None,
        };
        Some(HertzHistory {
            restitution: restitution_damping::restitution_from_beta(normal.beta),
            beta: normal.beta,
            mu,
            mu_wall,
            mu_r,
            mu_r_wall,
            tangential_damping,
            limit_force: normal.limit_force,
        })
    }

    /// Runs `v` on this combination, as its own monomorphised routine.
    pub fn visit<V: LawVisitor>(&self, v: V) -> V::Output {
        match self.normal {
            NormalChoice::OquendoMunoz2008(n) => self.with_normal(n, v),
            NormalChoice::LiggghtsHertz(n) => self.with_normal(n, v),
        }
    }

    fn with_normal<N: NormalTerm, V: LawVisitor>(&self, normal: N, v: V) -> V::Output {
        match self.tangential {
            TangentialChoice::None => self.with_tangential(normal, NoTangential, v),
            TangentialChoice::CundallStrack1979(t) => self.with_tangential(normal, t, v),
        }
    }

    fn with_tangential<N: NormalTerm, T: TangentialTerm, V: LawVisitor>(
        &self,
        normal: N,
        tangential: T,
        v: V,
    ) -> V::Output {
        match self.rolling {
            RollingChoice::None => v.visit(Terms {
                normal,
                tangential,
                rolling: NoRolling,
            }),
            RollingChoice::CdtAi2011(rolling) => v.visit(Terms {
                normal,
                tangential,
                rolling,
            }),
            RollingChoice::SdsLuding2008(rolling) => v.visit(Terms {
                normal,
                tangential,
                rolling,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `hertz_history`'s own terms are that law again; a combination with
    /// another normal force, another rolling term or a tangential damping
    /// of another β is not.
    #[test]
    fn only_hertz_history_s_terms_are_hertz_history() {
        let law = HertzHistory {
            restitution: 0.5,
            ..HertzHistory::new(0.5, 0.4, 0.05)
        };
        let t = law.terms();
        let spelled = TermsLaw {
            normal: NormalChoice::LiggghtsHertz(t.normal),
            tangential: TangentialChoice::CundallStrack1979(t.tangential),
            rolling: RollingChoice::CdtAi2011(t.rolling),
        };
        let back = spelled.as_hertz_history().expect("hertz_history's terms");
        assert!((back.restitution - 0.5).abs() < 1e-14);
        assert_eq!(
            HertzHistory {
                restitution: 0.5,
                ..back
            },
            law
        );
        let undamped = TermsLaw {
            tangential: TangentialChoice::CundallStrack1979(CundallStrack {
                damping_beta: None,
                ..t.tangential
            }),
            rolling: RollingChoice::None,
            ..spelled
        };
        let h = undamped.as_hertz_history().expect("an undamped spring, no rolling");
        assert!(!h.tangential_damping && h.mu_r == 0.0 && h.mu_r_wall == 0.0);
        let other_beta = TermsLaw {
            tangential: TangentialChoice::CundallStrack1979(CundallStrack {
                damping_beta: Some(0.5 * t.normal.beta),
                ..t.tangential
            }),
            ..spelled
        };
        let sds = TermsLaw {
            rolling: RollingChoice::SdsLuding2008(Sds {
                k_roll: 1.0,
                gamma_roll: 0.0,
                mu_roll: 0.1,
            }),
            ..spelled
        };
        let paper = TermsLaw {
            normal: NormalChoice::OquendoMunoz2008(OquendoMunozNormal {
                gamma_n: 3e6,
                clamp: true,
            }),
            ..spelled
        };
        for other in [other_beta, sds, paper] {
            assert_eq!(other.as_hertz_history(), None, "{other:?}");
        }
    }
}
