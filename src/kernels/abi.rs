//! The structs the GPU kernels read and write, defined once here as `#[repr(C)]` Pod and
//! mirrored field for field in `shaders/shared/layout.wgsl` (each WGSL struct names the Rust
//! one it mirrors, and each Rust struct the WGSL one). Every field is a 4-byte scalar, so the
//! WGSL layout is the plain C layout; the tests assert the sizes.

use bytemuck::{Pod, Zeroable};

use crate::model::torque_converter::torque_converter_coupling_sr;
use crate::model::Vehicle;

/// Defines a struct the GPU kernels share with the host, with `FIELDS`: each field's name and
/// byte offset, which the naga test holds the WGSL mirror in `shaders/shared/layout.wgsl` to.
macro_rules! gpu_struct {
    ($(#[$m:meta])* pub struct $name:ident { $($(#[$fm:meta])* pub $f:ident: $t:ty,)* }) => {
        $(#[$m])*
        pub struct $name {
            $($(#[$fm])* pub $f: $t,)*
        }
        impl $name {
            /// Each field's name and byte offset, in order: what its WGSL mirror must have.
            pub const FIELDS: &'static [(&'static str, usize)] =
                &[$((stringify!($f), std::mem::offset_of!($name, $f))),*];
        }
    };
}

gpu_struct! {
    /// One design's parameters in SI, f32. Mirrors `DesignGpu` in `shaders/shared/layout.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
    pub struct DesignGpu {
        // Road (src/model/road.rs).
        pub mass_kg: f32,
        pub aero_n_per_mps2: f32,
        pub rolling_resistance: f32,
        pub gravity_m_s2: f32,
        pub wheel_radius_m: f32,
        // Final drive and CVT.
        pub fd_ratio: f32,
        pub fd_efficiency: f32,
        pub cvt_ratio_min: f32,
        pub cvt_ratio_max: f32,
        pub cvt_efficiency: f32,
        // Torque converter.
        pub tc_b1: f32,
        pub tc_b2: f32,
        pub tc_b3: f32,
        pub tc_c1: f32,
        pub tc_c2: f32,
        pub tc_c3: f32,
        pub tc_a1: f32,
        pub tc_a2: f32,
        pub tc_a3: f32,
        pub tc_slip_radps: f32,
        pub tc_clutch_max_nm: f32,
        pub tc_coupling_sr: f32,
        // Engine (Willans, Pa and m units).
        pub eng_displacement_m3: f32,
        pub eng_stroke_m: f32,
        pub eng_omega_idle: f32,
        pub eng_omega_max: f32,
        pub eng_e00: f32,
        pub eng_e01: f32,
        pub eng_e02: f32,
        pub eng_e1: f32,
        pub eng_pml0: f32,
        pub eng_pml2: f32,
        pub eng_wot0: f32,
        pub eng_wot1: f32,
        pub eng_wot2: f32,
        pub eng_wot3: f32,
        pub eng_lhv_j_per_kg: f32,
        // ISA.
        pub isa_peak_power_w: f32,
        pub isa_omega_base: f32,
        pub isa_omega_max: f32,
        pub isa_k0: f32,
        pub isa_k1: f32,
        pub isa_efficiency: f32,
        pub isa_aux_power_w: f32,
        pub isa_brake_blend_limit: f32,
        // Battery pack.
        pub bat_ocv_full_v: f32,
        pub bat_ocv_slope_v: f32,
        pub bat_resistance_full_ohm: f32,
        pub bat_resistance_slope_ohm: f32,
        pub bat_capacity_c: f32,
        pub bat_power_max_w: f32,
        pub bat_soc_initial: f32,
        pub bat_soc_min: f32,
        pub bat_soc_max: f32,
        pub _pad1: f32,
        pub _pad2: f32,
    }
}

impl DesignGpu {
    pub fn from_vehicle(v: &Vehicle) -> DesignGpu {
        let tc = &v.torque_converter;
        let e = &v.engine;
        let m = &v.isa;
        let b = &v.battery;
        let f = |x: f64| x as f32;
        DesignGpu {
            mass_kg: f(v.road.mass_kg),
            aero_n_per_mps2: f(v.road.aero_n_per_mps2),
            rolling_resistance: f(v.road.rolling_resistance),
            gravity_m_s2: f(v.road.gravity_m_s2),
            wheel_radius_m: f(v.road.wheel_radius_m),
            fd_ratio: f(v.final_drive.ratio),
            fd_efficiency: f(v.final_drive.efficiency),
            cvt_ratio_min: f(v.cvt.ratio_min),
            cvt_ratio_max: f(v.cvt.ratio_max),
            cvt_efficiency: f(v.cvt.efficiency),
            tc_b1: f(tc.b[0]),
            tc_b2: f(tc.b[1]),
            tc_b3: f(tc.b[2]),
            tc_c1: f(tc.c[0]),
            tc_c2: f(tc.c[1]),
            tc_c3: f(tc.c[2]),
            tc_a1: f(tc.a[0]),
            tc_a2: f(tc.a[1]),
            tc_a3: f(tc.a[2]),
            tc_slip_radps: f(tc.slip_radps),
            tc_clutch_max_nm: f(tc.clutch_max_torque_nm),
            tc_coupling_sr: f(torque_converter_coupling_sr(tc)),
            eng_displacement_m3: f(e.displacement_m3),
            eng_stroke_m: f(e.stroke_m),
            eng_omega_idle: f(e.omega_idle),
            eng_omega_max: f(e.omega_max),
            eng_e00: f(e.e00),
            eng_e01: f(e.e01),
            eng_e02: f(e.e02),
            eng_e1: f(e.e1),
            eng_pml0: f(e.pml0),
            eng_pml2: f(e.pml2),
            eng_wot0: f(e.wot[0]),
            eng_wot1: f(e.wot[1]),
            eng_wot2: f(e.wot[2]),
            eng_wot3: f(e.wot[3]),
            eng_lhv_j_per_kg: f(e.lhv_j_per_kg),
            isa_peak_power_w: f(m.peak_power_w),
            isa_omega_base: f(m.omega_base),
            isa_omega_max: f(m.omega_max),
            isa_k0: f(m.k0),
            isa_k1: f(m.k1),
            isa_efficiency: f(m.efficiency),
            isa_aux_power_w: f(m.aux_power_w),
            isa_brake_blend_limit: f(m.brake_blend_limit),
            bat_ocv_full_v: f(b.ocv_full_v),
            bat_ocv_slope_v: f(b.ocv_slope_v),
            bat_resistance_full_ohm: f(b.resistance_full_ohm),
            bat_resistance_slope_ohm: f(b.resistance_slope_ohm),
            bat_capacity_c: f(b.capacity_c),
            bat_power_max_w: f(b.power_max_w),
            bat_soc_initial: f(b.soc_initial),
            bat_soc_min: f(b.soc_min),
            bat_soc_max: f(b.soc_max),
            _pad1: 0.0,
            _pad2: 0.0,
        }
    }
}

gpu_struct! {
    /// One cycle step. Mirrors `StepGpu` in `shaders/shared/layout.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
    pub struct StepGpu {
        pub dt_s: f32,
        pub speed_mps: f32,
        pub accel_mps2: f32,
        pub grade: f32,
        /// 1 inside a key-off interval.
        pub key_off: u32,
        /// The step's index in its cycle: the row of a design's table that `candidate_table`
        /// writes for it.
        pub row: u32,
        /// Where this step's repeats start in the steps given to `candidate_table`, and how many
        /// there are: the steps after the first of the cycle's steps equal to it (in every field
        /// but `row`), whose march info and step info the kernel writes from this step's table
        /// rather than tabulating them again ([`StepGpu::table_order`]).
        pub repeats_begin: u32,
        pub repeats: u32,
    }
}

impl StepGpu {
    /// Step `row` of a cycle, with no repeats.
    pub fn from_step(row: usize, s: &crate::cycle::Step) -> StepGpu {
        StepGpu {
            dt_s: s.dt_s as f32,
            speed_mps: s.v_mean_mps as f32,
            accel_mps2: s.accel_mps2 as f32,
            grade: s.grade as f32,
            key_off: u32::from(s.key_off),
            row: row as u32,
            repeats_begin: 0,
            repeats: 0,
        }
    }

    /// Every step of a cycle, with no repeats.
    pub fn cycle_steps(steps: &[crate::cycle::Step]) -> Vec<StepGpu> {
        steps
            .iter()
            .enumerate()
            .map(|(k, s)| StepGpu::from_step(k, s))
            .collect()
    }

    /// A cycle's steps as `candidate_table` takes them, and how many it tabulates: first each
    /// distinct step (the first of those equal to it, in the cycle's order) with the place and
    /// number of its repeats, then the repeats, each distinct step's together. A step's table
    /// depends only on these fields (and the design), so a repeat is not tabulated again: a
    /// cycle's stops are one step however long, and on UDDS 996 of the 1369 steps are distinct.
    pub fn table_order(steps: &[crate::cycle::Step]) -> (Vec<StepGpu>, usize) {
        let all = StepGpu::cycle_steps(steps);
        let key = |s: &StepGpu| {
            [
                s.dt_s.to_bits(),
                s.speed_mps.to_bits(),
                s.accel_mps2.to_bits(),
                s.grade.to_bits(),
                s.key_off,
            ]
        };
        let mut first: std::collections::HashMap<[u32; 5], usize> = Default::default();
        let mut distinct: Vec<(StepGpu, Vec<u32>)> = Vec::new();
        for s in &all {
            match first.entry(key(s)) {
                std::collections::hash_map::Entry::Occupied(e) => distinct[*e.get()].1.push(s.row),
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(distinct.len());
                    distinct.push((*s, Vec::new()));
                }
            }
        }
        let n = distinct.len();
        let mut out = Vec::with_capacity(all.len());
        let mut begin = n;
        for (s, repeats) in &distinct {
            out.push(StepGpu {
                repeats_begin: begin as u32,
                repeats: repeats.len() as u32,
                ..*s
            });
            begin += repeats.len();
        }
        for (_, repeats) in &distinct {
            out.extend(repeats.iter().map(|&k| all[k as usize]));
        }
        (out, n)
    }
}

gpu_struct! {
    /// Sizes and settings of one dispatch (a uniform). Mirrors `SweepParamsGpu` in
    /// `shaders/shared/layout.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
    pub struct SweepParamsGpu {
        pub n_steps: u32,
        pub n_ratios: u32,
        pub n_torques: u32,
        /// Candidate slots per step: n_ratios engine-off + n_ratios × (n_torques + 1) engine-on.
        pub n_slots: u32,
        /// Designs in this batch.
        pub n_designs: u32,
        /// Probes in this dispatch.
        pub n_probes: u32,
        /// Invocations per row of workgroups (x extent × workgroup size), for 2-D dispatches;
        /// `pmp_sweep`, whose subgroups march the probes, takes workgroups per row.
        pub row_stride: u32,
        /// Loop iterations one probe (a subgroup) of `pmp_sweep` may run in a dispatch (see
        /// [`LOOP_BUDGET`]): it stops before a step that would exceed them and carries on in the
        /// next dispatch.
        pub loop_budget: u32,
        pub gamma_high_kg_s: f32,
        pub gamma_low_kg_s: f32,
        /// `pmp_sweep` marches each probe from its state's `next_step` up to this step.
        pub step_end: u32,
        /// First design (pool slot) this dispatch of `candidate_table` tabulates.
        pub design_begin: u32,
        /// 1: `candidate_table` reduces each step to its candidate front (what `pmp_sweep`
        /// marches over); 0: it leaves every slot in place (for testing the model port).
        pub build_front: u32,
        /// Entries of a step's front after its `n_slots` candidates ([`FRONT_CAPACITY`]).
        pub front_capacity: u32,
        /// Entry of the candidate table where its hull area starts: row r's hull (when it has
        /// at most [`HULL_SLOT`] candidates) again at `hull_base + r · HULL_SLOT`, so that a
        /// probe marching step by step reads its hulls from neighbouring memory. 0: no hull area
        /// (`candidate_table` writes none, `pmp_sweep` reads each hull in its step's region).
        pub hull_base: u32,
        /// Steps `candidate_table` tabulates a design (the first of the steps it is given: those
        /// of [`StepGpu::table_order`] that are distinct); `n_steps` is the cycle's.
        pub table_steps: u32,
    }
}

impl SweepParamsGpu {
    /// What every dispatch over a cycle of `n_steps` steps shares: the grid and co-state
    /// penalties of `opt`, `loop_budget` a probe, every step tabulated (fronts built) and
    /// marched to the end; one design from the first, no probes, no hull area, no row stride.
    /// Callers set what their dispatch needs on top.
    pub fn for_cycle(
        n_steps: usize,
        opt: &crate::control::OptimalParams,
        loop_budget: u32,
    ) -> SweepParamsGpu {
        SweepParamsGpu {
            n_steps: n_steps as u32,
            n_ratios: opt.ratios,
            n_torques: opt.torques,
            n_slots: candidate_slots(opt.ratios, opt.torques),
            n_designs: 1,
            n_probes: 0,
            row_stride: 0,
            loop_budget,
            gamma_high_kg_s: opt.gamma_high_kg_s as f32,
            gamma_low_kg_s: opt.gamma_low_kg_s as f32,
            step_end: n_steps as u32,
            design_begin: 0,
            build_front: 1,
            front_capacity: FRONT_CAPACITY,
            hull_base: 0,
            table_steps: n_steps as u32,
        }
    }
}

gpu_struct! {
    /// One co-state probe. Mirrors `ProbeGpu` in `shaders/shared/layout.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
    pub struct ProbeGpu {
        /// Design index within the batch.
        pub design: u32,
        pub lambda0: f32,
        pub tie_soc: f32,
        pub tie_band_kg_s: f32,
        /// Which co-state the probe marches with: [`COSTATE_SOC_DEPENDENT`] (`pmp`: λ' = −∂H/∂SOC,
        /// U_o(SOC), R_i(SOC) in H) or [`COSTATE_CONSTANT`] (`ecms`: λ constant, U_o and R_i of
        /// the design's initial SOC in H; the window still sees the SOC's own).
        pub costate: u32,
    }
}

/// [`ProbeGpu::costate`] of a SOC-dependent co-state (`pmp`). Mirrored in
/// `shaders/shared/layout.wgsl`.
pub const COSTATE_SOC_DEPENDENT: u32 = 0;
/// [`ProbeGpu::costate`] of a constant co-state (`ecms`). Mirrored in
/// `shaders/shared/layout.wgsl`.
pub const COSTATE_CONSTANT: u32 = 1;

/// The [`ProbeGpu::costate`] of a co-state model.
pub fn costate_code(m: crate::control::pmp::BatteryModel) -> u32 {
    match m {
        crate::control::pmp::BatteryModel::Variable => COSTATE_SOC_DEPENDENT,
        crate::control::pmp::BatteryModel::Constant => COSTATE_CONSTANT,
    }
}

gpu_struct! {
    /// The state of one probe's march, carried between the dispatches that march a cycle in
    /// parts (llvmpipe up to Mesa 22.3 ends a shader invocation's loops after 65 535 iterations in
    /// all, so no dispatch may loop more there; see [`crate::gpu::loop_limit`]). Mirrors `ProbeStateGpu` in `shaders/shared/layout.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
    pub struct ProbeStateGpu {
        pub soc: f32,
        pub lambda: f32,
        pub fuel_kg: f32,
        /// ∫P_b dt, J.
        pub battery_j: f32,
        /// First step with no admissible candidate, or −1.
        pub stuck_step: i32,
        /// The next step to march.
        pub next_step: u32,
        pub _pad1: u32,
        pub _pad2: u32,
    }
}

impl ProbeStateGpu {
    /// The state before the first step.
    pub fn start(soc: f32, lambda: f32) -> ProbeStateGpu {
        ProbeStateGpu {
            soc,
            lambda,
            fuel_kg: 0.0,
            battery_j: 0.0,
            stuck_step: -1,
            next_step: 0,
            _pad1: 0,
            _pad2: 0,
        }
    }
}

/// Tie band, kg/s, a candidate front is built for: the front keeps every candidate within this
/// much fuel of the staircase, so ties in any band up to it — the shooting's widest is
/// [`crate::control::shooting::MAX_TIE_BAND_KG_S`] — are broken as over every candidate.
/// Mirrors `FRONT_TIE_BAND_KG_S` in `shaders/shared/layout.wgsl`.
pub const FRONT_TIE_BAND_KG_S: f32 = 1.1e-6;

/// How far above the chord of two other staircase candidates, kg/s of fuel (in the plane of
/// fuel against the current a power draws at the highest resistance and lowest voltage of the
/// pack), a candidate must lie to be left out of the step's hull: at least this much above
/// the least H of any λ ≤ 0 at any SOC of [0, 1], so no tie within half of it can need one.
/// Mirrors `HULL_KEEP_KG_S` in `shaders/shared/layout.wgsl`.
pub const HULL_KEEP_KG_S: f32 = 2e-8;

/// Most candidates of a step's hull (a longer one is not built: the march then searches the
/// staircase). Mirrors `HULL_MAX` in `shaders/candidate_table.wgsl`.
pub const HULL_MAX: u32 = 64;

/// Entries a row takes in the candidate table's hull area (see
/// [`SweepParamsGpu::hull_base`]): hulls of up to this many candidates, nearly all of them, are
/// copied there; longer ones are read in their step's region.
/// Mirrors `HULL_SLOT` in `shaders/shared/layout.wgsl`.
pub const HULL_SLOT: u32 = 32;

/// A step's `step_info.w` holds the front's candidates within the band plus this many times
/// the candidates of its hull. Mirrors `STEP_INFO_HULL_UNIT` in `shaders/shared/layout.wgsl`.
pub const STEP_INFO_HULL_UNIT: u32 = 256;

/// f32 words of a step's march info, what `pmp_sweep` needs of the step before its search,
/// written by `candidate_table` and read by the march as two `rgba32float` texels: (dt s,
/// admissible candidates, staircase, `step_info.w`, the staircase's least power W, its most
/// power's fuel kg/s and power W, the step of the design's table whose region and hull the
/// step searches: its own, or for a repeated step the first equal to it). Mirrors
/// `MARCH_INFO_WORDS` in `shaders/shared/layout.wgsl`.
pub const MARCH_INFO_WORDS: usize = 8;

/// A step's front from its `step_info`: (staircase, within the band, hull) candidates.
pub fn step_info_front(info: &[f32; 4]) -> (u32, u32, u32) {
    front_counts(info[2], info[3])
}

/// (staircase, within the band, hull) candidates from a step's staircase count and
/// `step_info.w` (as `step_info` and the march info hold them).
pub fn front_counts(strict: f32, w: f32) -> (u32, u32, u32) {
    let w = w as u32;
    (
        strict as u32,
        w % STEP_INFO_HULL_UNIT,
        w / STEP_INFO_HULL_UNIT,
    )
}

const _: () = assert!(FRONT_CAPACITY < STEP_INFO_HULL_UNIT);

/// Entries kept for a step's candidate front (a longer front is not built: the march then
/// searches every admissible candidate of the step). Mirrors `FRONT_CAPACITY` in
/// `shaders/shared/layout.wgsl`.
pub const FRONT_CAPACITY: u32 = 224;

/// Entries of a step's region of the candidate table: its candidate slots, then its front.
pub fn step_entries(n_slots: u32) -> u32 {
    n_slots + FRONT_CAPACITY
}

/// Candidate slots of a step for a grid.
pub fn candidate_slots(n_ratios: u32, n_torques: u32) -> u32 {
    n_ratios + n_ratios * (n_torques + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Speeds 0, 0, 0, 1, 1, 0, 0 m/s a second apart: steps (mean speed, acceleration)
    /// (0, 0), (0, 0), (0.5, 1), (1, 0), (0.5, −1), (0, 0). Distinct: steps 0, 2, 3, 4 in that
    /// order; step 0 is repeated by steps 1 and 5, which follow the distinct ones.
    #[test]
    fn table_order_tabulates_each_distinct_step_once() {
        let text = "time_s,speed_mps\n0,0\n1,0\n2,0\n3,1\n4,1\n5,0\n6,0\n";
        let c = crate::cycle::from_csv_str(text, std::path::Path::new("t.csv")).unwrap();
        let steps = c.steps();
        assert_eq!(steps.len(), 6);
        let (order, n) = StepGpu::table_order(&steps);
        assert_eq!(n, 4);
        let rows: Vec<u32> = order.iter().map(|s| s.row).collect();
        assert_eq!(rows, [0, 2, 3, 4, 1, 5]);
        let repeats: Vec<(u32, u32)> = order[..n]
            .iter()
            .map(|s| (s.repeats_begin, s.repeats))
            .collect();
        assert_eq!(repeats, [(4, 2), (6, 0), (6, 0), (6, 0)]);
        assert_eq!((order[2].speed_mps, order[2].accel_mps2), (1.0, 0.0));
        // A repeat is its step with its own row and no repeats of its own.
        for s in &order[n..] {
            assert_eq!(*s, StepGpu::from_step(s.row as usize, &steps[0]));
            assert_eq!(
                StepGpu { row: 0, ..*s },
                StepGpu {
                    repeats_begin: 0,
                    repeats: 0,
                    ..order[0]
                }
            );
        }
    }

    #[test]
    fn sizes_match_the_wgsl_structs() {
        // Sizes of the WGSL structs (all 4-byte scalars): 56, 8, 16, 5 and 8 scalars.
        assert_eq!(std::mem::size_of::<DesignGpu>(), 56 * 4);
        assert_eq!(std::mem::size_of::<StepGpu>(), 32);
        assert_eq!(std::mem::size_of::<SweepParamsGpu>(), 64);
        assert_eq!(std::mem::size_of::<ProbeGpu>(), 20);
        assert_eq!(std::mem::size_of::<ProbeStateGpu>(), 32);
        assert_eq!(std::mem::size_of::<DesignGpu>() % 16, 0);
        assert_eq!(candidate_slots(16, 32), 544);
    }

    /// `shaders/shared/layout.wgsl`, parsed by naga.
    fn layout_module() -> naga::Module {
        let src = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/shaders/shared/layout.wgsl"
        ))
        .unwrap();
        naga::front::wgsl::parse_str(&src).expect("layout.wgsl parses")
    }

    /// The WGSL mirrors, as naga lays them out, have the sizes of the Rust structs.
    #[test]
    fn wgsl_mirrors_have_the_rust_sizes() {
        let module = layout_module();
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let size_of = |name: &str| {
            let (h, _) = module
                .types
                .iter()
                .find(|(_, t)| t.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("no WGSL struct {name}"));
            layouter[h].size as usize
        };
        assert_eq!(size_of("DesignGpu"), std::mem::size_of::<DesignGpu>());
        assert_eq!(size_of("StepGpu"), std::mem::size_of::<StepGpu>());
        assert_eq!(
            size_of("SweepParamsGpu"),
            std::mem::size_of::<SweepParamsGpu>()
        );
        assert_eq!(size_of("ProbeGpu"), std::mem::size_of::<ProbeGpu>());
        assert_eq!(
            size_of("ProbeStateGpu"),
            std::mem::size_of::<ProbeStateGpu>()
        );
    }

    /// The constants `shaders/shared/layout.wgsl` mirrors have the Rust values.
    #[test]
    fn wgsl_constants_have_the_rust_values() {
        let module = layout_module();
        let value = |name: &str| -> f64 {
            let (_, c) = module
                .constants
                .iter()
                .find(|(_, c)| c.name.as_deref() == Some(name))
                .unwrap_or_else(|| panic!("no WGSL constant {name}"));
            match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(v)) => f64::from(v),
                naga::Expression::Literal(naga::Literal::F32(v)) => f64::from(v),
                ref e => panic!("{name}: not a u32 or f32 literal: {e:?}"),
            }
        };
        let pairs: [(&str, f64); 8] = [
            ("COSTATE_SOC_DEPENDENT", f64::from(COSTATE_SOC_DEPENDENT)),
            ("COSTATE_CONSTANT", f64::from(COSTATE_CONSTANT)),
            ("FRONT_CAPACITY", f64::from(FRONT_CAPACITY)),
            ("STEP_INFO_HULL_UNIT", f64::from(STEP_INFO_HULL_UNIT)),
            ("MARCH_INFO_WORDS", MARCH_INFO_WORDS as f64),
            ("TEXEL_ROW", f64::from(crate::gpu::TEXEL_ROW)),
            ("HULL_KEEP_KG_S", f64::from(HULL_KEEP_KG_S)),
            ("FRONT_TIE_BAND_KG_S", f64::from(FRONT_TIE_BAND_KG_S)),
        ];
        for (name, want) in pairs {
            assert_eq!(value(name), want, "{name}");
        }
        assert_eq!(
            2f64.powf(value("TEXEL_ROW_SHIFT")),
            f64::from(crate::gpu::TEXEL_ROW)
        );
    }
}
