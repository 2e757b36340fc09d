//! WGSL assembly and validation: shaders fail at test time, not at run time.
//!
//! WGSL has no `#include`. A kernel's source is the shared WGSL (`shaders/shared/*.wgsl`, sorted
//! by file name) followed by the kernel file, joined by [`assemble`]. The host's kernel registry
//! builds each kernel's source that way (e.g. from an `include_str!` table), and the unit test
//! `gpu::tests::every_wgsl_file_validates` validates every kernel in `shaders/` assembled the same
//! way with [`validate_wgsl`], so a broken shader fails `cargo test` even where no adapter exists.

/// Concatenate `shared` sources (in the order given: sorted by file name) and then `kernel`,
/// each ending in a newline, into one WGSL module.
pub fn assemble(shared: &[&str], kernel: &str) -> String {
    let mut out =
        String::with_capacity(shared.iter().map(|s| s.len() + 1).sum::<usize>() + kernel.len() + 1);
    for source in shared.iter().copied().chain(std::iter::once(kernel)) {
        out.push_str(source);
        if !source.ends_with('\n') {
            out.push('\n');
        }
    }
    out
}

/// Parse `source` with naga's WGSL front end and validate it with every validation flag and
/// the capabilities wgpu grants a device opened with subgroup operations, the one optional
/// feature hevx's [`crate::gpu::gpu_context`] requests (`Capabilities::default()` and
/// `SUBGROUP`, in compute shaders).
///
/// # Errors
/// naga's diagnostic, rendered against `source` with `name` as the file name (line, column and
/// the offending line quoted).
pub fn validate_wgsl(source: &str, name: &str) -> Result<naga::Module, String> {
    let module = naga::front::wgsl::parse_str(source)
        .map_err(|e| e.emit_to_string_with_path(source, name))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default() | naga::valid::Capabilities::SUBGROUP,
    )
    .subgroup_stages(naga::valid::ShaderStages::COMPUTE)
    .subgroup_operations(naga::valid::SubgroupOperationSet::all())
    .validate(&module)
    .map_err(|e| e.emit_to_string_with_path(source, name))?;
    Ok(module)
}
