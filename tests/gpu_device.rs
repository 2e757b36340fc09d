//! The device and dispatch layer on a real adapter (lavapipe in CI): a round-trip kernel checked
//! element by element against the CPU, shader errors as `Err`, adapter listing and choice.
//!
//! Every GPU test gets its context from `test_context()`, which returns `None` (after printing
//! `no adapter: skipped`) on a machine without an adapter, and panics instead when `CI=true`.

use bytemuck::{Pod, Zeroable};
use hevx::gpu::*;

/// Mirrors `struct Params` in `DOUBLE_WGSL` (16 bytes: uniform structs round to 16).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Params {
    count: u32,
    _pad: [u32; 3],
}

const WORKGROUP_SIZE: u32 = 64;

/// `out[i] = a[i] * 2.0 + f32(i)`, with the 2-D linear index of `workgroups_for`.
const DOUBLE_WGSL: &str = "
struct Params { count: u32, _pad0: u32, _pad1: u32, _pad2: u32 }

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> a: array<f32>;
@group(0) @binding(2) var<storage, read_write> out: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * (nwg.x * 64u);
    if (i >= params.count) { return; }
    out[i] = a[i] * 2.0 + f32(i);
}
";

const BINDINGS: [Binding; 3] = [Binding::Uniform, Binding::ReadOnlyStorage, Binding::Storage];

fn context() -> Option<GpuContext> {
    let ctx = test_context();
    if ctx.is_none() {
        println!("no adapter: skipped");
    }
    ctx
}

/// Run the doubling kernel over `input` with `workgroups` and return the output.
fn run_double(
    ctx: &GpuContext,
    kernel: &ComputeKernel,
    input: &[f32],
    workgroups: [u32; 3],
) -> Vec<f32> {
    let n = input.len();
    let params = uniform_buffer(
        ctx,
        "params",
        &Params {
            count: n as u32,
            _pad: [0; 3],
        },
    );
    let a = storage_buffer(ctx, "a", input);
    let out = output_buffer(ctx, "out", (n * 4) as u64);
    kernel
        .dispatch(ctx, &[&params, &a, &out], workgroups)
        .expect("dispatch");
    read_buffer(ctx, &out, n).expect("read back")
}

fn check_against_cpu(input: &[f32], gpu: &[f32], what: &str) {
    assert_eq!(gpu.len(), input.len());
    let bad: Vec<String> = input
        .iter()
        .zip(gpu)
        .enumerate()
        .filter(|&(i, (&a, &g))| g != a * 2.0 + i as f32)
        .take(10)
        .map(|(i, (&a, &g))| format!("out[{i}] = {g}, expected {}", a * 2.0 + i as f32))
        .collect();
    assert!(
        bad.is_empty(),
        "{what}: first mismatches:\n{}",
        bad.join("\n")
    );
}

#[test]
fn round_trip_kernel_matches_the_cpu_in_1d_and_2d_dispatches() {
    let Some(ctx) = context() else { return };
    println!("adapter: {}", ctx.label());
    let kernel = ComputeKernel::new(&ctx, "double", DOUBLE_WGSL, "main", &BINDINGS).unwrap();
    assert_eq!(kernel.bindings(), &BINDINGS);

    const N: usize = 300_000;
    // Exactly representable values so the comparison can be exact: (k mod 1024) / 8.
    let input: Vec<f32> = (0..N).map(|k| (k % 1024) as f32 / 8.0 - 64.0).collect();

    // The device's own limits: 300 000 / 64 = 4688 workgroups fit one dimension.
    let groups = workgroups_for(&ctx, N as u32, WORKGROUP_SIZE).unwrap();
    assert_eq!(groups, [4688, 1, 1]);
    check_against_cpu(&input, &run_double(&ctx, &kernel, &input, groups), "1-D");

    // A fake limit of 100 workgroups per dimension forces the x/y split; the shader's linear
    // index must still cover every item exactly once.
    let split = split_workgroups(N as u32, WORKGROUP_SIZE, 100).unwrap();
    assert_eq!(split[2], 1);
    assert!(
        split[0] <= 100 && split[1] > 1 && split[1] <= 100,
        "{split:?}"
    );
    assert!(u64::from(split[0] * split[1] * WORKGROUP_SIZE) >= N as u64);
    check_against_cpu(&input, &run_double(&ctx, &kernel, &input, split), "2-D");

    // Tiny and empty inputs: buffers are padded, nothing is dispatched past the count.
    let small = [1.5f32, -2.0, 3.25];
    let groups = workgroups_for(&ctx, 3, WORKGROUP_SIZE).unwrap();
    check_against_cpu(
        &small,
        &run_double(&ctx, &kernel, &small, groups),
        "3 items",
    );
    let groups = workgroups_for(&ctx, 0, WORKGROUP_SIZE).unwrap();
    assert_eq!(groups, [0, 1, 1]);
    assert!(run_double(&ctx, &kernel, &[], groups).is_empty());
}

#[test]
fn workgroups_for_respects_the_device_limits() {
    let Some(ctx) = context() else { return };
    let max = ctx.limits.max_compute_workgroups_per_dimension;
    let items = max.saturating_mul(WORKGROUP_SIZE).saturating_add(1);
    let [x, y, z] = workgroups_for(&ctx, items, WORKGROUP_SIZE).unwrap();
    assert!(x <= max && y == 2 && z == 1, "{x} {y} {z}");
    let too_wide = ctx.limits.max_compute_invocations_per_workgroup + 1;
    assert!(workgroups_for(&ctx, 10, too_wide).is_err());
    assert_eq!(
        max_items_per_binding(&ctx, 4),
        ctx.limits
            .max_storage_buffer_binding_size
            .min(ctx.limits.max_buffer_size)
            / 4
    );
}

#[test]
fn bad_kernels_are_errors_not_panics() {
    let Some(ctx) = context() else { return };

    let syntax = DOUBLE_WGSL.replace("let i =", "let i ==");
    let err = ComputeKernel::new(&ctx, "syntax", &syntax, "main", &BINDINGS).unwrap_err();
    assert!(matches!(err, GpuError::Shader { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.starts_with("shader `syntax` failed to compile"),
        "{text}"
    );
    println!("syntax error reads:\n{text}");

    // The shader writes `out`, declared read-only here.
    let wrong = [
        Binding::Uniform,
        Binding::ReadOnlyStorage,
        Binding::ReadOnlyStorage,
    ];
    let err = ComputeKernel::new(&ctx, "binding", DOUBLE_WGSL, "main", &wrong).unwrap_err();
    assert!(matches!(err, GpuError::Shader { .. }), "{err}");
    println!("binding error reads:\n{err}");

    // Too few bindings for the shader.
    let err = ComputeKernel::new(&ctx, "missing", DOUBLE_WGSL, "main", &BINDINGS[..2]).unwrap_err();
    assert!(matches!(err, GpuError::Shader { .. }), "{err}");

    let err = ComputeKernel::new(&ctx, "entry", DOUBLE_WGSL, "nope", &BINDINGS).unwrap_err();
    assert!(matches!(err, GpuError::Shader { .. }), "{err}");

    // A good kernel with the wrong buffers is a dispatch error.
    let kernel = ComputeKernel::new(&ctx, "double", DOUBLE_WGSL, "main", &BINDINGS).unwrap();
    let a = storage_buffer(&ctx, "a", &[1.0f32; 4]);
    let out = output_buffer(&ctx, "out", 16);
    let err = kernel.dispatch(&ctx, &[&a, &out], [1, 1, 1]).unwrap_err();
    assert!(
        err.to_string().contains("3 bindings but 2 buffers"),
        "{err}"
    );
    let err = kernel
        .dispatch(&ctx, &[&a, &a, &out], [1, 1, 1])
        .unwrap_err();
    assert!(err.to_string().contains("binding 0 is Uniform"), "{err}");
    let max = ctx.limits.max_compute_workgroups_per_dimension;
    let params = uniform_buffer(&ctx, "params", &Params::zeroed());
    let err = kernel
        .dispatch(&ctx, &[&params, &a, &out], [max + 1, 1, 1])
        .unwrap_err();
    assert!(
        err.to_string()
            .contains("max_compute_workgroups_per_dimension"),
        "{err}"
    );

    // Reading more than the buffer holds.
    let err = read_buffer::<f32>(&ctx, &out, 5).unwrap_err();
    assert!(matches!(err, GpuError::Readback { .. }), "{err}");
}

#[test]
fn list_adapters_finds_the_test_adapter() {
    let Some(ctx) = context() else { return };
    let adapters = list_adapters();
    assert!(!adapters.is_empty(), "test_context opened {}", ctx.label());
    let found = adapters
        .iter()
        .find(|a| a.name == ctx.info.name && a.backend == ctx.info.backend.to_str())
        .unwrap_or_else(|| panic!("{} not in {adapters:?}", ctx.label()));
    // The device got the adapter's own key limits, not wgpu's defaults.
    assert_eq!(found.limits, KeyLimits::of(&ctx.limits));
    assert!(found.compute_shaders);
    for a in &adapters {
        println!("{}", serde_json::to_string(a).unwrap());
    }
}

#[test]
fn unmatched_adapter_name_is_a_clear_error() {
    let Some(ctx) = context() else { return };
    let choice = AdapterChoice {
        adapter_name: Some("definitely-not-a-gpu".to_string()),
        ..AdapterChoice::from_env(false)
    };
    let err = gpu_context(&choice).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, GpuError::NoMatchingAdapter { .. }), "{text}");
    assert!(
        text.starts_with("WGPU_ADAPTER_NAME=`definitely-not-a-gpu` matches none of: "),
        "{text}"
    );
    assert!(text.contains(&ctx.label()), "{text}");

    // The same name, matched case-insensitively, opens the same adapter.
    let choice = AdapterChoice {
        adapter_name: Some(ctx.info.name.to_uppercase()),
        ..AdapterChoice::from_env(false)
    };
    assert_eq!(gpu_context(&choice).unwrap().info.name, ctx.info.name);
}

#[test]
fn fallback_adapter_is_software() {
    let Some(_ctx) = context() else { return };
    let choice = AdapterChoice {
        fallback_adapter: true,
        ..AdapterChoice::from_env(false)
    };
    match gpu_context(&choice) {
        Ok(ctx) => assert_eq!(
            ctx.info.device_type,
            wgpu::DeviceType::Cpu,
            "{}",
            ctx.label()
        ),
        Err(err) => assert!(matches!(err, GpuError::NoFallbackAdapter { .. }), "{err}"),
    }
}

/// `out[i] = texel_at(t, first + i)` for i < count, with the shared `texel_at`.
const TEXEL_WGSL: &str = "
struct Params { first: u32, count: u32, _pad1: u32, _pad2: u32 }

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var t: texture_storage_2d<rg32float, read>;
@group(0) @binding(2) var<storage, read_write> out: array<vec2<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>,
        @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = gid.x + gid.y * (nwg.x * 64u);
    if (i >= params.count) { return; }
    out[i] = texel_at(t, params.first + i);
}
";

/// Reads texels `[first, first + count)` of `table` back through `texel_at`.
fn read_texels(ctx: &GpuContext, table: &TexelTable, first: u32, count: u32) -> Vec<[f32; 2]> {
    let shared: Vec<&str> = hevx::kernels::SHARED_WGSL.iter().map(|(_, s)| *s).collect();
    let source = assemble(&shared, TEXEL_WGSL);
    let kernel = ComputeKernel::new(
        ctx,
        "texels",
        &source,
        "main",
        &[
            Binding::Uniform,
            Binding::StorageTexture(wgpu::TextureFormat::Rg32Float),
            Binding::Storage,
        ],
    )
    .expect("the texel kernel builds");
    let params = uniform_buffer(ctx, "params", &[first, count, 0, 0]);
    let out = output_buffer(ctx, "out", u64::from(count) * 8);
    let bound = [(&params).into(), table.into(), (&out).into()];
    kernel
        .dispatch_repeated_bound(ctx, &bound, workgroups_for(ctx, count, 64).unwrap(), 1)
        .expect("dispatch");
    read_buffer(ctx, &out, count as usize).expect("read back")
}

/// A texel table holds texel e of its buffer at (e mod TEXEL_ROW, e / TEXEL_ROW), which the
/// shared texel_at reads back; a copy of a range takes the rows that hold it, and no others.
#[test]
fn texel_table_reads_back_what_its_buffer_holds() {
    let Some(ctx) = context() else { return };
    let texels = 2 * TEXEL_ROW as usize + 300;
    let table = TexelTable::new(&ctx, "t", wgpu::TextureFormat::Rg32Float, texels as u64)
        .expect("the table fits");
    assert_eq!(table.rows, 3);
    assert_eq!(table.buffer_bytes(), 3 * u64::from(TEXEL_ROW) * 8);
    let data: Vec<[f32; 2]> = (0..3 * TEXEL_ROW as usize)
        .map(|i| [i as f32, -(i as f32) * 0.5])
        .collect();
    let buffer = storage_buffer(&ctx, "b", &data);
    // Texels in row 1 only: rows 0 and 2 stay zero.
    table
        .copy_from(&ctx, &buffer, u64::from(TEXEL_ROW) + 10, 20)
        .expect("copy");
    let got = read_texels(&ctx, &table, 0, texels as u32);
    for (e, g) in got.iter().enumerate() {
        let want = if (TEXEL_ROW as usize..2 * TEXEL_ROW as usize).contains(&e) {
            data[e]
        } else {
            [0.0, 0.0]
        };
        assert_eq!(*g, want, "texel {e}");
    }
    // All of it.
    table
        .copy_from(&ctx, &buffer, 0, texels as u64)
        .expect("copy");
    let got = read_texels(&ctx, &table, 5, texels as u32 - 5);
    assert_eq!(got[..], data[5..texels]);
    // Beyond the table: an error naming the range, not a panic.
    let err = table
        .copy_from(&ctx, &buffer, 3 * u64::from(TEXEL_ROW) - 1, 2)
        .expect_err("beyond the table");
    assert!(err.to_string().contains("lie beyond"), "{err}");
    // More rows than the device allows.
    let too_many = u64::from(ctx.limits.max_texture_dimension_2d) * u64::from(TEXEL_ROW) + 1;
    let err = TexelTable::new(&ctx, "big", wgpu::TextureFormat::Rg32Float, too_many)
        .expect_err("too many rows");
    assert!(
        err.to_string().contains("max_texture_dimension_2d"),
        "{err}"
    );
}

/// Loops shaped like one step of `pmp_sweep` (a step loop around a pass over n entries on 8
/// lanes, and a second pass under a lane-varying condition), run until the adapter's loop
/// limit, if it has one, ends them: `out[0]` is the steps begun.
const STEP_LOOPS_WGSL: &str = "
struct Params { n: u32, ties: u32, steps: u32, _pad: u32 }

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read_write> out: array<u32>;

@compute @workgroup_size(8)
fn main(@builtin(local_invocation_index) li: u32) {
    var k = 0u;
    var acc = 0u;
    loop {
        if k >= params.steps {
            break;
        }
        for (var s = li; s < params.n; s += 8u) {
            acc += s;
        }
        // Uniform in value, but not to the compiler (as the march's ties).
        if (acc & 0u) + params.ties + (li & 0u) != 0u {
            for (var s = li; s < params.n; s += 8u) {
                acc ^= s;
            }
        }
        k++;
    }
    out[li] = k;
    out[8u + li] = acc;
}
";

/// llvmpipe up to Mesa 22.3 ends a SIMD vector's loops, silently, after 65 535 back edges in
/// all; the march's budget counts them with `pmp_step_loops`. Where the adapter's loops end
/// early (as `hevx::gpu::loop_limit` finds, and at more iterations than the march's budget
/// takes), the steps a vector begins before the limit ends them are what that count says:
/// 65 535 / pmp_step_loops (±1), for a pass that fits one round or many, with and without the
/// second pass. Where they do not (a GPU, Mesa 25.0's llvmpipe), every step runs.
#[test]
fn the_march_loop_count_is_what_llvmpipe_counts() {
    let Some(ctx) = context() else { return };
    let kernel = ComputeKernel::new(
        &ctx,
        "step loops",
        STEP_LOOPS_WGSL,
        "main",
        &[Binding::Uniform, Binding::Storage],
    )
    .expect("the step-loop kernel builds");
    let iterations = hevx::gpu::loop_limit::loop_iterations(&ctx).expect("the loop probe runs");
    let limited = hevx::gpu::loop_limit::loops_end_early(&ctx).expect("the loop probe runs");
    assert_eq!(
        limited,
        iterations < hevx::gpu::loop_limit::LOOP_LIMIT_PROBE
    );
    if limited {
        assert!(
            u64::from(iterations) > hevx::kernels::pmp_sweep::LOOP_BUDGET,
            "loops end after {iterations} iterations, within the march's budget"
        );
    }
    for (n, ties) in [
        (14u32, false),
        (14, true),
        (370, false),
        (370, true),
        (8, false),
    ] {
        let steps = 200_000u32;
        let params = uniform_buffer(&ctx, "params", &[n, u32::from(ties), steps, 0]);
        let out = output_buffer(&ctx, "out", 16 * 4);
        kernel
            .dispatch(&ctx, &[&params, &out], [1, 1, 1])
            .expect("dispatch");
        let got: Vec<u32> = read_buffer(&ctx, &out, 8).expect("read back");
        let begun = got[0];
        assert!(got.iter().all(|&k| k == begun), "{got:?}");
        if limited {
            let per_step = hevx::kernels::pmp_sweep_twin::pmp_step_loops(n, ties, 8);
            let want = 65_535 / per_step;
            assert!(
                begun.abs_diff(want) <= 1,
                "n {n}, ties {ties}: {begun} steps begun, {want} by pmp_step_loops ({per_step} a step)"
            );
        } else {
            assert_eq!(begun, steps, "n {n}, ties {ties}");
        }
    }
    eprintln!(
        "loops end early: {limited} ({iterations} of {} iterations ran)",
        hevx::gpu::loop_limit::LOOP_LIMIT_PROBE
    );
}
