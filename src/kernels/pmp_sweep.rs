//! Host-side scheduling of `shaders/pmp_sweep.wgsl`: how many loop iterations a probe may run
//! in one dispatch where the adapter ends loops early, and where a probe's march of a cycle is
//! cut into dispatches. The loop count of a step is the twin's
//! ([`super::pmp_sweep_twin::pmp_step_loops`]).

use super::pmp_sweep_twin::pmp_step_loops;

/// Loop iterations a shader may run where the adapter ends loops early
/// ([`crate::gpu::loop_limit`]): llvmpipe up to Mesa 22.3 ends an invocation's loops after
/// 65 535 iterations in all, silently (with a margin here); Mesa 25.0's runs them out. It counts an iteration once for the SIMD
/// vector of a workgroup's invocations however many lanes are active, so vectors of one
/// workgroup that loop at different times add up; a loop costs one more back edge as the
/// vector's last lane leaves it, and one when it is run masked, skipped by every lane
/// (`crate::kernels::pmp_sweep_twin::pmp_step_loops`, held to lavapipe by the test
/// `the_march_loop_count_is_what_llvmpipe_counts`). A `pmp_sweep` probe is one subgroup (one
/// vector) whose lanes loop together: each gets [`march_loop_budget`].
pub const LOOP_BUDGET: u64 = 65_000;

/// The loop budget of one `pmp_sweep` probe in workgroups of `vectors` SIMD vectors.
pub fn march_loop_budget(vectors: u32) -> u32 {
    (LOOP_BUDGET / u64::from(vectors.max(1))) as u32
}

/// The parts `[begin, end)` into which a probe's loop budget cuts its march of a cycle whose
/// steps have fronts of `front[k]` candidates (each step loops
/// [`crate::kernels::pmp_sweep_twin::pmp_step_loops`] times at most on `lanes` lanes; a probe stops
/// before the step that would take it past `budget`). Their number is how many dispatches
/// march the cycle. Empty for no steps.
pub fn march_segments(front: &[u32], budget: u32, lanes: u32) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    let mut begin = 0usize;
    let mut used = 0u64;
    for (k, &n) in front.iter().enumerate() {
        let cost = u64::from(pmp_step_loops(n, true, lanes));
        if k > begin && used + cost > u64::from(budget) {
            out.push((begin as u32, k as u32));
            begin = k;
            used = 0;
        }
        used += cost;
    }
    if begin < front.len() {
        out.push((begin as u32, front.len() as u32));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn march_segments_cover_the_cycle_within_the_loop_budget() {
        let budget = march_loop_budget(2);
        assert_eq!(budget, 32500);
        // 544-candidate steps on 8 lanes: 3 + 2·68 = 139 iterations, 233 steps a part.
        let full = vec![544u32; 1370];
        let segs = march_segments(&full, budget, 8);
        assert_eq!(segs[0], (0, 233));
        assert_eq!(segs.len(), 1370usize.div_ceil(233));
        // Mixed fronts: contiguous, complete, each within the budget, none extendable.
        let front: Vec<u32> = (0..5000).map(|k| (k * 7919 % 300) as u32).collect();
        let segs = march_segments(&front, budget, 8);
        let cost = |a: u32, b: u32| -> u64 {
            (a..b)
                .map(|k| 3 + 2 * u64::from(front[k as usize]).div_ceil(8))
                .sum()
        };
        assert_eq!(segs.first().unwrap().0, 0);
        assert_eq!(segs.last().unwrap().1, 5000);
        for w in segs.windows(2) {
            assert_eq!(w[0].1, w[1].0);
            assert!(cost(w[0].0, w[0].1 + 1) > u64::from(budget));
        }
        assert!(segs
            .iter()
            .all(|&(a, b)| b > a && cost(a, b) <= u64::from(budget)));
        assert!(march_segments(&[], budget, 8).is_empty());
    }
}
