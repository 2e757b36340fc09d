// pmp_sweep: one invocation per (design, co-state probe). Marches steps
// [params.step_begin, params.step_end) of the cycle — the host dispatches a cycle in segments,
// the probe's state carried in `states` — over the design's
// candidate table (shaders/candidate_table.wgsl) applying, each step, the candidate of least
// Hamiltonian H = fuel + λ·dSOC/dt with the SOC window as a hard limit and ties broken toward
// the probe's tie SOC, then λ' = −∂H/∂SOC. Same loop as the CPU reference pmp_march
// (src/control/pmp.rs) and its f32 twin src/cpu/pmp_sweep.rs.

@group(0) @binding(0) var<uniform> params: SweepParamsGpu;
@group(0) @binding(1) var<storage, read> designs: array<DesignGpu>;
@group(0) @binding(2) var<storage, read> steps: array<StepGpu>;
@group(0) @binding(3) var<storage, read> table: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read> probes: array<ProbeGpu>;
@group(0) @binding(5) var<storage, read_write> states: array<ProbeStateGpu>;

// dSOC/dt for terminal power p at (U, R), 1/s; ok = false beyond the voltage limit.
struct SocRate {
    rate: f32,
    ok: bool,
}

fn pmp_soc_rate(u: f32, r: f32, q: f32, p: f32) -> SocRate {
    let disc = u * u - 4.0 * r * p;
    if disc < 0.0 {
        return SocRate(0.0, false);
    }
    return SocRate(-(2.0 * p / (u + sqrt(disc))) / q, true);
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

@compute @workgroup_size(8)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let pi = gid.x + gid.y * params.row_stride;
    if pi >= params.n_probes {
        return;
    }
    let probe = probes[pi];
    let d = designs[probe.design];
    let st0 = states[pi];
    var soc = st0.soc;
    var lambda = st0.lambda;
    var fuel = st0.fuel_kg;
    var energy = st0.battery_j;
    var stuck = st0.stuck_step;
    for (var k = params.step_begin; k < params.step_end; k++) {
        if stuck >= 0 {
            break;
        }
        let dt = steps[k].dt_s;
        let base = (probe.design * params.n_steps + k) * params.n_slots;
        let u = battery_ocv(d, soc);
        let r = battery_resistance(d, soc);
        // Pass 1: least H within the window (and its argmin), and over all as the fallback.
        var h_win = INF;
        var h_any = INF;
        var arg_win = 0u;
        var arg_any = 0u;
        for (var s = 0u; s < params.n_slots; s++) {
            let e = table[base + s];
            let sr = pmp_soc_rate(u, r, d.bat_capacity_c, e.y);
            if e.x >= 0.0 && sr.ok {
                let h = e.x + lambda * sr.rate;
                if h < h_any {
                    h_any = h;
                    arg_any = s;
                }
                if h < h_win && !pmp_leaves_window(d, soc, sr.rate, dt) {
                    h_win = h;
                    arg_win = s;
                }
            }
        }
        let use_window = h_win < INF;
        var h_min = h_any;
        var arg = arg_any;
        if use_window {
            h_min = h_win;
            arg = arg_win;
        }
        if h_min < INF {
            // Pass 2: among candidates within the tie band, the one moving SOC toward tie_soc.
            // The band is at least a few f32 ulps of H, and the argmin of pass 1 stands in
            // should rounding differ between the passes.
            let band = h_min + max(probe.tie_band_kg_s, 4e-7 * abs(h_min));
            let up = soc < probe.tie_soc;
            var best = arg;
            var best_rate = 0.0;
            var found = false;
            for (var s = 0u; s < params.n_slots; s++) {
                let e = table[base + s];
                let sr = pmp_soc_rate(u, r, d.bat_capacity_c, e.y);
                var ok = e.x >= 0.0 && sr.ok;
                if ok && use_window {
                    ok = !pmp_leaves_window(d, soc, sr.rate, dt);
                }
                if ok && e.x + lambda * sr.rate <= band {
                    if !found || (up && sr.rate > best_rate) || (!up && sr.rate < best_rate) {
                        best = s;
                        best_rate = sr.rate;
                        found = true;
                    }
                }
            }
            let c = table[base + best];
            fuel += c.x * dt;
            energy += c.y * dt;
            lambda += dt * pmp_costate_rate(d, soc, lambda, c.y);
            let i = battery_current(d, soc, c.y).amps;
            soc += dt * (-i / d.bat_capacity_c);
        } else {
            stuck = i32(k);
        }
    }
    states[pi] = ProbeStateGpu(soc, lambda, fuel, energy, stuck, 0u, 0u, 0u);
}
