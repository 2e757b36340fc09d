//! `hevx adapters`: the adapters wgpu finds, their key limits, and the one a run would use.

use crate::error::Result;
use serde::Serialize;

use crate::gpu::device::{list_adapters, preferred_adapter, AdapterChoice, AdapterReport};

#[derive(Serialize)]
struct Listing {
    /// `WGPU_BACKEND` as set, if any.
    wgpu_backend: Option<String>,
    /// `WGPU_ADAPTER_NAME` as set, if any.
    wgpu_adapter_name: Option<String>,
    /// Every adapter found, best first.
    adapters: Vec<AdapterReport>,
    /// The adapter a run would try first, or `null`.
    selected: Option<String>,
    /// Why no adapter would be selected, or `null`.
    selection_error: Option<String>,
}

fn mib(bytes: u64) -> String {
    format!("{} MiB", bytes / (1024 * 1024))
}

/// Print the adapters wgpu finds on the backends `WGPU_BACKEND` names (all when unset), with
/// their key limits, and the adapter a run would choose (honouring `WGPU_ADAPTER_NAME`); as a
/// table, or as JSON with `json`.
///
/// # Errors
/// When `WGPU_BACKEND` names no known backend, or the output cannot be serialised.
pub fn adapters(json: bool) -> Result<()> {
    let choice = AdapterChoice::from_env(false);
    choice.backends()?;
    let adapters = list_adapters();
    let (selected, selection_error) = match preferred_adapter(&choice) {
        Ok(label) => (Some(label), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let listing = Listing {
        wgpu_backend: choice.backend.clone(),
        wgpu_adapter_name: choice.adapter_name.clone(),
        adapters,
        selected,
        selection_error,
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&listing)?);
        return Ok(());
    }
    let header = [
        "name",
        "backend",
        "type",
        "driver",
        "compute",
        "subgroup lanes",
        "march workgroup",
        "max binding",
        "max buffer",
        "max groups/dim",
        "max invocations/group",
    ];
    let rows: Vec<[String; 11]> = listing
        .adapters
        .iter()
        .map(|a| {
            [
                a.name.clone(),
                a.backend.clone(),
                a.device_type.clone(),
                crate::gpu::device::driver_label(&a.driver, &a.driver_info),
                if a.compute_shaders { "yes" } else { "no" }.to_string(),
                match a.subgroup_lanes {
                    Some([lo, hi]) if lo == hi => lo.to_string(),
                    Some([lo, hi]) => format!("{lo}-{hi}"),
                    None => "none".to_string(),
                },
                a.march_workgroup.map_or("-".to_string(), |w| w.to_string()),
                mib(a.limits.max_storage_buffer_binding_size),
                mib(a.limits.max_buffer_size),
                a.limits.max_compute_workgroups_per_dimension.to_string(),
                a.limits.max_compute_invocations_per_workgroup.to_string(),
            ]
        })
        .collect();
    let mut widths = header.map(str::len);
    for row in &rows {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |cells: &[String]| {
        let padded: Vec<String> = cells
            .iter()
            .zip(widths)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect();
        println!("{}", padded.join("  ").trim_end());
    };
    line(&header.map(String::from));
    for row in &rows {
        line(row);
    }
    if rows.is_empty() {
        println!("(no adapters found)");
    }
    println!();
    match (&listing.selected, &listing.selection_error) {
        (Some(label), _) => println!("selected: {label}"),
        (None, Some(error)) => println!("selected: none — {error}"),
        (None, None) => println!("selected: none"),
    }
    Ok(())
}
