//! Where a GPU sweep's time went.

/// Where a GPU sweep's time went, summed over every [`GpuSweep::evaluate`] so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct SweepStats {
    /// Designs in the device pool (the last cycle's).
    pub pool: usize,
    /// Seconds computing candidate tables and fronts (dispatch to readback).
    pub table_s: f64,
    /// Seconds marching probes.
    pub march_s: f64,
    /// Rounds of marches.
    pub rounds: usize,
    /// Probes marched.
    pub probes_marched: usize,
    /// Dispatches of the march kernel (a round takes several where the loop budget cuts it).
    pub march_dispatches: usize,
    /// Of those, the ones a shooting asked for (the rest were marched ahead on spare lanes
    /// and not needed).
    pub probes_used: usize,
    /// Times the pool's buffers and textures were made (once, unless a cycle needed more room
    /// than the ones kept from the cycle before).
    pub pool_allocations: usize,
}

impl SweepStats {
    /// Adds one cycle's figures to these (the pool is the latest).
    pub(super) fn add(&mut self, o: &SweepStats) {
        self.pool = o.pool;
        self.table_s += o.table_s;
        self.march_s += o.march_s;
        self.rounds += o.rounds;
        self.probes_marched += o.probes_marched;
        self.march_dispatches += o.march_dispatches;
        self.probes_used += o.probes_used;
        self.pool_allocations += o.pool_allocations;
    }

    /// What was added since `before` (the pool is the latest).
    pub fn since(&self, before: &SweepStats) -> SweepStats {
        SweepStats {
            pool: self.pool,
            table_s: self.table_s - before.table_s,
            march_s: self.march_s - before.march_s,
            rounds: self.rounds - before.rounds,
            probes_marched: self.probes_marched - before.probes_marched,
            march_dispatches: self.march_dispatches - before.march_dispatches,
            probes_used: self.probes_used - before.probes_used,
            pool_allocations: self.pool_allocations - before.pool_allocations,
        }
    }
}
