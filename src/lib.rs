//! hevx — a design-space explorer for parallel hybrid electric vehicles.
//!
//! The model (`docs/model.md`, from the dissertation of Wei, 2004, cited as "seed §x.y") lives in [`model`], one file
//! per component; drive cycles in [`cycle`]; design files in [`design`]; energy management in
//! [`control`]; the cycle simulation in [`sim`]; trace output in [`trace`].

pub mod backend;
pub mod control;
pub mod cpu;
pub mod cycle;
pub mod design;
pub mod dynamic;
pub mod error;
pub mod evaluate;
pub mod gpu;
pub mod layout;
pub mod model;
pub mod pareto;
pub mod perf;
pub mod plot;
pub mod provenance;
pub mod sim;
pub mod sweep;
pub mod trace;
pub mod units;
pub mod validate;

pub use error::{HevxError, Result};
