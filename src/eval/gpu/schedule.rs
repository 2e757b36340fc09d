//! Which probes a round of the GPU sweep marches: the one every design in the pool asks for,
//! and, on lanes that would otherwise idle, the probes a shooting would ask for next were the
//! pending one to end above or below the target (speculation, breadth-first over the designs).

use super::slot::{probe_gpu, same_probe, PoolSlot};
use crate::kernels::abi::ProbeGpu;

/// The probes of one round, at most `lanes` of them (speculation fills up to there), and the
/// pool slot each belongs to. Empty when no design in the pool is waiting for a probe.
pub(super) fn probes_for_round(
    slots: &mut [Option<PoolSlot>],
    lanes: usize,
) -> (Vec<ProbeGpu>, Vec<usize>) {
    let mut probes = Vec::new();
    let mut owners = Vec::new();
    let mut frontier = std::collections::VecDeque::new();
    for (k, slot) in slots.iter_mut().enumerate() {
        if let Some(s) = slot {
            for (m, sh) in s.shooters.iter_mut() {
                if let Some(p) = sh.next_probe() {
                    probes.push(probe_gpu(k, &p, *m));
                    owners.push(k);
                    frontier.push_back((k, *m, sh.clone()));
                }
            }
        }
    }
    let mut tries = 0;
    while probes.len() < lanes && tries < 4 * lanes {
        let Some((k, m, sh)) = frontier.pop_front() else {
            break;
        };
        for above in [true, false] {
            tries += 1;
            let Some((next, p)) = sh.speculate(above) else {
                continue;
            };
            let g = probe_gpu(k, &p, m);
            let s = slots[k].as_ref().expect("owner");
            let queued = probes
                .iter()
                .zip(&owners)
                .any(|(q, &o)| o == k && same_probe(q, &g));
            if s.lookup(&g).is_none() && !queued && probes.len() < lanes {
                probes.push(g);
                owners.push(k);
            }
            frontier.push_back((k, m, next));
        }
    }
    (probes, owners)
}
