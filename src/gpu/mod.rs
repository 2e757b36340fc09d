//! The GPU layer: adapter choice and device ([`device`]), a generic compute kernel with buffer
//! upload, readback and dispatch sizing ([`kernel`]), whether the adapter ends loops early
//! ([`loop_limit`]), WGSL assembly and validation ([`shader`]),
//! the test policy ([`test_context`]) and `hevx adapters` ([`cli`]).
//!
//! Get a device, then use it:
//!
//! ```no_run
//! use hevx::gpu::*;
//! # fn main() -> Result<(), GpuError> {
//! let ctx = gpu_context(&AdapterChoice::from_env(false))?;
//! let kernel = ComputeKernel::new(&ctx, "double", WGSL, "main",
//!     &[Binding::Uniform, Binding::ReadOnlyStorage, Binding::Storage])?;
//! let input = storage_buffer(&ctx, "input", &[1.0f32, 2.0, 3.0]);
//! let params = uniform_buffer(&ctx, "params", &[3u32, 0, 0, 0]);
//! let output = output_buffer(&ctx, "output", 3 * 4);
//! kernel.dispatch(&ctx, &[&params, &input, &output], workgroups_for(&ctx, 3, 64)?)?;
//! let out: Vec<f32> = read_buffer(&ctx, &output, 3)?;
//! # Ok(()) }
//! # const WGSL: &str = "";
//! ```

pub mod device;
pub mod kernel;
pub mod loop_limit;
pub mod shader;

pub use device::{
    adapter_label, gpu_context, list_adapters, preferred_adapter, AdapterChoice, AdapterReport,
    GpuContext, GpuError, KeyLimits,
};
pub use kernel::{
    max_items_per_binding, output_buffer, read_buffer, split_workgroups, storage_buffer,
    texel_rows, uniform_buffer, workgroups_for, Binding, Bound, ComputeKernel, TexelTable,
    MIN_BUFFER_BYTES, TEXEL_ROW,
};
pub use shader::{assemble, validate_wgsl};

/// The context GPU tests run on.
///
/// Returns `Some` when an adapter opens (honouring `WGPU_BACKEND` / `WGPU_ADAPTER_NAME`), and
/// `None` when this machine has no usable adapter — after printing `no adapter: skipped` and
/// the reason — so GPU tests return early on machines without one.
///
/// # Panics
/// - When the environment variable `CI` is `true` (or `1`) and there is no adapter: CI must run
///   the GPU tests (on lavapipe: install `mesa-vulkan-drivers`), never silently skip them.
/// - When adapters exist but the choice is misconfigured (`WGPU_ADAPTER_NAME` matching none,
///   an unknown `WGPU_BACKEND`) or no device opens: those are errors, not a missing GPU.
pub fn test_context() -> Option<GpuContext> {
    match gpu_context(&AdapterChoice::from_env(false)) {
        Ok(ctx) => Some(ctx),
        Err(error @ (GpuError::NoAdapter { .. } | GpuError::NoFallbackAdapter { .. })) => {
            let ci = std::env::var("CI").unwrap_or_default();
            if ci.eq_ignore_ascii_case("true") || ci == "1" {
                panic!("CI={ci}, so GPU tests must run, not skip, but {error}");
            }
            eprintln!("no adapter: skipped ({error})");
            None
        }
        Err(error) => panic!("GPU test setup failed: {error}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::{Path, PathBuf};

    /// Every `*.wgsl` file under `dir`, recursively, sorted by path.
    fn wgsl_files(dir: &Path) -> Vec<PathBuf> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(dir) = stack.pop() {
            let entries = std::fs::read_dir(&dir)
                .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()));
            for entry in entries {
                let path = entry
                    .unwrap_or_else(|e| panic!("reading {}: {e}", dir.display()))
                    .path();
                if path.is_dir() {
                    stack.push(path);
                } else if path.extension().is_some_and(|e| e == "wgsl") {
                    out.push(path);
                }
            }
        }
        out.sort();
        out
    }

    fn read(path: &Path) -> String {
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()))
    }

    /// Validate `source` as a kernel: naga-valid, with at least one compute entry point.
    fn validate_kernel(source: &str, name: &str) -> Result<(), String> {
        let module = validate_wgsl(source, name)?;
        if module
            .entry_points
            .iter()
            .any(|e| e.stage == naga::ShaderStage::Compute)
        {
            Ok(())
        } else {
            Err(format!("{name}: no @compute entry point"))
        }
    }

    const TINY: &str = "
        @group(0) @binding(0) var<storage, read_write> data: array<f32>;
        @compute @workgroup_size(64)
        fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
            if (gid.x < arrayLength(&data)) { data[gid.x] = data[gid.x] * 2.0; }
        }
    ";

    /// Validate every kernel under `root` (every `*.wgsl` not in `root/shared/`, recursively),
    /// each assembled after `root/shared/*.wgsl` sorted by file name. Returns the number of
    /// kernels and shared files, and one message per failing kernel.
    fn validate_shader_dir(root: &Path) -> (usize, usize, Vec<String>) {
        let shared_dir = root.join("shared");
        let mut shared: Vec<PathBuf> = if shared_dir.is_dir() {
            wgsl_files(&shared_dir)
                .into_iter()
                .filter(|p| p.parent() == Some(shared_dir.as_path()))
                .collect()
        } else {
            Vec::new()
        };
        shared.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
        let shared_sources: Vec<String> = shared.iter().map(|p| read(p)).collect();
        let shared_refs: Vec<&str> = shared_sources.iter().map(String::as_str).collect();
        let kernels: Vec<PathBuf> = if root.is_dir() {
            wgsl_files(root)
                .into_iter()
                .filter(|p| !p.starts_with(&shared_dir))
                .collect()
        } else {
            Vec::new()
        };
        let base = root.parent().unwrap_or(root);
        let failures = kernels
            .iter()
            .filter_map(|kernel| {
                let name = kernel
                    .strip_prefix(base)
                    .unwrap_or(kernel)
                    .display()
                    .to_string();
                let source = assemble(&shared_refs, &read(kernel));
                validate_kernel(&source, &name).err()
            })
            .collect();
        (kernels.len(), shared.len(), failures)
    }

    #[test]
    fn every_wgsl_file_validates() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
        let (kernels, shared, failures) = validate_shader_dir(&root);
        assert!(
            failures.is_empty(),
            "{} of {kernels} kernels in shaders/ fail to validate (each assembled after the \
             {shared} files of shaders/shared/):\n\n{}",
            failures.len(),
            failures.join("\n")
        );
        eprintln!("validated {kernels} kernels (with {shared} shared files)");

        // The validator itself: a good inline kernel passes, a broken one fails, so this test
        // checks something even while shaders/ holds no kernels.
        validate_kernel(TINY, "tiny.wgsl").expect("the inline kernel is valid");
        let broken = TINY.replace("data[gid.x] * 2.0", "data[gid.x] * 2u");
        let err = validate_kernel(&broken, "broken.wgsl").expect_err("f32 * u32 must not validate");
        assert!(err.contains("broken.wgsl"), "{err}");
        let syntax = TINY.replace("fn main(", "fn main[");
        let err = validate_wgsl(&syntax, "syntax.wgsl").expect_err("a syntax error must fail");
        assert!(err.contains("syntax.wgsl"), "{err}");
    }

    #[test]
    fn a_broken_kernel_fails_the_directory_check() {
        let dir = tempfile::tempdir().unwrap();
        let root = dir.path().join("shaders");
        std::fs::create_dir_all(root.join("shared")).unwrap();
        std::fs::create_dir_all(root.join("nested")).unwrap();
        let write = |path: &str, text: &str| std::fs::write(root.join(path), text).unwrap();
        // Sorted by file name, b.wgsl (which uses a()) comes after a.wgsl.
        write(
            "shared/b.wgsl",
            "fn twice(x: f32) -> f32 { return x * one(); }",
        );
        write("shared/a.wgsl", "fn one() -> f32 { return 2.0; }");
        write("shared/README.md", "not WGSL");
        write(
            "good.wgsl",
            "@compute @workgroup_size(1) fn main() { _ = twice(1.0); }",
        );
        write(
            "nested/broken.wgsl",
            "@compute @workgroup_size(1) fn main() { _ = twice(1u); }",
        );
        write("no_entry.wgsl", "fn helper() -> f32 { return one(); }");
        let (kernels, shared, failures) = validate_shader_dir(&root);
        assert_eq!((kernels, shared), (3, 2));
        assert_eq!(failures.len(), 2, "{failures:#?}");
        assert!(
            failures[0].contains("shaders/nested/broken.wgsl"),
            "{}",
            failures[0]
        );
        assert!(
            failures[1].contains("no @compute entry point"),
            "{}",
            failures[1]
        );
    }

    #[test]
    fn assemble_puts_shared_first_in_order() {
        let shared = [
            "fn a() -> f32 { return 1.0; }",
            "fn b() -> f32 { return a(); }\n",
        ];
        let kernel = "@compute @workgroup_size(1) fn main() { _ = b(); }";
        let source = assemble(&shared, kernel);
        assert_eq!(
            source,
            "fn a() -> f32 { return 1.0; }\nfn b() -> f32 { return a(); }\n\
             @compute @workgroup_size(1) fn main() { _ = b(); }\n"
        );
        validate_kernel(&source, "assembled.wgsl").unwrap();
        // A kernel using a shared helper does not validate alone.
        assert!(validate_wgsl(kernel, "alone.wgsl").is_err());
    }
}
