//! The explicit state of a contact (eqs. 3–7 switch between them): what
//! each law's tangential solve returns and the force pipeline keeps from
//! one evaluation to the next.

/// Explicit state of a contact at the last force evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum ContactState {
    /// Not touching (h ≤ 0).
    #[default]
    Open = 0,
    /// Holding: no slip, no roll (eq. 7).
    Static = 1,
    /// Rolling without sliding (eqs. 5–6).
    Rolling = 2,
    /// Sliding (eqs. 3–4); also a frictionless touching contact.
    Sliding = 3,
}
