//! Evaluation, chosen with `--backend auto|gpu|cpu` ([`Backend`], opened once as an
//! [`Evaluator`]): one design on one cycle under a controller ([`sim`]), its record ([`cpu`]'s
//! [`cpu::EvalRecord`]), many designs on the CPU ([`cpu`]) or on the GPU ([`gpu`]), and the
//! quasi-static performance metrics ([`perf`]).

pub mod cpu;
pub mod gpu;
pub mod perf;
pub mod sim;

use std::sync::Once;

use crate::control::{ControllerKind, OptimalParams};
use crate::cycle::Cycle;
use crate::design::Design;
use crate::error::Result;
use crate::gpu::device::AdapterChoice;
use cpu::{evaluate_designs, EvalRecord};
use gpu::GpuSweep;

/// The `--backend` choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// A GPU adapter with compute support if there is one, else the CPU path (said once).
    Auto,
    /// The GPU sweep (fails when there is no adapter).
    Gpu,
    /// The CPU reference path.
    Cpu,
}

/// The controller the GPU sweep runs: `pmp`, both of its shootings.
pub const GPU_CONTROLLER: ControllerKind = ControllerKind::Pmp;

/// Says once per process that `auto` fell back to the CPU.
static FALLBACK_NOTICE: Once = Once::new();

/// A backend opened once for many evaluations (a sweep's chunks): the GPU sweep with its
/// device and pipelines, or the CPU reference path.
pub struct Evaluator {
    gpu: Option<GpuSweep>,
}

impl Evaluator {
    /// Opens `backend` for `controller`: `auto` takes a GPU adapter with compute support and
    /// otherwise the CPU path, saying so once on stderr. The GPU sweep runs `pmp` only.
    pub fn open(
        backend: Backend,
        choice: &AdapterChoice,
        controller: ControllerKind,
    ) -> Result<Evaluator> {
        let gpu = match backend {
            Backend::Cpu => None,
            Backend::Gpu => {
                if controller != GPU_CONTROLLER {
                    return Err(crate::error::usage(
                        "--backend gpu",
                        format!("the GPU backend evaluates the {GPU_CONTROLLER} controller only, not `{controller}` (use --backend cpu)"),
                    ));
                }
                Some(GpuSweep::open(choice)?)
            }
            Backend::Auto => {
                if controller != GPU_CONTROLLER {
                    None
                } else {
                    match GpuSweep::open(choice) {
                        Ok(g) => Some(g),
                        Err(e) => {
                            FALLBACK_NOTICE.call_once(|| {
                                eprintln!("note: {e}; evaluating on the CPU instead")
                            });
                            None
                        }
                    }
                }
            }
        };
        Ok(Evaluator { gpu })
    }

    /// The GPU sweep, where this evaluator runs on one.
    pub fn gpu(&self) -> Option<&GpuSweep> {
        self.gpu.as_ref()
    }

    /// The records of every design on every cycle, and the name of what ran them.
    pub fn evaluate(
        &self,
        designs: &[Design],
        cycles: &[Cycle],
        controller: ControllerKind,
        opt: &OptimalParams,
    ) -> Result<(Vec<EvalRecord>, String)> {
        match &self.gpu {
            Some(g) => Ok((g.evaluate(designs, cycles, opt)?, g.adapter())),
            None => Ok((
                evaluate_designs(designs, cycles, controller, opt)?,
                format!(
                    "CPU reference, {} rayon threads",
                    rayon::current_num_threads()
                ),
            )),
        }
    }
}
