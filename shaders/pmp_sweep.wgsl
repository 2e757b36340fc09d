// pmp_sweep: one subgroup per (design, co-state probe), its lanes searching each step's
// candidates side by side (so that they read neighbouring entries and loop alike) and agreeing
// on the least H with subgroup reductions. Marches the probe from its state's
// next_step toward params.step_end over the candidate front of each step of the design's table
// (shaders/candidate_table.wgsl, as the step's march info counts them: the staircase's entries
// from entry n_slots of the step's region, with those within the band at the end of the front's
// room where ties need them, or the staircase's hull right after it — read from its copy in
// the table's hull area, params.hull_base — where that suffices; the
// admissible candidates from its start where the front does not suffice),
// stopping before a step that would take its loops past params.loop_budget (llvmpipe up to
// Mesa 22.3 silently ends an invocation's loops after 65 535 iterations; elsewhere the budget
// covers a cycle); the host dispatches again until every probe is through. Each step it applies the candidate of least
// Hamiltonian H = fuel + λ·dSOC/dt with the SOC window as a hard limit and ties broken toward
// the probe's tie SOC, then λ' = −∂H/∂SOC — or, for a probe of constant co-state
// (probe.costate, ecms), H with U_o and R_i of the design's initial SOC and λ held. Same loop as the CPU reference pmp_march
// (src/control/pmp.rs) and its f32 twin src/kernels/pmp_sweep_twin.rs.

@group(0) @binding(0) var<uniform> params: SweepParamsGpu;
@group(0) @binding(1) var<storage, read> designs: array<DesignGpu>;
// The candidate table: (fuel kg/s, battery power W) per entry, as a texel table (rg32float;
// see texel_at, which says why a read-only storage texture).
@group(0) @binding(2) var table: texture_storage_2d<rg32float, read>;
@group(0) @binding(3) var<storage, read> probes: array<ProbeGpu>;
@group(0) @binding(4) var<storage, read_write> states: array<ProbeStateGpu>;
// MARCH_INFO_WORDS words a step (candidate_table.wgsl): dt, admissible candidates, staircase,
// step_info.w, the staircase's least power, its most power's fuel and power, the row of the
// table whose region and hull the step searches (a repeated step's is the first's); two
// rgba32float texels of a texel table.
@group(0) @binding(5) var march_info: texture_storage_2d<rgba32float, read>;


// dSOC/dt for terminal power p at (U, R), 1/s; ok = false beyond the voltage limit.
struct SocRate {
    rate: f32,
    ok: bool,
}

// (−I/Q with I = 2P/(U + √(U² − 4RP)), in one division rather than two.)
fn pmp_soc_rate(u: f32, r: f32, q: f32, p: f32) -> SocRate {
    let disc = u * u - 4.0 * r * p;
    if disc < 0.0 {
        return SocRate(0.0, false);
    }
    return SocRate(-(2.0 * p) / ((u + sqrt(disc)) * q), true);
}

fn pmp_costate_rate(d: DesignGpu, soc: f32, lambda: f32, p: f32) -> f32 {
    let dsdot = -battery_current_dsoc(d, soc, p) / d.bat_capacity_c;
    var rate = -lambda * dsdot;
    if soc > d.bat_soc_max {
        rate -= params.gamma_high_kg_s;
    } else if soc < d.bat_soc_min {
        rate += params.gamma_low_kg_s;
    }
    return rate;
}

// Whether candidate power `p` at SOC rate `rate` would carry SOC out of the window this step.
fn pmp_leaves_window(d: DesignGpu, soc: f32, rate: f32, dt: f32) -> bool {
    let next = soc + rate * dt;
    return (next < d.bat_soc_min && rate < 0.0) || (next > d.bat_soc_max && rate > 0.0);
}

// Where entry `s` of a step's search lies: the first n1 from `at`, the rest `gap` further on.
fn pmp_entry(at: u32, s: u32, n1: u32, gap: u32) -> u32 {
    if s < n1 {
        return at + s;
    }
    return at + s + gap;
}

// Entry `e` of the candidate table: (fuel kg/s, battery power W).
fn pmp_table(e: u32) -> vec2<f32> {
    return texel_at(table, e);
}


// The least and second-least H of a set of entries, and the entry of the least.
struct PmpLeast2 {
    h: f32,
    h2: f32,
    arg: u32,
}

// Folds H = h of entry `s` into `l`.
fn pmp_least2(l: PmpLeast2, h: f32, s: u32) -> PmpLeast2 {
    if h < l.h {
        return PmpLeast2(h, l.h, s);
    }
    if h < l.h2 {
        return PmpLeast2(l.h, h, l.arg);
    }
    return l;
}

// What pass 1 keeps: the least two H within the window and over all.
struct PmpLeast {
    win: PmpLeast2,
    any: PmpLeast2,
}

// The battery of a step: U and R at the SOC (what the window sees), and as the Hamiltonian sees
// them (the same, or the initial SOC's for a constant co-state, `frozen`).
struct PmpBattery {
    u: f32,
    r: f32,
    uh: f32,
    rh: f32,
    frozen: bool,
}

// dSOC/dt of power p as H sees it (.x) and as the SOC moves (.y), and whether both are within
// the voltage limit.
struct PmpRates {
    h: f32,
    w: f32,
    ok: bool,
}

fn pmp_rates(b: PmpBattery, q: f32, p: f32) -> PmpRates {
    let sh = pmp_soc_rate(b.uh, b.rh, q, p);
    if !b.frozen {
        return PmpRates(sh.rate, sh.rate, sh.ok);
    }
    let sw = pmp_soc_rate(b.u, b.r, q, p);
    return PmpRates(sh.rate, sw.rate, sh.ok && sw.ok);
}

// Pass 1 over entry `s` (fuel, power) = e.
fn pmp_least_fold(a: PmpLeast, d: DesignGpu, e: vec2<f32>, s: u32, b: PmpBattery, soc: f32, lambda: f32, dt: f32) -> PmpLeast {
    var o = a;
    let sr = pmp_rates(b, d.bat_capacity_c, e.y);
    if sr.ok {
        let h = e.x + lambda * sr.h;
        o.any = pmp_least2(o.any, h, s);
        if !pmp_leaves_window(d, soc, sr.w, dt) {
            o.win = pmp_least2(o.win, h, s);
        }
    }
    return o;
}

// What pass 2 needs of the step: the state, whether the window holds, the top of the tie band
// kg/s, and whether ties break toward a higher SOC.
struct PmpWindow {
    soc: f32,
    lambda: f32,
    dt: f32,
    use_window: bool,
    band: f32,
    up: bool,
}

// What pass 2 keeps: the tied entry moving SOC furthest toward the tie SOC, and its rate.
struct PmpTie {
    best: u32,
    rate: f32,
    found: bool,
}

// Pass 2 over entry `s` (fuel, power) = e.
fn pmp_tie_fold(t: PmpTie, d: DesignGpu, e: vec2<f32>, s: u32, b: PmpBattery, w: PmpWindow) -> PmpTie {
    let sr = pmp_rates(b, d.bat_capacity_c, e.y);
    var ok = sr.ok;
    if ok && w.use_window {
        ok = !pmp_leaves_window(d, w.soc, sr.w, w.dt);
    }
    if ok && e.x + w.lambda * sr.h <= w.band {
        if !t.found || (w.up && sr.h > t.rate) || (!w.up && sr.h < t.rate) {
            return PmpTie(s, sr.h, true);
        }
    }
    return t;
}

// Which candidates a step searches: 0 every admissible one, 1 the front's staircase, 2 the
// staircase and the candidates within FRONT_TIE_BAND_KG_S of it (see candidate_table.wgsl).
// For λ ≤ 0 every candidate off the staircase has one on it of less or equal power and fuel,
// which the window admits whenever it admits the staircase's least-power end (`lo`); ties
// toward a higher SOC go to the least power tied, on the staircase in any band; ties toward a
// lower SOC go to the most power tied, which in a band up to FRONT_TIE_BAND_KG_S is among the
// candidates within it (in one up to PMP_STRICT_TIE_BAND, a candidate off the staircase ties
// only with one of all but its power and fuel). Otherwise — SOC at its ceiling, λ > 0, or ties
// toward a lower SOC in a wider band — every admissible candidate is searched.
fn pmp_front_use(d: DesignGpu, soc: f32, lambda: f32, u: f32, r: f32, dt: f32, lo_power: f32, probe: ProbeGpu) -> u32 {
    // Ties go toward a higher SOC only below the tie SOC (as in pass 2).
    let down = !(soc < probe.tie_soc);
    if lambda > 0.0 || (down && probe.tie_band_kg_s > PMP_FRONT_TIE_BAND) {
        return 0u;
    }
    let sr = pmp_soc_rate(u, r, d.bat_capacity_c, lo_power);
    if !sr.ok || pmp_leaves_window(d, soc, sr.rate, dt) {
        return 0u;
    }
    if down && probe.tie_band_kg_s > PMP_STRICT_TIE_BAND {
        return 2u;
    }
    return 1u;
}

// Tie band, kg/s, above which ties toward a lower SOC search every admissible candidate: the
// front holds what may tie within FRONT_TIE_BAND_KG_S (less the f32 floor of the band).
// Mirrors PMP_FRONT_TIE_BAND in src/kernels/pmp_sweep_twin.rs.
const PMP_FRONT_TIE_BAND: f32 = 1.05e-6;
// Tie band, kg/s, up to which ties toward a lower SOC search the staircase alone. Mirrors
// PMP_STRICT_TIE_BAND in src/kernels/pmp_sweep_twin.rs.
const PMP_STRICT_TIE_BAND: f32 = 1e-8;
// Tie band, kg/s, up to which a step may search the staircase's hull alone: half what the hull
// keeps (HULL_KEEP_KG_S), the rest a margin for f32 rounding. Mirrors PMP_HULL_BAND in
// src/kernels/pmp_sweep_twin.rs.
const PMP_HULL_BAND: f32 = 1e-8;

// Whether a step the staircase serves (pmp_front_use 1, so λ ≤ 0 and the window admits its
// least power `lo_power`) may search its hull alone: the hull holds the least H and what ties
// with it within HULL_KEEP_KG_S for λ ≤ 0 at SOC in [0, 1] (candidate_table.wgsl), but over
// the staircase, so the window must admit its most-power end `hi` too, and the band — the
// probe's, or the f32 floor of 4e-7·|H|, with λ·dSOC/dt(lo) ≤ H ≤ H(hi) (fuel ≥ 0, dSOC/dt
// falling as the power rises) — must be within PMP_HULL_BAND.
// (The hull's SOC is the one H sees, `soc_h`; the window's, `soc`.)
fn pmp_hull_use(d: DesignGpu, soc: f32, soc_h: f32, lambda: f32, b: PmpBattery, dt: f32, lo_power: f32, hi: vec2<f32>, probe: ProbeGpu) -> bool {
    if soc_h < 0.0 || soc_h > 1.0 || probe.tie_band_kg_s > PMP_HULL_BAND {
        return false;
    }
    let s_lo = pmp_rates(b, d.bat_capacity_c, lo_power);
    let s_hi = pmp_rates(b, d.bat_capacity_c, hi.y);
    if !s_lo.ok || !s_hi.ok || pmp_leaves_window(d, soc, s_hi.w, dt) {
        return false;
    }
    let h_hi = hi.x + lambda * s_hi.h;
    return 4e-7 * max(abs(lambda * s_lo.h), abs(h_hi)) <= PMP_HULL_BAND;
}

// The least two H over a subgroup's lanes, each holding the least two of its entries (lane
// l: entries l, l + lanes, …): the least H, the least index it is found at (as one scan in
// order finds it), and the second least of all. Three reductions, since llvmpipe runs each as
// a loop over the lanes: the second least is folded from the lanes' leasts and seconds in one.
fn pmp_least2_reduce(l: PmpLeast2) -> PmpLeast2 {
    let h = subgroupMin(l.h);
    let arg = subgroupMin(select(0xffffffffu, l.arg, l.h == h));
    // The second least is another lane's least or the second of the lane that holds the
    // least's entry (its own least is that entry; a lane's least is at most its second, and
    // a lane whose least is still the initial entry 0 but INF has both INF).
    return PmpLeast2(h, subgroupMin(select(l.h, l.h2, l.arg == arg)), arg);
}

// Pass 2 over a subgroup's lanes: the tied entry moving SOC furthest toward the tie SOC, the
// least index of those (as one scan in order finds it); `t` where no lane found one.
fn pmp_tie_reduce(t: PmpTie, up: bool) -> PmpTie {
    if !subgroupAny(t.found) {
        return t;
    }
    var rate = 0.0;
    if up {
        rate = subgroupMax(select(-INF, t.rate, t.found));
    } else {
        rate = subgroupMin(select(INF, t.rate, t.found));
    }
    let best = subgroupMin(select(0xffffffffu, t.best, t.found && t.rate == rate));
    return PmpTie(best, rate, true);
}

// Loop iterations llvmpipe counts for one step over n entries on `lanes` lanes: the step's
// own, and each pass's rounds plus one (the vector takes a loop's back edge once more as its
// last lane leaves, and runs a skipped pass 2 once, masked). Mirrors pmp_step_loops in
// src/kernels/pmp_sweep_twin.rs.
fn pmp_step_loops(n: u32, ties: bool, lanes: u32) -> u32 {
    let rounds = (n + lanes - 1u) / lanes;
    if ties {
        return 3u + 2u * rounds;
    }
    return 3u + rounds;
}

// Invocations a workgroup: set at pipeline creation to the adapter's widest subgroup
// (`march_workgroup` in src/eval/gpu/mod.rs), so a workgroup is one subgroup.
override MARCH_WORKGROUP: u32 = 8u;

// One subgroup per probe: its lanes search a step's entries side by side (lane l takes
// entries l, l + lanes, …) and agree on the candidate, so they march in step. Which
// workgroup and subgroup: probe (workgroup · subgroups a workgroup + subgroup). The lanes
// are the subgroup's invocations of this workgroup, counted: a subgroup may be wider than
// the workgroup, and then holds only the workgroup's; and a workgroup may hold several
// subgroups, where the compiler makes them narrower than the adapter's widest.

@compute @workgroup_size(MARCH_WORKGROUP)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_subgroups) n_sub: u32,
    @builtin(subgroup_id) sub: u32,
) {
    let pi = (wg.x + wg.y * params.row_stride) * n_sub + sub;
    if pi >= params.n_probes {
        return;
    }
    let lane = subgroupExclusiveAdd(1u);
    let lanes = subgroupAdd(1u);
    let probe = probes[pi];
    let d = designs[probe.design];
    let frozen = probe.costate == COSTATE_CONSTANT;
    let st0 = states[pi];
    var soc = st0.soc;
    var lambda = st0.lambda;
    var fuel = st0.fuel_kg;
    var energy = st0.battery_j;
    var stuck = st0.stuck_step;
    var k = st0.next_step;
    var used = 0u;
    loop {
        if k >= params.step_end || stuck >= 0 {
            break;
        }
        // The step's march info: dt, (admissible candidates, staircase, step_info.w), the
        // staircase's least power and its most-power entry, and the row whose table it is
        // (its own, or that of the first step equal to it).
        let own = probe.design * params.n_steps + k;
        let m0 = texel4_at(march_info, 2u * own);
        let m1 = texel4_at(march_info, 2u * own + 1u);
        let row = probe.design * params.n_steps + u32(m1.w);
        let region = row * (params.n_slots + params.front_capacity);
        let dt = m0.x;
        let counts = m0.yzw;
        let lo_power = m1.x;
        let hi = m1.yz;
        let u = battery_ocv(d, soc);
        let r = battery_resistance(d, soc);
        let soc_h = select(soc, d.bat_soc_initial, frozen);
        let b = PmpBattery(u, r, battery_ocv(d, soc_h), battery_resistance(d, soc_h), frozen);
        // Every admissible candidate, the front's staircase, the staircase and the candidates
        // within the band (which lie `gap` entries on, at the end of its room), or the
        // staircase's hull (right after it).
        var at = region;
        var n = u32(counts.x);
        var n1 = n;
        var gap = 0u;
        let n_strict = u32(counts.y);
        let n_near = u32(counts.z) % STEP_INFO_HULL_UNIT;
        let n_hull = u32(counts.z) / STEP_INFO_HULL_UNIT;
        if n_strict > 0u {
            let use_front = pmp_front_use(d, soc, lambda, u, r, dt, lo_power, probe);
            if use_front > 0u {
                at += params.n_slots;
                n = n_strict;
                n1 = n;
                if use_front == 2u {
                    n = n_strict + n_near;
                    gap = params.front_capacity - n;
                } else if n_hull > 0u && pmp_hull_use(d, soc, soc_h, lambda, b, dt, lo_power, hi, probe) {
                    at += n_strict;
                    // The same hull in the table's hull area, next to the other steps'.
                    if params.hull_base > 0u && n_hull <= HULL_SLOT {
                        at = params.hull_base + row * HULL_SLOT;
                    }
                    n = n_hull;
                    n1 = n;
                }
            }
        }
        if used + pmp_step_loops(n, true, lanes) > params.loop_budget {
            break;
        }
        // Pass 1: least H within the window (and its argmin), and over all as the fallback.
        let none = PmpLeast2(INF, INF, 0u);
        var a = PmpLeast(none, none);
        for (var s = lane; s < n; s += lanes) {
            a = pmp_least_fold(a, d, pmp_table(pmp_entry(at, s, n1, gap)), s, b, soc, lambda, dt);
        }
        var least = pmp_least2_reduce(a.win);
        let use_window = least.h < INF;
        if !use_window {
            least = pmp_least2_reduce(a.any);
        }
        let h_min = least.h;
        let h2 = least.h2;
        var best = least.arg;
        if h_min >= INF {
            stuck = i32(k);
            break;
        }
        // Pass 2, only when another candidate lies within the tie band: among the tied, the
        // one moving SOC toward tie_soc. The band is at least a few f32 ulps of H, and the
        // argmin of pass 1 stands in should rounding differ between the passes.
        let w = PmpWindow(soc, lambda, dt, use_window, h_min + max(probe.tie_band_kg_s, 4e-7 * abs(h_min)), soc < probe.tie_soc);
        let ties = h2 <= w.band;
        used += pmp_step_loops(n, ties, lanes);
        if ties {
            var t = PmpTie(best, 0.0, false);
            for (var s = lane; s < n; s += lanes) {
                t = pmp_tie_fold(t, d, pmp_table(pmp_entry(at, s, n1, gap)), s, b, w);
            }
            best = pmp_tie_reduce(t, w.up).best;
        }
        let c = pmp_table(pmp_entry(at, best, n1, gap));
        fuel += c.x * dt;
        energy += c.y * dt;
        if !frozen {
            lambda += dt * pmp_costate_rate(d, soc, lambda, c.y);
        }
        let i = battery_current(d, soc, c.y).amps;
        soc += dt * (-i / d.bat_capacity_c);
        k++;
    }
    if lane == 0u {
        states[pi] = ProbeStateGpu(soc, lambda, fuel, energy, stuck, k, 0u, 0u);
    }
}
