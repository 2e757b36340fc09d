//! Manoeuvres of seed Appendices A and B, and drive cycles, as speed commands for the driver.
//!
//! `docs/model.md` §10.2 (manoeuvres).
//!
//! | name | what | seed |
//! |---|---|---|
//! | `hard-accel` | steep ramp to a speed the vehicle cannot reach (full pedal) for 100 s, the ISA switched off at a quarter mile until braking, then a steep ramp to 0 at 100 s (full brake) | App. B.2, Fig. B.1 |
//! | `passing-30-50` | moderate ramp to 30 mph, 10 s hold, steep ramp to 60 mph (full pedal through 50 mph) | App. A, B |
//! | `passing-50-70` | the same from 50 mph, steep ramp to 80 mph | App. A, B |
//! | `gradeability` | 55 mph, then the grade rises 0.25 %/s; engine alone (`docs/model.md` §8) | App. A, eq 3.5 |
//! | `tip-in` | 30 mph cruise, then the pedal held at 0.5 for 5 s (tip-in) and at 0 for 5 s (tip-out) | §3.4.1, Fig. 3.5 |
//!
//! The seed draws these as figures without numbers; the ramps' times and speeds here are
//! hevx's (assumed). The passing commands overshoot the upper speed by 10 mph so that the pedal
//! stays saturated through it, and the passing time is measured from the step of the command.
//! Any drive cycle is a manoeuvre too: its samples are the speed command.

use crate::cycle::Cycle;
use crate::error::{HevxError, Result};
use crate::units::mph_to_mps;

/// The built-in manoeuvres.
pub const MANOEUVRES: [&str; 5] = [
    "hard-accel",
    "passing-30-50",
    "passing-50-70",
    "gradeability",
    "tip-in",
];

/// Quarter mile, m.
pub const QUARTER_MILE_M: f64 = 402.336;

/// What a scenario measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    HardAccel {
        /// Start of the braking ramp, s.
        brake_start_s: f64,
    },
    Passing {
        /// Step of the command, s.
        start_s: f64,
        from_mph: f64,
        to_mph: f64,
    },
    Gradeability {
        /// Start of the grade ramp, s.
        grade_start_s: f64,
        speed_mph: f64,
    },
    TipIn {
        tip_in_s: f64,
        tip_out_s: f64,
        pedal: f64,
    },
    Cycle,
}

/// A speed command with what goes with it.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub kind: Kind,
    /// The command (and grade) as a cycle: the driver follows it, the controllers are reset with
    /// it.
    pub command: Cycle,
    /// Simulated time, s.
    pub duration_s: f64,
    /// The ISA is switched off once this distance is covered, m (hard acceleration).
    pub isa_off_after_m: Option<f64>,
    /// ... and on again from this time, s.
    pub isa_on_again_s: Option<f64>,
    /// No ISA at all (gradeability with the engine alone).
    pub isa_off: bool,
    /// Open-loop pedal intervals (start, end, pedal): the driver's PID is bypassed.
    pub pedal_override: Vec<(f64, f64, f64)>,
}

fn command(name: &str, points: &[(f64, f64)], grade: &[(f64, f64)]) -> Cycle {
    let time_s: Vec<f64> = points.iter().map(|p| p.0).collect();
    let g = |t: f64| interp_points(grade, t);
    Cycle {
        name: name.to_string(),
        grade: time_s.iter().map(|&t| g(t)).collect(),
        speed_mps: points.iter().map(|p| p.1).collect(),
        time_s,
        key_off_s: Vec::new(),
    }
}

fn interp_points(p: &[(f64, f64)], t: f64) -> f64 {
    if p.is_empty() {
        return 0.0;
    }
    if t <= p[0].0 {
        return p[0].1;
    }
    for w in p.windows(2) {
        if t <= w[1].0 {
            let f = (t - w[0].0) / (w[1].0 - w[0].0);
            return w[0].1 + f * (w[1].1 - w[0].1);
        }
    }
    p[p.len() - 1].1
}

/// Inserts the grade breakpoints into the speed breakpoints so that a cycle holds both.
fn merge(points: &[(f64, f64)], grade: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut t: Vec<f64> = points.iter().map(|p| p.0).collect();
    t.extend(grade.iter().map(|g| g.0));
    t.sort_by(f64::total_cmp);
    t.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    t.iter().map(|&t| (t, interp_points(points, t))).collect()
}

impl Scenario {
    /// A built-in manoeuvre by name.
    pub fn manoeuvre(name: &str) -> Result<Scenario> {
        let mph = mph_to_mps;
        let flat = [(0.0, 0.0)];
        let s = match name {
            "hard-accel" => {
                // A command of 90 m/s (201 mph) is beyond any design's top speed.
                let top = 90.0;
                let pts = [
                    (0.0, 0.0),
                    (0.5, top),
                    (100.0, top),
                    (100.5, 0.0),
                    (125.0, 0.0),
                ];
                Scenario {
                    name: name.into(),
                    kind: Kind::HardAccel {
                        brake_start_s: 100.0,
                    },
                    command: command(name, &pts, &flat),
                    duration_s: 125.0,
                    isa_off_after_m: Some(QUARTER_MILE_M),
                    isa_on_again_s: Some(100.0),
                    isa_off: false,
                    pedal_override: Vec::new(),
                }
            }
            "passing-30-50" | "passing-50-70" => {
                let (from, to) = if name == "passing-30-50" {
                    (30.0, 50.0)
                } else {
                    (50.0, 70.0)
                };
                // 0.9 m/s² to the lower speed, 10 s hold, step to the upper speed + 10 mph.
                let t1 = mph(from) / 0.9;
                let start = t1 + 10.0;
                let pts = [
                    (0.0, 0.0),
                    (t1, mph(from)),
                    (start, mph(from)),
                    (start + 0.5, mph(to + 10.0)),
                    (start + 20.0, mph(to + 10.0)),
                ];
                Scenario {
                    name: name.into(),
                    kind: Kind::Passing {
                        start_s: start,
                        from_mph: from,
                        to_mph: to,
                    },
                    command: command(name, &pts, &flat),
                    duration_s: start + 20.0,
                    isa_off_after_m: None,
                    isa_on_again_s: None,
                    isa_off: false,
                    pedal_override: Vec::new(),
                }
            }
            "gradeability" => {
                let v = mph(55.0);
                let grade = [(0.0, 0.0), (30.0, 0.0), (230.0, 0.5)];
                let pts = merge(&[(0.0, 0.0), (25.0, v), (230.0, v)], &grade);
                Scenario {
                    name: name.into(),
                    kind: Kind::Gradeability {
                        grade_start_s: 30.0,
                        speed_mph: 55.0,
                    },
                    command: command(name, &pts, &grade),
                    duration_s: 230.0,
                    isa_off_after_m: None,
                    isa_on_again_s: None,
                    isa_off: true,
                    pedal_override: Vec::new(),
                }
            }
            "tip-in" => {
                let v = mph(30.0);
                let pts = [(0.0, 0.0), (15.0, v), (40.0, v)];
                Scenario {
                    name: name.into(),
                    kind: Kind::TipIn {
                        tip_in_s: 30.0,
                        tip_out_s: 35.0,
                        pedal: 0.5,
                    },
                    command: command(name, &pts, &flat),
                    duration_s: 40.0,
                    isa_off_after_m: None,
                    isa_on_again_s: None,
                    isa_off: false,
                    pedal_override: vec![(30.0, 35.0, 0.5), (35.0, 40.0, 0.0)],
                }
            }
            other => {
                return Err(HevxError::Unknown {
                    what: "manoeuvre",
                    name: other.into(),
                    known: MANOEUVRES.join(", "),
                })
            }
        };
        Ok(s)
    }

    /// A drive cycle followed by the driver.
    pub fn cycle(c: Cycle) -> Scenario {
        Scenario {
            name: c.name.clone(),
            kind: Kind::Cycle,
            duration_s: c.duration_s(),
            command: c,
            isa_off_after_m: None,
            isa_on_again_s: None,
            isa_off: false,
            pedal_override: Vec::new(),
        }
    }

    /// Time of the first command sample (the simulation starts there).
    pub fn start_s(&self) -> f64 {
        self.command.time_s[0]
    }

    /// Open-loop pedal at `t`, if any.
    pub fn pedal_at(&self, t: f64) -> Option<f64> {
        self.pedal_override
            .iter()
            .find(|(a, b, _)| t >= *a && t < *b)
            .map(|p| p.2)
    }

    /// May the ISA be used at time `t` after covering `distance_m`?
    pub fn isa_enabled(&self, t: f64, distance_m: f64, isa_was_cut: bool) -> bool {
        if self.isa_off {
            return false;
        }
        if let Some(t_on) = self.isa_on_again_s {
            if t >= t_on {
                return true;
            }
        }
        match self.isa_off_after_m {
            Some(d) => !(isa_was_cut || distance_m >= d),
            None => true,
        }
    }
}

/// Reads a speed command by cursor: linear interpolation between samples, with the segment's
/// slope as the commanded acceleration.
#[derive(Debug, Clone)]
pub struct CommandCursor {
    k: usize,
}

/// The command at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    pub speed_mps: f64,
    pub accel_mps2: f64,
    pub grade: f64,
    /// Index of the cycle step (interval) the time falls in.
    pub step: usize,
    pub key_off: bool,
}

impl CommandCursor {
    pub fn new() -> CommandCursor {
        CommandCursor { k: 0 }
    }

    /// The command at time `t` (times must not decrease between calls).
    pub fn at(&mut self, c: &Cycle, t: f64) -> Command {
        let n = c.time_s.len();
        while self.k + 2 < n && c.time_s[self.k + 1] <= t {
            self.k += 1;
        }
        let k = self.k;
        let (t0, t1) = (c.time_s[k], c.time_s[k + 1]);
        let f = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let (v0, v1) = (c.speed_mps[k], c.speed_mps[k + 1]);
        Command {
            speed_mps: v0 + f * (v1 - v0),
            accel_mps2: if t <= t1 { (v1 - v0) / (t1 - t0) } else { 0.0 },
            grade: c.grade[k] + f * (c.grade[k + 1] - c.grade[k]),
            step: k,
            key_off: c.key_off_s.iter().any(|[a, b]| t >= *a && t < *b),
        }
    }
}

impl Default for CommandCursor {
    fn default() -> Self {
        CommandCursor::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_and_policies() {
        let s = Scenario::manoeuvre("hard-accel").unwrap();
        let mut c = CommandCursor::new();
        let cmd = c.at(&s.command, 0.25);
        assert!((cmd.speed_mps - 45.0).abs() < 1e-9 && (cmd.accel_mps2 - 180.0).abs() < 1e-9);
        assert_eq!(c.at(&s.command, 50.0).speed_mps, 90.0);
        assert_eq!(c.at(&s.command, 101.0).speed_mps, 0.0);
        assert!(s.isa_enabled(5.0, 100.0, false));
        assert!(!s.isa_enabled(17.0, 402.4, false));
        assert!(!s.isa_enabled(50.0, 300.0, true));
        assert!(s.isa_enabled(100.0, 3000.0, true));
        let g = Scenario::manoeuvre("gradeability").unwrap();
        let mut c = CommandCursor::new();
        assert!((c.at(&g.command, 130.0).grade - 0.25).abs() < 1e-9);
        assert!((c.at(&g.command, 130.0).speed_mps - mph_to_mps(55.0)).abs() < 1e-9);
        let t = Scenario::manoeuvre("tip-in").unwrap();
        assert_eq!(t.pedal_at(31.0), Some(0.5));
        assert_eq!(t.pedal_at(36.0), Some(0.0));
        assert_eq!(t.pedal_at(29.0), None);
        let e = Scenario::manoeuvre("launch").unwrap_err().to_string();
        assert!(e.contains("launch") && e.contains("hard-accel"), "{e}");
    }
}
