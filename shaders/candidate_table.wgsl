// candidate_table: one invocation per (design, step) of a batch. Evaluates every candidate
// slot of the step (src/control/candidates.rs; CPU twin src/cpu/candidate_table.rs) and writes
// (fuel rate kg/s, battery power W) per slot, fuel -1 for a slot that is not admissible, and
// per step (the wheel torque no candidate can deliver N·m, the admissible candidates). Slot order: n_ratios engine-off candidates, then
// per ratio n_torques engine torques over [0, T_max] and the engine-alone torque.

@group(0) @binding(0) var<uniform> params: SweepParamsGpu;
@group(0) @binding(1) var<storage, read> designs: array<DesignGpu>;
@group(0) @binding(2) var<storage, read> steps: array<StepGpu>;
@group(0) @binding(3) var<storage, read_write> table: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> step_info: array<vec2<f32>>;

// The decision of a slot, and whether the slot is used in this step.
struct SlotDecision {
    dec: Decision,
    used: bool,
}

fn slot_decision(d: DesignGpu, dm: Demand, key_off: bool, slot: u32) -> SlotDecision {
    let off = Decision(d.cvt_ratio_max, false, 0.0, false, false);
    if key_off {
        return SlotDecision(off, slot == 0u);
    }
    let standstill = dm.speed_mps <= 0.0;
    var n_r = params.n_ratios;
    if standstill {
        n_r = 1u;
    }
    if slot < params.n_ratios {
        let r = cvt_ratio_grid(d.cvt_ratio_min, d.cvt_ratio_max, n_r, slot);
        return SlotDecision(Decision(r, false, 0.0, true, true), slot < n_r && d.isa_peak_power_w > 0.0);
    }
    let q = slot - params.n_ratios;
    let i = q / (params.n_torques + 1u);
    let j = q % (params.n_torques + 1u);
    if i >= n_r {
        return SlotDecision(off, false);
    }
    let r = cvt_ratio_grid(d.cvt_ratio_min, d.cvt_ratio_max, n_r, i);
    if standstill {
        return SlotDecision(Decision(r, true, 0.0, true, true), j == 0u);
    }
    let cr = vehicle_crank_request(d, dm, r, true);
    let w = cr.omega_crank;
    if w > d.eng_omega_max * (1.0 + 1e-7) {
        return SlotDecision(off, false);
    }
    let tmax = engine_max_torque(d, w);
    if j < params.n_torques {
        let t = tmax * f32(j) / f32(max(params.n_torques, 2u) - 1u);
        return SlotDecision(Decision(r, true, t, true, true), true);
    }
    let alone = clamp(cr.torque_crank, 0.0, tmax);
    return SlotDecision(Decision(r, true, alone, true, true), alone > 0.0 && alone < tmax);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let idx = gid.x + gid.y * params.row_stride;
    if idx >= params.n_designs * params.n_steps {
        return;
    }
    let di = idx / params.n_steps;
    let k = idx % params.n_steps;
    let d = designs[di];
    let s = steps[k];
    let dm = vehicle_demand(d, s);
    let key_off = s.key_off != 0u;
    let base = idx * params.n_slots;
    let p_max = d.bat_power_max_w;
    // "No torque unmet" up to f32 rounding of the wheel torque (the reference uses 1e-6 N·m
    // in f64); real shortfalls are orders of magnitude larger (the simulation counts > 0.5 N·m).
    let tol = 1e-6 + 2e-6 * abs(dm.torque_wheel);
    // Pass 1: every slot; keep those that leave no torque unmet, note the least unmet.
    var best_unmet = INF;
    var count = 0u;
    for (var slot = 0u; slot < params.n_slots; slot++) {
        let sd = slot_decision(d, dm, key_off, slot);
        var out = vec2<f32>(-1.0, 0.0);
        if sd.used {
            let c = vehicle_step_within(d, dm, 1.0, sd.dec, -p_max, p_max);
            if c.feasible {
                best_unmet = min(best_unmet, c.torque_unmet);
                if c.torque_unmet <= tol {
                    out = vec2<f32>(c.fuel_rate, c.power_battery);
                    count++;
                }
            }
        }
        table[base + slot] = out;
    }
    // Pass 2, only where every candidate leaves some torque unmet: keep the least-unmet ones.
    if best_unmet > tol && best_unmet < INF {
        count = 0u;
        for (var slot = 0u; slot < params.n_slots; slot++) {
            let sd = slot_decision(d, dm, key_off, slot);
            var out = vec2<f32>(-1.0, 0.0);
            if sd.used {
                let c = vehicle_step_within(d, dm, 1.0, sd.dec, -p_max, p_max);
                if c.feasible && c.torque_unmet <= best_unmet + tol {
                    out = vec2<f32>(c.fuel_rate, c.power_battery);
                    count++;
                }
            }
            table[base + slot] = out;
        }
    }
    var unmet = best_unmet;
    if best_unmet >= INF {
        unmet = max(dm.torque_wheel, 0.0);
    }
    step_info[idx] = vec2<f32>(unmet, f32(count));
}
