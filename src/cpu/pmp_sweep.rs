//! CPU twin of `shaders/pmp_sweep.wgsl`, in f32 with the kernel's loop and helper names: one
//! march per probe over the design's candidate table. (The reference, in f64, is
//! `control::pmp::pmp_march`; this twin shows what the kernel computes, bit for bit in intent.)

use crate::layout::{DesignGpu, ProbeGpu, ProbeStateGpu, StepGpu, SweepParamsGpu};

fn battery_ocv(d: &DesignGpu, soc: f32) -> f32 {
    d.bat_ocv_full_v - d.bat_ocv_slope_v * (1.0 - soc)
}

fn battery_resistance(d: &DesignGpu, soc: f32) -> f32 {
    d.bat_resistance_full_ohm + d.bat_resistance_slope_ohm * (1.0 - soc)
}

/// (amps, ok).
fn battery_current(d: &DesignGpu, soc: f32, p: f32) -> (f32, bool) {
    if p.abs() > d.bat_power_max_w * (1.0 + 1e-7) {
        return (0.0, false);
    }
    let u = battery_ocv(d, soc);
    let r = battery_resistance(d, soc);
    let disc = u * u - 4.0 * r * p;
    if disc < 0.0 {
        return (0.0, false);
    }
    (2.0 * p / (u + disc.sqrt()), true)
}

fn battery_current_dsoc(d: &DesignGpu, soc: f32, p: f32) -> f32 {
    let i = battery_current(d, soc, p).0;
    let root = battery_ocv(d, soc) - 2.0 * battery_resistance(d, soc) * i;
    -(i * d.bat_ocv_slope_v + i * i * d.bat_resistance_slope_ohm) / root
}

/// dSOC/dt for terminal power `p` at (U, R), or None beyond the voltage limit.
fn pmp_soc_rate(u: f32, r: f32, q: f32, p: f32) -> Option<f32> {
    let disc = u * u - 4.0 * r * p;
    (disc >= 0.0).then(|| -(2.0 * p / (u + disc.sqrt())) / q)
}

fn pmp_costate_rate(params: &SweepParamsGpu, d: &DesignGpu, soc: f32, lambda: f32, p: f32) -> f32 {
    let dsdot = -battery_current_dsoc(d, soc, p) / d.bat_capacity_c;
    let mut rate = -lambda * dsdot;
    if soc > d.bat_soc_max {
        rate -= params.gamma_high_kg_s;
    } else if soc < d.bat_soc_min {
        rate += params.gamma_low_kg_s;
    }
    rate
}

/// One invocation of the kernel: steps [step_begin, step_end) from `state`.
pub fn pmp_sweep_probe(
    params: &SweepParamsGpu,
    designs: &[DesignGpu],
    steps: &[StepGpu],
    table: &[[f32; 2]],
    probe: &ProbeGpu,
    state: &ProbeStateGpu,
) -> ProbeStateGpu {
    let d = &designs[probe.design as usize];
    let (n_steps, n_slots) = (params.n_steps as usize, params.n_slots as usize);
    let mut soc = state.soc;
    let mut lambda = state.lambda;
    let mut fuel = state.fuel_kg;
    let mut energy = state.battery_j;
    let mut stuck = state.stuck_step;
    let (k0, k1) = (params.step_begin as usize, params.step_end as usize);
    for (k, st) in steps.iter().enumerate().take(k1).skip(k0) {
        if stuck >= 0 {
            break;
        }
        let dt = st.dt_s;
        let row = &table[(probe.design as usize * n_steps + k) * n_slots..][..n_slots];
        let u = battery_ocv(d, soc);
        let r = battery_resistance(d, soc);
        let leaves = |rate: f32| pmp_leaves_window(d, soc, rate, dt);
        // Pass 1: least H within the window (and its argmin), and over all as the fallback.
        let (mut h_win, mut h_any) = (f32::INFINITY, f32::INFINITY);
        let (mut arg_win, mut arg_any) = (0usize, 0usize);
        for (s, e) in row.iter().enumerate() {
            let Some(rate) = pmp_soc_rate(u, r, d.bat_capacity_c, e[1]).filter(|_| e[0] >= 0.0)
            else {
                continue;
            };
            let h = e[0] + lambda * rate;
            if h < h_any {
                h_any = h;
                arg_any = s;
            }
            if h < h_win && !leaves(rate) {
                h_win = h;
                arg_win = s;
            }
        }
        let use_window = h_win < f32::INFINITY;
        let (h_min, arg) = if use_window {
            (h_win, arg_win)
        } else {
            (h_any, arg_any)
        };
        if h_min == f32::INFINITY {
            stuck = k as i32;
            continue;
        }
        // Pass 2: among candidates within the tie band, the one moving SOC toward tie_soc. The
        // band is at least a few f32 ulps of H; the argmin of pass 1 stands in otherwise.
        let band = h_min + probe.tie_band_kg_s.max(4e-7 * h_min.abs());
        let up = soc < probe.tie_soc;
        let mut best: Option<(usize, f32)> = None;
        for (s, e) in row.iter().enumerate() {
            let Some(rate) = pmp_soc_rate(u, r, d.bat_capacity_c, e[1]).filter(|_| e[0] >= 0.0)
            else {
                continue;
            };
            if (use_window && leaves(rate)) || e[0] + lambda * rate > band {
                continue;
            }
            let better = match best {
                None => true,
                Some((_, b)) => (up && rate > b) || (!up && rate < b),
            };
            if better {
                best = Some((s, rate));
            }
        }
        let c = row[best.map_or(arg, |b| b.0)];
        fuel += c[0] * dt;
        energy += c[1] * dt;
        lambda += dt * pmp_costate_rate(params, d, soc, lambda, c[1]);
        let i = battery_current(d, soc, c[1]).0;
        soc += dt * (-i / d.bat_capacity_c);
    }
    ProbeStateGpu {
        soc,
        lambda,
        fuel_kg: fuel,
        battery_j: energy,
        stuck_step: stuck,
        ..*state
    }
}

/// Whether a candidate at SOC rate `rate` would carry SOC out of the window this step.
fn pmp_leaves_window(d: &DesignGpu, soc: f32, rate: f32, dt: f32) -> bool {
    let next = soc + rate * dt;
    (next < d.bat_soc_min && rate < 0.0) || (next > d.bat_soc_max && rate > 0.0)
}

/// Every probe over the whole cycle (what the host's segmented dispatches add up to), from the
/// designs' initial SOC.
pub fn pmp_sweep(
    params: &SweepParamsGpu,
    designs: &[DesignGpu],
    steps: &[StepGpu],
    table: &[[f32; 2]],
    probes: &[ProbeGpu],
) -> Vec<ProbeStateGpu> {
    let whole = SweepParamsGpu {
        step_begin: 0,
        step_end: params.n_steps,
        ..*params
    };
    probes
        .iter()
        .map(|p| {
            let start = ProbeStateGpu::start(designs[p.design as usize].bat_soc_initial, p.lambda0);
            pmp_sweep_probe(&whole, designs, steps, table, p, &start)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::candidates::cycle_candidates;
    use crate::control::pmp::{pmp_march, BatteryModel, Tie};
    use crate::control::OptimalParams;
    use crate::cpu::candidate_table::candidate_table;
    use crate::design::Design;
    use crate::layout::candidate_slots;
    use crate::model::Vehicle;

    /// The f32 twin marches like the f64 reference: same fuel and final SOC at the same
    /// λ0 within f32 accuracy, for a hybrid and for the small battery.
    #[test]
    fn twin_march_matches_the_reference_march() {
        let opt = OptimalParams::default();
        for strings in [5, 2] {
            let mut d = Design::baseline();
            d.battery.strings = strings;
            let v = Vehicle::new(&d);
            let c = crate::cycle::built_in("udds").unwrap();
            let steps = c.steps();
            let reference = cycle_candidates(&v, &c, opt.ratios, opt.torques);
            let (table, unmet) = candidate_table(&v, &steps, opt.ratios, opt.torques);
            // Same admissible candidates per step, in the same order.
            let n_slots = candidate_slots(opt.ratios, opt.torques) as usize;
            for (k, st) in reference.steps.iter().enumerate() {
                let row: Vec<_> = table[k * n_slots..(k + 1) * n_slots]
                    .iter()
                    .filter(|e| e[0] >= 0.0)
                    .collect();
                assert_eq!(row.len(), st.candidates.len(), "step {k}");
                for (a, b) in row.iter().zip(&st.candidates) {
                    assert_eq!(a[0], b.fuel_rate as f32);
                    assert_eq!(a[1], b.power_battery as f32);
                }
                assert!((f64::from(unmet[k]) - st.unmet_nm).abs() < 1e-3);
            }
            let params = SweepParamsGpu {
                n_steps: steps.len() as u32,
                n_ratios: opt.ratios,
                n_torques: opt.torques,
                n_slots: n_slots as u32,
                n_designs: 1,
                n_probes: 1,
                row_stride: 0,
                step_begin: 0,
                gamma_high_kg_s: opt.gamma_high_kg_s as f32,
                gamma_low_kg_s: opt.gamma_low_kg_s as f32,
                step_end: steps.len() as u32,
                _pad0: 0,
            };
            let designs = [DesignGpu::from_vehicle(&v)];
            let gsteps: Vec<StepGpu> = steps.iter().map(StepGpu::from_step).collect();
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
                };
                let g = pmp_sweep(&params, &designs, &gsteps, &table, &[probe])[0];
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
            }
        }
    }
}
