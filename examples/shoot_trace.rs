//! The co-state shooting of random designs on a cycle, probe by probe, on the CPU reference:
//! each probe's λ(0) and SOC(t_f) − SOC(0) (with its tie SOC and band in the tie phase), then
//! the probes each design took and whether it converged. What the shooting's settings were
//! tuned on (`SLOPE`, `GUESS_EFFICIENCY`, the tie phase's order); measures, asserts nothing.
//!
//! `cargo run --release --example shoot_trace -- [designs=16] [seed=1] [cycle=udds]`

use hevx::control::candidates::cycle_candidates;
use hevx::control::pmp::{pmp_lambda_guess, pmp_march, BatteryModel};
use hevx::control::shooting::Shooter;
use hevx::control::OptimalParams;

fn main() {
    let arg = |i: usize| std::env::args().nth(i);
    let n: usize = arg(1).map_or(16, |s| s.parse().expect("designs: a count"));
    let seed: u64 = arg(2).map_or(1, |s| s.parse().expect("seed: an integer"));
    let cycle_name = arg(3).unwrap_or_else(|| "udds".into());
    let designs = hevx::eval::cpu::random_designs(n, seed, &Default::default());
    let cycle = hevx::cycle::resolve(&cycle_name).expect("a cycle");
    let opt = OptimalParams::default();
    let (mut total, mut converged) = (0, 0);
    for (i, d) in designs.iter().enumerate() {
        let v = d.vehicle();
        let table = cycle_candidates(&v, &cycle, opt.ratios, opt.torques);
        let steps = table.steps.len();
        let soc0 = v.battery.soc_initial;
        let guess = pmp_lambda_guess(&v, soc0);
        let mut sh = Shooter::with_params(guess, soc0, &opt);
        let mut line = format!("d{i} guess {guess:.4}:");
        while let Some(p) = sh.next_probe() {
            let m = pmp_march(
                &v,
                &opt,
                BatteryModel::Variable,
                &table,
                0..steps,
                soc0,
                p.lambda0,
                soc0,
                p.tie,
            );
            let tie = if p.tie.soc != soc0 || p.tie.band_kg_s != opt.tie_kg_s {
                format!(" t{:.3}/{:.0e}", p.tie.soc, p.tie.band_kg_s)
            } else {
                String::new()
            };
            line += &format!(" ({:.5},{:+.4}{tie})", p.lambda0, m.soc_final - soc0);
            sh.feed(m);
        }
        let s = sh.shot().expect("the shooting ended");
        total += s.iterations;
        converged += u32::from(s.converged);
        println!(
            "{line} => it {} conv {} {:?}",
            s.iterations, s.converged, s.reason
        );
    }
    println!("{n} designs, {converged} converged, {total} probes");
}
