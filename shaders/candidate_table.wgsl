// candidate_table: one invocation per (design, distinct step) of a dispatch (the first
// params.table_steps steps given; see StepGpu::table_order in src/kernels/abi.rs). Evaluates every candidate
// of the step (src/control/candidates.rs; CPU twin src/kernels/candidate_table_twin.rs) and writes
// (fuel rate kg/s, battery power W) per admissible candidate into the step's region of
// n_slots + front_capacity entries, and (the wheel torque no candidate can deliver N·m, the
// admissible candidates, the front's staircase, the front's candidates within the band) to
// step_info (.w: within the band + STEP_INFO_HULL_UNIT · the hull's candidates); and what
// pmp_sweep needs of the step before its search, MARCH_INFO_WORDS words to march_info, so
// that a probe's lanes read it with a load each (dt s, admissible candidates, staircase,
// step_info.w, the staircase's least power W, its most power's fuel kg/s and power W, the
// row); and the same step info and march info for each of the step's repeats, whose row is
// this step's: a repeat is not tabulated again.
//
// Without params.build_front every candidate keeps its slot — n_ratios engine-off candidates,
// then per ratio n_torques engine torques over [0, T_max] and the engine-alone torque — and a
// slot that is not admissible holds (-1, 0): for testing the model port.
//
// With params.build_front (what pmp_sweep marches over) the admissible candidates are packed
// at the start of the region, ratio by ratio — engine torques from the highest down, so that
// battery power rises (or holds) along them, with the engine-alone torque where its power
// falls among theirs, then engine off — and the step's front follows at entry n_slots. Its
// staircase, by rising power: the candidates that no other beats on both counts, each with
// less fuel than every candidate of less power (of equal power, the least fuel). Since
// dSOC/dt falls as the power rises, only they can minimise H = fuel + λ·dSOC/dt for λ ≤ 0 at
// any SOC. Then, from the end of the front's room down, the candidates within
// FRONT_TIE_BAND_KG_S of fuel of the staircase: with it, all that can tie with the least H
// within that band. Typically ~70 and ~20 of ~370 candidates. The packed candidates that burn
// fuel fall into runs of rising power (one a ratio), noted as they are packed; those that burn
// none (engine off) open none, and the least of them (by power, then fuel) is noted alone: the
// staircase ends at it. The front comes out of merging the runs and it. A staircase of length
// 0 (more than front_capacity, more runs, candidates or merge work than one invocation may
// loop) means "search every admissible candidate".
//
// Right after the staircase, its hull (and again in the table's hull area, params.hull_base):
// the staircase candidates that lie on, or less than HULL_KEEP_KG_S above, its lower convex
// hull in the plane of (g, fuel), g = 2P/(1 + √(1 − 4κP)) the voltage times the current of a
// pack drawing P at κ = R/U², here the highest over SOC [0, 1] (candidate_hull_kappa). dSOC/dt
// is −g at the pack's own κ(SOC) ≤ κ, over U·Q, and H = fuel + λ·dSOC/dt is linear in
// (g_κ(SOC), fuel); a candidate above the chord of two others by d at κ is above it by at least
// d at any κ' ≤ κ (g_κ' is a concave function of g_κ there), so its H is at least d above the
// least H of any λ ≤ 0 at any SOC in [0, 1]. So the hull holds the least H and every candidate
// tied within HULL_KEEP_KG_S of it: typically ~14 of a staircase of ~100 (none where it exceeds
// HULL_MAX or the room).

@group(0) @binding(0) var<uniform> params: SweepParamsGpu;
@group(0) @binding(1) var<storage, read> designs: array<DesignGpu>;
@group(0) @binding(2) var<storage, read> steps: array<StepGpu>;
// The candidate table and the march info, written straight into the texel tables pmp_sweep
// reads (write-only storage textures; see texel_coords), so that no copy into them is needed.
@group(0) @binding(3) var table: texture_storage_2d<rg32float, write>;
@group(0) @binding(4) var<storage, read_write> step_info: array<vec4<f32>>;
@group(0) @binding(5) var march_info: texture_storage_2d<rgba32float, write>;

// Writes entry `e` of the candidate table: (fuel kg/s, battery power W).
fn candidate_table_write(e: u32, v: vec2<f32>) {
    textureStore(table, texel_coords(e), vec4<f32>(v, 0.0, 0.0));
}

// Most runs of rising power among the candidates that burn fuel a step's candidates may fall
// into for a front to be built: one a CVT ratio (its engine-on torques) on the default grid of
// 16. The merge scans every one of them, and the no-fuel head, for each candidate, run or not:
// with a constant bound the run index is the same in every invocation and llvmpipe loads the
// heads as vectors, where a bound that differs between invocations has it gather them lane by
// lane. Engine off opens no run, so that the scan stays at one run a ratio. Mirrors MAX_RUNS in
// src/kernels/candidate_table_twin.rs.
const MAX_RUNS: u32 = 16u;
// Most loop iterations of building a front (candidates × (4 + MAX_RUNS)): llvmpipe up to
// Mesa 22.3 ends an invocation's loops after 65 535 iterations in all (the same bound
// everywhere, so that every adapter builds the same fronts). Mirrors MAX_MERGE_LOOPS in
// src/kernels/candidate_table_twin.rs.
const MAX_MERGE_LOOPS: u32 = 40000u;
// Most packed candidates of a step kept in the invocation's memory, `cand`, for the merge to
// read back (the 544 slots of the default grid and a little more); with more no front is
// built. llvmpipe gathers a private array's entries across its SIMD vector faster than it
// loads a storage buffer's, lane by lane (the table itself is write-only here). A larger array
// builds fronts for larger grids at the cost of compile time, which grows as its square on
// llvmpipe (once per machine: Mesa's shader cache keeps it). Mirrors CAND_MAX in
// src/kernels/candidate_table_twin.rs.
const CAND_MAX: u32 = 576u;

// Most candidates of a step's hull. Mirrors HULL_MAX in src/kernels/abi.rs.
const HULL_MAX: u32 = 64u;

// Most packed candidates of less fuel than FRONT_TIE_BAND_KG_S (engine off) a step keeps the
// places of for the front's last pass; with more it scans every packed candidate.
const TAIL_MAX: u32 = 32u;

// What packing the candidates of a step notes for building its front, so that it need not scan
// them to find them: where each run of rising power starts and its first candidate, and where
// the candidates of less fuel than FRONT_TIE_BAND_KG_S are.
var<private> run_at: array<u32, MAX_RUNS>;
var<private> run_first: array<vec2<f32>, MAX_RUNS>;
var<private> tail_at: array<u32, TAIL_MAX>;
// The packed candidates, as in the table.
var<private> cand: array<vec2<f32>, CAND_MAX>;
// The hull of the staircase so far (g, fuel, power), a stack.
var<private> hull: array<vec3<f32>, HULL_MAX>;
// The front as the merge finds it, laid out as its room in the table (the staircase from 0 up,
// those within the band from the end down), written to the table once the merge is done: in
// the merge a write would run, masked, at every power for every invocation of the SIMD vector.
var<private> room: array<vec2<f32>, FRONT_CAPACITY + 1u>;

// Where the candidates of one step go and what has been written so far: with packing, the
// runs (n_runs, up to MAX_RUNS of them noted) and the candidates of less fuel than the band
// (n_tail, up to TAIL_MAX noted) among them, the power of the last and whether it burnt fuel,
// and the least (power, then fuel) of those that burn none.
struct Tally {
    base: u32,
    pack: bool,
    limit: f32,
    best_unmet: f32,
    count: u32,
    n_runs: u32,
    n_tail: u32,
    last_power: f32,
    in_run: bool,
    zero: vec2<f32>,
}

// Writes candidate `slot` if it is admissible and leaves at most `limit` unmet — packed, or
// at its slot — and folds it into the tally.
fn candidate_table_put(tally: Tally, slot: u32, c: StepCost) -> Tally {
    var t = tally;
    if c.feasible {
        t.best_unmet = min(t.best_unmet, c.torque_unmet);
        if c.torque_unmet <= t.limit {
            let e = vec2<f32>(c.fuel_rate, c.power_battery);
            var at = t.base + slot;
            if t.pack {
                at = t.base + t.count;
                // A new run wherever the power falls or fuel is burnt again; a candidate of
                // no fuel opens none (the least of them is a head of its own).
                let zero = e.x <= 0.0;
                let start = !zero && (!t.in_run || e.y < t.last_power);
                t.in_run = !zero;
                if zero && candidate_front_less(e, t.zero) {
                    t.zero = e;
                }
                if start {
                    if t.n_runs < MAX_RUNS {
                        run_at[t.n_runs] = t.count;
                        run_first[t.n_runs] = e;
                    }
                    t.n_runs += 1u;
                }
                t.last_power = e.y;
                if e.x < FRONT_TIE_BAND_KG_S {
                    if t.n_tail < TAIL_MAX {
                        tail_at[t.n_tail] = t.count;
                    }
                    t.n_tail += 1u;
                }
            }
            candidate_table_write(at, e);
            if t.pack {
                cand[min(t.count, CAND_MAX - 1u)] = e;
            }
            t.count += 1u;
        }
    }
    return t;
}

// The outcome of the engine torque of turn `jj` at the crankshaft request `cr` (from the
// highest, `tmax`, down; the twin's candidate_table_fill works it out in its loop).
fn candidate_table_torque(d: DesignGpu, dm: Demand, cr: CrankRequest, tmax: f32, last: f32, jj: u32) -> StepCost {
    let j = params.n_torques - 1u - min(jj, params.n_torques - 1u);
    let p_max = d.bat_power_max_w;
    return vehicle_step_at(d, dm, cr, 1.0, Decision(cr.ratio, true, tmax * f32(j) / last, true, true), -p_max, p_max);
}

// Every candidate of the step at `base`; returns the tally (least unmet torque, written).
fn candidate_table_fill(base: u32, d: DesignGpu, dm: Demand, key_off: bool, limit: f32) -> Tally {
    let pack = params.build_front != 0u;
    if !pack {
        for (var s = 0u; s < params.n_slots; s++) {
            candidate_table_write(base + s, vec2<f32>(-1.0, 0.0));
        }
    }
    let p_max = d.bat_power_max_w;
    var t = Tally(base, pack, limit, INF, 0u, 0u, 0u, 0.0, false, vec2<f32>(INF, INF));
    if key_off {
        let dec = Decision(d.cvt_ratio_max, false, 0.0, false, false);
        return candidate_table_put(t, 0u, vehicle_step_within(d, dm, 1.0, dec, -p_max, p_max));
    }
    let standstill = dm.speed_mps <= 0.0;
    var n_r = params.n_ratios;
    if standstill {
        n_r = 1u;
    }
    let stride = params.n_torques + 1u;
    let last = f32(max(params.n_torques, 2u) - 1u);
    for (var i = 0u; i < n_r; i++) {
        let r = cvt_ratio_grid(d.cvt_ratio_min, d.cvt_ratio_max, n_r, i);
        // The crankshaft request of this ratio, once for all its engine torques.
        let cr = vehicle_crank_request(d, dm, r, true);
        let at = params.n_ratios + i * stride;
        let w = cr.omega_crank;
        if standstill {
            let idle = Decision(r, true, 0.0, true, true);
            t = candidate_table_put(t, at, vehicle_step_at(d, dm, cr, 1.0, idle, -p_max, p_max));
        } else if w <= d.eng_omega_max * (1.0 + 1e-7) {
            let tmax = engine_max_torque(d, w);
            // The engine-alone torque goes in where the power passes its own, keeping the run.
            let alone = clamp(cr.torque_crank, 0.0, tmax);
            var pending = alone > 0.0 && alone < tmax;
            let c_alone = vehicle_step_at(d, dm, cr, 1.0, Decision(r, true, alone, true, true), -p_max, p_max);
            // One candidate written a turn: the next engine torque (from the highest down),
            // or the engine-alone torque when its turn comes (before the first torque of more
            // power, or last), so n_torques + 1 turns: one write in the loop, since llvmpipe
            // runs a second call's masked body at every torque. The twin writes the same
            // candidates in the same order.
            var jj = 0u;
            var c = candidate_table_torque(d, dm, cr, tmax, last, 0u);
            for (var turn = 0u; turn <= params.n_torques; turn++) {
                let more = jj < params.n_torques;
                let j = params.n_torques - 1u - min(jj, params.n_torques - 1u);
                // The next torque's outcome ahead of this turn's write, so that the two
                // overlap (the model's chain of divisions and roots stalls the core otherwise).
                let c_next = candidate_table_torque(d, dm, cr, tmax, last, jj + 1u);
                let alone_now = pending && (!more || (c.feasible && c.torque_unmet <= t.limit && c.power_battery > c_alone.power_battery));
                var slot = at + j;
                var put = c;
                if alone_now {
                    slot = at + params.n_torques;
                    put = c_alone;
                    pending = false;
                } else {
                    jj += 1u;
                }
                if alone_now || more {
                    t = candidate_table_put(t, slot, put);
                }
                if !alone_now {
                    c = c_next;
                }
            }
        }
        if d.isa_peak_power_w > 0.0 {
            let off = Decision(r, false, 0.0, true, true);
            t = candidate_table_put(t, i, vehicle_step_within(d, dm, 1.0, off, -p_max, p_max));
        }
    }
    return t;
}

// Front order: battery power, then fuel.
fn candidate_front_less(a: vec2<f32>, b: vec2<f32>) -> bool {
    return a.y < b.y || (a.y == b.y && a.x < b.x);
}

// κ = R/U² of the pack at its highest resistance and lowest voltage over SOC [0, 1], 1/W:
// the hull's current g_κ(P) is a convex function of the current at any SOC there.
fn candidate_hull_kappa(d: DesignGpu) -> f32 {
    let u = d.bat_ocv_full_v - max(d.bat_ocv_slope_v, 0.0);
    let r = d.bat_resistance_full_ohm + max(d.bat_resistance_slope_ohm, 0.0);
    return r / (u * u);
}

// Where the front's entries go: the staircase from base + n_slots up, the candidates within
// the band of it from the end of the front's room down; the hull of the staircase so far
// (n_hull on the stack `hull`, none if it overflowed or a power lay beyond the voltage limit).
struct Front {
    out: u32,
    strict: u32,
    near: u32,
    ok: bool,
    kappa: f32,
    n_hull: u32,
    hull_ok: bool,
    // The staircase's least power and its last (most power) candidate.
    lo_power: f32,
    hi: vec2<f32>,
    // The hull's top two entries (hull[n_hull - 1] and hull[n_hull - 2], where there are).
    top: vec3<f32>,
    below: vec3<f32>,
}

// Pushes staircase candidate `g` (fuel, power) onto the hull, first dropping the candidates
// that lie more than HULL_KEEP_KG_S above the chord from the one below them to it. The top two
// of the stack are also kept in the front (`top`, `below`), so that only a drop reads the
// stack (indexed differently in each invocation, a load lane by lane).
fn candidate_hull_push(fr: Front, g: vec2<f32>) -> Front {
    var o = fr;
    let x = 1.0 - 4.0 * o.kappa * g.y;
    if x <= 0.0 {
        o.hull_ok = false;
    }
    if !o.hull_ok {
        return o;
    }
    let q = vec3<f32>(2.0 * g.y / (1.0 + sqrt(x)), g.x, g.y);
    loop {
        if o.n_hull < 2u {
            break;
        }
        let a = o.below;
        let b = o.top;
        let chord = a.y + (q.y - a.y) * ((b.x - a.x) / (q.x - a.x));
        if !(b.y - chord > HULL_KEEP_KG_S) {
            break;
        }
        o.n_hull -= 1u;
        o.top = a;
        if o.n_hull >= 2u {
            o.below = hull[o.n_hull - 2u];
        }
    }
    if o.n_hull == HULL_MAX {
        o.hull_ok = false;
        return o;
    }
    hull[o.n_hull] = q;
    o.below = o.top;
    o.top = q;
    o.n_hull += 1u;
    return o;
}

// Adds the least-fuel candidate `g` of one power to the front, judged against `f_min`, the
// least fuel of all candidates of less power, where `want`. It writes `room` whether or not the
// candidate is put (at FRONT_CAPACITY, a spare entry, where it is not), with no branch around
// the write, and its callers call it at every turn: llvmpipe runs a store under a branch that
// differs between invocations lane by lane, each lane behind a branch of its own.
fn candidate_front_put(fr: Front, g: vec2<f32>, f_min: f32, want: bool) -> Front {
    var o = fr;
    let near = g.x >= f_min;
    let keep = want && !(near && g.x >= f_min + FRONT_TIE_BAND_KG_S);
    let full = o.strict + o.near == params.front_capacity;
    o.ok = o.ok && !(keep && full);
    let put = keep && !full;
    o.near += select(0u, 1u, put && near);
    let strict = put && !near;
    o.lo_power = select(o.lo_power, g.y, strict && o.strict == 0u);
    o.hi = select(o.hi, g, strict);
    room[select(FRONT_CAPACITY, select(o.strict, params.front_capacity - o.near, near), put)] = g;
    o.strict += select(0u, 1u, strict);
    return o;
}

// What candidate_front returns: its staircase, within the band and hull candidates (zeros
// where it is not built), the staircase's least power and its most power candidate.
struct FrontBuilt {
    n: vec3<u32>,
    lo_power: f32,
    hi: vec2<f32>,
}

// The front of the `m` packed candidates at `base` (`t`: their tally), written from
// base + n_slots, its hull at `kappa` (see the head of this file).
fn candidate_front(base: u32, m: u32, t: Tally, kappa: f32) -> FrontBuilt {
    let none = FrontBuilt(vec3<u32>(0u), 0.0, vec2<f32>(0.0));
    let n_runs = t.n_runs;
    if (n_runs == 0u && t.zero.x >= INF) || n_runs > MAX_RUNS || m > CAND_MAX || m * (4u + MAX_RUNS) > MAX_MERGE_LOOPS {
        return none;
    }
    // Each run's next candidate and where it is, and last the least candidate of no fuel.
    var pos: array<u32, MAX_RUNS + 1u>;
    var head: array<vec2<f32>, MAX_RUNS + 1u>;
    for (var r = 0u; r < MAX_RUNS; r++) {
        head[r] = vec2<f32>(INF, INF);
    }
    head[MAX_RUNS] = t.zero;
    for (var r = 0u; r < n_runs; r++) {
        pos[r] = run_at[r];
        head[r] = run_first[r];
    }
    // Merge by rising power, a power at a time (its least fuel `g`): on the staircase when it
    // has less fuel than all of less power, within the band when less than that plus
    // FRONT_TIE_BAND_KG_S. Once the staircase reaches no fuel only candidates of more power
    // and less fuel than the band can follow: one pass adds them.
    var fr = Front(base + params.n_slots, 0u, 0u, true, kappa, 0u, true, 0.0, vec2<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    var f_min = INF;
    var g = vec2<f32>(INF, INF);
    var tail = false;
    for (var o = 0u; o <= m; o++) {
        var best = 0u;
        var key = vec2<f32>(INF, INF);
        if o < m {
            key = head[0];
            for (var r = 1u; r <= MAX_RUNS; r++) {
                if candidate_front_less(head[r], key) {
                    key = head[r];
                    best = r;
                }
            }
        }
        let flush = g.x < INF && (o == m || key.y != g.y);
        fr = candidate_front_put(fr, g, f_min, flush);
        if flush {
            f_min = min(f_min, g.x);
            if f_min <= 0.0 {
                tail = true;
                break;
            }
            g = vec2<f32>(INF, INF);
        }
        if o == m {
            break;
        }
        if key.x < g.x {
            g = key;
        }
        let p = pos[best] + 1u;
        pos[best] = p;
        // One write of the head (a second would run, masked, at every candidate). A run goes
        // on while fuel is burnt and the power rises (or holds), as packing noted it; the
        // no-fuel head has no run after it.
        var next = vec2<f32>(INF, INF);
        if best < MAX_RUNS && p < m {
            next = cand[p];
            if !(next.x > 0.0 && next.y >= key.y) {
                next = vec2<f32>(INF, INF);
            }
        }
        head[best] = next;
    }
    // Once the staircase reaches no fuel (at power g.y), outside the merge so that the
    // invocations of a SIMD vector scan together: the packed candidates of less fuel than the
    // band, in order, from their noted places (or all of them, if there were too many).
    if tail {
        if t.n_tail <= TAIL_MAX {
            for (var i = 0u; i < t.n_tail; i++) {
                let e = cand[tail_at[i]];
                fr = candidate_front_put(fr, e, 0.0, e.y > g.y);
            }
        } else {
            for (var s = 0u; s < m; s++) {
                let e = cand[s];
                fr = candidate_front_put(fr, e, 0.0, e.x < FRONT_TIE_BAND_KG_S && e.y > g.y);
            }
        }
    }
    if !fr.ok {
        return none;
    }
    // The front into the table, and the staircase's hull built from it.
    for (var i = 0u; i < fr.strict; i++) {
        let g = room[i];
        candidate_table_write(fr.out + i, g);
        fr = candidate_hull_push(fr, g);
    }
    for (var i = params.front_capacity - fr.near; i < params.front_capacity; i++) {
        candidate_table_write(fr.out + i, room[i]);
    }
    // The hull right after the staircase, where it was built and fits.
    var n_hull = 0u;
    if fr.hull_ok && fr.strict + fr.near + fr.n_hull <= params.front_capacity {
        n_hull = fr.n_hull;
        for (var i = 0u; i < n_hull; i++) {
            candidate_table_write(fr.out + fr.strict + i, hull[i].yz);
        }
    }
    return FrontBuilt(vec3<u32>(fr.strict, fr.near, n_hull), fr.lo_power, fr.hi);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = gid.x + gid.y * params.row_stride;
    if idx >= params.n_designs * params.table_steps {
        return;
    }
    let di = params.design_begin + idx / params.table_steps;
    let s = steps[idx % params.table_steps];
    let k = s.row;
    let d = designs[di];
    let dm = vehicle_demand(d, s);
    let key_off = s.key_off != 0u;
    let row = di * params.n_steps + k;
    let base = row * (params.n_slots + params.front_capacity);
    // "No torque unmet" up to f32 rounding of the wheel torque (the reference uses 1e-6 N·m
    // in f64); real shortfalls are orders of magnitude larger (the simulation counts > 0.5 N·m).
    let tol = 1e-6 + 2e-6 * abs(dm.torque_wheel);
    // Pass 1 keeps the candidates that leave no torque unmet; only where every one leaves some
    // unmet, pass 2 keeps the least-unmet ones.
    var t = candidate_table_fill(base, d, dm, key_off, tol);
    let best_unmet = t.best_unmet;
    if best_unmet > tol && best_unmet < INF {
        t = candidate_table_fill(base, d, dm, key_off, best_unmet + tol);
    }
    var unmet = best_unmet;
    if best_unmet >= INF {
        unmet = max(dm.torque_wheel, 0.0);
    }
    var front = FrontBuilt(vec3<u32>(0u), 0.0, vec2<f32>(0.0));
    if params.build_front != 0u {
        front = candidate_front(base, t.count, t, candidate_hull_kappa(d));
        // The hull again in the hull area, where the march reads it: the rows' hulls side by
        // side rather than a region (~6 KB) apart, so that a probe's step-by-step reads hit
        // the cache.
        if params.hull_base > 0u && front.n.z <= HULL_SLOT {
            for (var i = 0u; i < front.n.z; i++) {
                candidate_table_write(params.hull_base + row * HULL_SLOT + i, hull[i].yz);
            }
        }
    }
    let info = vec3<f32>(f32(t.count), f32(front.n.x), f32(front.n.y + STEP_INFO_HULL_UNIT * front.n.z));
    // The step's and its repeats' infos, which point the march to this step's row.
    let si = vec4<f32>(unmet, info);
    let m0 = vec4<f32>(s.dt_s, info);
    let m1 = vec4<f32>(front.lo_power, front.hi, f32(k));
    candidate_table_infos(row, si, m0, m1);
    for (var i = 0u; i < s.repeats; i++) {
        candidate_table_infos(di * params.n_steps + steps[s.repeats_begin + i].row, si, m0, m1);
    }
}

// Writes row `row`'s step info `si` and march info (`m0`, `m1`).
fn candidate_table_infos(row: u32, si: vec4<f32>, m0: vec4<f32>, m1: vec4<f32>) {
    step_info[row] = si;
    textureStore(march_info, texel_coords(2u * row), m0);
    textureStore(march_info, texel_coords(2u * row + 1u), m1);
}
