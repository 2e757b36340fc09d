//! A small generic compute helper: one WGSL entry point, one bind group of buffers, one dispatch;
//! plus buffer upload, readback and dispatch sizing.
//!
//! # Kernel conventions
//!
//! - Every binding lives in `@group(0)`, at `@binding(0..n)` in the order of the
//!   [`Binding`]s given to [`ComputeKernel::new`] (and of the buffers given to
//!   [`ComputeKernel::dispatch`]).
//! - Buffers made here are padded (to a multiple of 4 bytes and at least 16 bytes, since wgpu
//!   rejects zero-sized bindings), so a shader must take its item count from a uniform, never
//!   from `arrayLength`.
//! - Large dispatches are split over x and y by [`workgroups_for`]; the shader computes its
//!   linear item index as `gid.x + gid.y * (num_workgroups.x * WORKGROUP_SIZE)` and returns when
//!   it is at or past the item count:
//!
//! ```wgsl
//! @compute @workgroup_size(64)
//! fn main(@builtin(global_invocation_id) gid: vec3<u32>,
//!         @builtin(num_workgroups) nwg: vec3<u32>) {
//!     let i = gid.x + gid.y * (nwg.x * 64u);
//!     if (i >= params.count) { return; }
//!     // ...
//! }
//! ```

use std::sync::mpsc;

use bytemuck::Pod;
use wgpu::util::DeviceExt;

use super::device::{capture_errors, GpuContext, GpuError};

/// Minimum size of every buffer made here, bytes (wgpu rejects zero-sized bindings).
pub const MIN_BUFFER_BYTES: u64 = 16;

/// How a kernel sees one binding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Binding {
    /// `var<uniform>`; the buffer needs `UNIFORM` usage (see [`uniform_buffer`]).
    Uniform,
    /// `var<storage, read>`; the buffer needs `STORAGE` usage (see [`storage_buffer`]).
    ReadOnlyStorage,
    /// `var<storage, read_write>`; the buffer needs `STORAGE` usage (see [`output_buffer`]).
    Storage,
    /// `texture_storage_2d<FORMAT, read>` read with `textureLoad` (`rg32float`,
    /// `rgba32float`); bound as a texture view (see [`TexelTable`]).
    StorageTexture(wgpu::TextureFormat),
    /// `texture_storage_2d<FORMAT, write>` written with `textureStore`; bound as a texture
    /// view (see [`TexelTable`]).
    WriteStorageTexture(wgpu::TextureFormat),
}

impl Binding {
    fn layout_type(self) -> wgpu::BindingType {
        let ty = match self {
            Binding::Uniform => wgpu::BufferBindingType::Uniform,
            Binding::ReadOnlyStorage => wgpu::BufferBindingType::Storage { read_only: true },
            Binding::Storage => wgpu::BufferBindingType::Storage { read_only: false },
            Binding::StorageTexture(format) => {
                return storage_texture(wgpu::StorageTextureAccess::ReadOnly, format)
            }
            Binding::WriteStorageTexture(format) => {
                return storage_texture(wgpu::StorageTextureAccess::WriteOnly, format)
            }
        };
        wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        }
    }

    fn usage(self) -> wgpu::BufferUsages {
        match self {
            Binding::Uniform => wgpu::BufferUsages::UNIFORM,
            Binding::ReadOnlyStorage | Binding::Storage => wgpu::BufferUsages::STORAGE,
            Binding::StorageTexture(_) | Binding::WriteStorageTexture(_) => {
                wgpu::BufferUsages::empty()
            }
        }
    }

    /// Whether the binding takes a texture view.
    fn is_texture(self) -> bool {
        matches!(
            self,
            Binding::StorageTexture(_) | Binding::WriteStorageTexture(_)
        )
    }
}

/// The layout type of a 2-D storage texture binding.
fn storage_texture(
    access: wgpu::StorageTextureAccess,
    format: wgpu::TextureFormat,
) -> wgpu::BindingType {
    wgpu::BindingType::StorageTexture {
        access,
        format,
        view_dimension: wgpu::TextureViewDimension::D2,
    }
}

/// What one binding of a dispatch is given: a whole buffer or a texture view.
#[derive(Debug, Clone, Copy)]
pub enum Bound<'a> {
    Buffer(&'a wgpu::Buffer),
    Texture(&'a wgpu::TextureView),
}

impl<'a> From<&'a wgpu::Buffer> for Bound<'a> {
    fn from(b: &'a wgpu::Buffer) -> Self {
        Bound::Buffer(b)
    }
}

impl<'a> From<&'a TexelTable> for Bound<'a> {
    fn from(t: &'a TexelTable) -> Self {
        Bound::Texture(&t.view)
    }
}

/// Texels a row of a [`TexelTable`]: the least `max_texture_dimension_2d` WebGPU guarantees,
/// a power of two, so that a kernel finds texel `e` at (e mod width, e / width) with a mask
/// and a shift. Mirrors `TEXEL_ROW` in `shaders/shared/layout.wgsl`.
pub const TEXEL_ROW: u32 = 8192;

/// A table of texels laid out as a storage buffer of the same texels is: texel `e` at
/// (e mod [`TEXEL_ROW`], e / [`TEXEL_ROW`]) of a 2-D texture, written by a kernel as a
/// write-only storage texture ([`Binding::WriteStorageTexture`]) or filled from such a buffer
/// with [`TexelTable::copy_from`], and read as a read-only storage texture
/// ([`Binding::StorageTexture`]). A software adapter (llvmpipe) loads texels of differing
/// addresses across a SIMD vector much faster than it loads them from a storage buffer, which
/// it does lane by lane through memory, and faster than from a sampled texture, whose
/// `textureLoad` in a compute shader gathers the mip level's layout lane by lane too.
#[derive(Debug)]
pub struct TexelTable {
    pub texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    /// Bytes a texel.
    pub texel_bytes: u32,
    /// Rows of [`TEXEL_ROW`] texels.
    pub rows: u32,
}

/// Rows of [`TEXEL_ROW`] texels that hold `texels`, at least one.
pub fn texel_rows(texels: u64) -> u64 {
    texels.div_ceil(u64::from(TEXEL_ROW)).max(1)
}

impl TexelTable {
    /// A zeroed table of at least `texels` texels of `format` (`Rg32Float` or `Rgba32Float`).
    ///
    /// # Errors
    /// [`GpuError::Dispatch`] when the rows needed exceed `max_texture_dimension_2d`.
    pub fn new(
        ctx: &GpuContext,
        label: &str,
        format: wgpu::TextureFormat,
        texels: u64,
    ) -> Result<TexelTable, GpuError> {
        // llvmpipe compiles a kernel anew for an image whose height is a power of two (its
        // image state flags it): tables kept off the powers of two share one compile whatever
        // the pool's size, where a one-design warm-up (1 or 2 rows of march info) cost each
        // kernel a second compile (~6 s each without Mesa's shader cache).
        let mut rows = texel_rows(texels);
        while rows.is_power_of_two() {
            rows += 1;
        }
        let max = u64::from(ctx.limits.max_texture_dimension_2d);
        if rows > max {
            return Err(GpuError::Dispatch {
                label: label.to_string(),
                message: format!(
                    "{texels} texels need {rows} rows of {TEXEL_ROW}, more than max_texture_dimension_2d = {max}"
                ),
            });
        }
        let texel_bytes = format
            .block_copy_size(None)
            .expect("an uncompressed colour format");
        let (texture, error) = capture_errors(&ctx.device, || {
            ctx.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: TEXEL_ROW,
                    height: rows as u32,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::STORAGE_BINDING
                    | wgpu::TextureUsages::COPY_DST
                    | wgpu::TextureUsages::COPY_SRC,
                view_formats: &[],
            })
        });
        if let Some(error) = error {
            return Err(GpuError::Dispatch {
                label: label.to_string(),
                message: error.to_string(),
            });
        }
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        Ok(TexelTable {
            texture,
            view,
            texel_bytes,
            rows: rows as u32,
        })
    }

    /// A table of `format` holding `data` (its texels, in order; the rest zero), uploaded
    /// through a storage buffer.
    ///
    /// # Errors
    /// As [`TexelTable::new`] and [`TexelTable::copy_from`].
    pub fn upload<T: Pod>(
        ctx: &GpuContext,
        label: &str,
        format: wgpu::TextureFormat,
        data: &[T],
    ) -> Result<TexelTable, GpuError> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let texel_bytes = u64::from(
            format
                .block_copy_size(None)
                .expect("an uncompressed colour format"),
        );
        let texels = bytes.len() as u64 / texel_bytes;
        let table = TexelTable::new(ctx, label, format, texels)?;
        let mut padded = bytes.to_vec();
        padded.resize(table.buffer_bytes() as usize, 0);
        let buffer = storage_buffer(ctx, label, &padded);
        table.copy_from(ctx, &buffer, 0, texels)?;
        Ok(table)
    }

    /// The first `texels` texels of the table, as items of `T` (`texels` times the texel's
    /// bytes must be whole items): copies the rows that hold them to a buffer and reads it back
    /// (waiting for the work submitted before).
    ///
    /// # Errors
    /// [`GpuError::Dispatch`] when the texels lie beyond the table or wgpu rejects the copy;
    /// as [`read_buffer`].
    pub fn read<T: Pod>(&self, ctx: &GpuContext, texels: u64) -> Result<Vec<T>, GpuError> {
        let fail = |message: String| GpuError::Dispatch {
            label: "texel table read".to_string(),
            message,
        };
        let rows = texel_rows(texels);
        let bytes = texels * u64::from(self.texel_bytes);
        let item = std::mem::size_of::<T>() as u64;
        if rows > u64::from(self.rows) || !bytes.is_multiple_of(item) {
            return Err(fail(format!(
                "{texels} texels of {} bytes: beyond the table ({} rows) or not whole items of {item} bytes",
                self.texel_bytes, self.rows
            )));
        }
        let row_bytes = u64::from(TEXEL_ROW) * u64::from(self.texel_bytes);
        let buffer = output_buffer(ctx, "texel table read", rows * row_bytes);
        let error = submit_encoded(ctx, "texel table read", |encoder| {
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &self.texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(row_bytes as u32),
                        rows_per_image: None,
                    },
                },
                wgpu::Extent3d {
                    width: TEXEL_ROW,
                    height: rows as u32,
                    depth_or_array_layers: 1,
                },
            );
        });
        if let Some(error) = error {
            return Err(fail(error.to_string()));
        }
        read_buffer(ctx, &buffer, (bytes / item) as usize)
    }

    /// Texels the table holds (whole rows).
    pub fn texels(&self) -> u64 {
        u64::from(self.rows) * u64::from(TEXEL_ROW)
    }

    /// Bytes of a buffer laid out as the whole table (what [`TexelTable::copy_from`] reads).
    pub fn buffer_bytes(&self) -> u64 {
        u64::from(self.rows) * u64::from(TEXEL_ROW) * u64::from(self.texel_bytes)
    }

    /// Queues a copy of texels `[first, first + count)` of `buffer` (laid out as the table,
    /// `COPY_SRC`) into the table: the whole rows that hold them. Runs after the work
    /// submitted before it, before the work submitted after.
    ///
    /// # Errors
    /// [`GpuError::Dispatch`] when the texels lie beyond the table or the buffer, or wgpu
    /// rejects the copy.
    pub fn copy_from(
        &self,
        ctx: &GpuContext,
        buffer: &wgpu::Buffer,
        first: u64,
        count: u64,
    ) -> Result<(), GpuError> {
        let fail = |message: String| GpuError::Dispatch {
            label: "texel table copy".to_string(),
            message,
        };
        if count == 0 {
            return Ok(());
        }
        let row = u64::from(TEXEL_ROW);
        let (r0, r1) = (first / row, (first + count).div_ceil(row));
        let row_bytes = row * u64::from(self.texel_bytes);
        if r1 > u64::from(self.rows) || r1 * row_bytes > buffer.size() {
            return Err(fail(format!(
                "texels {first}..{} lie beyond the table ({} rows) or the buffer ({} bytes)",
                first + count,
                self.rows,
                buffer.size()
            )));
        }
        let error = submit_encoded(ctx, "texel table copy", |encoder| {
            encoder.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: r0 * row_bytes,
                        bytes_per_row: Some(row_bytes as u32),
                        rows_per_image: None,
                    },
                },
                wgpu::TexelCopyTextureInfo {
                    texture: &self.texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d {
                        x: 0,
                        y: r0 as u32,
                        z: 0,
                    },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d {
                    width: TEXEL_ROW,
                    height: (r1 - r0) as u32,
                    depth_or_array_layers: 1,
                },
            );
        });
        match error {
            Some(error) => Err(fail(error.to_string())),
            None => Ok(()),
        }
    }
}

/// Encodes what `encode` records into one command buffer labelled `label` and submits it;
/// returns the validation error wgpu raised, if any.
fn submit_encoded(
    ctx: &GpuContext,
    label: &str,
    encode: impl FnOnce(&mut wgpu::CommandEncoder),
) -> Option<wgpu::Error> {
    let ((), error) = capture_errors(&ctx.device, || {
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        encode(&mut encoder);
        ctx.queue.submit([encoder.finish()]);
    });
    error
}

/// A compiled compute pipeline with its bind group layout (group 0, bindings `0..n`).
#[derive(Debug)]
pub struct ComputeKernel {
    label: String,
    bindings: Vec<Binding>,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl ComputeKernel {
    /// Compile `wgsl_source` and build a pipeline for `entry_point` with `bindings` as
    /// `@group(0) @binding(0..n)`.
    ///
    /// # Errors
    /// [`GpuError::Shader`] with wgpu's (naga's) message when the source does not parse or
    /// validate, the entry point is missing, the shader's bindings disagree with `bindings`, or
    /// the backend cannot build the pipeline.
    pub fn new(
        ctx: &GpuContext,
        label: &str,
        wgsl_source: &str,
        entry_point: &str,
        bindings: &[Binding],
    ) -> Result<Self, GpuError> {
        Self::with_constants(ctx, label, wgsl_source, entry_point, bindings, &[])
    }

    /// [`ComputeKernel::with_constants`] with the bindings read from the shader itself
    /// ([`crate::gpu::shader::reflect`]): a kernel's bindings are written once, in its WGSL.
    /// Returns the kernel and its entry point's interface (bindings and workgroup size).
    ///
    /// # Errors
    /// [`GpuError::Shader`] when the source does not parse or its bindings cannot be read,
    /// and as [`ComputeKernel::with_constants`].
    pub fn reflected(
        ctx: &GpuContext,
        label: &str,
        wgsl_source: &str,
        entry_point: &str,
        constants: &[(&str, f64)],
    ) -> Result<(Self, crate::gpu::shader::KernelInterface), GpuError> {
        let shader_err = |message: String| GpuError::Shader {
            label: label.to_string(),
            message,
        };
        let module = naga::front::wgsl::parse_str(wgsl_source)
            .map_err(|e| shader_err(e.emit_to_string_with_path(wgsl_source, label)))?;
        let iface = crate::gpu::shader::reflect(&module, entry_point).map_err(shader_err)?;
        let kernel = Self::with_constants(
            ctx,
            label,
            wgsl_source,
            entry_point,
            &iface.bindings,
            constants,
        )?;
        Ok((kernel, iface))
    }

    /// [`ComputeKernel::new`] with values for the shader's pipeline-overridable constants
    /// (`override` declarations, by name), such as a workgroup size chosen for the adapter.
    pub fn with_constants(
        ctx: &GpuContext,
        label: &str,
        wgsl_source: &str,
        entry_point: &str,
        bindings: &[Binding],
        constants: &[(&str, f64)],
    ) -> Result<Self, GpuError> {
        let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupLayoutEntry {
                binding: i as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: b.layout_type(),
                count: None,
            })
            .collect();
        let ((pipeline, layout), error) = capture_errors(&ctx.device, || {
            // Bounds checks stay on; naga's forced loop bounding is turned off: every hevx
            // kernel loop is a `for` over a count from its uniform, and with the bounding
            // counter on, llvmpipe (lavapipe) ends the nested loops of pmp_sweep early.
            let mut checks = wgpu::ShaderRuntimeChecks::checked();
            checks.force_loop_bounding = false;
            // SAFETY: the only check relaxed is loop bounding, and every loop of the kernels
            // built here terminates (counted `for` loops over uniform sizes).
            let module = unsafe {
                ctx.device.create_shader_module_trusted(
                    wgpu::ShaderModuleDescriptor {
                        label: Some(label),
                        source: wgpu::ShaderSource::Wgsl(wgsl_source.into()),
                    },
                    checks,
                )
            };
            let layout = ctx
                .device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(label),
                    entries: &entries,
                });
            let pipeline_layout =
                ctx.device
                    .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                        label: Some(label),
                        bind_group_layouts: &[Some(&layout)],
                        immediate_size: 0,
                    });
            let pipeline = ctx
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(label),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry_point),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants,
                        ..Default::default()
                    },
                    cache: None,
                });
            (pipeline, layout)
        });
        if let Some(error) = error {
            return Err(GpuError::Shader {
                label: label.to_string(),
                message: error.to_string(),
            });
        }
        Ok(Self {
            label: label.to_string(),
            bindings: bindings.to_vec(),
            pipeline,
            layout,
        })
    }

    /// The label given to [`ComputeKernel::new`].
    pub fn label(&self) -> &str {
        &self.label
    }

    /// The bindings, in `@binding` order.
    pub fn bindings(&self) -> &[Binding] {
        &self.bindings
    }

    /// The pipeline, for callers that encode several passes themselves.
    pub fn pipeline(&self) -> &wgpu::ComputePipeline {
        &self.pipeline
    }

    /// The layout of `@group(0)`, for callers that build their own bind groups.
    pub fn bind_group_layout(&self) -> &wgpu::BindGroupLayout {
        &self.layout
    }

    /// Encodes one dispatch per buffer set, in order, into a single command buffer and submits
    /// it once: for a kernel run in many small segments (the per-submit cost dominates on a
    /// software adapter). Each set is bound as in [`ComputeKernel::dispatch`].
    ///
    /// # Errors
    /// As [`ComputeKernel::dispatch`], for any of the sets.
    pub fn dispatch_sequence(
        &self,
        ctx: &GpuContext,
        sets: &[Vec<&wgpu::Buffer>],
        workgroups: [u32; 3],
    ) -> Result<(), GpuError> {
        let sets: Vec<Vec<Bound>> = sets
            .iter()
            .map(|s| s.iter().map(|&b| Bound::Buffer(b)).collect())
            .collect();
        self.dispatch_sequence_bound(ctx, &sets, workgroups)
    }

    /// [`ComputeKernel::dispatch_sequence`] with buffers and texture views, as the bindings
    /// say.
    ///
    /// # Errors
    /// As [`ComputeKernel::dispatch_repeated_bound`], for any of the sets.
    pub fn dispatch_sequence_bound(
        &self,
        ctx: &GpuContext,
        sets: &[Vec<Bound>],
        workgroups: [u32; 3],
    ) -> Result<(), GpuError> {
        let sets: Vec<&[Bound]> = sets.iter().map(Vec::as_slice).collect();
        self.submit(ctx, &sets, workgroups, 1)
    }

    /// Bind `buffers` (whole, in binding order), encode one compute pass of `workgroups` and
    /// submit it. Does not wait: [`read_buffer`] waits for the work before copying.
    ///
    /// # Errors
    /// [`GpuError::Dispatch`] when the number of buffers or a buffer's usage does not match the
    /// bindings, a workgroup count exceeds `max_compute_workgroups_per_dimension`, or wgpu
    /// rejects the bind group, pass or submission (e.g. a buffer smaller than the shader's
    /// struct, or larger than `max_storage_buffer_binding_size`).
    pub fn dispatch(
        &self,
        ctx: &GpuContext,
        buffers: &[&wgpu::Buffer],
        workgroups: [u32; 3],
    ) -> Result<(), GpuError> {
        self.dispatch_repeated(ctx, buffers, workgroups, 1)
    }

    /// [`ComputeKernel::dispatch`] `times` times over, in one compute pass with one bind group
    /// (each dispatch sees what the one before wrote): for a kernel that carries its state in
    /// a buffer and takes it further each time. Does not wait.
    ///
    /// # Errors
    /// As [`ComputeKernel::dispatch`].
    pub fn dispatch_repeated(
        &self,
        ctx: &GpuContext,
        buffers: &[&wgpu::Buffer],
        workgroups: [u32; 3],
        times: u32,
    ) -> Result<(), GpuError> {
        let bound: Vec<Bound> = buffers.iter().map(|&b| Bound::Buffer(b)).collect();
        self.submit(ctx, &[&bound], workgroups, times)
    }

    /// [`ComputeKernel::dispatch_repeated`] with buffers and texture views, as the bindings
    /// say.
    ///
    /// # Errors
    /// As [`ComputeKernel::dispatch`], and when a buffer is given for a texture binding or a
    /// texture for a buffer binding.
    pub fn dispatch_repeated_bound(
        &self,
        ctx: &GpuContext,
        bound: &[Bound],
        workgroups: [u32; 3],
        times: u32,
    ) -> Result<(), GpuError> {
        self.submit(ctx, &[bound], workgroups, times)
    }

    /// Checks every buffer set against the bindings and `workgroups` against the device, then
    /// encodes one compute pass per set with `times` dispatches each into one command buffer
    /// and submits it.
    fn submit(
        &self,
        ctx: &GpuContext,
        sets: &[&[Bound]],
        workgroups: [u32; 3],
        times: u32,
    ) -> Result<(), GpuError> {
        let fail = |message: String| GpuError::Dispatch {
            label: self.label.clone(),
            message,
        };
        for buffers in sets {
            if buffers.len() != self.bindings.len() {
                return Err(fail(format!(
                    "the kernel has {} bindings but {} buffers were given",
                    self.bindings.len(),
                    buffers.len()
                )));
            }
            for (i, (bound, binding)) in buffers.iter().zip(&self.bindings).enumerate() {
                match (bound, binding) {
                    (Bound::Texture(_), b) if b.is_texture() => {}
                    (Bound::Buffer(buffer), b) if !b.is_texture() => {
                        if !buffer.usage().contains(binding.usage()) {
                            return Err(fail(format!(
                                "binding {i} is {binding:?} but its buffer has usage {:?}",
                                buffer.usage()
                            )));
                        }
                    }
                    (Bound::Texture(_), b) => {
                        return Err(fail(format!(
                            "binding {i} is {b:?} but a texture was given"
                        )))
                    }
                    (Bound::Buffer(_), b) => {
                        return Err(fail(format!("binding {i} is {b:?} but a buffer was given")))
                    }
                }
            }
        }
        let max = ctx.limits.max_compute_workgroups_per_dimension;
        if workgroups.iter().any(|&n| n > max) {
            return Err(fail(format!(
                "workgroups {workgroups:?} exceed max_compute_workgroups_per_dimension = {max} \
                 (size dispatches with workgroups_for)"
            )));
        }
        let ((), error) = capture_errors(&ctx.device, || {
            let groups: Vec<wgpu::BindGroup> = sets
                .iter()
                .map(|buffers| {
                    let entries: Vec<wgpu::BindGroupEntry> = buffers
                        .iter()
                        .enumerate()
                        .map(|(i, b)| wgpu::BindGroupEntry {
                            binding: i as u32,
                            resource: match b {
                                Bound::Buffer(b) => b.as_entire_binding(),
                                Bound::Texture(v) => wgpu::BindingResource::TextureView(v),
                            },
                        })
                        .collect();
                    ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some(&self.label),
                        layout: &self.layout,
                        entries: &entries,
                    })
                })
                .collect();
            let mut encoder = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some(&self.label),
                });
            for g in &groups {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(&self.label),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, g, &[]);
                for _ in 0..times {
                    pass.dispatch_workgroups(workgroups[0], workgroups[1], workgroups[2]);
                }
            }
            ctx.queue.submit([encoder.finish()]);
        });
        match error {
            Some(error) => Err(fail(error.to_string())),
            None => Ok(()),
        }
    }
}

/// `bytes` rounded up to a multiple of 4 and to at least [`MIN_BUFFER_BYTES`].
fn padded(bytes: u64) -> u64 {
    bytes
        .div_ceil(wgpu::COPY_BUFFER_ALIGNMENT)
        .saturating_mul(wgpu::COPY_BUFFER_ALIGNMENT)
        .max(MIN_BUFFER_BYTES)
}

fn check_size(ctx: &GpuContext, label: &str, bytes: u64) {
    assert!(
        bytes <= ctx.limits.max_buffer_size,
        "buffer `{label}` of {bytes} bytes exceeds max_buffer_size = {} on {} \
         (size chunks with max_items_per_binding)",
        ctx.limits.max_buffer_size,
        ctx.label()
    );
}

fn init_buffer(
    ctx: &GpuContext,
    label: &str,
    contents: &[u8],
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    let size = padded(contents.len() as u64);
    check_size(ctx, label, size);
    if size == contents.len() as u64 {
        return ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            });
    }
    let mut bytes = contents.to_vec();
    bytes.resize(size as usize, 0);
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: &bytes,
            usage,
        })
}

/// A storage buffer holding `data` (`STORAGE | COPY_SRC | COPY_DST`), padded to at least
/// [`MIN_BUFFER_BYTES`]; an empty slice gives a zeroed minimum-size buffer.
///
/// # Panics
/// When the padded size exceeds `limits.max_buffer_size` (size inputs with
/// [`max_items_per_binding`]).
pub fn storage_buffer<T: Pod>(ctx: &GpuContext, label: &str, data: &[T]) -> wgpu::Buffer {
    init_buffer(
        ctx,
        label,
        bytemuck::cast_slice(data),
        wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
    )
}

/// A uniform buffer holding `value` (`UNIFORM | COPY_DST`, so it can be rewritten with
/// `queue.write_buffer`), padded to at least [`MIN_BUFFER_BYTES`]. The Rust struct must match
/// the WGSL struct's layout (16-byte alignment rules of the uniform address space).
pub fn uniform_buffer<T: Pod>(ctx: &GpuContext, label: &str, value: &T) -> wgpu::Buffer {
    init_buffer(
        ctx,
        label,
        bytemuck::bytes_of(value),
        wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
    )
}

/// A zeroed storage buffer of `bytes` (padded as above) for a kernel to write
/// (`STORAGE | COPY_SRC | COPY_DST`: read back with [`read_buffer`], cleared or rewritten for
/// reuse).
///
/// # Panics
/// When the padded size exceeds `limits.max_buffer_size`.
pub fn output_buffer(ctx: &GpuContext, label: &str, bytes: u64) -> wgpu::Buffer {
    let size = padded(bytes);
    check_size(ctx, label, size);
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::STORAGE
            | wgpu::BufferUsages::COPY_SRC
            | wgpu::BufferUsages::COPY_DST,
        // wgpu zero-initialises every buffer that is not mapped at creation.
        mapped_at_creation: false,
    })
}

/// Copy the first `count` items of type `T` out of `buffer` (which needs `COPY_SRC`): copies to
/// a `MAP_READ` staging buffer, waits for the device (and so for every dispatch submitted
/// before), maps and copies out.
///
/// # Errors
/// [`GpuError::Readback`] when `buffer` is too small or lacks `COPY_SRC`, or the copy, wait or
/// map fails.
pub fn read_buffer<T: Pod>(
    ctx: &GpuContext,
    buffer: &wgpu::Buffer,
    count: usize,
) -> Result<Vec<T>, GpuError> {
    let fail = |message: String| GpuError::Readback {
        buffer_bytes: buffer.size(),
        message,
    };
    let item = std::mem::size_of::<T>() as u64;
    let bytes = (count as u64)
        .checked_mul(item)
        .ok_or_else(|| fail(format!("{count} items of {item} bytes overflow u64")))?;
    let mut out = vec![T::zeroed(); count];
    if bytes == 0 {
        return Ok(out);
    }
    let copy = bytes.div_ceil(wgpu::COPY_BUFFER_ALIGNMENT) * wgpu::COPY_BUFFER_ALIGNMENT;
    if copy > buffer.size() {
        return Err(fail(format!(
            "{count} items of {item} bytes need {bytes} bytes"
        )));
    }
    if !buffer.usage().contains(wgpu::BufferUsages::COPY_SRC) {
        return Err(fail(format!(
            "the buffer lacks COPY_SRC (usage {:?})",
            buffer.usage()
        )));
    }
    let (staging, error) = capture_errors(&ctx.device, || {
        let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("hevx readback"),
            size: copy,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("hevx readback"),
            });
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, copy);
        ctx.queue.submit([encoder.finish()]);
        staging
    });
    if let Some(error) = error {
        return Err(fail(format!("copy to the staging buffer: {error}")));
    }
    let (sender, receiver) = mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |result| {
        // The receiver outlives the poll below; a send error cannot happen.
        let _ = sender.send(result);
    });
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| fail(format!("waiting for the device: {e}")))?;
    receiver
        .recv()
        .map_err(|_| fail("the map callback never ran".to_string()))?
        .map_err(|e| fail(format!("mapping the staging buffer: {e}")))?;
    {
        let view = staging
            .get_mapped_range(..)
            .map_err(|e| fail(format!("viewing the mapped staging buffer: {e}")))?;
        bytemuck::cast_slice_mut::<T, u8>(&mut out).copy_from_slice(&view[..bytes as usize]);
    }
    staging.unmap();
    Ok(out)
}

/// How many items of `bytes_per_item` fit one storage binding on this device: the smaller of
/// `max_storage_buffer_binding_size` and `max_buffer_size`, divided by the item size (an item
/// size of 0 counts as 1).
pub fn max_items_per_binding(ctx: &GpuContext, bytes_per_item: u64) -> u64 {
    let bytes = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    bytes / bytes_per_item.max(1)
}

/// The dispatch size for `items` invocations of a kernel declaring
/// `@workgroup_size(workgroup_size)` on this device: `[n, 1, 1]` while
/// `n = ceil(items / workgroup_size)` fits `max_compute_workgroups_per_dimension`, otherwise
/// split over x and y (see [`split_workgroups`]). The shader computes its linear index as
/// `gid.x + gid.y * (num_workgroups.x * workgroup_size)` and bounds-checks it.
///
/// # Errors
/// [`GpuError::Workgroups`] when `workgroup_size` is 0 or exceeds
/// `max_compute_workgroup_size_x` / `max_compute_invocations_per_workgroup`, or the split does
/// not fit (see [`split_workgroups`]).
pub fn workgroups_for(
    ctx: &GpuContext,
    items: u32,
    workgroup_size: u32,
) -> Result<[u32; 3], GpuError> {
    let max_size = ctx
        .limits
        .max_compute_workgroup_size_x
        .min(ctx.limits.max_compute_invocations_per_workgroup);
    if workgroup_size > max_size {
        return Err(GpuError::Workgroups {
            items,
            workgroup_size,
            reason: format!("the device allows at most {max_size} invocations per workgroup in x"),
        });
    }
    split_workgroups(
        items,
        workgroup_size,
        ctx.limits.max_compute_workgroups_per_dimension,
    )
}

/// The pure arithmetic of [`workgroups_for`], for a given `max_per_dimension`.
///
/// With `n = ceil(items / workgroup_size)` workgroups: `[n, 1, 1]` when `n <= max_per_dimension`;
/// otherwise `y = ceil(n / max_per_dimension)` rows of `x = ceil(n / y)` workgroups (balanced, so
/// at most `y - 1` workgroups are idle). `items == 0` gives `[0, 1, 1]` (an empty dispatch, valid
/// in WebGPU).
///
/// # Errors
/// [`GpuError::Workgroups`] when `workgroup_size` or `max_per_dimension` is 0, `y` would exceed
/// `max_per_dimension`, or the linear index `x * y * workgroup_size` would overflow `u32`.
pub fn split_workgroups(
    items: u32,
    workgroup_size: u32,
    max_per_dimension: u32,
) -> Result<[u32; 3], GpuError> {
    let fail = |reason: String| GpuError::Workgroups {
        items,
        workgroup_size,
        reason,
    };
    if workgroup_size == 0 {
        return Err(fail("the workgroup size is 0".to_string()));
    }
    if max_per_dimension == 0 {
        return Err(fail(
            "max_compute_workgroups_per_dimension is 0".to_string(),
        ));
    }
    let groups = items.div_ceil(workgroup_size);
    if groups <= max_per_dimension {
        return Ok([groups, 1, 1]);
    }
    let y = groups.div_ceil(max_per_dimension);
    if y > max_per_dimension {
        return Err(fail(format!(
            "{groups} workgroups exceed {max_per_dimension} x {max_per_dimension}"
        )));
    }
    let x = groups.div_ceil(y);
    let invocations = u64::from(x) * u64::from(y) * u64::from(workgroup_size);
    if invocations > u64::from(u32::MAX) {
        return Err(fail(format!(
            "{x} x {y} workgroups of {workgroup_size} overflow the u32 linear index"
        )));
    }
    Ok([x, y, 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn padding_is_at_least_16_and_a_multiple_of_4() {
        assert_eq!(padded(0), 16);
        assert_eq!(padded(3), 16);
        assert_eq!(padded(16), 16);
        assert_eq!(padded(17), 20);
        assert_eq!(padded(1 << 30), 1 << 30);
    }

    #[test]
    fn small_dispatches_stay_one_dimensional() {
        assert_eq!(split_workgroups(0, 64, 65535).unwrap(), [0, 1, 1]);
        assert_eq!(split_workgroups(1, 64, 65535).unwrap(), [1, 1, 1]);
        assert_eq!(split_workgroups(64, 64, 65535).unwrap(), [1, 1, 1]);
        assert_eq!(split_workgroups(65, 64, 65535).unwrap(), [2, 1, 1]);
        assert_eq!(split_workgroups(300_000, 64, 65535).unwrap(), [4688, 1, 1]);
    }

    #[test]
    fn large_dispatches_split_over_y_and_cover_every_item() {
        for (items, size, max) in [
            (300_000, 64, 1000),
            (300_000, 64, 70),
            (65535 * 256 + 1, 256, 65535),
            (u32::MAX / 2, 256, 65535),
            (1_000_003, 1, 1024),
        ] {
            let [x, y, z] = split_workgroups(items, size, max).unwrap();
            assert!(
                x <= max && y <= max && z == 1,
                "{items} {size} {max}: {x} {y}"
            );
            assert!(y > 1, "{items} {size} {max}: expected a 2-D split");
            let covered = u64::from(x) * u64::from(y) * u64::from(size);
            assert!(covered >= u64::from(items), "{items}: covers {covered}");
            // Balanced: fewer than one row of whole workgroups is idle.
            let groups = u64::from(items.div_ceil(size));
            assert!(u64::from(x) * u64::from(y) - groups < u64::from(y));
        }
    }

    #[test]
    fn impossible_dispatches_are_errors() {
        let err = split_workgroups(1000, 1, 10).unwrap_err().to_string();
        assert!(err.contains("exceed 10 x 10"), "{err}");
        assert!(split_workgroups(10, 0, 10).is_err());
        assert!(split_workgroups(10, 1, 0).is_err());
        assert!(split_workgroups(u32::MAX, 1, 65535).is_err());
    }
}
