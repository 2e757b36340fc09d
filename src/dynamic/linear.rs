//! Linearisation of the dynamic model and its eigenvalues: the driveline resonances of seed
//! App. B.2 (Table B.2: 2.45–7.46 Hz with the converter locked, 3.90–8.51 Hz open).
//! `docs/model.md` §10.2 (the linearisation and its resonances).
//!
//! The Jacobian ∂f/∂x of [`derivatives`] is taken by central differences at a steady operating
//! point (road load at constant speed, mode frozen, inputs held, the production delay left out),
//! over the mechanical states — crankshaft, CVT secondary, driveshaft torque and vehicle speed —
//! as the seed's frequency analysis is of the driveline alone (Figs B.9–B.10); the nonlinear
//! damper enters through its slope, D1 at zero twist rate, the seed's "linear approximation".
//! Eigenvalues come from `nalgebra` (balancing, then the real Schur form). The resonances are swept over the
//! CVT ratio range with the crankshaft at a fixed speed: in steady cruise with the converter
//! locked, at launch (multiplication mode, speed ratio 0.5) with it open.

use nalgebra::linalg::balancing::balance_parlett_reinsch;
use nalgebra::linalg::Schur;
use nalgebra::DMatrix;
use serde::Serialize;

use crate::model::cvt::{cvt_primary_torque, cvt_ratio_grid, cvt_secondary_torque};
use crate::model::final_drive::{final_drive_input_torque, final_drive_output_torque};
use crate::model::road::road_resistance_force;

use super::engine::{air_request_for_torque, manifold_pressure_for_flow};
use super::torque_converter::TcMode;
use super::vehicle::{derivatives, ix, Discrete, DynVehicle, Inputs, State};

/// The mechanical states of the resonance analysis.
pub const MECHANICAL: [usize; 4] = [ix::W_E, ix::W_S, ix::T_DS, ix::V];

/// Eigenvalues (re, im) of a real square matrix (row-major rows), by `nalgebra`: Parlett–Reinsch
/// balancing (the Jacobian mixes rad/s, N·m and m/s, entries spread over many decades), then the
/// real Schur form by Francis double-shift QR. Err for a ragged or non-finite matrix, or when the
/// QR iteration does not converge.
pub fn eigenvalues(a: &[Vec<f64>]) -> Result<Vec<(f64, f64)>, String> {
    let n = a.len();
    if n == 0 {
        return Ok(Vec::new());
    }
    if a.iter().any(|r| r.len() != n) {
        return Err("matrix is not square".into());
    }
    for (i, row) in a.iter().enumerate() {
        if let Some(j) = row.iter().position(|x| !x.is_finite()) {
            return Err(format!("matrix entry ({i}, {j}) is not finite"));
        }
    }
    let mut m = DMatrix::from_fn(n, n, |i, j| a[i][j]);
    balance_parlett_reinsch(&mut m);
    let schur = Schur::try_new(m, f64::EPSILON, 100 * n)
        .ok_or_else(|| format!("the QR iteration did not converge on the {n}×{n} matrix"))?;
    Ok(schur
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect())
}

#[derive(Debug, Clone, Copy)]
pub struct OperatingPoint {
    pub state: State,
    pub inputs: Inputs,
    pub discrete: Discrete,
}

/// Speed ratio of the open converter at its operating points, –: multiplication mode, where an
/// open converter runs (launch; above the lockup speed it is locked).
pub const OPEN_SPEED_RATIO: f64 = 0.5;

/// An operating point at CVT ratio `ratio` on the level, ISA and brakes idle. Locked: steady
/// cruise with the crankshaft at `omega` rad/s, road load carried by the engine, the shaft
/// twisted to the road-load torque. Open: the pump at `omega` and the turbine at
/// [`OPEN_SPEED_RATIO`] of it (a launch), the engine holding the pump torque, the shaft carrying
/// the turbine's torque (the vehicle accelerates; the Jacobian does not need a rest point).
pub fn operating_point(v: &DynVehicle, tc: TcMode, ratio: f64, omega: f64) -> OperatingPoint {
    let qs = &v.qs;
    let fd = &qs.final_drive;
    let radius = qs.road.wheel_radius_m;
    let slip = qs.torque_converter.slip_radps;
    let (w_e, w_t, t_pump, t_wheel) = if tc == TcMode::Locked {
        let w_t = omega - slip;
        let speed = w_t * radius / (ratio * fd.ratio);
        let t_wheel = road_resistance_force(&qs.road, speed, 0.0) * radius;
        let t_turbine = cvt_primary_torque(&qs.cvt, ratio, final_drive_input_torque(fd, t_wheel));
        (omega, w_t, t_turbine, t_wheel)
    } else {
        let w_t = OPEN_SPEED_RATIO * omega;
        let (t_p, t_t) = super::torque_converter::tc_fluid_torques(&v.tc, omega, w_t);
        let t_wheel = final_drive_output_torque(fd, cvt_secondary_torque(&qs.cvt, ratio, t_t));
        (omega, w_t, t_p, t_wheel)
    };
    let speed = w_t * radius / (ratio * fd.ratio);
    let air = air_request_for_torque(&v.engine, w_e, t_pump);
    let mut x = [0.0; ix::N];
    x[ix::M_TH] = air;
    x[ix::P_M] = manifold_pressure_for_flow(&v.engine, w_e, air);
    x[ix::W_E] = w_e;
    x[ix::RATIO] = ratio;
    x[ix::W_S] = w_t / ratio;
    x[ix::T_DS] = t_wheel;
    x[ix::V] = speed;
    x[ix::SOC] = qs.battery.soc_initial;
    x[ix::ENGAGE] = if tc == TcMode::Locked { 1.0 } else { 0.0 };
    OperatingPoint {
        state: State(x),
        inputs: Inputs {
            air_req_kg_s: air,
            isa_torque_req_nm: 0.0,
            ratio_req: ratio,
            brake_torque_req_nm: 0.0,
            lockup: tc == TcMode::Locked,
            engine_on: true,
            fuel_cut: false,
            grade: 0.0,
        },
        discrete: Discrete {
            tc,
            slip_sign: 1.0,
            running: true,
            injecting: true,
        },
    }
}

/// Jacobian ∂ẋ_i/∂x_j over the states `idx` at `op` (central differences), row-major.
pub fn jacobian(v: &DynVehicle, op: &OperatingPoint, idx: &[usize]) -> Vec<Vec<f64>> {
    let f = |s: &State| derivatives(v, s, &op.inputs, &op.discrete, None).dx;
    let mut jac = vec![vec![0.0; idx.len()]; idx.len()];
    for (c, &j) in idx.iter().enumerate() {
        let x0 = op.state.0[j];
        let h = 1e-6 * x0.abs().max(1.0);
        let mut sp = op.state;
        let mut sm = op.state;
        sp.0[j] = x0 + h;
        sm.0[j] = x0 - h;
        let (fp, fm) = (f(&sp), f(&sm));
        for (r, &i) in idx.iter().enumerate() {
            jac[r][c] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

/// An oscillatory mode: one eigenvalue pair σ ± iω.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Mode {
    /// Damped frequency ω/2π, Hz.
    pub freq_hz: f64,
    /// Undamped natural frequency |λ|/2π, Hz.
    pub natural_freq_hz: f64,
    /// Damping ratio −σ/|λ|, –.
    pub damping_ratio: f64,
}

/// The oscillatory modes (im > 0) of a set of eigenvalues, lowest frequency first.
pub fn modes(eig: &[(f64, f64)]) -> Vec<Mode> {
    let mut m: Vec<Mode> = eig
        .iter()
        .filter(|e| e.1 > 1e-9)
        .map(|&(re, im)| {
            let mag = (re * re + im * im).sqrt();
            Mode {
                freq_hz: im / (2.0 * std::f64::consts::PI),
                natural_freq_hz: mag / (2.0 * std::f64::consts::PI),
                damping_ratio: -re / mag,
            }
        })
        .collect();
    m.sort_by(|a, b| a.freq_hz.total_cmp(&b.freq_hz));
    m
}

/// The driveline modes of the mechanical states at an operating point.
pub fn driveline_modes(v: &DynVehicle, op: &OperatingPoint) -> Result<Vec<Mode>, String> {
    Ok(modes(&eigenvalues(&jacobian(v, op, &MECHANICAL))?))
}

/// One row of the resonance sweep.
#[derive(Debug, Clone, Serialize)]
pub struct ResonanceRow {
    pub tc_mode: TcMode,
    pub cvt_ratio: f64,
    pub speed_mps: f64,
    pub crank_speed_radps: f64,
    pub modes: Vec<Mode>,
}

/// Resonances over `n` CVT ratios across the range, the crankshaft (locked) or pump (open) at
/// `omega` rad/s.
pub fn resonance_sweep(
    v: &DynVehicle,
    tc: TcMode,
    n: u32,
    omega: f64,
) -> Result<Vec<ResonanceRow>, String> {
    let cvt = &v.qs.cvt;
    (0..n)
        .map(|i| {
            let r = cvt_ratio_grid(cvt.ratio_min, cvt.ratio_max, n, i);
            let op = operating_point(v, tc, r, omega);
            Ok(ResonanceRow {
                tc_mode: tc,
                cvt_ratio: r,
                speed_mps: op.state.0[ix::V],
                crank_speed_radps: op.state.0[ix::W_E],
                modes: driveline_modes(v, &op)?,
            })
        })
        .collect()
}

/// Lowest and highest damped frequency of the first (driveline) mode over a sweep, Hz.
pub fn resonance_range(rows: &[ResonanceRow]) -> Option<(f64, f64)> {
    let f: Vec<f64> = rows
        .iter()
        .filter_map(|r| r.modes.first().map(|m| m.freq_hz))
        .collect();
    if f.is_empty() {
        return None;
    }
    Some((
        f.iter().copied().fold(f64::INFINITY, f64::min),
        f.iter().copied().fold(0.0, f64::max),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut e: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
        e.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        e
    }

    #[test]
    fn eigenvalues_of_a_companion_matrix() {
        // (x − 1)(x − 2)(x + 3)(x² + 2x + 5): roots 1, 2, −3, −1 ± 2i.
        let roots = [
            (1.0, 0.0),
            (2.0, 0.0),
            (-3.0, 0.0),
            (-1.0, 2.0),
            (-1.0, -2.0),
        ];
        // Coefficients of Π(x − r) by repeated multiplication (complex pairs combined).
        let mut c = vec![1.0];
        let mut mul = |f: &[f64]| {
            let mut out = vec![0.0; c.len() + f.len() - 1];
            for (i, a) in c.iter().enumerate() {
                for (j, b) in f.iter().enumerate() {
                    out[i + j] += a * b;
                }
            }
            c = out;
        };
        mul(&[1.0, -1.0]);
        mul(&[1.0, -2.0]);
        mul(&[1.0, 3.0]);
        mul(&[1.0, 2.0, 5.0]);
        let n = c.len() - 1;
        let mut a = vec![vec![0.0; n]; n];
        for j in 0..n {
            a[0][j] = -c[j + 1];
        }
        for i in 1..n {
            a[i][i - 1] = 1.0;
        }
        let got = sorted(eigenvalues(&a).unwrap());
        let want = sorted(roots.to_vec());
        for (g, w) in got.iter().zip(&want) {
            assert!(
                (g.0 - w.0).abs() < 1e-9 && (g.1 - w.1).abs() < 1e-9,
                "{g:?} vs {w:?}"
            );
        }
    }

    #[test]
    fn eigenvalues_of_badly_scaled_and_block_matrices() {
        // A two-mass oscillator in SI with very different scales: x = [ω1, ω2, T_spring],
        // J1 ω1' = −T, J2 ω2' = T, T' = K(ω1 − ω2). Eigenvalues 0 and ±i·√(K(1/J1 + 1/J2)).
        let (j1, j2, k): (f64, f64, f64) = (0.68, 139.3, 2300.0);
        let a = vec![
            vec![0.0, 0.0, -1.0 / j1],
            vec![0.0, 0.0, 1.0 / j2],
            vec![k, -k, 0.0],
        ];
        let w = (k * (1.0 / j1 + 1.0 / j2)).sqrt();
        let m = modes(&eigenvalues(&a).unwrap());
        assert_eq!(m.len(), 1);
        assert!((m[0].freq_hz - w / (2.0 * std::f64::consts::PI)).abs() < 1e-9);
        // Trace and determinant of a general matrix are the sum and product of its eigenvalues.
        let b = vec![
            vec![4.0, -2.0, 1.0, 0.5],
            vec![3.0, 6.0, -4.0, 2.0],
            vec![2.0, 1.0, 8.0, -1.0],
            vec![0.1, 5.0, 2.0, -3.0],
        ];
        let e = eigenvalues(&b).unwrap();
        let tr: f64 = e.iter().map(|z| z.0).sum();
        assert!((tr - 15.0).abs() < 1e-9, "{tr}");
        let (mut pr, mut pi) = (1.0, 0.0);
        for &(re, im) in &e {
            let nr = pr * re - pi * im;
            pi = pr * im + pi * re;
            pr = nr;
        }
        // det(b) by cofactor expansion, computed independently below.
        let det = det4(&b);
        assert!((pr - det).abs() < 1e-8 * det.abs() && pi.abs() < 1e-8 * det.abs());
    }

    fn det3(m: [[f64; 3]; 3]) -> f64 {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    }

    fn det4(b: &[Vec<f64>]) -> f64 {
        let mut d = 0.0;
        for c in 0..4 {
            let mut minor = [[0.0; 3]; 3];
            for i in 1..4 {
                let row = b[i].iter().enumerate().filter(|&(j, _)| j != c);
                for (cc, (_, &x)) in row.enumerate() {
                    minor[i - 1][cc] = x;
                }
            }
            let s = if c % 2 == 0 { 1.0 } else { -1.0 };
            d += s * b[0][c] * det3(minor);
        }
        d
    }
}
