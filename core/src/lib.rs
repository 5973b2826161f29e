//! granudem's simulator core: spheres in a container with the grain model
//! of Oquendo & Muñoz (Rev. Col. Fís. 40, 2008) and the peers'
//! `hertz_history` law.
//!
//! particles → neighbours → contacts ([`contact`], one file a term) → the
//! force pipeline ([`forces`]) → integrate → walls → observe, driven by
//! [`step::Stepper`] from a [`scene::Scene`]. The core knows nothing of
//! experiments, fits, tables or plots: the harness (crate `granudem`:
//! validation, calibration, fits, benchmarks, the command line) builds on
//! it, and the compiler keeps it so, as this crate does not depend on it.

pub mod contact;
pub mod energy;
pub mod error;
pub mod forces;
pub mod integrate;
pub mod material;
pub mod neighbours;
pub mod observe;
pub mod particles;
pub mod rng;
pub mod scene;
pub(crate) mod simd;
pub mod sources;
pub mod step;
pub mod timestep;
pub mod walls;
pub mod world;

pub use error::{Error, Result};
