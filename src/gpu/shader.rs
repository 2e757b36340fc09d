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

/// What the host must know of a kernel's entry point, read from its WGSL by naga: the
/// bindings of `@group(0)` in `@binding` order and the `@workgroup_size` (0 in a dimension set
/// by a pipeline-overridable constant).
#[derive(Debug, Clone, PartialEq)]
pub struct KernelInterface {
    pub bindings: Vec<crate::gpu::Binding>,
    pub workgroup_size: [u32; 3],
}

/// The [`KernelInterface`] of `entry_point` in `module`.
///
/// # Errors
/// When there is no such compute entry point, when the bindings of group 0 are not numbered
/// 0, 1, 2, … or a binding is of a kind [`crate::gpu::Binding`] does not cover.
pub fn reflect(module: &naga::Module, entry_point: &str) -> Result<KernelInterface, String> {
    use crate::gpu::Binding;
    let ep = module
        .entry_points
        .iter()
        .find(|e| e.name == entry_point && e.stage == naga::ShaderStage::Compute)
        .ok_or_else(|| format!("no compute entry point `{entry_point}`"))?;
    let mut found: Vec<(u32, Binding)> = Vec::new();
    for (_, g) in module.global_variables.iter() {
        let Some(rb) = &g.binding else { continue };
        if rb.group != 0 {
            return Err(format!(
                "`{}` is in @group({}); kernels bind group 0 only",
                g.name.as_deref().unwrap_or("?"),
                rb.group
            ));
        }
        let name = g.name.as_deref().unwrap_or("?");
        let b = match g.space {
            naga::AddressSpace::Uniform => Binding::Uniform,
            naga::AddressSpace::Storage { access } => {
                if access.contains(naga::StorageAccess::STORE) {
                    Binding::Storage
                } else {
                    Binding::ReadOnlyStorage
                }
            }
            naga::AddressSpace::Handle => match module.types[g.ty].inner {
                naga::TypeInner::Image {
                    class: naga::ImageClass::Storage { format, access },
                    dim: naga::ImageDimension::D2,
                    arrayed: false,
                } => {
                    let format = match format {
                        naga::StorageFormat::Rg32Float => wgpu::TextureFormat::Rg32Float,
                        naga::StorageFormat::Rgba32Float => wgpu::TextureFormat::Rgba32Float,
                        naga::StorageFormat::R32Float => wgpu::TextureFormat::R32Float,
                        other => return Err(format!("`{name}`: storage format {other:?}")),
                    };
                    if access.contains(naga::StorageAccess::STORE) {
                        Binding::WriteStorageTexture(format)
                    } else {
                        Binding::StorageTexture(format)
                    }
                }
                ref other => return Err(format!("`{name}`: a binding of type {other:?}")),
            },
            other => return Err(format!("`{name}`: a binding in address space {other:?}")),
        };
        found.push((rb.binding, b));
    }
    found.sort_by_key(|(i, _)| *i);
    for (k, (i, _)) in found.iter().enumerate() {
        if *i as usize != k {
            return Err(format!(
                "bindings of group 0 are not numbered 0, 1, 2, …: @binding({i}) at position {k}"
            ));
        }
    }
    Ok(KernelInterface {
        bindings: found.into_iter().map(|(_, b)| b).collect(),
        workgroup_size: ep.workgroup_size,
    })
}
