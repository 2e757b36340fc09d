//! The device pool of a GPU sweep: the buffers and textures its designs' tables, step info
//! and march info live in, kept from one cycle to the next, and the plan of one cycle's layout.

use bytemuck::Zeroable;

use crate::cycle::Step;
use crate::error::Result;
use crate::gpu::device::GpuContext;
use crate::gpu::kernel::{output_buffer, storage_buffer, TexelTable};
use crate::kernels::abi::DesignGpu;

/// The buffers and textures of the device pool ([`GpuSweep::evaluate`]): the designs, the
/// candidate tables and the march info (texel tables the table kernel writes and the march
/// reads) and the step info read back. Kept from one cycle to the next — a sweep evaluates chunk after chunk,
/// each cycle in turn — and made anew only when a cycle needs more room: allocating them
/// afresh, mostly the first touch of their pages, is a sizeable share of a chunk's time on a
/// software adapter. Whatever an earlier
/// cycle left in them is never read: a design's table, step info and march info are written
/// for its pool slot before anything reads them, and the march reads a step's entries only up
/// to the counts its step info gives.
pub(super) struct PoolResources {
    pub(super) designs: wgpu::Buffer,
    pub(super) table_tex: TexelTable,
    pub(super) info: wgpu::Buffer,
    pub(super) march_tex: TexelTable,
    /// What they were made for.
    made_for: PoolNeeds,
}

/// What a cycle needs of the pool: designs, table texels, step-info rows, march-info texels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PoolNeeds {
    pub(super) designs: u64,
    pub(super) table_texels: u64,
    pub(super) info_rows: u64,
    pub(super) march_texels: u64,
}

impl PoolNeeds {
    /// The larger of each of the two's needs: what serves both.
    fn max(self, o: PoolNeeds) -> PoolNeeds {
        PoolNeeds {
            designs: self.designs.max(o.designs),
            table_texels: self.table_texels.max(o.table_texels),
            info_rows: self.info_rows.max(o.info_rows),
            march_texels: self.march_texels.max(o.march_texels),
        }
    }
}

impl PoolResources {
    fn new(ctx: &GpuContext, n: PoolNeeds) -> Result<PoolResources> {
        let designs = storage_buffer(
            ctx,
            "designs",
            &vec![DesignGpu::zeroed(); n.designs as usize],
        );
        let table_tex = TexelTable::new(
            ctx,
            "candidate table",
            wgpu::TextureFormat::Rg32Float,
            n.table_texels,
        )?;
        let info = output_buffer(ctx, "step info", n.info_rows * 16);
        let march_tex = TexelTable::new(
            ctx,
            "march info",
            wgpu::TextureFormat::Rgba32Float,
            n.march_texels,
        )?;
        Ok(PoolResources {
            designs,
            table_tex,
            info,
            march_tex,
            made_for: n,
        })
    }

    /// The pool `kept` from the cycle before where it holds what `needs` asks for, else one
    /// made anew for what this cycle and the last pool both need, so that cycles of different
    /// lengths in turn (a sweep's chunk after chunk on UDDS and HWFET, whose pools hold 17
    /// designs of 1369 steps and 30 of 765) stop remaking it after the first of each; the old
    /// one goes first. Also returns how many pools were made (0 or 1).
    pub(super) fn kept_or_made(
        kept: Option<PoolResources>,
        ctx: &GpuContext,
        needs: PoolNeeds,
    ) -> Result<(PoolResources, usize)> {
        Ok(match kept {
            Some(r) if r.fits(needs) => (r, 0),
            Some(r) => {
                let both = needs.max(r.made_for);
                drop(r);
                (PoolResources::new(ctx, both)?, 1)
            }
            None => (PoolResources::new(ctx, needs)?, 1),
        })
    }

    /// Whether these hold what `n` asks for.
    fn fits(&self, n: PoolNeeds) -> bool {
        self.designs.size() >= n.designs * std::mem::size_of::<DesignGpu>() as u64
            && self.table_tex.texels() >= n.table_texels
            && self.info.size() >= n.info_rows * 16
            && self.march_tex.texels() >= n.march_texels
    }
}

/// How one cycle is laid out on the device ([`super::GpuSweep::plan_cycle`]).
pub(super) struct CyclePlan {
    pub(super) steps: Vec<Step>,
    /// The steps in table order (each distinct step once, then the repeats), on the device.
    pub(super) steps_buf: wgpu::Buffer,
    /// Distinct steps, tabulated.
    pub(super) table_steps: usize,
    /// Candidate slots of a step on the grid.
    pub(super) n_slots: u32,
    /// Designs in the pool.
    pub(super) pool: usize,
    /// Entry of the texel table where the hull areas start.
    pub(super) hull_base: u32,
    pub(super) needs: PoolNeeds,
    /// Workgroups of one table dispatch.
    pub(super) table_wg: [u32; 3],
    pub(super) distance_m: f64,
}
