// pmp_sweep: one invocation per (design, co-state probe). Marches the cycle over the design's
// candidate table (shaders/candidate_table.wgsl) applying, each step, the candidate of least
// Hamiltonian H = fuel + λ·dSOC/dt with the SOC window as a hard limit and ties broken toward
// the probe's tie SOC, then λ' = −∂H/∂SOC. Same loop as the CPU reference pmp_march
// (src/control/pmp.rs) and its f32 twin src/cpu/pmp_sweep.rs.

@group(0) @binding(0) var<uniform> params: SweepParamsGpu;
@group(0) @binding(1) var<storage, read> designs: array<DesignGpu>;
@group(0) @binding(2) var<storage, read> steps: array<StepGpu>;
@group(0) @binding(3) var<storage, read> table: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read> probes: array<ProbeGpu>;
@group(0) @binding(5) var<storage, read_write> results: array<ProbeResultGpu>;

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

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let pi = gid.x + gid.y * params.row_stride;
    if pi >= params.n_probes {
        return;
    }
    let probe = probes[pi];
    let d = designs[probe.design];
    var soc = d.bat_soc_initial;
    var lambda = probe.lambda0;
    var fuel = 0.0;
    var energy = 0.0;
    var stuck = -1;
    for (var k = 0u; k < params.n_steps; k++) {
        let dt = steps[k].dt_s;
        let base = (probe.design * params.n_steps + k) * params.n_slots;
        let u = battery_ocv(d, soc);
        let r = battery_resistance(d, soc);
        // Pass 1: least H within the window, and over all as the fallback.
        var h_win = INF;
        var h_any = INF;
        for (var s = 0u; s < params.n_slots; s++) {
            let e = table[base + s];
            if e.x < 0.0 {
                continue;
            }
            let sr = pmp_soc_rate(u, r, d.bat_capacity_c, e.y);
            if !sr.ok {
                continue;
            }
            let h = e.x + lambda * sr.rate;
            h_any = min(h_any, h);
            let next = soc + sr.rate * dt;
            let leaves = (next < d.bat_soc_min && sr.rate < 0.0) || (next > d.bat_soc_max && sr.rate > 0.0);
            if !leaves {
                h_win = min(h_win, h);
            }
        }
        let use_window = h_win < INF;
        var h_min = h_any;
        if use_window {
            h_min = h_win;
        }
        if h_min >= INF {
            stuck = i32(k);
            break;
        }
        // Pass 2: among candidates within the tie band, the one moving SOC toward tie_soc.
        let band = h_min + probe.tie_band_kg_s;
        let up = soc < probe.tie_soc;
        var best = -1;
        var best_rate = 0.0;
        for (var s = 0u; s < params.n_slots; s++) {
            let e = table[base + s];
            if e.x < 0.0 {
                continue;
            }
            let sr = pmp_soc_rate(u, r, d.bat_capacity_c, e.y);
            if !sr.ok {
                continue;
            }
            if use_window {
                let next = soc + sr.rate * dt;
                let leaves = (next < d.bat_soc_min && sr.rate < 0.0) || (next > d.bat_soc_max && sr.rate > 0.0);
                if leaves {
                    continue;
                }
            }
            let h = e.x + lambda * sr.rate;
            if h > band {
                continue;
            }
            if best < 0 || (up && sr.rate > best_rate) || (!up && sr.rate < best_rate) {
                best = i32(s);
                best_rate = sr.rate;
            }
        }
        let c = table[base + u32(best)];
        fuel += c.x * dt;
        energy += c.y * dt;
        lambda += dt * pmp_costate_rate(d, soc, lambda, c.y);
        let i = battery_current(d, soc, c.y).amps;
        soc += dt * (-i / d.bat_capacity_c);
    }
    results[pi] = ProbeResultGpu(soc, fuel, energy, stuck);
}
