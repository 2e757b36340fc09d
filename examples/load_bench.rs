//! Loads whose address differs across a SIMD vector's lanes, from a storage buffer against a
//! sampled texture and a read-only storage texture (what `gpu::TexelTable` is bound as), timed
//! on the adapter `WGPU_ADAPTER_NAME` /
//! `WGPU_BACKEND` choose: each of 4096 invocations makes 4000 dependent loads of an `rg32float`
//! entry. Measures; asserts nothing.
//!
//! `cargo run --release --example load_bench`
use hevx::gpu::*;
use wgpu::util::DeviceExt;

const N_ENTRIES: u32 = 8192 * 512;

fn main() {
    let ctx = gpu_context(&AdapterChoice::from_env(false)).unwrap();
    println!("{}", ctx.label());
    let data: Vec<[f32; 2]> = (0..N_ENTRIES)
        .map(|i| [i as f32 * 1e-6, (i % 7) as f32])
        .collect();
    let buf = ctx
        .device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: bytemuck::cast_slice(&data),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        });
    let tex = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: 8192,
            height: N_ENTRIES / 8192,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rg32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_buffer_to_texture(
        wgpu::TexelCopyBufferInfo {
            buffer: &buf,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(8192 * 8),
                rows_per_image: None,
            },
        },
        wgpu::TexelCopyTextureInfo {
            texture: &tex,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::Extent3d {
            width: 8192,
            height: N_ENTRIES / 8192,
            depth_or_array_layers: 1,
        },
    );
    ctx.queue.submit([enc.finish()]);
    let out = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: 4 * 4096,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let view = tex.create_view(&Default::default());
    for (name, src) in [
        ("storage", "@group(0) @binding(0) var<storage, read> t: array<vec2<f32>>;
         fn fetch(e: u32) -> vec2<f32> { return t[e]; }"),
        ("texture", "@group(0) @binding(0) var t: texture_2d<f32>;
         fn fetch(e: u32) -> vec2<f32> { return textureLoad(t, vec2<u32>(e & 8191u, e >> 13u), 0).xy; }"),
        ("storage texture", "@group(0) @binding(0) var t: texture_storage_2d<rg32float, read>;
         fn fetch(e: u32) -> vec2<f32> { return textureLoad(t, vec2<u32>(e & 8191u, e >> 13u)).xy; }"),
    ] {
        let wgsl = format!("{src}
         @group(0) @binding(1) var<storage, read_write> o: array<f32>;
         @compute @workgroup_size(8) fn main(@builtin(global_invocation_id) g: vec3<u32>) {{
            var acc = 0.0; var e = g.x * 977u;
            for (var i = 0u; i < 4000u; i++) {{
                let v = fetch(e % {N_ENTRIES}u);
                acc += v.x * v.y;
                e = e + 13u + u32(v.y);
            }}
            o[g.x] = acc;
         }}");
        let m = ctx.device.create_shader_module(wgpu::ShaderModuleDescriptor { label: None, source: wgpu::ShaderSource::Wgsl(wgsl.into()) });
        let p = ctx.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor { label: None, layout: None, module: &m, entry_point: Some("main"), compilation_options: Default::default(), cache: None });
        let res0 = if name == "storage" { buf.as_entire_binding() } else { wgpu::BindingResource::TextureView(&view) };
        let bg = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor { label: None, layout: &p.get_bind_group_layout(0), entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: res0 }, wgpu::BindGroupEntry { binding: 1, resource: out.as_entire_binding() }] });
        for rep in 0..3 {
            let t0 = std::time::Instant::now();
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            { let mut pass = enc.begin_compute_pass(&Default::default()); pass.set_pipeline(&p); pass.set_bind_group(0, &bg, &[]); pass.dispatch_workgroups(512, 1, 1); }
            ctx.queue.submit([enc.finish()]);
            ctx.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            let s = t0.elapsed().as_secs_f64();
            println!("{name} rep {rep}: {:.3} s, {:.1} ns per load per invocation", s, s * 1e9 / (4096.0 * 4000.0));
        }
    }
}
