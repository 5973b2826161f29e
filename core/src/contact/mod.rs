//! Contact laws. One file per term, named after what it is, with the
//! paper's equation numbers in the doc comments; the law of the paper is
//! composed in [`oquendo_munoz_2008`], the peer-compatible law of SPEC §M9
//! (LIGGGHTS `model hertz tangential history rolling_friction cdt`) in
//! [`hertz_mindlin_liggghts`] from [`cundall_strack_1979`] and
//! [`rolling_cdt_ai_2011`]. [`lammps_viscoelastic`] is the §M10 mapping of
//! the paper's damping onto LAMMPS `damping viscoelastic`.

pub mod cundall_strack_1979;
pub mod hertz_mindlin_liggghts;
pub mod lammps_viscoelastic;
pub mod normal_force;
pub mod normal_torque;
pub mod oquendo_munoz_2008;
pub mod rolling_cdt_ai_2011;
pub mod rolling_friction;
pub mod sliding_friction;
pub mod state;
pub mod static_friction;

pub use hertz_mindlin_liggghts::HertzHistory;
pub use oquendo_munoz_2008::OquendoMunoz2008;
pub use state::ContactState;

/// The contact law of a scene, chosen once per run (the force stage
/// matches on it once per evaluation and runs a routine monomorphised for
/// the law).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactLaw {
    /// The paper's law, eqs. 1–7.
    OquendoMunoz2008(OquendoMunoz2008),
    /// Hertz + Cundall–Strack history + cdt rolling, as LIGGGHTS (§M9).
    HertzHistory(HertzHistory),
}
