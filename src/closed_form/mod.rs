//! Closed-form results the simulator is checked against (§E1, §E2, §E4).
//! Each is exact for its idealised problem; the tests and `validate` state
//! which approximations the simulation adds.

pub mod billiard;
pub mod hertz;
pub mod incline;
pub mod restitution;
