//! CPU twin of `shaders/candidate_table.wgsl`: the candidates of every (design, step), written
//! as the kernel writes them into a step's region of `n_slots + FRONT_CAPACITY` entries —
//! (fuel rate kg/s, battery power W) per admissible candidate — with (least unmet wheel torque,
//! admissible candidates, front candidates, 0) per step. Without `build_front` every candidate
//! keeps its slot (fuel −1 where it is not admissible); with it the admissible candidates are
//! packed in the kernel's loop order and the step's candidate front follows at entry `n_slots`
//! (see [`candidate_front`]). It evaluates the candidates with the f64 reference model
//! (`vehicle_step_at`), so it is also the yardstick the kernel's f32 port of the model is
//! compared against.

use crate::cycle::Step;
use crate::kernels::abi::{
    candidate_slots, step_entries, DesignGpu, StepGpu, FRONT_CAPACITY, FRONT_TIE_BAND_KG_S,
    HULL_KEEP_KG_S, HULL_MAX, HULL_SLOT, MARCH_INFO_WORDS, STEP_INFO_HULL_UNIT,
};
use crate::model::cvt::cvt_ratio_grid;
use crate::model::engine::engine_max_torque;
use crate::model::vehicle::{
    vehicle_crank_request, vehicle_demand, vehicle_step_at, vehicle_step_within, Decision, Demand,
    Outcome, Vehicle,
};

/// Most runs of rising power among the candidates that burn fuel a step's candidates may fall
/// into for a front to be built: one a CVT ratio on the default grid of 16 (the kernel scans
/// all of them, and the no-fuel head, for every candidate, so that its loop bound is constant;
/// mirrors `MAX_RUNS` in `shaders/candidate_table.wgsl`).
pub const MAX_RUNS: usize = 16;
/// Most loop iterations of building a front in the kernel (candidates × (4 + [`MAX_RUNS`]);
/// mirrors `MAX_MERGE_LOOPS` in `shaders/candidate_table.wgsl`).
pub const MAX_MERGE_LOOPS: usize = 40_000;
/// Most packed candidates of a step the kernel keeps in its invocation's memory for the merge
/// (the 544 slots of the default grid and a little more; the kernel's compile time on
/// llvmpipe grows as its square); with more no front is built. Mirrors `CAND_MAX` in
/// `shaders/candidate_table.wgsl`.
pub const CAND_MAX: usize = 576;

/// The feasible outcome of every candidate of one step with its slot, in the kernel's loop
/// order: ratio by ratio, the engine torques from the highest down with the engine-alone torque
/// where its battery power falls among theirs, then engine off.
pub fn candidate_table_fill(
    v: &Vehicle,
    d: &Demand,
    key_off: bool,
    n_ratios: u32,
    n_torques: u32,
) -> Vec<(usize, Outcome)> {
    let mut out = Vec::new();
    let pmax = v.battery.power_max_w;
    let limits = (-pmax, pmax);
    let mut put = |slot: usize, o: Outcome| {
        if o.feasible {
            out.push((slot, o));
        }
    };
    if key_off {
        let dec = crate::control::candidates::key_off_decision(v);
        put(0, vehicle_step_within(v, d, 1.0, &dec, limits));
        return out;
    }
    let standstill = d.standstill();
    let n_r = if standstill { 1 } else { n_ratios };
    let stride = (n_torques + 1) as usize;
    let last = f64::from(n_torques.max(2) - 1);
    let on = |ratio: f64, t: f64| Decision {
        ratio,
        engine_on: true,
        engine_torque: t,
        isa_charge: true,
        isa_discharge: true,
    };
    for i in 0..n_r {
        let r = cvt_ratio_grid(v.cvt.ratio_min, v.cvt.ratio_max, n_r, i);
        // The crankshaft request of this ratio, once for all its engine torques.
        let cr = vehicle_crank_request(v, d, r, true);
        let at = n_ratios as usize + i as usize * stride;
        let w = cr.omega_crank;
        if standstill {
            put(at, vehicle_step_at(v, d, &cr, 1.0, &on(r, 0.0), limits));
        } else if w <= v.engine.omega_max * (1.0 + 1e-9) {
            let tmax = engine_max_torque(&v.engine, w);
            // The engine-alone torque goes in where the power passes its own, keeping the run
            // (among the candidates that leave nothing unmet, as the kernel's first pass).
            let alone = cr.torque_crank.clamp(0.0, tmax);
            let mut pending = alone > 0.0 && alone < tmax;
            let c_alone = vehicle_step_at(v, d, &cr, 1.0, &on(r, alone), limits);
            // One candidate a turn, as the kernel writes them: the next engine torque (from
            // the highest down), or the engine-alone torque when its turn comes (before the
            // first torque of more power, or last).
            let nt = n_torques as usize;
            let mut jj = 0;
            for _turn in 0..=nt {
                let more = jj < nt;
                let j = nt - 1 - jj.min(nt - 1);
                let c = vehicle_step_at(v, d, &cr, 1.0, &on(r, tmax * j as f64 / last), limits);
                let alone_now = pending
                    && (!more
                        || (c.feasible
                            && c.torque_unmet <= 1e-6
                            && c.power_battery > c_alone.power_battery));
                if alone_now {
                    put(at + nt, c_alone);
                    pending = false;
                } else if more {
                    put(at + j, c);
                    jj += 1;
                }
            }
        }
        if v.isa.present() {
            let off = Decision {
                ratio: r,
                engine_on: false,
                engine_torque: 0.0,
                isa_charge: true,
                isa_discharge: true,
            };
            put(i as usize, vehicle_step_within(v, d, 1.0, &off, limits));
        }
    }
    out
}

/// Front order: battery power, then fuel.
pub fn candidate_front_less(a: [f32; 2], b: [f32; 2]) -> bool {
    a[1] < b[1] || (a[1] == b[1] && a[0] < b[0])
}

/// κ = R/U² of the pack at its highest resistance and lowest voltage over SOC [0, 1], 1/W:
/// what the hull of a step's staircase is drawn at (the kernel's head comment says why).
pub fn candidate_hull_kappa(d: &DesignGpu) -> f32 {
    let u = d.bat_ocv_full_v - d.bat_ocv_slope_v.max(0.0);
    let r = d.bat_resistance_full_ohm + d.bat_resistance_slope_ohm.max(0.0);
    r / (u * u)
}

/// The hull of the staircase so far: (g, fuel, power) on a stack; `ok` false once it
/// overflowed [`HULL_MAX`] or a power lay beyond the voltage limit at κ.
struct Hull {
    kappa: f32,
    stack: Vec<[f32; 3]>,
    ok: bool,
}

/// Pushes staircase candidate `g` (fuel, power) onto the hull, first dropping the candidates
/// that lie more than [`HULL_KEEP_KG_S`] above the chord from the one below them to it.
fn candidate_hull_push(h: &mut Hull, g: [f32; 2]) {
    let x = 1.0 - 4.0 * h.kappa * g[1];
    if x <= 0.0 {
        h.ok = false;
    }
    if !h.ok {
        return;
    }
    let q = [2.0 * g[1] / (1.0 + x.sqrt()), g[0], g[1]];
    while h.stack.len() >= 2 {
        let a = h.stack[h.stack.len() - 2];
        let b = h.stack[h.stack.len() - 1];
        let chord = a[1] + (q[1] - a[1]) * ((b[0] - a[0]) / (q[0] - a[0]));
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(b[1] - chord > HULL_KEEP_KG_S) {
            break;
        }
        h.stack.pop();
    }
    if h.stack.len() == HULL_MAX as usize {
        h.ok = false;
        return;
    }
    h.stack.push(q);
}

/// Adds the least-fuel candidate `g` of one power to the front, judged against `f_min`, the
/// least fuel of all candidates of less power: to the staircase (`front[..*strict]`), to the
/// candidates within the band (from the end of `front` down), or not at all. False when the
/// front is full.
fn candidate_front_put(
    front: &mut [[f32; 2]],
    strict: &mut usize,
    near: &mut usize,
    g: [f32; 2],
    f_min: f32,
) -> bool {
    let is_near = g[0] >= f_min;
    if is_near && g[0] >= f_min + FRONT_TIE_BAND_KG_S {
        return true;
    }
    if *strict + *near == front.len() {
        return false;
    }
    if is_near {
        *near += 1;
        let at = front.len() - *near;
        front[at] = g;
    } else {
        front[*strict] = g;
        *strict += 1;
    }
    true
}

/// The front of the packed candidates `packed` into `front` (its room: `front.len()`
/// entries), its hull drawn at `kappa` ([`candidate_hull_kappa`]); returns (staircase, within
/// the band, hull), zeros where it is not built (more than the room, more than [`MAX_RUNS`]
/// runs, more than [`CAND_MAX`] candidates or more than [`MAX_MERGE_LOOPS`] loop iterations
/// in the kernel). The staircase, in `front[..staircase]` by rising power: the candidates no other
/// beats on both fuel and battery power, each with less fuel than every candidate of less
/// power (of equal power, the least fuel). Since dSOC/dt falls as the power rises, only they
/// can minimise H = fuel + λ·dSOC/dt for λ ≤ 0 at any SOC. Within the band, from the end of
/// `front` down: the candidates within [`FRONT_TIE_BAND_KG_S`] of fuel of the staircase; with
/// it, all that can tie with the least H within that band. The packed candidates that burn
/// fuel fall into runs of rising (or equal) power, which are merged a power at a time with the
/// least (power, then fuel) of those that burn none — the staircase ends there, so the others
/// need no run; once the staircase reaches no fuel only candidates of more power and less fuel
/// than the band can follow, and one pass adds them. The hull, right after the staircase in `front`: the staircase
/// candidates on or less than [`HULL_KEEP_KG_S`] above its lower convex hull in the plane of
/// (g, fuel), g = 2P/(1 + √(1 − 4κP)); it holds the least H and every candidate within
/// [`HULL_KEEP_KG_S`] of it for any λ ≤ 0 at any SOC in [0, 1] (the kernel's head comment
/// says why), and is left out (0) where it exceeds [`HULL_MAX`] or the room. (The kernel notes where the runs start and where the candidates of
/// less fuel than the band are as it packs them, instead of reading them back; the front is
/// the same, as `tests/gpu_parity.rs` checks against this function.)
pub fn candidate_front(
    packed: &[[f32; 2]],
    front: &mut [[f32; 2]],
    kappa: f32,
) -> (usize, usize, usize) {
    let m = packed.len();
    let inf = [f32::INFINITY, f32::INFINITY];
    // A run starts at a candidate that burns fuel where the one before burns none or has more
    // power, and goes on while the power rises (or holds) and fuel is burnt.
    let goes_on = |s: usize| {
        s > 0 && packed[s][0] > 0.0 && packed[s - 1][0] > 0.0 && packed[s][1] >= packed[s - 1][1]
    };
    let (mut pos, mut head) = (Vec::new(), Vec::new());
    let mut zero = inf;
    for (s, &e) in packed.iter().enumerate() {
        if e[0] <= 0.0 {
            if candidate_front_less(e, zero) {
                zero = e;
            }
        } else if !goes_on(s) {
            if pos.len() == MAX_RUNS {
                return (0, 0, 0);
            }
            pos.push(s);
            head.push(e);
        }
    }
    let n_runs = pos.len();
    if (n_runs == 0 && zero[0] == f32::INFINITY)
        || m > CAND_MAX
        || m * (4 + MAX_RUNS) > MAX_MERGE_LOOPS
    {
        return (0, 0, 0);
    }
    // The no-fuel head last, with no run after it.
    head.push(zero);
    let (mut strict, mut near, mut ok) = (0, 0, true);
    let mut f_min = f32::INFINITY;
    let mut g = inf;
    let mut tail = false;
    for o in 0..=m {
        let mut best = 0;
        let mut key = inf;
        if o < m {
            key = head[0];
            for (r, &h) in head.iter().enumerate().skip(1) {
                if candidate_front_less(h, key) {
                    key = h;
                    best = r;
                }
            }
        }
        if g[0] < f32::INFINITY && (o == m || key[1] != g[1]) {
            ok &= candidate_front_put(front, &mut strict, &mut near, g, f_min);
            f_min = f_min.min(g[0]);
            if f_min <= 0.0 {
                tail = true;
                break;
            }
            g = inf;
        }
        if o == m {
            break;
        }
        if key[0] < g[0] {
            g = key;
        }
        head[best] = if best < n_runs && pos[best] + 1 < m && goes_on(pos[best] + 1) {
            pos[best] += 1;
            packed[pos[best]]
        } else {
            inf
        };
    }
    // Once the staircase reaches no fuel (at power g[1]); the kernel scans after the merge so
    // that the invocations of a SIMD vector scan together.
    if tail {
        for e in packed {
            if e[0] < FRONT_TIE_BAND_KG_S && e[1] > g[1] {
                ok &= candidate_front_put(front, &mut strict, &mut near, *e, 0.0);
            }
        }
    }
    if !ok {
        return (0, 0, 0);
    }
    // The staircase's hull, built from it once the merge is done (as the kernel builds it),
    // right after it where it was built and fits.
    let mut hull = Hull {
        kappa,
        stack: Vec::with_capacity(HULL_MAX as usize),
        ok: true,
    };
    for &g in &front[..strict] {
        candidate_hull_push(&mut hull, g);
    }
    let n_hull = hull.stack.len();
    if !hull.ok || strict + near + n_hull > front.len() {
        return (strict, near, 0);
    }
    for (i, q) in hull.stack.iter().enumerate() {
        front[strict + i] = [q[1], q[2]];
    }
    (strict, near, n_hull)
}

/// One step into `out` (its region: `n_slots + FRONT_CAPACITY` entries); returns
/// (least unmet torque N·m, admissible candidates, the front's staircase, the front's
/// candidates within the band + [`STEP_INFO_HULL_UNIT`] × its hull's). `kappa`: the design's
/// [`candidate_hull_kappa`].
pub fn candidate_table_step(
    v: &Vehicle,
    s: &Step,
    n_ratios: u32,
    n_torques: u32,
    build_front: bool,
    kappa: f32,
    out: &mut [[f32; 2]],
) -> [f32; 4] {
    let n_slots = candidate_slots(n_ratios, n_torques) as usize;
    let d = vehicle_demand(v, s);
    let costs = candidate_table_fill(v, &d, s.key_off, n_ratios, n_torques);
    let best_unmet = costs
        .iter()
        .map(|(_, o)| o.torque_unmet)
        .fold(f64::INFINITY, f64::min);
    out.fill([-1.0, 0.0]);
    let mut count = 0;
    for (slot, o) in &costs {
        if o.torque_unmet <= best_unmet.max(0.0) + 1e-6 {
            let at = if build_front { count } else { *slot };
            out[at] = [o.fuel_rate as f32, o.power_battery as f32];
            count += 1;
        }
    }
    let (strict, near, hull) = if build_front {
        let (packed, rest) = out.split_at_mut(n_slots);
        candidate_front(
            &packed[..count],
            &mut rest[..FRONT_CAPACITY as usize],
            kappa,
        )
    } else {
        (0, 0, 0)
    };
    let unmet = if best_unmet.is_finite() {
        best_unmet as f32
    } else {
        d.torque_wheel.max(0.0) as f32
    };
    let w = near + STEP_INFO_HULL_UNIT as usize * hull;
    [unmet, count as f32, strict as f32, w as f32]
}

/// The march info of every row of a table (as the kernel writes it to `march_info`, from the
/// rows' steps `steps`, `step_info` and regions of `table`): what `pmp_sweep` needs of a step
/// before its search ([`crate::kernels::abi::MARCH_INFO_WORDS`] words: dt s, admissible
/// candidates, staircase, `step_info.w`, the staircase's least power W, its most power's fuel
/// kg/s and power W, the row's step: every row is tabulated here, so each is its own). Rows
/// run design by design, a cycle's `steps` each.
pub fn candidate_march_info(
    steps: &[StepGpu],
    table: &[[f32; 2]],
    step_info: &[[f32; 4]],
    n_slots: usize,
) -> Vec<[f32; MARCH_INFO_WORDS]> {
    let per_step = n_slots + FRONT_CAPACITY as usize;
    step_info
        .iter()
        .enumerate()
        .map(|(row, i)| {
            let front = &table[row * per_step + n_slots..][..FRONT_CAPACITY as usize];
            let strict = i[2] as usize;
            let (lo, hi) = if strict > 0 {
                (front[0][1], front[strict - 1])
            } else {
                (0.0, [0.0, 0.0])
            };
            let k = row % steps.len();
            [steps[k].dt_s, i[1], i[2], i[3], lo, hi[0], hi[1], k as f32]
        })
        .collect()
}

/// The hull area of a table (as the kernel writes it from `params.hull_base` on, with the
/// rows' `step_info` and regions of `table`): [`HULL_SLOT`] entries a row, its step's hull
/// where that has at most [`HULL_SLOT`] candidates, zeros elsewhere. `pmp_sweep` reads a
/// hull there rather than in its step's region, so that a probe's reads of one step after
/// another lie side by side.
pub fn candidate_hull_area(
    table: &[[f32; 2]],
    step_info: &[[f32; 4]],
    n_slots: usize,
) -> Vec<[f32; 2]> {
    let per_step = n_slots + FRONT_CAPACITY as usize;
    let slot = HULL_SLOT as usize;
    let mut area = vec![[0.0f32; 2]; step_info.len() * slot];
    for (row, i) in step_info.iter().enumerate() {
        let (strict, _, hull) = crate::kernels::abi::step_info_front(i);
        let (strict, hull) = (strict as usize, hull as usize);
        if hull <= slot {
            let at = row * per_step + n_slots + strict;
            area[row * slot..][..hull].copy_from_slice(&table[at..at + hull]);
        }
    }
    area
}

/// The whole table of one design on a cycle's steps: (table, step info).
pub fn candidate_table(
    v: &Vehicle,
    steps: &[Step],
    n_ratios: u32,
    n_torques: u32,
    build_front: bool,
) -> (Vec<[f32; 2]>, Vec<[f32; 4]>) {
    let per_step = step_entries(candidate_slots(n_ratios, n_torques)) as usize;
    let mut table = vec![[-1.0f32, 0.0]; steps.len() * per_step];
    let kappa = candidate_hull_kappa(&DesignGpu::from_vehicle(v));
    let info = steps
        .iter()
        .zip(table.chunks_mut(per_step))
        .map(|(s, row)| candidate_table_step(v, s, n_ratios, n_torques, build_front, kappa, row))
        .collect();
    (table, info)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The front keeps what the tie rule may pick: for co-states λ ≤ 0 and tie bands up to
    /// FRONT_TIE_BAND_KG_S, the least H over the front is the least over every candidate, and
    /// ties broken toward a higher or a lower SOC (least or most power within the band) pick
    /// a candidate of the same power, and of fuel within the band. It also holds the strict
    /// staircase, starts with the least power and is not built past its capacity.
    #[test]
    fn front_keeps_what_the_tie_rule_may_pick() {
        let mut rng = crate::eval::cpu::SplitMix64(7);
        let band_max = FRONT_TIE_BAND_KG_S;
        let mut beyond = 0;
        for trial in 0..400 {
            let n = 1 + trial % 90;
            // Fuel in steps of 2e-7 kg/s (so that candidates fall within the band of each
            // other), power in runs of rising or equal watts.
            let mut packed: Vec<[f32; 2]> = Vec::new();
            let mut p = 0.0f32;
            for _ in 0..n {
                if rng.next_f64() < 0.2 {
                    p = (rng.next_f64() * 8.0).floor() as f32 - 4.0;
                } else {
                    p += (rng.next_f64() * 2.0).floor() as f32;
                }
                let f = if rng.next_f64() < 0.1 {
                    0.0
                } else {
                    (rng.next_f64() * 40.0).floor() as f32 * 2e-7
                };
                packed.push([f, p]);
            }
            let mut room = vec![[0.0f32; 2]; 256];
            // κ = 0: g = P, as the test's H has it.
            let (n1, n2, n3) = candidate_front(&packed, &mut room, 0.0);
            // Runs of fuel burnt and rising power: past MAX_RUNS no front.
            let runs = (0..n)
                .filter(|&s| {
                    packed[s][0] > 0.0
                        && (s == 0 || packed[s - 1][0] <= 0.0 || packed[s][1] < packed[s - 1][1])
                })
                .count();
            if runs > MAX_RUNS {
                assert_eq!((n1, n2, n3), (0, 0, 0), "trial {trial}: {runs} runs");
                beyond += 1;
                continue;
            }
            assert!(n1 > 0, "trial {trial}");
            let staircase = room[..n1].to_vec();
            let mut all_front = staircase.clone();
            all_front.extend_from_slice(&room[256 - n2..]);
            let front = &all_front[..];
            let least_power = packed
                .iter()
                .copied()
                .min_by(|a, b| a[1].total_cmp(&b[1]).then(a[0].total_cmp(&b[0])))
                .unwrap();
            assert_eq!(front[0], least_power, "trial {trial}");
            for e in &packed {
                let strict = !packed
                    .iter()
                    .any(|o| o[0] <= e[0] && o[1] <= e[1] && (o[0] < e[0] || o[1] < e[1]));
                if strict {
                    assert!(
                        staircase.contains(e),
                        "trial {trial}: {e:?} of the staircase missing"
                    );
                }
            }
            // H = fuel − λ·P (dSOC/dt = −P), λ ≤ 0.
            for _ in 0..8 {
                let lambda = -(rng.next_f64() as f32) * 2e-7;
                let band = (rng.next_f64() as f32) * 0.95 * band_max;
                let h = |e: &[f32; 2]| e[0] - lambda * e[1];
                let least = |xs: &[[f32; 2]]| xs.iter().map(h).fold(f32::INFINITY, f32::min);
                let (hf, ha) = (least(&staircase), least(&packed));
                assert_eq!(hf, ha, "trial {trial} λ {lambda}");
                for up in [true, false] {
                    let pick = |xs: &[[f32; 2]]| {
                        let tied = xs.iter().filter(|e| h(e) <= ha + band);
                        if up {
                            tied.min_by(|a, b| a[1].total_cmp(&b[1])).copied()
                        } else {
                            tied.max_by(|a, b| a[1].total_cmp(&b[1])).copied()
                        }
                        .unwrap()
                    };
                    // Toward a higher SOC the staircase alone is enough.
                    let a = if up { pick(&staircase) } else { pick(front) };
                    let b = pick(&packed);
                    assert_eq!(a[1], b[1], "trial {trial} λ {lambda} band {band} up {up}");
                    assert!((a[0] - b[0]).abs() <= band * 1.0001, "trial {trial}");
                }
            }
            // The staircase is in rising power; too small a room: not built.
            assert!(
                staircase.windows(2).all(|w| w[0][1] < w[1][1]),
                "trial {trial}"
            );
            let mut short = vec![[0.0f32; 2]; n1 + n2 - 1];
            assert_eq!(candidate_front(&packed, &mut short, 0.0), (0, 0, 0));
            // The hull: a subsequence of the staircase from its first to its last.
            assert!(n3 > 0, "trial {trial}");
            let hull = &room[n1..n1 + n3];
            assert_eq!(hull[0], staircase[0], "trial {trial}");
            assert_eq!(hull[n3 - 1], staircase[n1 - 1], "trial {trial}");
            let mut from = 0;
            for e in hull {
                from += staircase[from..]
                    .iter()
                    .position(|x| x == e)
                    .expect("on the staircase");
            }
        }
        // Both sides of the bound are tried, most within it.
        assert!((20..100).contains(&beyond), "{beyond} of 400 past MAX_RUNS");
    }

    /// The hull holds the least H of the staircase and everything tied within
    /// `HULL_KEEP_KG_S / 2` of it, for λ ≤ 0 at any pack κ' = R/U² ≤ κ, with dSOC/dt as the
    /// march computes it: staircases shaped like a step's (runs of fuel falling as power
    /// rises, nearly straight), fuel in kg/s, power in W.
    #[test]
    fn hull_holds_the_least_h_and_its_ties_at_any_soc() {
        let mut rng = crate::eval::cpu::SplitMix64(11);
        let (mut kept, mut total, mut interior, mut tied) = (0usize, 0usize, 0usize, 0usize);
        for trial in 0..300 {
            // A pack of U0 V and R0 Ω at its lowest voltage and highest resistance.
            let u0 = 200.0 + 200.0 * rng.next_f64() as f32;
            let r0 = 0.1 + 0.4 * rng.next_f64() as f32;
            let kappa = r0 / (u0 * u0);
            let n = 2 + trial % 60;
            let mut packed: Vec<[f32; 2]> = Vec::new();
            for _ in 0..1 + trial % 5 {
                // One run: straight in the hull's plane (g, fuel), with a kink and a little
                // noise (P = g − κg²).
                let g0 = -20e3 + 15e3 * rng.next_f64() as f32;
                let slope = 5e-8 + 5e-8 * rng.next_f64() as f32;
                let f0 = 1e-3 + 2e-3 * rng.next_f64() as f32;
                for j in 0..n {
                    let g = g0 + 600.0 * j as f32;
                    let p = g - kappa * g * g;
                    let kink = if j > n / 2 { 0.3 } else { 0.0 };
                    // Some in line, some just off it (within a tie), some further.
                    let x = rng.next_f64();
                    let noise = if x < 0.4 {
                        0.0
                    } else if x < 0.7 {
                        4e-9 * rng.next_f64() as f32
                    } else {
                        3e-8 * rng.next_f64() as f32
                    };
                    let f = f0 - slope * (1.0 + kink) * (g - g0) + noise;
                    if f >= 0.0 && p.abs() < 0.2 / kappa {
                        packed.push([f, p]);
                    }
                }
            }
            if packed.is_empty() {
                continue;
            }
            let mut room = vec![[0.0f32; 2]; 224];
            let (n1, _, n3) = candidate_front(&packed, &mut room, kappa);
            assert!(n1 > 0 && n3 > 0, "trial {trial}: {n1} {n3}");
            let staircase = &room[..n1];
            let hull = &room[n1..n1 + n3];
            kept += n3;
            total += n1;
            for _ in 0..20 {
                // A pack at some SOC: κ' = R/U² ≤ κ (a quarter of them at κ).
                let (mut u, mut r) = (u0, r0);
                if rng.next_f64() < 0.75 {
                    u *= 1.0 + 0.3 * rng.next_f64() as f32;
                    r *= 1.0 - 0.5 * rng.next_f64() as f32;
                }
                let q = 1e5f32;
                // μ = −λ/(U·Q) about the slope of fuel against power.
                let rate =
                    |p: f32| crate::kernels::pmp_sweep_twin::pmp_soc_rate(u, r, q, p).unwrap();
                let mut lambda = -(rng.next_f64() as f32) * 1.5e-7 * u * q;
                if n1 > 1 && rng.next_f64() < 0.5 {
                    // Or where two neighbours of the staircase tie (and what lies in line).
                    let i = (rng.next_f64() * (n1 - 1) as f64) as usize;
                    let (a, b) = (staircase[i], staircase[i + 1]);
                    lambda = -(a[0] - b[0]) / (rate(a[1]) - rate(b[1]));
                }
                let h = |e: &[f32; 2]| e[0] + lambda * rate(e[1]);
                let least = |xs: &[[f32; 2]]| xs.iter().map(h).fold(f32::INFINITY, f32::min);
                let h_min = least(staircase);
                assert_eq!(least(hull), h_min, "trial {trial} λ {lambda}");
                let arg = staircase.iter().position(|e| h(e) == h_min).unwrap();
                interior += usize::from(arg > 0 && arg + 1 < n1);
                for e in staircase {
                    if h(e) <= h_min + 0.5 * HULL_KEEP_KG_S {
                        tied += usize::from(e != &staircase[arg]);
                        assert!(
                            hull.contains(e),
                            "trial {trial} λ {lambda}: {e:?} tied, not on the hull"
                        );
                    }
                }
            }
        }
        // The point of it: the hull is a fraction of the staircase.
        assert!(kept * 2 < total, "hull {kept} of staircase {total}");
        eprintln!("hull {kept} of {total}, interior {interior} tied {tied}");
    }
}
