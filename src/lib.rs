//! granudem: a 3D discrete-element simulator of granular media with the
//! grain model of Oquendo & Muñoz (Rev. Col. Fís. 40, 2008), and the harness
//! that validates it and calibrates its micro-parameters against Bauer's law.
//!
//! The core (particles → neighbours → contacts → forces → integrate → walls
//! → observe) knows nothing of experiments, fits, tables or plots.

pub mod bench;
pub mod calibrate;
pub mod cli;
pub mod closed_form;
pub mod contact;
pub mod error;
pub mod fit;
pub mod forces;
pub mod fused;
pub(crate) mod fused_lanes;
pub mod integrate;
pub mod material;
pub mod neighbours;
pub mod observe;
pub mod paper_stage;
pub mod particles;
pub mod reference;
pub mod rng;
pub mod run;
pub mod scene;
pub(crate) mod simd;
pub mod sources;
pub mod step;
pub mod timestep;
pub mod track;
pub mod validate;
pub mod vtk;
pub mod walls;
pub mod world;

pub use error::{Error, Result};
