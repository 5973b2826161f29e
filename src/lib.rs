//! granudem: a 3D discrete-element simulator of granular media with the
//! grain model of Oquendo & Muñoz (Rev. Col. Fís. 40, 2008), and the harness
//! that validates it and calibrates its micro-parameters against Bauer's law.
//!
//! The simulator core (particles → neighbours → contacts → forces →
//! integrate → walls → observe, and the scenes) is the crate
//! `granudem-core` (`core/`), re-exported here module by module; it knows
//! nothing of experiments, fits, tables or plots. This crate is the
//! harness: validation, calibration, fits, benchmarks, peers' references,
//! outputs and the command line.

pub use granudem_core::{
    contact, energy, error, forces, integrate, material, neighbours, observe, particles, rng, scene, sources, step,
    timestep, walls, world,
};

pub mod bench;
pub mod calibrate;
pub mod cli;
pub mod closed_form;
pub mod fit;
pub mod output_dir;
pub mod reference;
pub mod run;
pub mod track;
pub mod validate;
pub mod vtk;

pub use error::{Error, Result};
