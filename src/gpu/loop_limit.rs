//! Whether the adapter ends a shader's loops early. llvmpipe up to Mesa 22.3 (Debian 12's own
//! lavapipe) ends an invocation's loops after 65 535 iterations in all, silently; Mesa 25.0's
//! (bookworm-backports) and GPUs run them out. [`crate::eval::gpu::GpuSweep`] asks once, at
//! start, and sizes the march's loop budget by the answer: [`crate::kernels::pmp_sweep::LOOP_BUDGET`] a
//! dispatch where loops end early, a whole cycle a dispatch where they do not.

use super::device::{GpuContext, GpuError};
use super::kernel::{output_buffer, read_buffer, uniform_buffer, Binding, ComputeKernel};

/// One SIMD vector of 8 invocations (a workgroup, as a `pmp_sweep` probe) loops
/// `params.x` times, each turn a step of a linear congruential generator (a loop the compiler
/// cannot fold away), and writes the turns it ran (`out[0..8]`) and the generator's state
/// (`out[8..16]`).
pub const LOOP_LIMIT_WGSL: &str = "
@group(0) @binding(0) var<uniform> params: vec4<u32>;
@group(0) @binding(1) var<storage, read_write> out: array<u32>;

@compute @workgroup_size(8)
fn main(@builtin(local_invocation_index) li: u32) {
    var k = 0u;
    var x = li;
    loop {
        if k >= params.x {
            break;
        }
        x = x * 1664525u + 1013904223u;
        k++;
    }
    out[li] = k;
    out[8u + li] = x;
}
";

/// Iterations the probe asks for: well past llvmpipe's 65 535.
pub const LOOP_LIMIT_PROBE: u32 = 200_000;

/// The iterations a loop of [`LOOP_LIMIT_PROBE`] runs on `ctx`'s adapter: all of them, or
/// fewer where the adapter ends loops early (65 535 on llvmpipe up to Mesa 22.3).
///
/// # Errors
/// [`GpuError`] where the probe kernel cannot be built, dispatched or read back.
pub fn loop_iterations(ctx: &GpuContext) -> Result<u32, GpuError> {
    let kernel = ComputeKernel::new(
        ctx,
        "loop limit",
        LOOP_LIMIT_WGSL,
        "main",
        &[Binding::Uniform, Binding::Storage],
    )?;
    let params = uniform_buffer(ctx, "loop limit params", &[LOOP_LIMIT_PROBE, 0, 0, 0]);
    let out = output_buffer(ctx, "loop limit out", 16 * 4);
    kernel.dispatch(ctx, &[&params, &out], [1, 1, 1])?;
    let got: Vec<u32> = read_buffer(ctx, &out, 8)?;
    Ok(got.into_iter().min().unwrap_or(0))
}

/// Whether `ctx`'s adapter ends loops before [`LOOP_LIMIT_PROBE`] iterations.
///
/// # Errors
/// As [`loop_iterations`].
pub fn loops_end_early(ctx: &GpuContext) -> Result<bool, GpuError> {
    Ok(loop_iterations(ctx)? < LOOP_LIMIT_PROBE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_loop_limit_probe_validates() {
        crate::gpu::shader::validate_wgsl(LOOP_LIMIT_WGSL, "loop_limit.wgsl")
            .expect("the probe kernel is valid WGSL");
    }
}
