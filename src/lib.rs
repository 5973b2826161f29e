//! granudem: a 3D discrete-element simulator of granular media with the
//! grain model of Oquendo & Muñoz (Rev. Col. Fís. 40, 2008), and the harness
//! that validates it and calibrates its micro-parameters against Bauer's law.

pub mod error;
pub mod fit;

pub use error::{Error, Result};
