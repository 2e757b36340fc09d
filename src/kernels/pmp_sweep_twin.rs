//! CPU twin of `shaders/pmp_sweep.wgsl`, in f32 with the kernel's loop and helper names: one
//! march per probe over the candidate front of each step of the design's table (`step_info`
//! entry 2 candidates, as `candidate_table` leaves them). (The reference, in f64, is
//! `control::pmp::pmp_march`; this twin shows what the kernel computes, bit for bit in intent.)

use crate::control::pmp::costate_rate_at;
use crate::kernels::abi::{
    front_counts, DesignGpu, ProbeGpu, ProbeStateGpu, SweepParamsGpu, MARCH_INFO_WORDS,
};
use crate::model::battery::{current_at, current_dsoc_at, ocv_at, resistance_at};

// The battery of `shaders/shared/model.wgsl` in f32: the model's own formulas
// (`src/model/battery.rs`) at the kernel's precision, with its f32 rating margin.

fn battery_ocv(d: &DesignGpu, soc: f32) -> f32 {
    ocv_at(d.bat_ocv_full_v, d.bat_ocv_slope_v, soc)
}

fn battery_resistance(d: &DesignGpu, soc: f32) -> f32 {
    resistance_at(d.bat_resistance_full_ohm, d.bat_resistance_slope_ohm, soc)
}

/// (amps, ok).
fn battery_current(d: &DesignGpu, soc: f32, p: f32) -> (f32, bool) {
    if p.abs() > d.bat_power_max_w * (1.0 + 1e-7) {
        return (0.0, false);
    }
    match current_at(battery_ocv(d, soc), battery_resistance(d, soc), p) {
        Some(i) => (i, true),
        None => (0.0, false),
    }
}

fn battery_current_dsoc(d: &DesignGpu, soc: f32, p: f32) -> f32 {
    let i = battery_current(d, soc, p).0;
    current_dsoc_at(
        battery_ocv(d, soc),
        battery_resistance(d, soc),
        i,
        d.bat_ocv_slope_v,
        d.bat_resistance_slope_ohm,
    )
}

/// dSOC/dt for terminal power `p` at (U, R), or None beyond the voltage limit (−I/Q in one
/// division, as the kernel).
pub fn pmp_soc_rate(u: f32, r: f32, q: f32, p: f32) -> Option<f32> {
    let disc = u * u - 4.0 * r * p;
    (disc >= 0.0).then(|| -(2.0 * p) / ((u + disc.sqrt()) * q))
}

fn pmp_costate_rate(params: &SweepParamsGpu, d: &DesignGpu, soc: f32, lambda: f32, p: f32) -> f32 {
    let dsdot = -battery_current_dsoc(d, soc, p) / d.bat_capacity_c;
    costate_rate_at(
        lambda,
        dsdot,
        soc,
        (d.bat_soc_min, d.bat_soc_max),
        (params.gamma_high_kg_s, params.gamma_low_kg_s),
    )
}

/// Loop iterations llvmpipe counts for one step over `n` entries in the kernel on `lanes`
/// lanes: the step's own, and each pass's rounds plus one — a SIMD vector takes a loop's back
/// edge once more, when its last lane leaves, and runs a loop it skips (pass 2 without
/// `ties`) once, masked. (An undercount would let a march of every candidate at each step run
/// past llvmpipe's limit, silently cutting a search short.)
pub fn pmp_step_loops(n: u32, ties: bool, lanes: u32) -> u32 {
    let rounds = n.div_ceil(lanes.max(1));
    if ties {
        3 + 2 * rounds
    } else {
        3 + rounds
    }
}

/// The least and second-least H of a set of entries, and the entry of the least.
#[derive(Debug, Clone, Copy)]
struct PmpLeast2 {
    h: f32,
    h2: f32,
    arg: usize,
}

/// Folds H = `h` of entry `s` into `l`.
fn pmp_least2(l: PmpLeast2, h: f32, s: usize) -> PmpLeast2 {
    if h < l.h {
        PmpLeast2 { h, h2: l.h, arg: s }
    } else if h < l.h2 {
        PmpLeast2 { h2: h, ..l }
    } else {
        l
    }
}

/// The least two H over a subgroup's lanes, each holding the least two of its entries (lane
/// l: entries l, l + lanes, …): the least H, the least index it is found at (as one scan in
/// order finds it), and the second least of all.
fn pmp_least2_reduce(lanes: &[PmpLeast2]) -> PmpLeast2 {
    let h = lanes.iter().map(|l| l.h).fold(f32::INFINITY, f32::min);
    let arg = lanes
        .iter()
        .filter(|l| l.h == h)
        .map(|l| l.arg)
        .min()
        .unwrap_or(usize::MAX);
    // The second least is another lane's least or the second of the lane that holds the
    // least's entry (its own least is that entry; a lane's least is at most its second, and
    // a lane whose least is still the initial entry 0 but INF has both INF): one reduction
    // more, as in the kernel.
    let h2 = lanes
        .iter()
        .map(|l| if l.arg == arg { l.h2 } else { l.h })
        .fold(f32::INFINITY, f32::min);
    PmpLeast2 { h, h2, arg }
}

/// What pass 1 keeps: the least two H within the window and over all.
#[derive(Debug, Clone, Copy)]
struct PmpLeast {
    win: PmpLeast2,
    any: PmpLeast2,
}

/// The battery of a step: U and R at the SOC (what the window sees), and as the Hamiltonian
/// sees them (the same, or the initial SOC's for a constant co-state, `frozen`).
#[derive(Debug, Clone, Copy)]
struct PmpBattery {
    u: f32,
    r: f32,
    uh: f32,
    rh: f32,
    frozen: bool,
}

/// dSOC/dt of power `p` as H sees it and as the SOC moves, or None beyond either's voltage
/// limit.
fn pmp_rates(b: &PmpBattery, q: f32, p: f32) -> Option<(f32, f32)> {
    let h = pmp_soc_rate(b.uh, b.rh, q, p);
    if !b.frozen {
        return h.map(|h| (h, h));
    }
    let w = pmp_soc_rate(b.u, b.r, q, p);
    h.zip(w)
}

/// Pass 1 over entry `s` (fuel, power) = `e`.
#[allow(clippy::too_many_arguments)]
fn pmp_least_fold(
    a: PmpLeast,
    d: &DesignGpu,
    e: [f32; 2],
    s: usize,
    b: &PmpBattery,
    soc: f32,
    lambda: f32,
    dt: f32,
) -> PmpLeast {
    let mut o = a;
    if let Some((rate, rate_w)) = pmp_rates(b, d.bat_capacity_c, e[1]) {
        let h = e[0] + lambda * rate;
        o.any = pmp_least2(o.any, h, s);
        if !pmp_leaves_window(d, soc, rate_w, dt) {
            o.win = pmp_least2(o.win, h, s);
        }
    }
    o
}

/// What pass 2 needs of the step: the state, whether the window holds, the top of the tie band
/// kg/s, and whether ties break toward a higher SOC.
struct PmpWindow {
    soc: f32,
    lambda: f32,
    dt: f32,
    use_window: bool,
    band: f32,
    up: bool,
}

/// What pass 2 keeps: the tied entry moving SOC furthest toward the tie SOC, and its rate.
#[derive(Debug, Clone, Copy)]
struct PmpTie {
    best: usize,
    rate: f32,
    found: bool,
}

/// Pass 2 over a subgroup's lanes: the tied entry moving SOC furthest toward the tie SOC, the
/// least index of those (as one scan in order finds it); `t` where no lane found one.
fn pmp_tie_reduce(lanes: &[PmpTie], t: PmpTie, up: bool) -> PmpTie {
    let found = lanes.iter().filter(|l| l.found);
    let rate = if up {
        found
            .clone()
            .map(|l| l.rate)
            .fold(f32::NEG_INFINITY, f32::max)
    } else {
        found.clone().map(|l| l.rate).fold(f32::INFINITY, f32::min)
    };
    match found.filter(|l| l.rate == rate).map(|l| l.best).min() {
        Some(best) => PmpTie {
            best,
            rate,
            found: true,
        },
        None => t,
    }
}

/// Pass 2 over entry `s` (fuel, power) = `e`.
fn pmp_tie_fold(
    t: PmpTie,
    d: &DesignGpu,
    e: [f32; 2],
    s: usize,
    b: &PmpBattery,
    w: &PmpWindow,
) -> PmpTie {
    let Some((rate, rate_w)) = pmp_rates(b, d.bat_capacity_c, e[1]) else {
        return t;
    };
    let ok = !(w.use_window && pmp_leaves_window(d, w.soc, rate_w, w.dt));
    if ok
        && e[0] + w.lambda * rate <= w.band
        && (!t.found || (w.up && rate > t.rate) || (!w.up && rate < t.rate))
    {
        return PmpTie {
            best: s,
            rate,
            found: true,
        };
    }
    t
}

/// Tie band, kg/s, above which ties toward a lower SOC search every admissible candidate: the
/// front holds what may tie within [`crate::kernels::abi::FRONT_TIE_BAND_KG_S`] (less the f32 floor
/// of the band). Mirrors `PMP_FRONT_TIE_BAND` in `shaders/pmp_sweep.wgsl`.
pub const PMP_FRONT_TIE_BAND: f32 = 1.05e-6;
/// Tie band, kg/s, up to which ties toward a lower SOC search the staircase alone (mirrors
/// `PMP_STRICT_TIE_BAND` in `shaders/pmp_sweep.wgsl`).
pub const PMP_STRICT_TIE_BAND: f32 = 1e-8;
/// Tie band, kg/s, up to which a step may search the staircase's hull alone: half what the
/// hull keeps ([`crate::kernels::abi::HULL_KEEP_KG_S`]), the rest a margin for f32 rounding
/// (mirrors `PMP_HULL_BAND` in `shaders/pmp_sweep.wgsl`).
pub const PMP_HULL_BAND: f32 = 1e-8;

/// Whether a step the staircase serves may search its hull alone (the kernel's comment says
/// why): the SOC H sees (`soc_h`) in [0, 1], the window admits the staircase's most-power end
/// `hi` at the SOC `soc`, and the tie band is within [`PMP_HULL_BAND`] (the f32 floor of the
/// band on λ·dSOC/dt(lo) ≤ H ≤ H(hi)).
#[allow(clippy::too_many_arguments)]
fn pmp_hull_use(
    d: &DesignGpu,
    soc: f32,
    soc_h: f32,
    lambda: f32,
    b: &PmpBattery,
    dt: f32,
    lo_power: f32,
    hi: [f32; 2],
    probe: &ProbeGpu,
) -> bool {
    if !(0.0..=1.0).contains(&soc_h) || probe.tie_band_kg_s > PMP_HULL_BAND {
        return false;
    }
    let q = d.bat_capacity_c;
    let (Some((s_lo, _)), Some((s_hi, s_hi_w))) =
        (pmp_rates(b, q, lo_power), pmp_rates(b, q, hi[1]))
    else {
        return false;
    };
    if pmp_leaves_window(d, soc, s_hi_w, dt) {
        return false;
    }
    let h_hi = hi[0] + lambda * s_hi;
    4e-7 * (lambda * s_lo).abs().max(h_hi.abs()) <= PMP_HULL_BAND
}

/// Which candidates a step searches (the kernel's comment says why): 0 every admissible one,
/// 1 the front's staircase, 2 the staircase and the candidates within the band.
#[allow(clippy::too_many_arguments)]
fn pmp_front_use(
    d: &DesignGpu,
    soc: f32,
    lambda: f32,
    u: f32,
    r: f32,
    dt: f32,
    lo_power: f32,
    probe: &ProbeGpu,
) -> u32 {
    // Ties go toward a higher SOC only below the tie SOC (as in pass 2).
    let up = soc < probe.tie_soc;
    let down = !up;
    if lambda > 0.0 || (down && probe.tie_band_kg_s > PMP_FRONT_TIE_BAND) {
        return 0;
    }
    match pmp_soc_rate(u, r, d.bat_capacity_c, lo_power) {
        Some(rate) if !pmp_leaves_window(d, soc, rate, dt) => {}
        _ => return 0,
    }
    if down && probe.tie_band_kg_s > PMP_STRICT_TIE_BAND {
        2
    } else {
        1
    }
}

/// Where entry `s` of a step's search lies: the first `n1` from `at`, the rest `gap` further.
fn pmp_entry(at: usize, s: usize, n1: usize, gap: usize) -> usize {
    if s < n1 {
        at + s
    } else {
        at + s + gap
    }
}

/// What the steps a march visited searched, by kind (index 0 every admissible candidate, 1 the
/// staircase, 2 the staircase and the candidates within the band, 3 the hull): the steps, the
/// rounds of pass 1 (the lanes' folds, an entry each a lane), those of pass 2 where ties ran
/// it, and why a step searched every candidate (no front, λ > 0, or the window or the tie band
/// ruling the staircase out). For measuring (`examples/march_stats`); the kernel keeps none.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SearchCounts {
    pub visits: [u64; 4],
    pub rounds: [u64; 4],
    pub tie_rounds: [u64; 4],
    pub no_front: u64,
    pub positive_costate: u64,
    pub window_or_band: u64,
}

impl SearchCounts {
    /// Adds `o`'s counts.
    pub fn add(&mut self, o: &SearchCounts) {
        for k in 0..4 {
            self.visits[k] += o.visits[k];
            self.rounds[k] += o.rounds[k];
            self.tie_rounds[k] += o.tie_rounds[k];
        }
        self.no_front += o.no_front;
        self.positive_costate += o.positive_costate;
        self.window_or_band += o.window_or_band;
    }
}

/// One subgroup of the kernel on `lanes` lanes: from `state.next_step` toward `step_end`,
/// stopping before a step that would take its loops past `loop_budget`. Each lane folds its
/// share of a step's entries (lane l: l, l + lanes, …) and the lanes' results are reduced, as
/// the kernel's lanes do. What each step searched is counted into `counts`. One long function
/// on purpose: it follows the kernel's `main` statement for statement, so that the two are read
/// side by side.
#[allow(clippy::too_many_arguments)]
pub fn pmp_sweep_probe(
    params: &SweepParamsGpu,
    lanes: u32,
    designs: &[DesignGpu],
    table: &[[f32; 2]],
    march_info: &[[f32; MARCH_INFO_WORDS]],
    probe: &ProbeGpu,
    state: &ProbeStateGpu,
    counts: &mut SearchCounts,
) -> ProbeStateGpu {
    let d = &designs[probe.design as usize];
    let frozen = probe.costate == crate::kernels::abi::COSTATE_CONSTANT;
    let n_steps = params.n_steps as usize;
    let n_slots = params.n_slots as usize;
    let per_step = n_slots + params.front_capacity as usize;
    let mut soc = state.soc;
    let mut lambda = state.lambda;
    let mut fuel = state.fuel_kg;
    let mut energy = state.battery_j;
    let mut stuck = state.stuck_step;
    let mut k = state.next_step as usize;
    let mut used = 0u32;
    // The lanes' partial results, reused from step to step.
    let nl = lanes.max(1) as usize;
    let (mut win, mut any, mut tied) = (
        Vec::with_capacity(nl),
        Vec::with_capacity(nl),
        Vec::with_capacity(nl),
    );
    while k < params.step_end as usize && stuck < 0 {
        // The step's march info: dt, the counts of step_info, the staircase's ends, and the
        // row whose table the step searches (its own, or the first step equal to it).
        let mi = &march_info[probe.design as usize * n_steps + k];
        let row_index = probe.design as usize * n_steps + mi[7] as usize;
        let dt = mi[0];
        let (lo_power, hi) = (mi[4], [mi[5], mi[6]]);
        let u = battery_ocv(d, soc);
        let r = battery_resistance(d, soc);
        let soc_h = if frozen { d.bat_soc_initial } else { soc };
        let b = PmpBattery {
            u,
            r,
            uh: battery_ocv(d, soc_h),
            rh: battery_resistance(d, soc_h),
            frozen,
        };
        // Every admissible candidate, the front's staircase, the staircase and the candidates
        // within the band (which lie `gap` entries on, at the end of its room), or the
        // staircase's hull (right after it).
        let mut at = row_index * per_step;
        let mut n = mi[1] as usize;
        let mut n1 = n;
        let mut gap = 0;
        let (n_strict, n_near, n_hull) = front_counts(mi[2], mi[3]);
        let (n_strict, n_near, n_hull) = (n_strict as usize, n_near as usize, n_hull as usize);
        let mut kind = 0usize;
        if n_strict > 0 {
            let use_front = pmp_front_use(d, soc, lambda, u, r, dt, lo_power, probe);
            kind = use_front as usize;
            if use_front > 0 {
                at += n_slots;
                n = n_strict;
                n1 = n;
                if use_front == 2 {
                    n = n_strict + n_near;
                    gap = params.front_capacity as usize - n;
                } else if n_hull > 0
                    && pmp_hull_use(d, soc, soc_h, lambda, &b, dt, lo_power, hi, probe)
                {
                    kind = 3;
                    at += n_strict;
                    n = n_hull;
                    n1 = n;
                }
            }
        }
        if used + pmp_step_loops(n as u32, true, lanes) > params.loop_budget {
            break;
        }
        let rounds = n.div_ceil(nl) as u64;
        counts.visits[kind] += 1;
        counts.rounds[kind] += rounds;
        if kind == 0 {
            if n_strict == 0 {
                counts.no_front += 1;
            } else if lambda > 0.0 {
                counts.positive_costate += 1;
            } else {
                counts.window_or_band += 1;
            }
        }
        let entry = |s: usize| table[pmp_entry(at, s, n1, gap)];
        // Pass 1: least H within the window (and its argmin), and over all as the fallback.
        let none = PmpLeast2 {
            h: f32::INFINITY,
            h2: f32::INFINITY,
            arg: 0,
        };
        win.clear();
        any.clear();
        for l in 0..nl {
            let mut a = PmpLeast {
                win: none,
                any: none,
            };
            for s in (l..n).step_by(nl) {
                a = pmp_least_fold(a, d, entry(s), s, &b, soc, lambda, dt);
            }
            win.push(a.win);
            any.push(a.any);
        }
        let least_win = pmp_least2_reduce(&win);
        let use_window = least_win.h < f32::INFINITY;
        let least = if use_window {
            least_win
        } else {
            pmp_least2_reduce(&any)
        };
        let (h_min, h2, mut best) = (least.h, least.h2, least.arg);
        if h_min == f32::INFINITY {
            stuck = k as i32;
            break;
        }
        // Pass 2, only when another candidate lies within the tie band: among the tied, the
        // one moving SOC toward tie_soc. The band is at least a few f32 ulps of H; the argmin
        // of pass 1 stands in otherwise.
        let w = PmpWindow {
            soc,
            lambda,
            dt,
            use_window,
            band: h_min + probe.tie_band_kg_s.max(4e-7 * h_min.abs()),
            up: soc < probe.tie_soc,
        };
        let ties = h2 <= w.band;
        if ties {
            counts.tie_rounds[kind] += rounds;
        }
        used += pmp_step_loops(n as u32, ties, lanes);
        if ties {
            let t = PmpTie {
                best,
                rate: 0.0,
                found: false,
            };
            tied.clear();
            for l in 0..nl {
                let mut tl = t;
                for s in (l..n).step_by(nl) {
                    tl = pmp_tie_fold(tl, d, entry(s), s, &b, &w);
                }
                tied.push(tl);
            }
            best = pmp_tie_reduce(&tied, t, w.up).best;
        }
        let c = entry(best);
        fuel += c[0] * dt;
        energy += c[1] * dt;
        if !frozen {
            lambda += dt * pmp_costate_rate(params, d, soc, lambda, c[1]);
        }
        let i = battery_current(d, soc, c[1]).0;
        soc += dt * (-i / d.bat_capacity_c);
        k += 1;
    }
    ProbeStateGpu {
        soc,
        lambda,
        fuel_kg: fuel,
        battery_j: energy,
        stuck_step: stuck,
        next_step: k as u32,
        ..*state
    }
}

/// Whether a candidate at SOC rate `rate` would carry SOC out of the window this step.
fn pmp_leaves_window(d: &DesignGpu, soc: f32, rate: f32, dt: f32) -> bool {
    let next = soc + rate * dt;
    (next < d.bat_soc_min && rate < 0.0) || (next > d.bat_soc_max && rate > 0.0)
}

/// Every probe over the whole cycle from the designs' initial SOC on subgroups of `lanes`,
/// invoked again and again as the host dispatches the kernel until every probe is through.
pub fn pmp_sweep(
    params: &SweepParamsGpu,
    lanes: u32,
    designs: &[DesignGpu],
    table: &[[f32; 2]],
    march_info: &[[f32; MARCH_INFO_WORDS]],
    probes: &[ProbeGpu],
) -> Vec<ProbeStateGpu> {
    let mut counts = SearchCounts::default();
    pmp_sweep_counted(
        params,
        lanes,
        designs,
        table,
        march_info,
        probes,
        &mut counts,
    )
}

/// [`pmp_sweep`], counting into `counts` what each step of every probe searched.
pub fn pmp_sweep_counted(
    params: &SweepParamsGpu,
    lanes: u32,
    designs: &[DesignGpu],
    table: &[[f32; 2]],
    march_info: &[[f32; MARCH_INFO_WORDS]],
    probes: &[ProbeGpu],
    counts: &mut SearchCounts,
) -> Vec<ProbeStateGpu> {
    let whole = SweepParamsGpu {
        step_end: params.n_steps,
        ..*params
    };
    probes
        .iter()
        .map(|p| {
            let mut st =
                ProbeStateGpu::start(designs[p.design as usize].bat_soc_initial, p.lambda0);
            while st.next_step < whole.step_end && st.stuck_step < 0 {
                let before = st.next_step;
                st = pmp_sweep_probe(&whole, lanes, designs, table, march_info, p, &st, counts);
                assert!(
                    st.next_step > before || st.stuck_step >= 0,
                    "loop budget {} is less than one step needs",
                    whole.loop_budget
                );
            }
            st
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Splitting a scan over lanes and reducing them finds what one scan in order finds: the
    /// least two H and the first entry of the least, and the first tied entry of the extreme
    /// rate, with many equal values, on any number of lanes.
    #[test]
    fn lane_reductions_equal_one_scan_in_order() {
        let mut rng = crate::eval::cpu::SplitMix64(3);
        for trial in 0..2000 {
            let n = 1 + trial % 70;
            let hs: Vec<f32> = (0..n)
                .map(|_| {
                    if rng.next_f64() < 0.1 {
                        f32::INFINITY
                    } else {
                        (rng.next_f64() * 6.0).floor() as f32
                    }
                })
                .collect();
            let rates: Vec<f32> = (0..n)
                .map(|_| (rng.next_f64() * 4.0).floor() as f32 - 2.0)
                .collect();
            let none = PmpLeast2 {
                h: f32::INFINITY,
                h2: f32::INFINITY,
                arg: 0,
            };
            let one = hs
                .iter()
                .enumerate()
                .fold(none, |l, (s, &h)| pmp_least2(l, h, s));
            for lanes in [1usize, 2, 3, 4, 8, 16, 32, 33] {
                let part: Vec<PmpLeast2> = (0..lanes)
                    .map(|l| {
                        (l..n)
                            .step_by(lanes)
                            .fold(none, |a, s| pmp_least2(a, hs[s], s))
                    })
                    .collect();
                let r = pmp_least2_reduce(&part);
                assert_eq!((r.h, r.h2), (one.h, one.h2), "trial {trial} lanes {lanes}");
                if one.h < f32::INFINITY {
                    assert_eq!(r.arg, one.arg, "trial {trial} lanes {lanes}");
                }
                for up in [true, false] {
                    // Tied: H within one of the least (a stand-in for the band).
                    let fold = |t: PmpTie, s: usize| {
                        let better = (up && rates[s] > t.rate) || (!up && rates[s] < t.rate);
                        if hs[s] <= one.h + 1.0 && (!t.found || better) {
                            PmpTie {
                                best: s,
                                rate: rates[s],
                                found: true,
                            }
                        } else {
                            t
                        }
                    };
                    let t0 = PmpTie {
                        best: 99,
                        rate: 0.0,
                        found: false,
                    };
                    let want = (0..n).fold(t0, fold);
                    let part: Vec<PmpTie> = (0..lanes)
                        .map(|l| (l..n).step_by(lanes).fold(t0, fold))
                        .collect();
                    let got = pmp_tie_reduce(&part, t0, up);
                    assert_eq!(got.best, want.best, "trial {trial} lanes {lanes} up {up}");
                }
            }
        }
    }
    use crate::control::candidates::cycle_candidates;
    use crate::control::pmp::{pmp_march, BatteryModel, Tie};
    use crate::control::OptimalParams;
    use crate::design::Design;
    use crate::kernels::abi::candidate_slots;
    use crate::kernels::abi::{StepGpu, STEP_INFO_HULL_UNIT};
    use crate::kernels::candidate_table_twin::{candidate_march_info, candidate_table};

    /// The f32 twin marches like the f64 reference: same fuel and final SOC at the same
    /// λ0 within f32 accuracy, for a hybrid and for the small battery.
    #[test]
    fn twin_march_matches_the_reference_march() {
        let opt = OptimalParams::default();
        for strings in [5, 2] {
            let mut d = Design::baseline();
            d.battery.strings = strings;
            let v = d.vehicle();
            let c = crate::cycle::built_in("udds").unwrap();
            let steps = c.steps();
            let reference = cycle_candidates(&v, &c, opt.ratios, opt.torques);
            let (raw, raw_info) = candidate_table(&v, &steps, opt.ratios, opt.torques, false);
            let (table, info) = candidate_table(&v, &steps, opt.ratios, opt.torques, true);
            // Same admissible candidates per step, in the same order.
            let n_slots = candidate_slots(opt.ratios, opt.torques) as usize;
            for (k, st) in reference.steps.iter().enumerate() {
                let per_step = crate::kernels::abi::step_entries(n_slots as u32) as usize;
                let row: Vec<_> = raw[k * per_step..k * per_step + n_slots]
                    .iter()
                    .filter(|e| e[0] >= 0.0)
                    .collect();
                assert_eq!(row.len(), st.candidates.len(), "step {k}");
                for (a, b) in row.iter().zip(&st.candidates) {
                    assert_eq!(a[0], b.fuel_rate as f32);
                    assert_eq!(a[1], b.power_battery as f32);
                }
                assert!((f64::from(raw_info[k][0]) - st.unmet_nm).abs() < 1e-3);
                assert_eq!(info[k][1] as usize, st.candidates.len());
                assert!(info[k][2] <= info[k][1]);
            }
            // The same table with every admissible candidate searched at every step, and with
            // the staircase searched where the hull would be.
            let all: Vec<[f32; 4]> = info.iter().map(|i| [i[0], i[1], 0.0, 0.0]).collect();
            let no_hull: Vec<[f32; 4]> = info
                .iter()
                .map(|i| [i[0], i[1], i[2], (i[3] as u32 % STEP_INFO_HULL_UNIT) as f32])
                .collect();
            let gsteps: Vec<StepGpu> = StepGpu::cycle_steps(&steps);
            let march = |info: &[[f32; 4]]| candidate_march_info(&gsteps, &table, info, n_slots);
            let (all, no_hull, info_all) = (march(&all), march(&no_hull), info.clone());
            let info = march(&info);
            let hulls = info_all
                .iter()
                .filter(|i| i[3] >= STEP_INFO_HULL_UNIT as f32)
                .count();
            // Most steps have a hull (98 % with 5 strings; 85 % with 2, whose small pack draws
            // some steps' powers beyond its voltage limit at the hull's R/U²).
            assert!(hulls * 100 >= info_all.len() * 80, "{hulls} hulls");
            // Nearly every step has a front, far shorter than its candidates.
            let fronts = info_all.iter().filter(|i| i[2] > 0.0).count();
            assert!(
                fronts * 100 >= info_all.len() * 95,
                "{fronts} of {} steps",
                info_all.len()
            );
            let (sum_adm, sum_front) = info_all
                .iter()
                .fold((0.0, 0.0), |(a, f), i| (a + i[1], f + i[2]));
            assert!(sum_front * 3.0 < sum_adm, "{sum_front} of {sum_adm}");
            let params = SweepParamsGpu {
                n_probes: 1,
                ..SweepParamsGpu::for_cycle(
                    steps.len(),
                    &opt,
                    crate::kernels::pmp_sweep::march_loop_budget(1),
                )
            };
            let designs = [DesignGpu::from_vehicle(&v)];
            // At λ0 = −0.7 SOC rides its ceiling, where the window shuts out the front's
            // charging end and every admissible candidate is searched.
            for lambda0 in [-0.6, -0.656, -0.7] {
                let lambda0 = lambda0 * f64::from(strings) / 5.0;
                let tie = Tie {
                    soc: 0.7,
                    band_kg_s: 1e-9,
                };
                let m = pmp_march(
                    &v,
                    &opt,
                    BatteryModel::Variable,
                    &reference,
                    0..steps.len(),
                    0.7,
                    lambda0,
                    0.7,
                    tie,
                );
                let probe = ProbeGpu {
                    design: 0,
                    lambda0: lambda0 as f32,
                    tie_soc: 0.7,
                    tie_band_kg_s: 1e-9,
                    costate: crate::kernels::abi::COSTATE_SOC_DEPENDENT,
                };
                let g = pmp_sweep(&params, 8, &designs, &table, &info, &[probe])[0];
                // Marching the front chooses what marching every candidate chooses.
                let full = pmp_sweep(&params, 8, &designs, &table, &all, &[probe])[0];
                // The hull chooses what the staircase chooses.
                let stair = pmp_sweep(&params, 8, &designs, &table, &no_hull, &[probe])[0];
                assert_eq!(g, stair, "strings {strings} λ {lambda0}: hull vs staircase");
                // A small loop budget (the march in many parts) changes nothing, nor does the
                // number of lanes the entries are split over (one lane: a scan in order).
                let small = SweepParamsGpu {
                    loop_budget: 2000,
                    ..params
                };
                for lanes in [1, 3, 8, 32] {
                    let parts = pmp_sweep(&small, lanes, &designs, &table, &info, &[probe])[0];
                    assert_eq!(parts, g, "{lanes} lanes");
                }
                assert!(
                    (g.fuel_kg / full.fuel_kg - 1.0).abs() < 1e-6
                        && (g.soc - full.soc).abs() < 1e-6,
                    "strings {strings} λ {lambda0}: front {g:?} vs every candidate {full:?}"
                );
                // So do the tie-phase probes (wide bands, ties broken either way), but for
                // candidates of equal power tied within the band, which differ only in fuel
                // (by at most the band a second): the front keeps the one of least.
                for tie_soc in [0.65, 0.75] {
                    let wide = ProbeGpu {
                        tie_soc,
                        tie_band_kg_s: 1e-6,
                        ..probe
                    };
                    let a = pmp_sweep(&params, 8, &designs, &table, &info, &[wide])[0];
                    let b = pmp_sweep(&params, 8, &designs, &table, &all, &[wide])[0];
                    let one = pmp_sweep(&params, 1, &designs, &table, &info, &[wide])[0];
                    assert_eq!(a, one, "tie {tie_soc}: lanes");
                    assert!(
                        (a.fuel_kg / b.fuel_kg - 1.0).abs() < 1e-4 && (a.soc - b.soc).abs() < 1e-6,
                        "strings {strings} λ {lambda0} tie {tie_soc}: front {a:?} vs every candidate {b:?}"
                    );
                }
                assert_eq!(g.stuck_step, -1);
                assert!(
                    (f64::from(g.fuel_kg) / m.fuel_kg - 1.0).abs() < 2e-3,
                    "strings {strings} λ {lambda0}: {} vs {}",
                    g.fuel_kg,
                    m.fuel_kg
                );
                assert!(
                    (f64::from(g.soc) - m.soc_final).abs() < 2e-3,
                    "strings {strings} λ {lambda0}: {} vs {}",
                    g.soc,
                    m.soc_final
                );
                // The constant co-state (ecms): the twin keeps λ and marches like the
                // reference's `BatteryModel::Constant`, front or every candidate.
                let e = pmp_march(
                    &v,
                    &opt,
                    BatteryModel::Constant,
                    &reference,
                    0..steps.len(),
                    0.7,
                    lambda0,
                    0.7,
                    tie,
                );
                let constant = ProbeGpu {
                    costate: crate::kernels::abi::COSTATE_CONSTANT,
                    ..probe
                };
                let ge = pmp_sweep(&params, 8, &designs, &table, &info, &[constant])[0];
                let ge_all = pmp_sweep(&params, 8, &designs, &table, &all, &[constant])[0];
                assert_eq!(ge.lambda, lambda0 as f32, "λ held");
                assert_ne!(
                    ge, g,
                    "strings {strings} λ {lambda0}: the co-state changes the march"
                );
                assert!(
                    (ge.fuel_kg / ge_all.fuel_kg - 1.0).abs() < 1e-6
                        && (ge.soc - ge_all.soc).abs() < 1e-6,
                    "strings {strings} λ {lambda0}: constant, front {ge:?} vs every candidate {ge_all:?}"
                );
                assert!(
                    (f64::from(ge.fuel_kg) / e.fuel_kg - 1.0).abs() < 2e-3
                        && (f64::from(ge.soc) - e.soc_final).abs() < 2e-3,
                    "strings {strings} λ {lambda0}: constant, twin {ge:?} vs reference {e:?}"
                );
            }
        }
    }
}
