//! The GPU kernels: the structs and constants they share with the host ([`abi`], mirrored in
//! `shaders/shared/layout.wgsl`), the registry of their WGSL sources (here), and for each
//! kernel `shaders/<name>.wgsl` its host-side scheduling (`<name>.rs`) beside its CPU twin
//! (`<name>_twin.rs`), which computes what the kernel computes with the same loop shape, helper
//! names and buffer layouts, so that a kernel can be read, debugged and tested beside its twin.
//! The twins are not the reference — the f64 CPU path in `src/control/` is — but they fix the
//! contract the kernels are held to.

pub mod abi;
pub mod candidate_table_twin;
pub mod pmp_sweep;
pub mod pmp_sweep_twin;

/// The shared WGSL every kernel is assembled with, in order.
pub const SHARED_WGSL: &[(&str, &str)] = &[
    (
        "shared/layout.wgsl",
        include_str!("../../shaders/shared/layout.wgsl"),
    ),
    (
        "shared/model.wgsl",
        include_str!("../../shaders/shared/model.wgsl"),
    ),
];

/// The kernels the host registers: `shaders/<name>.wgsl`, each with a CPU twin `src/kernels/<name>_twin.rs`.
pub const KERNELS: &[(&str, &str)] = &[
    (
        "candidate_table",
        include_str!("../../shaders/candidate_table.wgsl"),
    ),
    ("pmp_sweep", include_str!("../../shaders/pmp_sweep.wgsl")),
];

/// The full source of kernel `name`: the shared WGSL (in file-name order, which is dependency
/// order), then the kernel — as [`crate::gpu::assemble`] puts it together.
pub fn kernel_source(name: &str) -> String {
    let kernel = KERNELS
        .iter()
        .find(|(n, _)| *n == name)
        .unwrap_or_else(|| panic!("unknown kernel {name}"))
        .1;
    // Shader development: HEVX_KERNEL_DIR names a directory laid out as `shaders/` to read
    // every kernel from instead of the built-in copies (no rebuild to try a change).
    if let Ok(dir) = std::env::var("HEVX_KERNEL_DIR") {
        return kernel_source_in(&dir, name);
    }
    let shared: Vec<&str> = SHARED_WGSL.iter().map(|(_, text)| *text).collect();
    crate::gpu::assemble(&shared, kernel)
}

/// [`kernel_source`] of kernel `name` read from folder `dir`, laid out as `shaders/` (for
/// trying a changed copy of the kernels: `HEVX_KERNEL_DIR`, `examples/kernel_ab`); panics,
/// naming the file, where one cannot be read.
pub fn kernel_source_in(dir: &str, name: &str) -> String {
    let read = |p: &str| {
        let path = format!("{dir}/{p}");
        std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("kernel folder {dir}: cannot read {path}: {e}"))
    };
    let shared: Vec<String> = SHARED_WGSL.iter().map(|(n, _)| read(n)).collect();
    let shared: Vec<&str> = shared.iter().map(|s| s.as_str()).collect();
    crate::gpu::assemble(&shared, &read(&format!("{name}.wgsl")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::Binding::*;

    /// What the host reads from each kernel's WGSL: the bindings in order and the workgroup
    /// size, as the kernels declare them.
    #[test]
    fn the_kernels_interfaces_are_read_from_their_wgsl() {
        let iface = |name: &str| {
            let src = kernel_source(name);
            let module = crate::gpu::validate_wgsl(&src, name).unwrap();
            crate::gpu::shader::reflect(&module, "main").unwrap()
        };
        let rg = wgpu::TextureFormat::Rg32Float;
        let rgba = wgpu::TextureFormat::Rgba32Float;
        let table = iface("candidate_table");
        assert_eq!(
            table.bindings,
            [
                Uniform,
                ReadOnlyStorage,
                ReadOnlyStorage,
                WriteStorageTexture(rg),
                Storage,
                WriteStorageTexture(rgba),
            ]
        );
        assert_eq!(table.workgroup_size, [64, 1, 1]);
        let march = iface("pmp_sweep");
        assert_eq!(
            march.bindings,
            [
                Uniform,
                ReadOnlyStorage,
                StorageTexture(rg),
                ReadOnlyStorage,
                Storage,
                StorageTexture(rgba),
            ]
        );
        // An entry point that is not there, and a binding numbering with a hole, are errors.
        let module = crate::gpu::validate_wgsl(&kernel_source("pmp_sweep"), "pmp_sweep").unwrap();
        assert!(crate::gpu::shader::reflect(&module, "nope").is_err());
        let holey = "@group(0) @binding(0) var<uniform> a: u32;\n\
                     @group(0) @binding(2) var<storage, read_write> b: array<u32>;\n\
                     @compute @workgroup_size(8) fn main() { b[0] = a; }\n";
        let module = crate::gpu::validate_wgsl(holey, "holey").unwrap();
        assert!(crate::gpu::shader::reflect(&module, "main")
            .unwrap_err()
            .contains("@binding(2)"));
    }

    /// Every struct `shaders/shared/layout.wgsl` mirrors has, as naga lays it out, the Rust
    /// struct's field names in order, at the Rust offsets, and its size.
    #[test]
    fn wgsl_mirrors_have_the_rust_fields_and_offsets() {
        use abi::*;
        let src = kernel_source("pmp_sweep");
        let module = crate::gpu::validate_wgsl(&src, "pmp_sweep").unwrap();
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let check = |name: &str, fields: &[(&str, usize)], size: usize| {
            let (h, t) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("no WGSL struct {name}"));
            let naga::TypeInner::Struct { members, .. } = &t.inner else {
                panic!("{name} is not a struct in WGSL");
            };
            let wgsl: Vec<(&str, usize)> = members
                .iter()
                .map(|m| (m.name.as_deref().unwrap_or("?"), m.offset as usize))
                .collect();
            assert_eq!(wgsl, fields, "{name}: fields and offsets");
            assert_eq!(layouter[h].size as usize, size, "{name}: size");
        };
        check(
            "DesignGpu",
            DesignGpu::FIELDS,
            std::mem::size_of::<DesignGpu>(),
        );
        check("StepGpu", StepGpu::FIELDS, std::mem::size_of::<StepGpu>());
        check(
            "SweepParamsGpu",
            SweepParamsGpu::FIELDS,
            std::mem::size_of::<SweepParamsGpu>(),
        );
        check(
            "ProbeGpu",
            ProbeGpu::FIELDS,
            std::mem::size_of::<ProbeGpu>(),
        );
        check(
            "ProbeStateGpu",
            ProbeStateGpu::FIELDS,
            std::mem::size_of::<ProbeStateGpu>(),
        );
    }

    /// Every constant of every kernel (shared WGSL included) is either mirrored by a Rust
    /// constant of the same value or named here as the kernel's own.
    #[test]
    fn every_wgsl_constant_is_mirrored_or_the_kernels_own() {
        use crate::kernels::candidate_table_twin::{CAND_MAX, MAX_MERGE_LOOPS, MAX_RUNS};
        use crate::kernels::pmp_sweep_twin::{
            PMP_FRONT_TIE_BAND, PMP_HULL_BAND, PMP_STRICT_TIE_BAND,
        };
        use abi::*;
        let mirrored: Vec<(&str, f64)> = vec![
            ("COSTATE_SOC_DEPENDENT", f64::from(COSTATE_SOC_DEPENDENT)),
            ("COSTATE_CONSTANT", f64::from(COSTATE_CONSTANT)),
            ("FRONT_TIE_BAND_KG_S", f64::from(FRONT_TIE_BAND_KG_S)),
            ("HULL_KEEP_KG_S", f64::from(HULL_KEEP_KG_S)),
            ("STEP_INFO_HULL_UNIT", f64::from(STEP_INFO_HULL_UNIT)),
            ("HULL_SLOT", f64::from(HULL_SLOT)),
            ("FRONT_CAPACITY", f64::from(FRONT_CAPACITY)),
            ("MARCH_INFO_WORDS", MARCH_INFO_WORDS as f64),
            ("TEXEL_ROW", f64::from(crate::gpu::TEXEL_ROW)),
            (
                "TEXEL_ROW_SHIFT",
                f64::from(crate::gpu::TEXEL_ROW.trailing_zeros()),
            ),
            ("MAX_RUNS", MAX_RUNS as f64),
            ("MAX_MERGE_LOOPS", MAX_MERGE_LOOPS as f64),
            ("CAND_MAX", CAND_MAX as f64),
            ("HULL_MAX", f64::from(HULL_MAX)),
            ("PMP_FRONT_TIE_BAND", f64::from(PMP_FRONT_TIE_BAND)),
            ("PMP_STRICT_TIE_BAND", f64::from(PMP_STRICT_TIE_BAND)),
            ("PMP_HULL_BAND", f64::from(PMP_HULL_BAND)),
        ];
        // The kernels' own: π and a large f32 stand-in for infinity (the twins use Rust's),
        // and the size of a scratch array the twin, with growable vectors, does without.
        let own = ["PI", "INF", "TAIL_MAX"];
        let mut seen = std::collections::BTreeSet::new();
        for (name, _) in KERNELS {
            let src = kernel_source(name);
            let module = crate::gpu::validate_wgsl(&src, name).unwrap();
            for (_, c) in module.constants.iter() {
                let cname = c.name.as_deref().unwrap_or("?");
                seen.insert(cname.to_string());
                if own.contains(&cname) {
                    continue;
                }
                let want = mirrored
                    .iter()
                    .find(|(n, _)| *n == cname)
                    .unwrap_or_else(|| panic!("{name}: WGSL constant {cname} has no Rust mirror"))
                    .1;
                let got = match module.global_expressions[c.init] {
                    naga::Expression::Literal(naga::Literal::U32(v)) => f64::from(v),
                    naga::Expression::Literal(naga::Literal::F32(v)) => f64::from(v),
                    ref e => panic!("{cname}: not a u32 or f32 literal: {e:?}"),
                };
                assert_eq!(got, want, "{name}: {cname}");
            }
        }
        for (n, _) in &mirrored {
            assert!(
                seen.contains(*n),
                "{n} is mirrored but no kernel declares it"
            );
        }
    }
}
