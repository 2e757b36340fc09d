//! The CPU twins of the GPU kernels: `src/cpu/<name>.rs` computes what `shaders/<name>.wgsl`
//! computes, with the same loop shape, helper names and buffer layouts (`src/layout.rs`), so a
//! kernel can be read, debugged and tested beside its twin. The twins are not the reference —
//! the f64 CPU path in `src/control/` is — but they fix the contract the kernels are held to.

pub mod candidate_table;
pub mod pmp_sweep;
