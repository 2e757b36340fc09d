//! Two versions of one kernel timed against each other in one process, on the adapter
//! `WGPU_ADAPTER_NAME` / `WGPU_BACKEND` choose, dispatch by dispatch in turn, so that the
//! machine's drift falls on both alike (on this 2-core VM two runs of one kernel stay within
//! ~1–3 % of each other at 16–24 rounds, where `scripts/kernel-ab.sh` needs several whole
//! benches for 5 %). Kernel folders A and B are laid out as `shaders/` (copy it, edit the copy).
//!
//! - `table`: the `candidate_table` kernel over a pool of random designs on a cycle's distinct
//!   steps, with fronts and hull area as a sweep builds them, each kernel writing tables of its
//!   own (so that what one leaves unwritten shows); each folder's kernel at the workgroup size
//!   it declares, all designs in one dispatch, or with `PER_DESIGN=1` one dispatch a design in
//!   one submission (as a sweep tabulates the designs entering its pool; `PER_DESIGN_B=1` for
//!   B alone, which times the dispatches' own cost: 1.02 on lavapipe, 16 or 4 designs).
//! - `march`: the `pmp_sweep` kernel over the twin's tables of random designs (with hull area,
//!   uploaded once, as `GpuSweep::march_table` lays them out): four probes a design, at 0.96,
//!   1 and 1.04 times the energy-equivalent guess and at the guess in the tie band 10⁻⁷ kg/s,
//!   marched over the whole cycle.
//!
//! Prints each kernel's median seconds a round, the median (min, max) of B/A over the rounds,
//! and how many outputs differ. The first round compiles and warms up, untimed. Measures;
//! asserts nothing.
//!
//! `cargo run --release --example kernel_ab -- table|march A B [rounds=8] [designs=16] [cycle=udds]`

use hevx::control::pmp::pmp_lambda_guess;
use hevx::control::OptimalParams;
use hevx::eval::gpu::GpuSweep;
use hevx::gpu::kernel::{
    output_buffer, read_buffer, storage_buffer, uniform_buffer, workgroups_for, Bound,
    ComputeKernel, TexelTable,
};
use hevx::gpu::GpuContext;
use hevx::kernels::abi::{
    candidate_slots, step_entries, DesignGpu, ProbeGpu, StepGpu, SweepParamsGpu, HULL_SLOT,
    MARCH_INFO_WORDS,
};
use hevx::kernels::candidate_table_twin::candidate_table;
use hevx::kernels::kernel_source_in;
use hevx::model::Vehicle;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: kernel_ab table|march A B [rounds=8] [designs=16] [cycle=udds]";
    if args.len() < 4 || !["table", "march"].contains(&args[1].as_str()) {
        eprintln!("{usage}");
        std::process::exit(2);
    }
    let dirs = [args[2].as_str(), args[3].as_str()];
    let rounds: usize = args
        .get(4)
        .map_or(8, |s| s.parse().expect("rounds: a count"));
    let n_designs: usize = args
        .get(5)
        .map_or(16, |s| s.parse().expect("designs: a count"));
    let cycle_name = args.get(6).map_or("udds", |s| s.as_str());
    let ctx = hevx::gpu::test_context().expect("an adapter");
    let steps = hevx::cycle::resolve(cycle_name).expect("a cycle").steps();
    let vehicles: Vec<Vehicle> = hevx::eval::cpu::random_designs(n_designs, 1, &Default::default())
        .iter()
        .map(hevx::design::Design::vehicle)
        .collect();
    let ab = Ab {
        ctx: &ctx,
        dirs,
        rounds,
        vehicles: &vehicles,
        steps: &steps,
        what: format!("{n_designs} designs on {cycle_name}"),
    };
    if args[1] == "table" {
        table(&ab);
    } else {
        march(&ab);
    }
}

/// What both comparisons take: the device, the kernel folders A and B, the timed rounds, the
/// designs and the cycle's steps, and how to name them.
struct Ab<'a> {
    ctx: &'a GpuContext,
    dirs: [&'a str; 2],
    rounds: usize,
    vehicles: &'a [Vehicle],
    steps: &'a [hevx::cycle::Step],
    what: String,
}

/// Runs `run(0)` and `run(1)` (kernel A and B) in turn for `rounds` timed rounds after one
/// untimed: the seconds of each timed run, and the outputs of the untimed round.
fn in_turn<T>(rounds: usize, mut run: impl FnMut(usize) -> T) -> ([Vec<f64>; 2], [T; 2]) {
    let first = [run(0), run(1)];
    let mut times = [Vec::new(), Vec::new()];
    for _ in 0..rounds {
        for (i, t) in times.iter_mut().enumerate() {
            let t0 = std::time::Instant::now();
            run(i);
            t.push(t0.elapsed().as_secs_f64());
        }
    }
    (times, first)
}

/// The x extent of the `@workgroup_size` a kernel's source declares.
fn workgroup_size(src: &str) -> u32 {
    let at = src.find("@workgroup_size(").expect("a compute entry point") + 16;
    let digits: String = src[at..].chars().take_while(char::is_ascii_digit).collect();
    digits.parse().expect("a workgroup size")
}

fn report(what: &str, unit: &str, times: &[Vec<f64>; 2]) {
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let ratios: Vec<f64> = times[0].iter().zip(&times[1]).map(|(a, b)| b / a).collect();
    println!(
        "{what}: A {:.4} s, B {:.4} s {unit} (medians of {}); B/A in turn: median {:.4}, min {:.4}, max {:.4}",
        median(&times[0]),
        median(&times[1]),
        ratios.len(),
        median(&ratios),
        ratios.iter().copied().fold(f64::INFINITY, f64::min),
        ratios.iter().copied().fold(0.0, f64::max)
    );
}

fn table(ab: &Ab) {
    let (ctx, dirs, rounds, vehicles, steps) = (ab.ctx, ab.dirs, ab.rounds, ab.vehicles, ab.steps);
    let opt = OptimalParams::default();
    let (gs, table_steps) = StepGpu::table_order(steps);
    let gd: Vec<DesignGpu> = vehicles.iter().map(DesignGpu::from_vehicle).collect();
    let n_slots = candidate_slots(opt.ratios, opt.torques);
    let n = gd.len() * gs.len();
    let regions = n * step_entries(n_slots) as usize;
    let entries = regions + n * HULL_SLOT as usize;
    // Each folder's workgroup size, as its kernel declares it; with PER_DESIGN, one dispatch a
    // design in one submission, as a sweep tabulates the designs entering its pool.
    let per_design = std::env::var("PER_DESIGN").is_ok();
    let per_design_b = std::env::var("PER_DESIGN_B").is_ok();
    let sources: Vec<String> = dirs
        .iter()
        .map(|dir| kernel_source_in(dir, "candidate_table"))
        .collect();
    let plans: Vec<([u32; 3], Vec<wgpu::Buffer>)> = sources
        .iter()
        .enumerate()
        .map(|(i, src)| {
            let size = workgroup_size(src);
            let (designs, begins) = if per_design || (i == 1 && per_design_b) {
                (1, (0..gd.len() as u32).collect())
            } else {
                (gd.len() as u32, vec![0])
            };
            let wg = workgroups_for(ctx, designs * table_steps as u32, size).unwrap();
            let params = begins
                .into_iter()
                .map(|b| {
                    let p = SweepParamsGpu {
                        n_designs: designs,
                        design_begin: b,
                        row_stride: wg[0] * size,
                        hull_base: regions as u32,
                        table_steps: table_steps as u32,
                        ..SweepParamsGpu::for_cycle(gs.len(), &opt, 0)
                    };
                    uniform_buffer(ctx, "p", &p)
                })
                .collect();
            (wg, params)
        })
        .collect();
    let db = storage_buffer(ctx, "d", &gd);
    let sb = storage_buffer(ctx, "s", &gs);
    let march_texels = (n * MARCH_INFO_WORDS / 4) as u64;
    let targets: Vec<_> = (0..2)
        .map(|_| {
            let tt = TexelTable::new(ctx, "t", wgpu::TextureFormat::Rg32Float, entries as u64);
            let mt = TexelTable::new(ctx, "m", wgpu::TextureFormat::Rgba32Float, march_texels);
            (
                tt.unwrap(),
                output_buffer(ctx, "i", n as u64 * 16),
                mt.unwrap(),
            )
        })
        .collect();
    let kernels: Vec<ComputeKernel> = sources
        .iter()
        .map(|wgsl| {
            ComputeKernel::reflected(ctx, "candidate_table", wgsl, "main", &[])
                .unwrap()
                .0
        })
        .collect();
    let (times, [a, b]) = in_turn(rounds, |i| {
        let (tt, ib, mt) = &targets[i];
        let (wg, params) = &plans[i];
        let sets: Vec<Vec<Bound>> = params
            .iter()
            .map(|pb| {
                vec![
                    pb.into(),
                    (&db).into(),
                    (&sb).into(),
                    tt.into(),
                    ib.into(),
                    mt.into(),
                ]
            })
            .collect();
        kernels[i].dispatch_sequence_bound(ctx, &sets, *wg).unwrap();
        read_buffer::<[f32; 4]>(ctx, ib, n).unwrap()
    });
    let what = format!(
        "{}, {table_steps} distinct steps{}",
        ab.what,
        if per_design {
            ", a dispatch a design"
        } else {
            ""
        }
    );
    report(&what, "a dispatch", &times);
    let read = |i: usize| -> Vec<[f32; 2]> { targets[i].0.read(ctx, entries as u64).unwrap() };
    let (ta, tb) = (read(0), read(1));
    println!(
        "entries differing: {} of {}; step infos differing: {} of {}",
        ta.iter().zip(&tb).filter(|(x, y)| x != y).count(),
        ta.len(),
        a.iter().zip(&b).filter(|(x, y)| x != y).count(),
        a.len()
    );
}

fn march(ab: &Ab) {
    let (ctx, dirs, rounds, vehicles, steps) = (ab.ctx, ab.dirs, ab.rounds, ab.vehicles, ab.steps);
    let opt = OptimalParams::default();
    let gs = StepGpu::cycle_steps(steps);
    let gd: Vec<DesignGpu> = vehicles.iter().map(DesignGpu::from_vehicle).collect();
    let (mut table, mut info) = (Vec::new(), Vec::new());
    for v in vehicles {
        let (t, i) = candidate_table(v, steps, opt.ratios, opt.torques, true);
        table.extend(t);
        info.extend(i);
    }
    let mut probes = Vec::new();
    for (di, v) in vehicles.iter().enumerate() {
        let guess = pmp_lambda_guess(v, v.battery.soc_initial) as f32;
        for (f, band) in [(0.96, 1e-9), (1.0, 1e-9), (1.04, 1e-9), (1.0, 1e-7)] {
            probes.push(ProbeGpu {
                design: di as u32,
                lambda0: guess * f,
                tie_soc: v.battery.soc_initial as f32,
                tie_band_kg_s: band,
                costate: hevx::kernels::abi::COSTATE_SOC_DEPENDENT,
            });
        }
    }
    let sweeps: Vec<GpuSweep> = dirs
        .iter()
        .map(|dir| {
            let wgsl = kernel_source_in(dir, "pmp_sweep");
            GpuSweep::with_march_source(ctx.clone(), &wgsl).unwrap()
        })
        .collect();
    // Uploaded once, as `GpuSweep::march_table` lays it out; each kernel marches over it.
    let up = sweeps[0]
        .upload_table(&gd, &gs, &table, &info, &opt)
        .unwrap();
    let (times, [a, b]) = in_turn(rounds, |i| {
        sweeps[i].march_uploaded(&up, &probes, &opt).unwrap().0
    });
    report(
        &format!("{}, {} probes", ab.what, probes.len()),
        "a round",
        &times,
    );
    println!(
        "final states differing: {} of {}",
        a.iter().zip(&b).filter(|(x, y)| x != y).count(),
        a.len()
    );
}
