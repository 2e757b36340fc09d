//! The GPU sweep against its CPU twins and the CPU reference. Runs on any adapter (lavapipe in
//! CI, where a missing adapter fails the test rather than skipping it: `gpu::test_context`).

use hevx::control::ControllerKind;
use hevx::control::OptimalParams;
use hevx::cycle;
use hevx::design::Design;
use hevx::eval::gpu::GpuSweep;
use hevx::gpu::kernel::{
    output_buffer, read_buffer, storage_buffer, uniform_buffer, workgroups_for, ComputeKernel,
    TexelTable,
};
use hevx::kernels::abi::{
    candidate_slots, step_entries, DesignGpu, StepGpu, SweepParamsGpu, HULL_SLOT, MARCH_INFO_WORDS,
};
use hevx::kernels::candidate_table_twin::candidate_table;
use hevx::kernels::kernel_source;
use hevx::model::Vehicle;

fn sweep() -> Option<GpuSweep> {
    hevx::gpu::test_context().map(|ctx| GpuSweep::new(ctx).expect("pipelines build"))
}

/// A table kernel's output: (table, step info, march info).
type DeviceTable = (Vec<[f32; 2]>, Vec<[f32; 4]>, Vec<[f32; MARCH_INFO_WORDS]>);

/// Runs the `candidate_table` kernel over `vehicles` on `steps`: (table, step info, march info).
fn device_table(
    g: &GpuSweep,
    vehicles: &[Vehicle],
    steps: &[hevx::cycle::Step],
    opt: &OptimalParams,
    build_front: bool,
) -> DeviceTable {
    device_table_with(g, vehicles, steps, opt, build_front, false)
}

/// [`device_table`], with the table's hull area after its regions when `hull_area`.
fn device_table_with(
    g: &GpuSweep,
    vehicles: &[Vehicle],
    steps: &[hevx::cycle::Step],
    opt: &OptimalParams,
    build_front: bool,
    hull_area: bool,
) -> DeviceTable {
    let gs = StepGpu::cycle_steps(steps);
    device_table_of(g, vehicles, &gs, steps.len(), opt, build_front, hull_area)
}

/// [`device_table_with`] for steps `gs` of which the kernel tabulates the first `table_steps`
/// (as [`StepGpu::table_order`] gives them).
fn device_table_of(
    g: &GpuSweep,
    vehicles: &[Vehicle],
    gs: &[StepGpu],
    table_steps: usize,
    opt: &OptimalParams,
    build_front: bool,
    hull_area: bool,
) -> DeviceTable {
    let ctx = &g.ctx;
    let n_slots = candidate_slots(opt.ratios, opt.torques);
    let gd: Vec<DesignGpu> = vehicles.iter().map(DesignGpu::from_vehicle).collect();
    let n = gd.len() * gs.len();
    let regions = n * step_entries(n_slots) as usize;
    let entries = regions + if hull_area { n * HULL_SLOT as usize } else { 0 };
    let wg = workgroups_for(ctx, (gd.len() * table_steps) as u32, 64).unwrap();
    let params = SweepParamsGpu {
        n_designs: gd.len() as u32,
        row_stride: wg[0] * 64,
        build_front: u32::from(build_front),
        hull_base: if hull_area { regions as u32 } else { 0 },
        table_steps: table_steps as u32,
        ..SweepParamsGpu::for_cycle(gs.len(), opt, 0)
    };
    let (k, _) = ComputeKernel::reflected(
        ctx,
        "candidate_table",
        &kernel_source("candidate_table"),
        "main",
        &[],
    )
    .unwrap();
    let pb = uniform_buffer(ctx, "p", &params);
    let db = storage_buffer(ctx, "d", &gd);
    let sb = storage_buffer(ctx, "s", gs);
    let tt = TexelTable::new(ctx, "t", wgpu::TextureFormat::Rg32Float, entries as u64).unwrap();
    let ib = output_buffer(ctx, "i", n as u64 * 16);
    let march_texels = (n * MARCH_INFO_WORDS / 4) as u64;
    let mt = TexelTable::new(ctx, "m", wgpu::TextureFormat::Rgba32Float, march_texels).unwrap();
    let bound = [
        (&pb).into(),
        (&db).into(),
        (&sb).into(),
        (&tt).into(),
        (&ib).into(),
        (&mt).into(),
    ];
    k.dispatch_repeated_bound(ctx, &bound, wg, 1).unwrap();
    (
        tt.read(ctx, entries as u64).unwrap(),
        read_buffer(ctx, &ib, n).unwrap(),
        mt.read(ctx, march_texels).unwrap(),
    )
}

/// A cycle's repeated steps are tabulated once: with the steps in `StepGpu::table_order`, the
/// kernel tabulates only the distinct ones (996 of UDDS's 1369 steps, 195 of NEDC's 1179, as
/// counted by a script over the cycles' CSV files), and every step gets the step info and march
/// info that tabulating it gives, but for the row the march is pointed to: its own for a
/// distinct step, the first equal to it (found here by a scan) for a repeat. The distinct
/// steps' table rows are those of tabulating every step.
#[test]
fn repeated_steps_are_tabulated_once() {
    let Some(g) = sweep() else { return };
    let opt = OptimalParams::default();
    let vehicles = &table_designs()[..3];
    for (name, distinct) in [("udds", 996), ("nedc", 195)] {
        let steps = cycle::built_in(name).unwrap().steps();
        let n = steps.len();
        let (gs, table_steps) = StepGpu::table_order(&steps);
        assert_eq!(table_steps, distinct, "{name}");
        let each = StepGpu::cycle_steps(&steps);
        let same = |a: &StepGpu, b: &StepGpu| StepGpu { row: 0, ..*a } == StepGpu { row: 0, ..*b };
        let first: Vec<usize> = (0..n)
            .map(|k| (0..=k).find(|&j| same(&each[j], &each[k])).unwrap())
            .collect();
        let (t_all, i_all, m_all) = device_table(&g, vehicles, &steps, &opt, true);
        let (t_once, i_once, m_once) =
            device_table_of(&g, vehicles, &gs, table_steps, &opt, true, false);
        let per_step = step_entries(candidate_slots(opt.ratios, opt.torques)) as usize;
        for row in 0..vehicles.len() * n {
            let k = row % n;
            assert_eq!(i_once[row], i_all[row], "{name} row {row}");
            assert_eq!(m_once[row][..7], m_all[row][..7], "{name} row {row}");
            assert_eq!(m_all[row][7], k as f32, "{name} row {row}");
            assert_eq!(m_once[row][7], first[k] as f32, "{name} row {row}");
            if first[k] == k {
                let r = row * per_step..(row + 1) * per_step;
                assert_eq!(t_once[r.clone()], t_all[r], "{name} row {row}");
            }
        }
    }
}

fn table_designs() -> Vec<Vehicle> {
    let mut designs = vec![Design::baseline()];
    designs.extend(hevx::eval::cpu::random_designs(3, 5, &Default::default()));
    let more = hevx::eval::cpu::random_designs(32, 1, &Default::default());
    designs.push(more[0].clone());
    designs.push(more[14].clone());
    designs.iter().map(Design::vehicle).collect()
}

/// The device's candidate table (f32 port of the model) equals the twin's (f64 model) slot by
/// slot: the same slots admissible, fuel and battery power within f32 accuracy.
#[test]
fn candidate_table_kernel_matches_its_twin() {
    let Some(g) = sweep() else { return };
    let opt = OptimalParams::default();
    let c = cycle::built_in("udds").unwrap();
    let steps = c.steps();
    let n_slots = candidate_slots(opt.ratios, opt.torques);
    let vehicles = table_designs();
    let (table, info, _) = device_table(&g, &vehicles, &steps, &opt, false);
    let mut mismatches = Vec::new();
    for (di, v) in vehicles.iter().enumerate() {
        let (twin, twin_info) = candidate_table(v, &steps, opt.ratios, opt.torques, false);
        let per_step = step_entries(n_slots) as usize;
        let base = di * steps.len() * per_step;
        for (i, (a, b)) in table[base..base + twin.len()].iter().zip(&twin).enumerate() {
            let (k, slot) = (i / per_step, i % per_step);
            if slot >= n_slots as usize {
                continue;
            }
            let same_admissible = (a[0] >= 0.0) == (b[0] >= 0.0);
            let close = |x: f32, y: f32, scale: f32| (x - y).abs() <= 2e-3 * y.abs().max(scale);
            if !same_admissible
                || (b[0] >= 0.0 && !(close(a[0], b[0], 1e-4) && close(a[1], b[1], 50.0)))
            {
                mismatches.push(format!(
                    "design {di} step {k} slot {slot}: gpu {a:?} twin {b:?}"
                ));
            }
        }
        for (k, t) in twin_info.iter().enumerate() {
            let gi = info[di * steps.len() + k];
            assert!(
                (gi[0] - t[0]).abs() <= 1e-2 * t[0].abs().max(1.0),
                "design {di} step {k}: unmet {} vs {}",
                gi[0],
                t[0]
            );
        }
    }
    let total = vehicles.len() * steps.len() * n_slots as usize;
    let shown: Vec<_> = mismatches.iter().take(20).cloned().collect();
    // Slots at a limit (battery power rating, an engine surplus the ISA just absorbs) may fall
    // either side in f32: allow 0.5 % of slots; the parity of the results is tested end to end.
    assert!(
        mismatches.len() * 200 <= total,
        "{} of {total} slots differ, e.g.:\n{}",
        mismatches.len(),
        shown.join("\n")
    );
}

/// The device's candidate fronts: its packed candidates are its admissible slots; its front
/// (staircase and candidates within the band) is exactly what the twin's `candidate_front`
/// makes of them, and its staircase holds, at every step, the least Hamiltonian of all of them
/// for λ ≤ 0; fronts are built at nearly every step, with staircases of nearly the same length
/// as the twin's of the f64 model.
#[test]
fn candidate_front_kernel_matches_its_twin() {
    let Some(g) = sweep() else { return };
    let opt = OptimalParams::default();
    let c = cycle::built_in("udds").unwrap();
    let steps = c.steps();
    let n_slots = candidate_slots(opt.ratios, opt.torques) as usize;
    let per_step = step_entries(n_slots as u32) as usize;
    let vehicles = table_designs();
    let (raw, _, _) = device_table(&g, &vehicles, &steps, &opt, false);
    let (table, info, march) = device_table(&g, &vehicles, &steps, &opt, true);
    // The kernel's march info is the twin's of the kernel's table.
    let gs: Vec<StepGpu> = StepGpu::cycle_steps(&steps);
    let n_slots_all = candidate_slots(opt.ratios, opt.torques) as usize;
    let want_march =
        hevx::kernels::candidate_table_twin::candidate_march_info(&gs, &table, &info, n_slots_all);
    assert_eq!(march, want_march, "march info");
    let (mut rows, mut same_len, mut built) = (0usize, 0usize, 0usize);
    let key = |a: &[f32; 2], b: &[f32; 2]| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1]));
    for (di, v) in vehicles.iter().enumerate() {
        let (_, twin_info) = candidate_table(v, &steps, opt.ratios, opt.torques, true);
        let guess = hevx::control::pmp::pmp_lambda_guess(v, v.battery.soc_initial) as f32;
        let q = v.battery.capacity_c as f32;
        let u = hevx::model::battery::battery_ocv(&v.battery, v.battery.soc_initial) as f32;
        for k in 0..steps.len() {
            rows += 1;
            let at = (di * steps.len() + k) * per_step;
            let gi = info[di * steps.len() + k];
            let (m, n) = (gi[1] as usize, gi[2] as usize);
            if gi[2] == twin_info[k][2] {
                same_len += 1;
            }
            let mut all: Vec<[f32; 2]> = raw[at..at + n_slots]
                .iter()
                .copied()
                .filter(|e| e[0] >= 0.0)
                .collect();
            let mut packed = table[at..at + m].to_vec();
            let cap = hevx::kernels::abi::FRONT_CAPACITY as usize;
            let mut want = vec![[0.0f32; 2]; cap];
            let kappa = hevx::kernels::candidate_table_twin::candidate_hull_kappa(
                &DesignGpu::from_vehicle(v),
            );
            let (w1, w2, w3) =
                hevx::kernels::candidate_table_twin::candidate_front(&packed, &mut want, kappa);
            let (_, near, n_hull) = hevx::kernels::abi::step_info_front(&gi);
            let (near, n_hull) = (near as usize, n_hull as usize);
            let room = &table[at + n_slots..at + n_slots + cap];
            let front = &room[..n];
            assert_eq!((n, near, n_hull), (w1, w2, w3), "design {di} step {k}");
            assert_eq!(front, &want[..w1], "design {di} step {k}");
            assert_eq!(
                &room[n..n + n_hull],
                &want[w1..w1 + w3],
                "design {di} step {k}"
            );
            assert_eq!(
                &room[cap - near..],
                &want[cap - w2..],
                "design {di} step {k}"
            );
            all.sort_by(key);
            packed.sort_by(key);
            assert_eq!(packed, all, "design {di} step {k}");
            if n == 0 {
                continue;
            }
            built += 1;
            // H with dSOC/dt = −P/(U·Q), falling with P as the front needs.
            for lambda in [guess, 0.5 * guess, 0.0] {
                let h = |e: &[f32; 2]| e[0] - lambda * e[1] / (u * q);
                let least = |xs: &[[f32; 2]]| xs.iter().map(h).fold(f32::INFINITY, f32::min);
                assert_eq!(least(front), least(&all), "design {di} step {k} λ {lambda}");
            }
        }
    }
    assert!(
        built * 100 >= rows * 95,
        "fronts built at {built} of {rows} steps"
    );
    // Candidates a few f32 ulps apart in power may fall either side of the staircase.
    assert!(
        same_len * 10 >= rows * 9,
        "{same_len} of {rows} fronts of the same length"
    );
}

/// With a hull area the kernel writes each row's hull again there, as the twin lays it out
/// from the table's regions (what `GpuSweep::march_table` uploads), and leaves the regions as
/// they are without one.
#[test]
fn candidate_hull_area_kernel_matches_its_twin() {
    let Some(g) = sweep() else { return };
    let opt = OptimalParams::default();
    let n_slots = candidate_slots(opt.ratios, opt.torques) as usize;
    let vehicles = table_designs();
    for name in ["udds", "us06"] {
        let steps = cycle::built_in(name).unwrap().steps();
        let (plain, plain_info, _) = device_table(&g, &vehicles, &steps, &opt, true);
        let (table, info, _) = device_table_with(&g, &vehicles, &steps, &opt, true, true);
        let regions = plain.len();
        assert_eq!(&table[..regions], &plain[..], "{name}: regions");
        assert_eq!(info, plain_info, "{name}: step info");
        let want = hevx::kernels::candidate_table_twin::candidate_hull_area(&plain, &info, n_slots);
        assert_eq!(&table[regions..], &want[..], "{name}: hull area");
        // Hulls that fit are copied (all but a few); the longest are left to their regions.
        let hulls = info
            .iter()
            .map(|i| hevx::kernels::abi::step_info_front(i).2)
            .filter(|&h| h > 0);
        let (fit, long): (Vec<u32>, Vec<u32>) = hulls.partition(|&h| h <= HULL_SLOT);
        assert!(
            fit.len() > 50 * long.len(),
            "{name}: {} fit, {} longer",
            fit.len(),
            long.len()
        );
        assert!(
            want.iter().filter(|e| e[1] != 0.0 || e[0] != 0.0).count()
                >= fit.iter().sum::<u32>() as usize * 9 / 10,
            "{name}: the hull area holds the hulls"
        );
    }
}

/// The device's marches equal the f32 twin's on the same table, probe by probe.
#[test]
fn pmp_sweep_kernel_matches_its_twin() {
    let Some(g) = sweep() else { return };
    march_matches_the_twin(&g);
}

/// The same with the march kernel's workgroup narrower than the adapter's subgroup (half of
/// it) and wider (twice: several subgroups a workgroup, or one wider subgroup): the lanes are
/// the subgroup's invocations of the workgroup, not the subgroup's width (counting the width
/// skipped entries, which this test caught), and every probe is marched however the compiler
/// splits a workgroup into subgroups.
#[test]
fn pmp_sweep_kernel_matches_its_twin_in_workgroups_narrower_and_wider_than_a_subgroup() {
    let Some(ctx) = hevx::gpu::test_context() else {
        return;
    };
    let widest = hevx::eval::gpu::march_workgroup(&ctx);
    for wg in [(widest / 2).max(1), widest * 2] {
        let g = GpuSweep::with_march_workgroup(ctx.clone(), wg).expect("pipelines build");
        march_matches_the_twin(&g);
    }
}

fn march_matches_the_twin(g: &GpuSweep) {
    let opt = OptimalParams::default();
    let designs = hevx::eval::cpu::random_designs(4, 9, &Default::default());
    let c = cycle::built_in("udds").unwrap();
    let steps = c.steps();
    let n_slots = candidate_slots(opt.ratios, opt.torques);
    let vehicles: Vec<Vehicle> = designs.iter().map(Design::vehicle).collect();
    let gd: Vec<DesignGpu> = vehicles.iter().map(DesignGpu::from_vehicle).collect();
    let gs: Vec<StepGpu> = StepGpu::cycle_steps(&steps);
    let (mut table, mut info) = (Vec::new(), Vec::new());
    for v in &vehicles {
        let (t, i) = candidate_table(v, &steps, opt.ratios, opt.torques, true);
        table.extend(t);
        info.extend(i);
    }
    let mut probes = Vec::new();
    for (i, v) in vehicles.iter().enumerate() {
        let l = hevx::control::pmp::pmp_lambda_guess(v, 0.7) as f32;
        // Plain probes, and tie-phase ones breaking ties either way in bands that search the
        // staircase with the candidates near it, or every candidate.
        for (f, tie_soc, band) in [
            (0.85f32, 0.7, 1e-9),
            (0.9, 0.7, 1e-9),
            (0.95, 0.7, 1e-9),
            (1.0, 0.7, 1e-9),
            (0.95, 0.65, 1e-7),
            (0.95, 0.75, 1e-7),
            (0.95, 0.65, 2e-6),
        ] {
            probes.push(hevx::kernels::abi::ProbeGpu {
                design: i as u32,
                lambda0: l * f,
                tie_soc,
                tie_band_kg_s: band,
                costate: hevx::kernels::abi::COSTATE_SOC_DEPENDENT,
            });
        }
    }
    // The same probes with the constant co-state of `ecms`.
    let constant: Vec<_> = probes
        .iter()
        .map(|p| hevx::kernels::abi::ProbeGpu {
            costate: hevx::kernels::abi::COSTATE_CONSTANT,
            ..*p
        })
        .collect();
    probes.extend(constant);
    let got = g
        .march_table(&gd, &gs, &table, &info, &probes, &opt)
        .unwrap();
    let params = SweepParamsGpu {
        n_designs: gd.len() as u32,
        n_probes: probes.len() as u32,
        ..SweepParamsGpu::for_cycle(steps.len(), &opt, g.loop_budget())
    };
    let lanes = g.lanes().0;
    let march = hevx::kernels::candidate_table_twin::candidate_march_info(
        &gs,
        &table,
        &info,
        n_slots as usize,
    );
    let want =
        hevx::kernels::pmp_sweep_twin::pmp_sweep(&params, lanes, &gd, &table, &march, &probes);
    for (i, (a, b)) in got.iter().zip(&want).enumerate() {
        assert_eq!(a.stuck_step, b.stuck_step, "probe {i}: {a:?} vs {b:?}");
        assert!(
            (a.fuel_kg / b.fuel_kg - 1.0).abs() < 2e-3,
            "probe {i}: {a:?} vs {b:?}"
        );
        assert!((a.soc - b.soc).abs() < 2e-3, "probe {i}: {a:?} vs {b:?}");
    }
}

/// Parity with the CPU reference (seeded): 1000 random sizings on UDDS, HWFET and NYCC under
/// charge-sustaining PMP. Relative fuel difference ≤ 0.5 % for ≥ 99 % of the designs both call
/// feasible and ≤ 2 % for all, the same feasibility verdicts, and the GPU's final SOC within the
/// tolerance. On failure every pair is written to `target/gpu-parity-differences.csv`.
#[test]
fn gpu_matches_the_cpu_reference_on_1000_designs() {
    let Some(g) = sweep() else { return };
    let opt = OptimalParams::default();
    let n: usize = std::env::var("HEVX_PARITY_DESIGNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let designs = hevx::eval::cpu::random_designs(n, 2026, &Default::default());
    let cycles: Vec<_> = ["udds", "hwfet", "nycc"]
        .iter()
        .map(|c| cycle::built_in(c).unwrap())
        .collect();
    let gpu = g.evaluate(&designs, &cycles, &opt).unwrap();
    let cpu =
        hevx::eval::cpu::evaluate_designs(&designs, &cycles, ControllerKind::Pmp, &opt).unwrap();
    let r = hevx::analysis::validate::compare(&gpu, &cpu, opt.soc_tolerance);
    let ok = r.within_half_pct >= 0.99
        && r.within_two_pct >= 1.0
        && r.feasibility_disagreements == 0
        && r.gpu_soc_out_of_tolerance == 0;
    if !ok {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("target/gpu-parity-differences.csv");
        hevx::analysis::validate::write_pairs(&path, &gpu, &cpu).unwrap();
        panic!(
            "parity failed on {}: {r:?}; all pairs written to {}",
            g.adapter(),
            path.display()
        );
    }
    println!("{n} designs × 3 cycles on {}: {r:?}", g.adapter());
}

/// The pool's buffers and textures, kept from one cycle to the next, give the same records as
/// fresh ones: UDDS, then HWFET in the buffers UDDS left (no new ones: HWFET's tables are
/// smaller), then UDDS again, equal the same cycles on a sweep of their own each.
#[test]
fn kept_pool_buffers_give_what_fresh_ones_give() {
    let Some(g) = sweep() else { return };
    let opt = OptimalParams::default();
    let designs = hevx::eval::cpu::random_designs(5, 17, &Default::default());
    let udds = vec![cycle::built_in("udds").unwrap()];
    let hwfet = vec![cycle::built_in("hwfet").unwrap()];
    let before = g.stats();
    let first = g.evaluate(&designs, &udds, &opt).unwrap();
    let on_kept = g.evaluate(&designs, &hwfet, &opt).unwrap();
    let again = g.evaluate(&designs, &udds, &opt).unwrap();
    assert_eq!(
        g.stats().since(&before).pool_allocations,
        1,
        "the pool made for UDDS is kept for HWFET and UDDS again"
    );
    let fresh = |cycles: &[cycle::Cycle]| {
        let f = sweep().expect("an adapter");
        let r = f.evaluate(&designs, cycles, &opt).unwrap();
        assert_eq!(f.stats().pool_allocations, 1);
        r
    };
    assert_eq!(on_kept, fresh(&hwfet));
    assert_eq!(first, again);
    assert_eq!(again, fresh(&udds));
}

/// Cycles in turn whose pools need more of different things (3 designs of UDDS's 1369 steps:
/// more table texels; 5 of HWFET's 765: more designs) remake the pool once for both, not at
/// every turn, and give the records fresh pools give.
#[test]
fn cycles_in_turn_stop_remaking_the_pool() {
    let Some(g) = sweep() else { return };
    let opt = OptimalParams::default();
    let designs = hevx::eval::cpu::random_designs(5, 23, &Default::default());
    let udds = vec![cycle::built_in("udds").unwrap()];
    let hwfet = vec![cycle::built_in("hwfet").unwrap()];
    let before = g.stats();
    let mut got = Vec::new();
    for _ in 0..2 {
        got.push(g.evaluate(&designs[..3], &udds, &opt).unwrap());
        got.push(g.evaluate(&designs, &hwfet, &opt).unwrap());
    }
    assert_eq!(
        g.stats().since(&before).pool_allocations,
        2,
        "UDDS's pool, then one that holds HWFET's too"
    );
    let fresh_udds = sweep()
        .unwrap()
        .evaluate(&designs[..3], &udds, &opt)
        .unwrap();
    let fresh_hwfet = sweep().unwrap().evaluate(&designs, &hwfet, &opt).unwrap();
    assert_eq!(got[0], fresh_udds);
    assert_eq!(got[2], fresh_udds);
    assert_eq!(got[1], fresh_hwfet);
    assert_eq!(got[3], fresh_hwfet);
}

/// A march cut into segments of llvmpipe's old loop budget, dispatch after dispatch (as on
/// Mesa 22.3's lavapipe, whose loops end after 65 535 iterations), gives the same records as
/// one that marches each cycle in one dispatch where loops run out (Mesa 25.0's lavapipe, a
/// GPU); where loops end early both are segmented.
#[test]
fn a_segmented_march_equals_a_whole_one() {
    let Some(g) = sweep() else { return };
    let opt = OptimalParams::default();
    let designs = hevx::eval::cpu::random_designs(6, 11, &Default::default());
    let cycles = vec![cycle::built_in("udds").unwrap()];
    let whole = g.evaluate(&designs, &cycles, &opt).unwrap();
    let whole_dispatches = g.stats().march_dispatches;
    let s = sweep().unwrap().with_segmented_march();
    let segmented = s.evaluate(&designs, &cycles, &opt).unwrap();
    assert_eq!(whole, segmented);
    let rounds = s.stats().rounds;
    assert!(
        s.stats().march_dispatches >= 2 * rounds,
        "a segment and one more a round on UDDS: {} dispatches in {rounds} rounds",
        s.stats().march_dispatches
    );
    if !g.loops_end_early() {
        assert_eq!(whole_dispatches, g.stats().rounds);
    }
}

/// More designs than fit one batch give the same records as the same designs in batches of one
/// size and another.
#[test]
fn chunked_sweep_equals_one_batch() {
    let Some(mut g) = sweep() else { return };
    let opt = OptimalParams::default();
    let designs = hevx::eval::cpu::random_designs(7, 3, &Default::default());
    let cycles = vec![cycle::built_in("nycc").unwrap()];
    let whole = g.evaluate(&designs, &cycles, &opt).unwrap();
    g.max_batch = 3;
    assert!(
        g.batch_size(
            cycles[0].steps().len(),
            candidate_slots(opt.ratios, opt.torques)
        ) == 3
    );
    let chunked = g.evaluate(&designs, &cycles, &opt).unwrap();
    assert_eq!(whole, chunked);
    assert_eq!(
        whole.iter().map(|r| r.design_id).collect::<Vec<_>>(),
        (0..7).collect::<Vec<_>>()
    );
}
