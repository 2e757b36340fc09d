//! hevx — a design-space explorer for parallel hybrid electric vehicles.
//!
//! The model (`docs/model.md`, from the dissertation of Wei, 2004, cited as "seed §x.y"). Each
//! folder is one layer and depends only on the layers listed before it:
//!
//! - [`error`], [`units`], [`check`]: errors, unit conversions, range checks of inputs;
//! - [`cycle`]: drive cycles;
//! - [`model`]: the quasi-static physics, one file per component;
//! - [`control`]: energy management (rules, PMP, ECMS, DP, windows, sliding);
//! - [`design`]: design files;
//! - [`gpu`]: adapters, devices, compute kernels and WGSL assembly;
//! - [`kernels`]: the GPU kernels' shared structs, registry, host scheduling and CPU twins;
//! - [`eval`]: one design on one cycle, many designs on the CPU or the GPU, performance;
//! - [`io`]: tables (Parquet, CSV), plots, provenance;
//! - [`dynamic`]: the low-frequency dynamic model and driveability;
//! - [`sweep`]: sweep files, shards, runs and merges;
//! - [`analysis`]: Pareto fronts and validation;
//! - [`cli`]: the `hevx` subcommands.

pub mod analysis;
pub mod check;
pub mod cli;
pub mod control;
pub mod cycle;
pub mod design;
pub mod dynamic;
pub mod error;
pub mod eval;
pub mod gpu;
pub mod io;
pub mod kernels;
pub mod model;
pub mod sweep;
pub mod units;

pub use error::{HevxError, Result};
