//! Adapter choice and device creation: one function, [`gpu_context`], finds the adapter and opens
//! the device; everything else takes the resulting [`GpuContext`].
//!
//! The choice honours `WGPU_BACKEND` (wgpu's own comma-list parser: `vulkan`/`vk`, `metal`/`mtl`,
//! `dx12`/`d3d12`, `gl`/`gles`/`opengl`, `webgpu`) and `WGPU_ADAPTER_NAME` (a case-insensitive
//! substring of the adapter name) through [`AdapterChoice::from_env`], and a `--fallback-adapter`
//! flag that forces wgpu's fallback (software, `DeviceType::Cpu`) adapter such as lavapipe.

use std::fmt::Write as _;

use serde::Serialize;
use thiserror::Error;

/// Everything that can go wrong in the GPU layer, with the context needed to act on it.
#[derive(Debug, Error)]
pub enum GpuError {
    /// `WGPU_BACKEND` (or [`AdapterChoice::backend`]) names no backend wgpu knows.
    #[error(
        "WGPU_BACKEND=`{value}` names no known backend \
         (expected a comma list of vulkan, metal, dx12, gl, webgpu)"
    )]
    UnknownBackend {
        /// The value as given.
        value: String,
    },
    /// No adapter with compute shaders exists on the requested backends.
    #[error(
        "no GPU adapter with compute support found (backends tried: {backends}){seen}; \
         install a Vulkan driver (e.g. lavapipe from mesa-vulkan-drivers) or set WGPU_BACKEND"
    )]
    NoAdapter {
        /// The backends that were enumerated, comma-separated.
        backends: String,
        /// Adapters that were seen but cannot run compute shaders (empty, or `"; …"`).
        seen: String,
    },
    /// `--fallback-adapter` was asked for but no software adapter exists.
    #[error(
        "no fallback (software, DeviceType::Cpu) adapter found (backends tried: {backends}); \
         adapters seen: {seen}"
    )]
    NoFallbackAdapter {
        /// The backends that were enumerated, comma-separated.
        backends: String,
        /// Labels of the adapters seen, comma-separated, or `none`.
        seen: String,
    },
    /// `WGPU_ADAPTER_NAME` (or [`AdapterChoice::adapter_name`]) matches no adapter.
    #[error("WGPU_ADAPTER_NAME=`{wanted}` matches none of: {seen}")]
    NoMatchingAdapter {
        /// The requested name substring.
        wanted: String,
        /// Labels of the adapters seen, comma-separated, or `none`.
        seen: String,
    },
    /// Every candidate adapter refused to open a device.
    #[error("no adapter could open a device: {failures}")]
    RequestDevice {
        /// One `label: reason` per adapter tried, separated by `; `.
        failures: String,
    },
    /// A kernel's WGSL failed to parse or validate, or its pipeline could not be created
    /// (e.g. the shader's bindings disagree with the declared [`crate::gpu::Binding`]s).
    #[error("shader `{label}` failed to compile: {message}")]
    Shader {
        /// The kernel label.
        label: String,
        /// wgpu's (naga's) error text.
        message: String,
    },
    /// A dispatch was rejected: wrong buffers for the bindings, too many workgroups, or a
    /// validation error while binding, encoding or submitting.
    #[error("dispatch of kernel `{label}` failed: {message}")]
    Dispatch {
        /// The kernel label.
        label: String,
        /// What was wrong.
        message: String,
    },
    /// The work cannot be laid out as a dispatch on this device.
    #[error("cannot dispatch {items} items in workgroups of {workgroup_size}: {reason}")]
    Workgroups {
        /// Number of items (invocations) asked for.
        items: u32,
        /// Workgroup size the kernel declares.
        workgroup_size: u32,
        /// Which limit was exceeded.
        reason: String,
    },
    /// Copying a buffer back to the host failed.
    #[error("reading back a buffer of {buffer_bytes} bytes failed: {message}")]
    Readback {
        /// Size of the source buffer.
        buffer_bytes: u64,
        /// What was wrong.
        message: String,
    },
}

impl From<GpuError> for crate::HevxError {
    fn from(e: GpuError) -> Self {
        crate::HevxError::Gpu(Box::new(e))
    }
}

/// Which adapter to use: the backends, an optional name filter and whether to force the
/// software fallback adapter.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct AdapterChoice {
    /// Comma list of backends as `WGPU_BACKEND` takes it (`"vulkan"`, `"gl,vulkan"`); `None`
    /// enumerates every backend built into this binary.
    pub backend: Option<String>,
    /// Case-insensitive substring of the adapter name (`WGPU_ADAPTER_NAME`); `None` picks the
    /// best adapter by type (discrete > integrated > virtual > CPU).
    pub adapter_name: Option<String>,
    /// Use only wgpu's fallback adapter (a `DeviceType::Cpu` software adapter like lavapipe).
    pub fallback_adapter: bool,
}

impl AdapterChoice {
    /// The choice from `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` (empty values count as unset) and
    /// the `--fallback-adapter` flag.
    pub fn from_env(fallback: bool) -> Self {
        let var = |name: &str| std::env::var(name).ok().filter(|v| !v.trim().is_empty());
        Self {
            backend: var("WGPU_BACKEND"),
            adapter_name: var("WGPU_ADAPTER_NAME"),
            fallback_adapter: fallback,
        }
    }

    /// The backends to enumerate, parsed with wgpu's own [`wgpu::Backends::from_comma_list`].
    ///
    /// # Errors
    /// [`GpuError::UnknownBackend`] when the list names no backend wgpu knows.
    pub fn backends(&self) -> Result<wgpu::Backends, GpuError> {
        match &self.backend {
            None => Ok(wgpu::Backends::all()),
            Some(value) => {
                let backends = wgpu::Backends::from_comma_list(value);
                if backends.is_empty() {
                    Err(GpuError::UnknownBackend {
                        value: value.clone(),
                    })
                } else {
                    Ok(backends)
                }
            }
        }
    }
}

/// The limits a sweep cares about, requested at the adapter's own values (not wgpu's defaults),
/// since sweeps need big buffers and many workgroups.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct KeyLimits {
    /// Largest storage-buffer binding, bytes.
    pub max_storage_buffer_binding_size: u64,
    /// Largest buffer, bytes.
    pub max_buffer_size: u64,
    /// Largest workgroup count in one dispatch dimension.
    pub max_compute_workgroups_per_dimension: u32,
    /// Storage buffers visible to one shader stage.
    pub max_storage_buffers_per_shader_stage: u32,
    /// Largest product of a kernel's `@workgroup_size` dimensions.
    pub max_compute_invocations_per_workgroup: u32,
    /// Largest `@workgroup_size` x dimension.
    pub max_compute_workgroup_size_x: u32,
    /// Largest 2-D texture side, texels (a texel table's rows: `gpu::TexelTable`).
    pub max_texture_dimension_2d: u32,
}

impl KeyLimits {
    /// The key limits out of a full [`wgpu::Limits`].
    pub fn of(limits: &wgpu::Limits) -> Self {
        Self {
            max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
            max_buffer_size: limits.max_buffer_size,
            max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
            max_storage_buffers_per_shader_stage: limits.max_storage_buffers_per_shader_stage,
            max_compute_invocations_per_workgroup: limits.max_compute_invocations_per_workgroup,
            max_compute_workgroup_size_x: limits.max_compute_workgroup_size_x,
            max_texture_dimension_2d: limits.max_texture_dimension_2d,
        }
    }

    /// `base` with these key limits written over it.
    pub fn apply_to(&self, base: wgpu::Limits) -> wgpu::Limits {
        wgpu::Limits {
            max_storage_buffer_binding_size: self.max_storage_buffer_binding_size,
            max_buffer_size: self.max_buffer_size,
            max_compute_workgroups_per_dimension: self.max_compute_workgroups_per_dimension,
            max_storage_buffers_per_shader_stage: self.max_storage_buffers_per_shader_stage,
            max_compute_invocations_per_workgroup: self.max_compute_invocations_per_workgroup,
            max_compute_workgroup_size_x: self.max_compute_workgroup_size_x,
            max_texture_dimension_2d: self.max_texture_dimension_2d,
            ..base
        }
    }
}

/// An open device: what every GPU function in hevx takes.
#[derive(Debug, Clone)]
pub struct GpuContext {
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter the device was opened on (its name goes into every results file; see
    /// [`GpuContext::label`]).
    pub info: wgpu::AdapterInfo,
    /// The limits the device was created with (the adapter's own for the [`KeyLimits`]).
    pub limits: wgpu::Limits,
}

impl GpuContext {
    /// The adapter label, as [`adapter_label`] writes it.
    pub fn label(&self) -> String {
        adapter_label(&self.info)
    }
}

/// One adapter as `hevx adapters` reports it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct AdapterReport {
    /// Adapter name (`llvmpipe (LLVM 15.0.7, 256 bits)`).
    pub name: String,
    /// Backend (`vulkan`, `gl`, `metal`, `dx12`).
    pub backend: String,
    /// Device type (`discrete_gpu`, `integrated_gpu`, `virtual_gpu`, `cpu`, `other`).
    pub device_type: String,
    /// Driver name.
    pub driver: String,
    /// Driver version and details.
    pub driver_info: String,
    /// Backend-specific vendor id (usually the PCI vendor id).
    pub vendor: u32,
    /// Backend-specific device id (usually the PCI device id).
    pub device: u32,
    /// Whether the adapter runs compute shaders (hevx can use it).
    pub compute_shaders: bool,
    /// The fewest and most lanes of a subgroup, where the adapter has subgroup operations
    /// (wgpu's `subgroups` feature, which the PMP march needs); `null` where it has none.
    pub subgroup_lanes: Option<[u32; 2]>,
    /// The PMP march's workgroup on this adapter ([`subgroup_workgroup`]); `null` without
    /// subgroup operations.
    pub march_workgroup: Option<u32>,
    /// The adapter's key limits.
    pub limits: KeyLimits,
}

/// An adapter's driver and its details in one label, as `hevx adapters` and `hevx bench` show
/// it: `llvmpipe Mesa 25.0.7-2~bpo12+1 (LLVM 15.0.6)` (lavapipe's adapter name is the same on
/// every Mesa; its driver is not).
pub fn driver_label(driver: &str, driver_info: &str) -> String {
    format!("{driver} {driver_info}").trim().to_string()
}

/// A human label for an adapter: `llvmpipe (LLVM 15.0.7, 256 bits) (Vulkan, Cpu)`.
pub fn adapter_label(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
}

/// Every adapter wgpu finds on the backends `WGPU_BACKEND` names (all built-in backends when it
/// is unset or names nothing valid), in the order [`gpu_context`] would prefer them.
pub fn list_adapters() -> Vec<AdapterReport> {
    let backends = AdapterChoice::from_env(false)
        .backends()
        .unwrap_or(wgpu::Backends::all());
    let adapters = enumerate(backends);
    let mut order: Vec<usize> = (0..adapters.len()).collect();
    order.sort_by_key(|&i| preference(&adapters[i].get_info()));
    order.into_iter().map(|i| report(&adapters[i])).collect()
}

/// The label of the adapter [`gpu_context`] would try first for `choice`, without opening a
/// device.
///
/// # Errors
/// The same selection errors as [`gpu_context`].
pub fn preferred_adapter(choice: &AdapterChoice) -> Result<String, GpuError> {
    let backends = choice.backends()?;
    let adapters = enumerate(backends);
    let candidates: Vec<Candidate> = adapters.iter().map(Candidate::of).collect();
    let order = rank(&candidates, choice, backends)?;
    Ok(adapter_label(&candidates[order[0]].info))
}

/// Find an adapter with compute support and open a device on it.
///
/// Candidates are the adapters on `choice`'s backends, filtered by name (case-insensitive
/// substring) and, with `fallback_adapter`, to software (`DeviceType::Cpu`) adapters; they are
/// tried best first (discrete > integrated > virtual > CPU > other, then Vulkan > Metal > DX12 >
/// GL), and the first that opens a device wins. The device gets the adapter's own values of the
/// [`KeyLimits`] and wgpu's defaults (clamped to the adapter) for every other limit; of the
/// optional features only subgroup operations are requested, where the adapter has them.
///
/// # Errors
/// [`GpuError::UnknownBackend`], [`GpuError::NoAdapter`], [`GpuError::NoFallbackAdapter`],
/// [`GpuError::NoMatchingAdapter`] for the selection, [`GpuError::RequestDevice`] when no
/// candidate opens a device.
pub fn gpu_context(choice: &AdapterChoice) -> Result<GpuContext, GpuError> {
    let backends = choice.backends()?;
    let adapters = enumerate(backends);
    let candidates: Vec<Candidate> = adapters.iter().map(Candidate::of).collect();
    let order = rank(&candidates, choice, backends)?;
    let mut failures = Vec::new();
    for i in order {
        match open(&adapters[i]) {
            Ok(ctx) => return Ok(ctx),
            Err(reason) => {
                failures.push(format!("{}: {reason}", adapter_label(&candidates[i].info)))
            }
        }
    }
    Err(GpuError::RequestDevice {
        failures: failures.join("; "),
    })
}

/// Open a device on `adapter` with its own key limits.
fn open(adapter: &wgpu::Adapter) -> Result<GpuContext, String> {
    let info = adapter.get_info();
    let adapter_limits = adapter.limits();
    // Defaults clamped to the adapter (so downlevel adapters still open), then the adapter's
    // own key limits. Asking for *all* the adapter's limits would fail: some native-only limits
    // (e.g. `max_immediate_size`) need features we do not request.
    let base = wgpu::Limits::defaults().or_worse_values_from(&adapter_limits);
    let required_limits = KeyLimits::of(&adapter_limits).apply_to(base);
    let desc = wgpu::DeviceDescriptor {
        label: Some("hevx"),
        // Subgroup operations where the adapter has them: the PMP march needs them.
        required_features: adapter.features() & wgpu::Features::SUBGROUP,
        required_limits,
        ..Default::default()
    };
    let (device, queue) =
        pollster::block_on(adapter.request_device(&desc)).map_err(|e| e.to_string())?;
    let limits = device.limits();
    Ok(GpuContext {
        device,
        queue,
        info,
        limits,
    })
}

fn enumerate(backends: wgpu::Backends) -> Vec<wgpu::Adapter> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
    desc.backends = backends;
    let instance = wgpu::Instance::new(desc);
    pollster::block_on(instance.enumerate_adapters(backends))
}

fn report(adapter: &wgpu::Adapter) -> AdapterReport {
    let c = Candidate::of(adapter);
    let subgroup_lanes = adapter
        .features()
        .contains(wgpu::Features::SUBGROUP)
        .then_some([c.info.subgroup_min_size, c.info.subgroup_max_size]);
    let limits = KeyLimits::of(&adapter.limits());
    AdapterReport {
        name: c.info.name.clone(),
        backend: c.info.backend.to_str().to_string(),
        device_type: device_type_name(c.info.device_type).to_string(),
        driver: c.info.driver.clone(),
        driver_info: c.info.driver_info.clone(),
        vendor: c.info.vendor,
        device: c.info.device,
        compute_shaders: c.compute,
        subgroup_lanes,
        march_workgroup: subgroup_lanes
            .map(|l| subgroup_workgroup(l, limits.max_compute_invocations_per_workgroup)),
        limits,
    }
}

fn device_type_name(t: wgpu::DeviceType) -> &'static str {
    match t {
        wgpu::DeviceType::DiscreteGpu => "discrete_gpu",
        wgpu::DeviceType::IntegratedGpu => "integrated_gpu",
        wgpu::DeviceType::VirtualGpu => "virtual_gpu",
        wgpu::DeviceType::Cpu => "cpu",
        wgpu::DeviceType::Other => "other",
    }
}

/// What the selection needs to know about an adapter.
#[derive(Debug, Clone)]
struct Candidate {
    info: wgpu::AdapterInfo,
    compute: bool,
}

impl Candidate {
    fn of(adapter: &wgpu::Adapter) -> Self {
        Self {
            info: adapter.get_info(),
            compute: adapter
                .get_downlevel_capabilities()
                .flags
                .contains(wgpu::DownlevelFlags::COMPUTE_SHADERS),
        }
    }
}

/// Sort key: lower is preferred.
fn preference(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let by_type = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Cpu => 3,
        wgpu::DeviceType::Other => 4,
    };
    let by_backend = match info.backend {
        wgpu::Backend::Vulkan => 0,
        wgpu::Backend::Metal => 1,
        wgpu::Backend::Dx12 => 2,
        wgpu::Backend::Gl => 3,
        wgpu::Backend::BrowserWebGpu => 4,
        wgpu::Backend::Noop => 5,
    };
    (by_type, by_backend)
}

/// `vulkan, gl` for the backends actually enumerated, noting requested ones not built in.
fn backends_tried(backends: wgpu::Backends) -> String {
    let built = wgpu::Instance::enabled_backend_features();
    let names = |set: wgpu::Backends| -> Vec<&'static str> {
        wgpu::Backend::ALL
            .iter()
            .filter(|&&b| b != wgpu::Backend::Noop && set.contains(wgpu::Backends::from(b)))
            .map(|b| b.to_str())
            .collect()
    };
    let tried = names(backends & built);
    let mut out = if tried.is_empty() {
        "none".to_string()
    } else {
        tried.join(", ")
    };
    // Only mention missing backends when the user narrowed the list; `all()` always includes
    // platforms this binary cannot have.
    if backends != wgpu::Backends::all() {
        let missing = names(backends - built);
        if !missing.is_empty() {
            let _ = write!(out, "; not built into this binary: {}", missing.join(", "));
        }
    }
    out
}

fn labels(candidates: &[Candidate], which: impl Iterator<Item = usize>) -> String {
    let all: Vec<String> = which.map(|i| adapter_label(&candidates[i].info)).collect();
    if all.is_empty() {
        "none".to_string()
    } else {
        all.join(", ")
    }
}

/// The candidates to try, best first.
fn rank(
    candidates: &[Candidate],
    choice: &AdapterChoice,
    backends: wgpu::Backends,
) -> Result<Vec<usize>, GpuError> {
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    if candidates.is_empty() {
        return Err(GpuError::NoAdapter {
            backends: backends_tried(backends),
            seen: String::new(),
        });
    }
    if let Some(wanted) = &choice.adapter_name {
        let needle = wanted.to_lowercase();
        order.retain(|&i| candidates[i].info.name.to_lowercase().contains(&needle));
        if order.is_empty() {
            return Err(GpuError::NoMatchingAdapter {
                wanted: wanted.clone(),
                seen: labels(candidates, 0..candidates.len()),
            });
        }
    }
    if choice.fallback_adapter {
        let before = order.clone();
        order.retain(|&i| candidates[i].info.device_type == wgpu::DeviceType::Cpu);
        if order.is_empty() {
            return Err(GpuError::NoFallbackAdapter {
                backends: backends_tried(backends),
                seen: labels(candidates, before.into_iter()),
            });
        }
    }
    let before = order.clone();
    order.retain(|&i| candidates[i].compute);
    if order.is_empty() {
        return Err(GpuError::NoAdapter {
            backends: backends_tried(backends),
            seen: format!(
                "; adapters without compute shaders: {}",
                labels(candidates, before.into_iter())
            ),
        });
    }
    order.sort_by_key(|&i| preference(&candidates[i].info));
    Ok(order)
}

/// Run `f` with validation, out-of-memory and internal error scopes pushed on this thread, and
/// return its result with the first error any scope caught, so wgpu errors become values
/// instead of the default uncaptured-error panic.
pub(crate) fn capture_errors<R>(
    device: &wgpu::Device,
    f: impl FnOnce() -> R,
) -> (R, Option<wgpu::Error>) {
    let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let result = f();
    // Scopes pop in reverse order of pushing.
    let validation = pollster::block_on(validation.pop());
    let oom = pollster::block_on(oom.pop());
    let internal = pollster::block_on(internal.pop());
    (result, validation.or(oom).or(internal))
}

/// Largest workgroup a one-subgroup-a-workgroup kernel (the PMP march) is given.
pub const MAX_SUBGROUP_WORKGROUP: u32 = 64;

/// The workgroup size that makes a workgroup one subgroup on an adapter whose subgroups have
/// `subgroup_lanes` (fewest, most) lanes and whose workgroups may have `max_invocations`: its
/// widest subgroup — 8 on lavapipe at 256-bit vectors, 4 at 128, 32 on NVIDIA, 64 on AMD —
/// within [`MAX_SUBGROUP_WORKGROUP`] and the limit.
pub fn subgroup_workgroup(subgroup_lanes: [u32; 2], max_invocations: u32) -> u32 {
    subgroup_lanes[1]
        .max(subgroup_lanes[0])
        .clamp(1, MAX_SUBGROUP_WORKGROUP)
        .min(max_invocations.max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(
        name: &str,
        backend: wgpu::Backend,
        device_type: wgpu::DeviceType,
        compute: bool,
    ) -> Candidate {
        let mut info = wgpu::AdapterInfo::new(device_type, backend);
        info.name = name.to_string();
        Candidate { info, compute }
    }

    fn machine() -> Vec<Candidate> {
        vec![
            candidate(
                "llvmpipe (LLVM 15.0.7, 256 bits)",
                wgpu::Backend::Vulkan,
                wgpu::DeviceType::Cpu,
                true,
            ),
            candidate(
                "Intel(R) UHD Graphics 630",
                wgpu::Backend::Vulkan,
                wgpu::DeviceType::IntegratedGpu,
                true,
            ),
            candidate(
                "NVIDIA GeForce RTX 4090",
                wgpu::Backend::Gl,
                wgpu::DeviceType::DiscreteGpu,
                true,
            ),
            candidate(
                "NVIDIA GeForce RTX 4090",
                wgpu::Backend::Vulkan,
                wgpu::DeviceType::DiscreteGpu,
                true,
            ),
            candidate(
                "Old GLES",
                wgpu::Backend::Gl,
                wgpu::DeviceType::Other,
                false,
            ),
        ]
    }

    #[test]
    fn prefers_discrete_then_integrated_then_cpu_and_vulkan_over_gl() {
        let order = rank(&machine(), &AdapterChoice::default(), wgpu::Backends::all()).unwrap();
        assert_eq!(order, vec![3, 2, 1, 0]);
    }

    #[test]
    fn name_filter_is_case_insensitive_substring() {
        let choice = AdapterChoice {
            adapter_name: Some("LLVMPIPE".into()),
            ..Default::default()
        };
        assert_eq!(
            rank(&machine(), &choice, wgpu::Backends::all()).unwrap(),
            vec![0]
        );
    }

    #[test]
    fn unmatched_name_lists_the_adapters_seen() {
        let choice = AdapterChoice {
            adapter_name: Some("definitely-not-a-gpu".into()),
            ..Default::default()
        };
        let err = rank(&machine(), &choice, wgpu::Backends::all())
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("WGPU_ADAPTER_NAME=`definitely-not-a-gpu` matches none of: "),
            "{err}"
        );
        assert!(
            err.contains("llvmpipe (LLVM 15.0.7, 256 bits) (Vulkan, Cpu)"),
            "{err}"
        );
        assert!(err.contains("Old GLES (Gl, Other)"), "{err}");
    }

    #[test]
    fn fallback_keeps_only_software_adapters() {
        let choice = AdapterChoice {
            fallback_adapter: true,
            ..Default::default()
        };
        assert_eq!(
            rank(&machine(), &choice, wgpu::Backends::all()).unwrap(),
            vec![0]
        );
        let gpus_only = &machine()[1..4];
        let err = rank(gpus_only, &choice, wgpu::Backends::VULKAN)
            .unwrap_err()
            .to_string();
        assert!(err.starts_with("no fallback (software"), "{err}");
        let tried = backends_tried(wgpu::Backends::VULKAN);
        assert!(err.contains(&format!("backends tried: {tried})")), "{err}");
    }

    #[test]
    fn no_adapter_message_names_the_backends() {
        let err = rank(&[], &AdapterChoice::default(), wgpu::Backends::VULKAN)
            .unwrap_err()
            .to_string();
        let tried = backends_tried(wgpu::Backends::VULKAN);
        assert!(
            err.starts_with(&format!(
                "no GPU adapter with compute support found (backends tried: {tried})"
            )),
            "{err}"
        );
        if cfg!(target_os = "linux") {
            assert_eq!(tried, "vulkan");
            assert_eq!(
                backends_tried(wgpu::Backends::DX12 | wgpu::Backends::VULKAN),
                "vulkan; not built into this binary: dx12"
            );
        }
        let no_compute = &machine()[4..];
        let err = rank(no_compute, &AdapterChoice::default(), wgpu::Backends::GL)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("adapters without compute shaders: Old GLES (Gl, Other)"),
            "{err}"
        );
    }

    #[test]
    fn backend_lists_use_wgpus_parser() {
        let choice = |s: &str| AdapterChoice {
            backend: Some(s.into()),
            ..Default::default()
        };
        assert_eq!(choice("vulkan").backends().unwrap(), wgpu::Backends::VULKAN);
        assert_eq!(
            choice("GL, vk").backends().unwrap(),
            wgpu::Backends::VULKAN | wgpu::Backends::GL
        );
        let err = choice("vulkn").backends().unwrap_err().to_string();
        assert!(
            err.starts_with("WGPU_BACKEND=`vulkn` names no known backend"),
            "{err}"
        );
        assert_eq!(
            AdapterChoice::default().backends().unwrap(),
            wgpu::Backends::all()
        );
    }

    #[test]
    fn label_names_backend_and_type() {
        let c = &machine()[0];
        assert_eq!(
            adapter_label(&c.info),
            "llvmpipe (LLVM 15.0.7, 256 bits) (Vulkan, Cpu)"
        );
    }
}
