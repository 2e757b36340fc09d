//! Two versions of the `candidate_table` kernel timed against each other in one process, on
//! the adapter `WGPU_ADAPTER_NAME` / `WGPU_BACKEND` choose: each dispatch tabulates a pool of
//! random designs on a cycle's distinct steps (with fronts and hull area, as a sweep does),
//! and the two kernels take turns dispatch by dispatch, so that the machine's drift falls on
//! both alike (on this 2-core VM the ratio of two runs of one kernel stays within ~1 % at 16
//! rounds where `scripts/kernel-ab.sh` needs several whole benches). Prints each kernel's
//! median seconds a dispatch, the median of B/A over the rounds, and how many entries of
//! their tables (each kernel writes its own) and step infos differ. Kernel folders are laid out as `shaders/` (copy it, edit the copy).
//! Measures; asserts nothing.
//!
//! `cargo run --release --example table_ab -- A B [rounds=8] [designs=16] [cycle=udds]`

use hevx::backend::TABLE_BINDINGS;
use hevx::control::OptimalParams;
use hevx::gpu::kernel::{
    output_buffer, read_buffer, storage_buffer, uniform_buffer, workgroups_for, ComputeKernel,
    TexelTable,
};
use hevx::layout::{
    candidate_slots, kernel_source_in, step_entries, DesignGpu, StepGpu, SweepParamsGpu, HULL_SLOT,
    MARCH_INFO_WORDS,
};
use hevx::model::Vehicle;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: table_ab A B [rounds=8] [designs=16] [cycle=udds]");
        std::process::exit(2);
    }
    let rounds: usize = args.get(3).map_or(8, |s| s.parse().expect("rounds"));
    let n_designs: usize = args.get(4).map_or(16, |s| s.parse().expect("designs"));
    let cycle_name = args.get(5).map_or("udds", |s| s.as_str());
    let ctx = hevx::gpu::test_context().expect("an adapter");
    let opt = OptimalParams::default();
    let steps = hevx::cycle::resolve(cycle_name).expect("a cycle").steps();
    let (gs, table_steps) = StepGpu::table_order(&steps);
    let designs = hevx::evaluate::random_designs(n_designs, 1, &Default::default());
    let gd: Vec<DesignGpu> = designs
        .iter()
        .map(|d| DesignGpu::from_vehicle(&Vehicle::new(d)))
        .collect();
    let n_slots = candidate_slots(opt.ratios, opt.torques);
    let n = gd.len() * gs.len();
    let regions = n * step_entries(n_slots) as usize;
    let entries = regions + n * HULL_SLOT as usize;
    let wg = workgroups_for(&ctx, (gd.len() * table_steps) as u32, 64).unwrap();
    let params = SweepParamsGpu {
        n_steps: gs.len() as u32,
        n_ratios: opt.ratios,
        n_torques: opt.torques,
        n_slots,
        n_designs: gd.len() as u32,
        row_stride: wg[0] * 64,
        step_end: gs.len() as u32,
        front_capacity: hevx::layout::FRONT_CAPACITY,
        build_front: 1,
        hull_base: regions as u32,
        table_steps: table_steps as u32,
        ..bytemuck::Zeroable::zeroed()
    };
    let pb = uniform_buffer(&ctx, "p", &params);
    let db = storage_buffer(&ctx, "d", &gd);
    let sb = storage_buffer(&ctx, "s", &gs);
    let march_texels = (n * MARCH_INFO_WORDS / 4) as u64;
    // Each kernel writes tables of its own, so that what one leaves unwritten shows.
    let outputs_of = |_| {
        let tt = TexelTable::new(&ctx, "t", wgpu::TextureFormat::Rg32Float, entries as u64);
        let mt = TexelTable::new(&ctx, "m", wgpu::TextureFormat::Rgba32Float, march_texels);
        (
            tt.unwrap(),
            output_buffer(&ctx, "i", n as u64 * 16),
            mt.unwrap(),
        )
    };
    let targets: Vec<_> = (0..2).map(outputs_of).collect();
    let kernels: Vec<ComputeKernel> = args[1..3]
        .iter()
        .map(|dir| {
            let wgsl = kernel_source_in(dir, "candidate_table");
            ComputeKernel::new(&ctx, "candidate_table", &wgsl, "main", TABLE_BINDINGS).unwrap()
        })
        .collect();
    let mut times = [Vec::new(), Vec::new()];
    let mut outputs = [None, None];
    for round in 0..=rounds {
        for (i, k) in kernels.iter().enumerate() {
            let (tt, ib, mt) = &targets[i];
            let bound = [
                (&pb).into(),
                (&db).into(),
                (&sb).into(),
                tt.into(),
                ib.into(),
                mt.into(),
            ];
            let t0 = std::time::Instant::now();
            k.dispatch_repeated_bound(&ctx, &bound, wg, 1).unwrap();
            let info: Vec<[f32; 4]> = read_buffer(&ctx, ib, n).unwrap();
            let dt = t0.elapsed().as_secs_f64();
            // The first round compiles and warms up, untimed.
            if round > 0 {
                times[i].push(dt);
            } else {
                let t: Vec<[f32; 2]> = tt.read(&ctx, entries as u64).unwrap();
                outputs[i] = Some((t, info));
            }
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (a, b) = (median(&mut times[0].clone()), median(&mut times[1].clone()));
    let ratios: Vec<f64> = times[0].iter().zip(&times[1]).map(|(x, y)| y / x).collect();
    let mut r = ratios.clone();
    println!(
        "{} designs x {table_steps} steps of {cycle_name}: A {a:.4} s, B {b:.4} s a dispatch (medians of {rounds}); B/A in turn: median {:.4}, min {:.4}, max {:.4}",
        gd.len(),
        median(&mut r),
        ratios.iter().copied().fold(f64::INFINITY, f64::min),
        ratios.iter().copied().fold(0.0, f64::max)
    );
    let (ta, ia) = outputs[0].take().unwrap();
    let (tb, ib) = outputs[1].take().unwrap();
    let same_table = ta.iter().zip(&tb).filter(|(x, y)| x != y).count();
    let same_info = ia.iter().zip(&ib).filter(|(x, y)| x != y).count();
    println!(
        "entries differing: {same_table} of {}; step infos differing: {same_info} of {}",
        ta.len(),
        ia.len()
    );
}
