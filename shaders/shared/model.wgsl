// The quasi-static drivetrain of src/model/ in f32, function for function: each function has
// the name and the formula of its Rust original (src/model/<component>.rs). Infeasibility is
// carried in flags, not NaN (shader compilers may fold NaN checks away).

// src/model/road.rs
fn road_tractive_force(d: DesignGpu, v: f32, a: f32, grade: f32) -> f32 {
    let theta = atan(grade);
    var rolling = 0.0;
    if v > 0.0 {
        rolling = d.mass_kg * d.gravity_m_s2 * d.rolling_resistance * cos(theta);
    }
    return d.mass_kg * a + d.aero_n_per_mps2 * v * v + rolling + d.mass_kg * d.gravity_m_s2 * sin(theta);
}

// src/model/final_drive.rs
fn final_drive_input_torque(d: DesignGpu, t_wheel: f32) -> f32 {
    if t_wheel >= 0.0 {
        return t_wheel / (d.fd_ratio * d.fd_efficiency);
    }
    return t_wheel * d.fd_efficiency / d.fd_ratio;
}

fn final_drive_output_torque(d: DesignGpu, t_in: f32) -> f32 {
    if t_in >= 0.0 {
        return t_in * d.fd_ratio * d.fd_efficiency;
    }
    return t_in * d.fd_ratio / d.fd_efficiency;
}

// src/model/cvt.rs
fn cvt_primary_torque(d: DesignGpu, ratio: f32, t_sec: f32) -> f32 {
    if t_sec >= 0.0 {
        return t_sec / (ratio * d.cvt_efficiency);
    }
    return t_sec * d.cvt_efficiency / ratio;
}

fn cvt_secondary_torque(d: DesignGpu, ratio: f32, t_prim: f32) -> f32 {
    if t_prim >= 0.0 {
        return t_prim * ratio * d.cvt_efficiency;
    }
    return t_prim * ratio / d.cvt_efficiency;
}

fn cvt_ratio_grid(lo: f32, hi: f32, n: u32, i: u32) -> f32 {
    if n <= 1u {
        return hi;
    }
    return hi - (hi - lo) * f32(i) / f32(n - 1u);
}

// src/model/torque_converter.rs. State codes as TcState: 0 locked, 1 multiplication,
// 2 coupling, 3 disengaged.
struct TcTorques {
    pump: f32,
    turbine: f32,
    state: u32,
}

fn torque_converter_open_torques(d: DesignGpu, wp: f32, wt: f32) -> TcTorques {
    let tp = d.tc_b1 * wp * wp + d.tc_b2 * wp * wt + d.tc_b3 * wt * wt;
    let tt = d.tc_c1 * wp * wp + d.tc_c2 * wp * wt + d.tc_c3 * wt * wt;
    if tt > tp {
        return TcTorques(tp, tt, 1u);
    }
    let t = d.tc_a1 * wp * wp + d.tc_a2 * wp * wt + d.tc_a3 * wt * wt;
    return TcTorques(t, t, 2u);
}

fn torque_converter_pump_speed(d: DesignGpu, omega_turbine: f32, torque_turbine: f32) -> f32 {
    let wt = max(omega_turbine, 0.0);
    let tt = max(torque_turbine, 0.0);
    let disc = (d.tc_c2 * wt) * (d.tc_c2 * wt) - 4.0 * d.tc_c1 * (d.tc_c3 * wt * wt - tt);
    let wp_mult = (-d.tc_c2 * wt + sqrt(max(disc, 0.0))) / (2.0 * d.tc_c1);
    if wt <= d.tc_coupling_sr * wp_mult {
        return wp_mult;
    }
    let q = d.tc_a3 - tt / (wt * wt);
    let dd = d.tc_a2 * d.tc_a2 - 4.0 * d.tc_a1 * q;
    var x: f32;
    if abs(d.tc_a1) < 1e-15 {
        x = -q / d.tc_a2;
    } else {
        x = (-d.tc_a2 + sqrt(max(dd, 0.0))) / (2.0 * d.tc_a1);
    }
    return wt * max(x, 1.0);
}

// src/model/engine.rs
fn engine_mean_piston_speed(d: DesignGpu, omega: f32) -> f32 {
    return d.eng_stroke_m * omega / PI;
}

fn engine_torque_from_pme(d: DesignGpu, pme: f32) -> f32 {
    return pme * d.eng_displacement_m3 / (4.0 * PI);
}

fn engine_friction_pme(d: DesignGpu, omega: f32) -> f32 {
    let cm = engine_mean_piston_speed(d, omega);
    return d.eng_pml0 + d.eng_pml2 * cm * cm;
}

fn engine_max_torque(d: DesignGpu, omega: f32) -> f32 {
    if omega < d.eng_omega_idle * (1.0 - 1e-7) || omega > d.eng_omega_max * (1.0 + 1e-7) {
        return 0.0;
    }
    let cm = engine_mean_piston_speed(d, omega);
    let pme = d.eng_wot0 + cm * (d.eng_wot1 + cm * (d.eng_wot2 + cm * d.eng_wot3));
    return engine_torque_from_pme(d, pme);
}

fn engine_min_torque(d: DesignGpu, omega: f32) -> f32 {
    return -engine_torque_from_pme(d, engine_friction_pme(d, omega));
}

// Fuel mass flow, kg/s; -1 where the Willans line has no solution.
fn engine_fuel_rate(d: DesignGpu, omega: f32, torque: f32, fuel_cut: bool) -> f32 {
    if fuel_cut && torque <= 0.0 {
        return 0.0;
    }
    let cm = engine_mean_piston_speed(d, omega);
    let e0 = d.eng_e00 + cm * (d.eng_e01 + cm * d.eng_e02);
    let pml = d.eng_pml0 + d.eng_pml2 * cm * cm;
    let pme = 4.0 * PI * max(torque, 0.0) / d.eng_displacement_m3;
    let c = pme + pml;
    var pma: f32;
    if abs(d.eng_e1) < 1e-30 {
        pma = c / e0;
    } else {
        let disc = e0 * e0 - 4.0 * d.eng_e1 * c;
        if disc < 0.0 {
            return -1.0;
        }
        pma = 2.0 * c / (e0 + sqrt(disc));
    }
    return pma * d.eng_displacement_m3 * omega / (4.0 * PI * d.eng_lhv_j_per_kg);
}

// src/model/isa.rs
fn isa_max_torque(d: DesignGpu, omega: f32) -> f32 {
    if d.isa_peak_power_w <= 0.0 || omega > d.isa_omega_max * (1.0 + 1e-7) {
        return 0.0;
    }
    if omega <= d.isa_omega_base {
        return d.isa_peak_power_w / d.isa_omega_base;
    }
    return d.isa_peak_power_w / omega;
}

fn isa_loss_power(d: DesignGpu, omega: f32) -> f32 {
    if d.isa_peak_power_w <= 0.0 {
        return 0.0;
    }
    let rated = d.isa_peak_power_w / d.isa_omega_base;
    return rated * omega * (d.isa_k0 + d.isa_k1 * omega / d.isa_omega_base);
}

fn isa_electrical_power(d: DesignGpu, omega: f32, torque: f32) -> f32 {
    let pm = torque * omega;
    if pm > 0.0 {
        return (pm + isa_loss_power(d, omega)) / d.isa_efficiency;
    } else if pm < 0.0 {
        return d.isa_efficiency * pm + isa_loss_power(d, omega);
    }
    return 0.0;
}

// (T_lo, T_hi).
fn isa_torque_limits(d: DesignGpu, omega: f32, p_lo: f32, p_hi: f32) -> vec2<f32> {
    let tmax = isa_max_torque(d, omega);
    if tmax <= 0.0 || omega <= 0.0 {
        return vec2<f32>(0.0, 0.0);
    }
    let loss = isa_loss_power(d, omega);
    let hi = clamp((d.isa_efficiency * (p_hi - d.isa_aux_power_w) - loss) / omega, 0.0, tmax);
    let lo = clamp((p_lo - d.isa_aux_power_w - loss) / (d.isa_efficiency * omega), -tmax, 0.0);
    return vec2<f32>(lo, hi);
}

struct IsaStep {
    torque: f32,
    surplus: bool,
}

fn isa_step_torque(d: DesignGpu, omega: f32, p_lo: f32, p_hi: f32, driven: bool, request: f32, engine_torque: f32, charge: bool, discharge: bool) -> IsaStep {
    var lim = vec2<f32>(0.0, 0.0);
    if driven {
        lim = isa_torque_limits(d, omega, p_lo, p_hi);
    }
    if !charge {
        lim.x = 0.0;
    }
    if !discharge {
        lim.y = 0.0;
    }
    var asked = request;
    if request < 0.0 {
        asked = d.isa_brake_blend_limit * request;
    }
    let want = asked - engine_torque;
    return IsaStep(clamp(want, lim.x, lim.y), want < lim.x - 1e-6 && request > 0.0);
}

// src/model/battery.rs
fn battery_ocv(d: DesignGpu, soc: f32) -> f32 {
    return d.bat_ocv_full_v - d.bat_ocv_slope_v * (1.0 - soc);
}

fn battery_resistance(d: DesignGpu, soc: f32) -> f32 {
    return d.bat_resistance_full_ohm + d.bat_resistance_slope_ohm * (1.0 - soc);
}

struct BatteryCurrent {
    amps: f32,
    ok: bool,
}

fn battery_current(d: DesignGpu, soc: f32, p: f32) -> BatteryCurrent {
    if abs(p) > d.bat_power_max_w * (1.0 + 1e-7) {
        return BatteryCurrent(0.0, false);
    }
    let u = battery_ocv(d, soc);
    let r = battery_resistance(d, soc);
    let disc = u * u - 4.0 * r * p;
    if disc < 0.0 {
        return BatteryCurrent(0.0, false);
    }
    return BatteryCurrent(2.0 * p / (u + sqrt(disc)), true);
}

fn battery_current_dsoc(d: DesignGpu, soc: f32, p: f32) -> f32 {
    let i = battery_current(d, soc, p).amps;
    let root = battery_ocv(d, soc) - 2.0 * battery_resistance(d, soc) * i;
    return -(i * d.bat_ocv_slope_v + i * i * d.bat_resistance_slope_ohm) / root;
}

// src/model/vehicle.rs
struct Demand {
    dt_s: f32,
    speed_mps: f32,
    omega_wheel: f32,
    torque_wheel: f32,
}

fn vehicle_demand(d: DesignGpu, s: StepGpu) -> Demand {
    let f = road_tractive_force(d, s.speed_mps, s.accel_mps2, s.grade);
    return Demand(s.dt_s, s.speed_mps, s.speed_mps / d.wheel_radius_m, f * d.wheel_radius_m);
}

struct CrankRequest {
    ratio: f32,
    omega_turbine: f32,
    torque_turbine: f32,
    omega_crank: f32,
    torque_crank: f32,
    torque_turbine_full: f32,
    tc_state: u32,
}

fn vehicle_crank_request(d: DesignGpu, dm: Demand, ratio: f32, engine_on: bool) -> CrankRequest {
    let omega_s = d.fd_ratio * dm.omega_wheel;
    let torque_s = final_drive_input_torque(d, dm.torque_wheel);
    let omega_t = ratio * omega_s;
    let torque_t = cvt_primary_torque(d, ratio, torque_s);
    var slip = 0.0;
    if torque_t > 0.0 {
        slip = d.tc_slip_radps;
    } else if torque_t < 0.0 {
        slip = -d.tc_slip_radps;
    }
    let omega_lock = max(omega_t + slip, 0.0);
    let idle = d.eng_omega_idle;
    if dm.speed_mps <= 0.0 {
        var w = 0.0;
        if engine_on {
            w = idle;
        }
        return CrankRequest(ratio, omega_t, torque_t, w, 0.0, 0.0, 3u);
    }
    if !engine_on || omega_lock >= idle {
        return CrankRequest(ratio, omega_t, torque_t, omega_lock, torque_t, torque_t, 0u);
    }
    if torque_t <= 0.0 {
        return CrankRequest(ratio, omega_t, torque_t, idle, 0.0, 0.0, 3u);
    }
    let omega_p = max(torque_converter_pump_speed(d, omega_t, torque_t), idle);
    let o = torque_converter_open_torques(d, omega_p, omega_t);
    return CrankRequest(ratio, omega_t, torque_t, omega_p, o.pump, o.turbine, o.state);
}

struct Decision {
    ratio: f32,
    engine_on: bool,
    engine_torque: f32,
    isa_charge: bool,
    isa_discharge: bool,
}

// What the candidate table needs of vehicle_step_within's Outcome.
struct StepCost {
    fuel_rate: f32,
    power_battery: f32,
    torque_unmet: f32,
    feasible: bool,
}

fn vehicle_step_within(d: DesignGpu, dm: Demand, soc: f32, dec: Decision, p_lo: f32, p_hi: f32) -> StepCost {
    return vehicle_step_at(d, dm, vehicle_crank_request(d, dm, dec.ratio, dec.engine_on), soc, dec, p_lo, p_hi);
}

// vehicle_step_within for a crankshaft request already worked out (at dec.ratio, dec.engine_on).
fn vehicle_step_at(d: DesignGpu, dm: Demand, cr: CrankRequest, soc: f32, dec: Decision, p_lo: f32, p_hi: f32) -> StepCost {
    let w = cr.omega_crank;
    var feasible = w <= d.eng_omega_max * (1.0 + 1e-7);
    let driven = cr.tc_state != 3u;
    var cap = INF;
    if cr.tc_state == 0u {
        cap = d.tc_clutch_max_nm;
    }
    let request = clamp(cr.torque_crank, -cap, cap);
    var t_e = 0.0;
    var fuel = 0.0;
    if dec.engine_on {
        if driven {
            t_e = clamp(dec.engine_torque, engine_min_torque(d, w), min(max(engine_max_torque(d, w), 0.0), cap));
        }
        let fuel_cut = driven && cr.torque_crank <= 0.0 && t_e <= 0.0;
        fuel = engine_fuel_rate(d, w, t_e, fuel_cut);
        if fuel < 0.0 {
            feasible = false;
        }
    }
    let isa = isa_step_torque(d, w, p_lo, p_hi, driven, request, t_e, dec.isa_charge, dec.isa_discharge);
    let t_isa = isa.torque;
    if isa.surplus {
        feasible = false;
    }
    let t_c = t_e + t_isa;
    var t_t = 0.0;
    if cr.tc_state == 0u {
        t_t = t_c;
    } else if cr.tc_state != 3u && cr.torque_crank > 0.0 {
        t_t = cr.torque_turbine_full * clamp(t_c / cr.torque_crank, 0.0, 1.0);
    }
    let t_w = final_drive_output_torque(d, cvt_secondary_torque(d, cr.ratio, t_t));
    let gap = dm.torque_wheel - t_w;
    var unmet = 0.0;
    if dm.speed_mps > 0.0 && gap > 0.0 {
        unmet = gap;
    }
    let p_b = isa_electrical_power(d, w, t_isa) + d.isa_aux_power_w;
    if !battery_current(d, soc, p_b).ok {
        feasible = false;
    }
    return StepCost(fuel, p_b, unmet, feasible);
}
