//! Where the co-state shooting's marches go, on the CPU twin of the GPU sweep (the kernel's
//! table and march, f32): every design of a set shot as the GPU sweep shoots it, with each
//! probe marched by `pmp_sweep`. Prints the probes by class (plain, the wide tie bands 1e-7 and
//! 1e-6, the narrow ones), the steps they visited and the search rounds they took by what the
//! steps searched (every admissible candidate, the staircase, the staircase and the band, the
//! hull), why steps searched every candidate, and the designs that converged. With `DESIGNS=1`
//! a line a design: its sizing, guess, root, f at the guess, probes in and after the plain
//! phase, and the jump of f across the final bracket. With `TRACE=1` a line a probe. What
//! `SLOPE_DOWN` and `TIE_MAX_JUMP` (src/control/shooting.rs) were measured with; asserts
//! nothing.
//!
//! `cargo run --release --example march_stats -- [designs=16 | sweep.toml] [seed=1] [cycle=udds]`

use hevx::control::pmp::{pmp_lambda_guess, March};
use hevx::control::shooting::Shooter;
use hevx::control::OptimalParams;
use hevx::kernels::abi::{candidate_slots, DesignGpu, ProbeGpu, StepGpu, SweepParamsGpu};
use hevx::kernels::candidate_table_twin::{candidate_march_info, candidate_table};
use hevx::kernels::pmp_sweep_twin::{pmp_sweep_counted, SearchCounts};

fn main() {
    let arg = |i: usize| std::env::args().nth(i);
    let first = arg(1).unwrap_or_else(|| "16".into());
    let seed: u64 = arg(2).map_or(1, |s| s.parse().expect("seed: an integer"));
    let cycle_name = arg(3).unwrap_or_else(|| "udds".into());
    let designs = if first.ends_with(".toml") {
        let sweep = hevx::sweep::Sweep::from_file(std::path::Path::new(&first)).expect("a sweep");
        (0..sweep.len())
            .map(|i| sweep.design(i).expect("a design"))
            .collect()
    } else {
        let n = first.parse().expect("designs: a count");
        hevx::eval::cpu::random_designs(n, seed, &Default::default())
    };
    let per_design = std::env::var("DESIGNS").is_ok();
    let trace = std::env::var("TRACE").is_ok();
    let cycle = hevx::cycle::resolve(&cycle_name).expect("a cycle");
    let steps = cycle.steps();
    let opt = OptimalParams::default();
    let n_slots = candidate_slots(opt.ratios, opt.torques);
    let gs = StepGpu::cycle_steps(&steps);
    let names = ["plain", "tie 1e-7..1e-6", "tie narrow"];
    let mut by_class = [SearchCounts::default(); 3];
    let mut probes_by = [0u64; 3];
    let mut converged = 0;
    for (di, d) in designs.iter().enumerate() {
        let v = d.vehicle();
        let gd = [DesignGpu::from_vehicle(&v)];
        let (table, info) = candidate_table(&v, &steps, opt.ratios, opt.torques, true);
        let march = candidate_march_info(&gs, &table, &info, n_slots as usize);
        let params = SweepParamsGpu {
            n_probes: 1,
            ..SweepParamsGpu::for_cycle(
                steps.len(),
                &opt,
                hevx::kernels::pmp_sweep::march_loop_budget(1),
            )
        };
        let soc0 = v.battery.soc_initial;
        let guess = pmp_lambda_guess(&v, soc0);
        let mut sh = Shooter::with_params(guess, soc0, &opt);
        let mut plain: Vec<(f64, f64)> = Vec::new();
        while let Some(p) = sh.next_probe() {
            let class = if p.tie.band_kg_s == opt.tie_kg_s && p.tie.soc == soc0 {
                0
            } else if p.tie.band_kg_s >= 0.99e-7 {
                1
            } else {
                2
            };
            let g = ProbeGpu {
                design: 0,
                lambda0: p.lambda0 as f32,
                tie_soc: p.tie.soc as f32,
                tie_band_kg_s: p.tie.band_kg_s as f32,
                costate: hevx::kernels::abi::COSTATE_SOC_DEPENDENT,
            };
            let mut counts = SearchCounts::default();
            let r = pmp_sweep_counted(&params, 8, &gd, &table, &march, &[g], &mut counts)[0];
            by_class[class].add(&counts);
            probes_by[class] += 1;
            let f = f64::from(r.soc) - soc0;
            if class == 0 {
                plain.push((p.lambda0, f));
            }
            if std::env::var("PROBES").is_ok() {
                println!(
                    "P {} {} {}",
                    di,
                    counts.visits.iter().sum::<u64>(),
                    counts.rounds.iter().chain(&counts.tie_rounds).sum::<u64>()
                );
            }
            if trace {
                println!(
                    "  probe λ0 {:.5} tie {:.3}/{:.0e}: f {f:+.4}, {} steps searched every candidate, {} rounds",
                    p.lambda0,
                    p.tie.soc,
                    p.tie.band_kg_s,
                    counts.visits[0],
                    counts.rounds.iter().chain(&counts.tie_rounds).sum::<u64>()
                );
            }
            sh.feed(March {
                soc_final: f64::from(r.soc),
                fuel_kg: f64::from(r.fuel_kg),
                evaluations: 0,
                stuck_at: (r.stuck_step >= 0).then_some(r.stuck_step as usize),
            });
        }
        let shot = sh.shot().expect("the shooting ended");
        converged += u32::from(shot.converged);
        if per_design {
            // f at the last plain probes on either side: the jump across the final bracket.
            let above = plain
                .iter()
                .rev()
                .find(|q| q.1 > 0.0)
                .map_or(f64::NAN, |q| q.1);
            let below = plain
                .iter()
                .rev()
                .find(|q| q.1 < 0.0)
                .map_or(f64::NAN, |q| q.1);
            println!(
                "design strings {} isa {:.1} kW disp {:.2} L fd {:.2}: guess {guess:.4} root {:.4} ({:.3} of the guess), f at the guess {:+.4}; probes {} plain + {} tie, converged {}, jump {:.4}",
                d.battery.strings,
                d.isa.peak_power_kw,
                d.engine.displacement_l,
                d.driveline.final_drive_ratio,
                shot.lambda0,
                shot.lambda0 / guess,
                plain[0].1,
                plain.len(),
                shot.iterations as usize - plain.len(),
                shot.converged,
                above - below
            );
        }
    }
    let mut all = SearchCounts::default();
    for (c, counts) in by_class.iter().enumerate() {
        all.add(counts);
        println!(
            "{}: {} probes, steps {:?}, rounds {:?}, tie rounds {:?} (every / staircase / staircase and band / hull); every candidate: {} no front, {} λ > 0, {} window or band",
            names[c],
            probes_by[c],
            counts.visits,
            counts.rounds,
            counts.tie_rounds,
            counts.no_front,
            counts.positive_costate,
            counts.window_or_band
        );
    }
    println!(
        "{} designs on {cycle_name}: {converged} converged, {} probes, {} steps, {} rounds",
        designs.len(),
        probes_by.iter().sum::<u64>(),
        all.visits.iter().sum::<u64>(),
        all.rounds.iter().chain(&all.tie_rounds).sum::<u64>()
    );
}
