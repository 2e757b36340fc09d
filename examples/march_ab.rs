//! Two versions of the `pmp_sweep` kernel timed against each other in one process, on the
//! adapter `WGPU_ADAPTER_NAME` / `WGPU_BACKEND` choose: random designs' candidate tables (the
//! CPU twin's, with hull area, as `GpuSweep::march_table` lays them out) are uploaded once,
//! and each round marches the same probes over the whole cycle with each kernel in turn —
//! three probes a design about the energy-equivalent guess, and one in the tie band 10⁻⁷ kg/s
//! — so that the machine's drift falls on both alike. Prints each kernel's median seconds a
//! round, the median of B/A over the rounds, and how many final states differ. Kernel folders
//! are laid out as `shaders/` (copy it, edit the copy). Measures; asserts nothing.
//!
//! `cargo run --release --example march_ab -- A B [rounds=8] [designs=16] [cycle=udds]`

use hevx::backend::GpuSweep;
use hevx::control::pmp::pmp_lambda_guess;
use hevx::control::OptimalParams;
use hevx::cpu::candidate_table::{candidate_hull_area, candidate_march_info, candidate_table};
use hevx::gpu::kernel::{storage_buffer, TexelTable};
use hevx::layout::{
    candidate_slots, kernel_source_in, DesignGpu, ProbeGpu, ProbeStateGpu, StepGpu,
};
use hevx::model::Vehicle;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: march_ab A B [rounds=8] [designs=16] [cycle=udds]");
        std::process::exit(2);
    }
    let rounds: usize = args.get(3).map_or(8, |s| s.parse().expect("rounds"));
    let n_designs: usize = args.get(4).map_or(16, |s| s.parse().expect("designs"));
    let cycle_name = args.get(5).map_or("udds", |s| s.as_str());
    let ctx = hevx::gpu::test_context().expect("an adapter");
    let opt = OptimalParams::default();
    let steps = hevx::cycle::resolve(cycle_name).expect("a cycle").steps();
    let n_steps = steps.len();
    let gs = StepGpu::cycle_steps(&steps);
    let n_slots = candidate_slots(opt.ratios, opt.torques);
    let vehicles: Vec<Vehicle> = hevx::evaluate::random_designs(n_designs, 1, &Default::default())
        .iter()
        .map(Vehicle::new)
        .collect();
    let gd: Vec<DesignGpu> = vehicles.iter().map(DesignGpu::from_vehicle).collect();
    let (mut table, mut info) = (Vec::new(), Vec::new());
    for v in &vehicles {
        let (t, i) = candidate_table(v, &steps, opt.ratios, opt.torques, true);
        table.extend(t);
        info.extend(i);
    }
    let march = candidate_march_info(&gs, &table, &info, n_slots as usize);
    let hull_base = table.len() as u32;
    let hulls = candidate_hull_area(&table, &info, n_slots as usize);
    table.extend(hulls);
    let mut probes = Vec::new();
    for (di, v) in vehicles.iter().enumerate() {
        let guess = pmp_lambda_guess(v, v.battery.soc_initial) as f32;
        let soc0 = v.battery.soc_initial as f32;
        for (f, band) in [(0.96, 1e-9), (1.0, 1e-9), (1.04, 1e-9), (1.0, 1e-7)] {
            probes.push(ProbeGpu {
                design: di as u32,
                lambda0: guess * f,
                tie_soc: soc0,
                tie_band_kg_s: band,
            });
        }
    }
    let mut front = vec![0u32; n_steps];
    for p in &probes {
        let rows = &info[p.design as usize * n_steps..][..n_steps];
        for (f, x) in front.iter_mut().zip(rows) {
            *f = (*f).max(x[2] as u32);
        }
    }
    let start: Vec<ProbeStateGpu> = probes
        .iter()
        .map(|p| ProbeStateGpu::start(gd[p.design as usize].bat_soc_initial, p.lambda0))
        .collect();
    let d = storage_buffer(&ctx, "designs", &gd);
    let rg = wgpu::TextureFormat::Rg32Float;
    let t = TexelTable::upload(&ctx, "table", rg, &table).unwrap();
    let rgba = wgpu::TextureFormat::Rgba32Float;
    let m = TexelTable::upload(&ctx, "march info", rgba, &march).unwrap();
    let sweeps: Vec<GpuSweep> = args[1..3]
        .iter()
        .map(|dir| {
            GpuSweep::with_march_source(ctx.clone(), &kernel_source_in(dir, "pmp_sweep")).unwrap()
        })
        .collect();
    let mut times = [Vec::new(), Vec::new()];
    let mut states = [Vec::new(), Vec::new()];
    for round in 0..=rounds {
        for (i, g) in sweeps.iter().enumerate() {
            let t0 = std::time::Instant::now();
            let (s, _) = g
                .run_probes(
                    &d, &t, &m, &probes, &start, &front, &opt, n_slots, hull_base,
                )
                .unwrap();
            let dt = t0.elapsed().as_secs_f64();
            // The first round compiles and warms up, untimed.
            if round > 0 {
                times[i].push(dt);
            } else {
                states[i] = s;
            }
        }
    }
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let ratios: Vec<f64> = times[0].iter().zip(&times[1]).map(|(x, y)| y / x).collect();
    println!(
        "{} probes of {} designs on {cycle_name}: A {:.4} s, B {:.4} s a round (medians of {rounds}); B/A in turn: median {:.4}, min {:.4}, max {:.4}",
        probes.len(),
        gd.len(),
        median(&times[0]),
        median(&times[1]),
        median(&ratios),
        ratios.iter().copied().fold(f64::INFINITY, f64::min),
        ratios.iter().copied().fold(0.0, f64::max)
    );
    let differ = states[0]
        .iter()
        .zip(&states[1])
        .filter(|(a, b)| a != b)
        .count();
    println!("final states differing: {differ} of {}", probes.len());
}
