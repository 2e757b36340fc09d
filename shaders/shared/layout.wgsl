// GPU-visible structs. Each mirrors the Rust struct of the same name in src/kernels/abi.rs
// (#[repr(C)], Pod); every field is a 4-byte scalar so the layouts are identical.

// Mirrors `DesignGpu` in src/kernels/abi.rs.
struct DesignGpu {
    mass_kg: f32,
    aero_n_per_mps2: f32,
    rolling_resistance: f32,
    gravity_m_s2: f32,
    wheel_radius_m: f32,
    fd_ratio: f32,
    fd_efficiency: f32,
    cvt_ratio_min: f32,
    cvt_ratio_max: f32,
    cvt_efficiency: f32,
    tc_b1: f32,
    tc_b2: f32,
    tc_b3: f32,
    tc_c1: f32,
    tc_c2: f32,
    tc_c3: f32,
    tc_a1: f32,
    tc_a2: f32,
    tc_a3: f32,
    tc_slip_radps: f32,
    tc_clutch_max_nm: f32,
    tc_coupling_sr: f32,
    eng_displacement_m3: f32,
    eng_stroke_m: f32,
    eng_omega_idle: f32,
    eng_omega_max: f32,
    eng_e00: f32,
    eng_e01: f32,
    eng_e02: f32,
    eng_e1: f32,
    eng_pml0: f32,
    eng_pml2: f32,
    eng_wot0: f32,
    eng_wot1: f32,
    eng_wot2: f32,
    eng_wot3: f32,
    eng_lhv_j_per_kg: f32,
    isa_peak_power_w: f32,
    isa_omega_base: f32,
    isa_omega_max: f32,
    isa_k0: f32,
    isa_k1: f32,
    isa_efficiency: f32,
    isa_aux_power_w: f32,
    isa_brake_blend_limit: f32,
    bat_ocv_full_v: f32,
    bat_ocv_slope_v: f32,
    bat_resistance_full_ohm: f32,
    bat_resistance_slope_ohm: f32,
    bat_capacity_c: f32,
    bat_power_max_w: f32,
    bat_soc_initial: f32,
    bat_soc_min: f32,
    bat_soc_max: f32,
    _pad1: f32,
    _pad2: f32,
}

// Mirrors `StepGpu` in src/kernels/abi.rs.
struct StepGpu {
    dt_s: f32,
    speed_mps: f32,
    accel_mps2: f32,
    grade: f32,
    key_off: u32,
    // The step's index in its cycle (its table's row), and where its repeats are among the
    // steps given and how many (StepGpu::table_order in src/kernels/abi.rs).
    row: u32,
    repeats_begin: u32,
    repeats: u32,
}

// Mirrors `SweepParamsGpu` in src/kernels/abi.rs.
struct SweepParamsGpu {
    n_steps: u32,
    n_ratios: u32,
    n_torques: u32,
    n_slots: u32,
    n_designs: u32,
    n_probes: u32,
    row_stride: u32,
    loop_budget: u32,
    gamma_high_kg_s: f32,
    gamma_low_kg_s: f32,
    step_end: u32,
    design_begin: u32,
    build_front: u32,
    front_capacity: u32,
    // Entry of the candidate table where its hull area starts (row r's hull again at
    // hull_base + r · HULL_SLOT); 0: none.
    hull_base: u32,
    // Steps candidate_table tabulates a design (the first of those it is given).
    table_steps: u32,
}

// Mirrors `ProbeGpu` in src/kernels/abi.rs.
struct ProbeGpu {
    design: u32,
    lambda0: f32,
    tie_soc: f32,
    tie_band_kg_s: f32,
    // COSTATE_SOC_DEPENDENT (pmp) or COSTATE_CONSTANT (ecms).
    costate: u32,
}

// ProbeGpu.costate values; mirror COSTATE_SOC_DEPENDENT and COSTATE_CONSTANT in src/kernels/abi.rs.
const COSTATE_SOC_DEPENDENT: u32 = 0u;
const COSTATE_CONSTANT: u32 = 1u;

// Mirrors `ProbeStateGpu` in src/kernels/abi.rs.
struct ProbeStateGpu {
    soc: f32,
    lambda: f32,
    fuel_kg: f32,
    battery_j: f32,
    stuck_step: i32,
    next_step: u32,
    _pad1: u32,
    _pad2: u32,
}

const PI: f32 = 3.14159265358979;
const INF: f32 = 3.0e38;
// Tie band, kg/s, a candidate front is built for: it keeps every candidate within this much
// fuel of the staircase, so ties in any band up to it are broken as over every candidate.
// Mirrors FRONT_TIE_BAND_KG_S in src/kernels/abi.rs.
const FRONT_TIE_BAND_KG_S: f32 = 1.1e-6;
// How far above the chord of two other staircase candidates, kg/s, a candidate must lie to be
// left out of the step's hull (see candidate_table.wgsl). Mirrors HULL_KEEP_KG_S in
// src/kernels/abi.rs.
const HULL_KEEP_KG_S: f32 = 2e-8;
// step_info.w = (front candidates within the band) + STEP_INFO_HULL_UNIT · (hull candidates).
// Mirrors STEP_INFO_HULL_UNIT in src/kernels/abi.rs.
const STEP_INFO_HULL_UNIT: u32 = 256u;
// Entries a row takes in the candidate table's hull area (SweepParamsGpu.hull_base). Mirrors
// HULL_SLOT in src/kernels/abi.rs.
const HULL_SLOT: u32 = 32u;
// Entries kept for a step's candidate front (params.front_capacity is this). Mirrors
// FRONT_CAPACITY in src/kernels/abi.rs.
const FRONT_CAPACITY: u32 = 224u;
// f32 words of a step's march info (see candidate_table.wgsl). Mirrors MARCH_INFO_WORDS in
// src/kernels/abi.rs.
const MARCH_INFO_WORDS: u32 = 8u;
// Texels a row of a texel table (a 2-D texture laid out as a storage buffer of its texels,
// texel e at (e mod TEXEL_ROW, e / TEXEL_ROW)). Mirrors TEXEL_ROW in src/gpu/kernel.rs.
const TEXEL_ROW: u32 = 8192u;
const TEXEL_ROW_SHIFT: u32 = 13u;

// Where texel `e` of a texel table lies.
fn texel_coords(e: u32) -> vec2<u32> {
    return vec2<u32>(e & (TEXEL_ROW - 1u), e >> TEXEL_ROW_SHIFT);
}

// Texel `e` of an rg32float texel table, bound as a read-only storage texture: llvmpipe loads
// a storage texture's texels of differing addresses across its SIMD vector faster than a
// storage buffer's (lane by lane, through memory), and faster than a sampled texture's, whose
// textureLoad in a compute shader gathers the mip level's layout lane by lane too.
fn texel_at(t: texture_storage_2d<rg32float, read>, e: u32) -> vec2<f32> {
    return textureLoad(t, texel_coords(e)).xy;
}

// Texel `e` of an rgba32float texel table (as texel_at).
fn texel4_at(t: texture_storage_2d<rgba32float, read>, e: u32) -> vec4<f32> {
    return textureLoad(t, texel_coords(e));
}
