//! Driveability metrics (seed §3.4, eqs 3.8–3.10; `docs/model.md` §8): frequency weighting of the
//! vehicle acceleration, acceleration RMS, vibration dose value, maximum transient vibration
//! value, jerk, and the tip-in response.
//!
//! **Weightings.** ã is the longitudinal acceleration weighted either with ISO 2631-1 Wd — the
//! product of the band limiting (2nd-order Butterworth high-pass at f1 = 0.4 Hz and low-pass at
//! f2 = 100 Hz, Q = 1/√2) and the acceleration–velocity transition
//! H_t(s) = (1 + s/ω3)/(1 + s/(Q4·ω4) + s²/ω4²), f3 = f4 = 2 Hz, Q4 = 0.63 — or with the seed's
//! 1–32 Hz band-pass (§3.4.1, taken as 2nd-order Butterworth high-pass at 1 Hz and low-pass at
//! 32 Hz; the seed gives only the band). Each second-order section is discretised with the
//! bilinear transform, pre-warped at its own corner frequency, and run at the integrator's sample
//! rate; a low-pass corner at or above 0.45 of the sample rate is left out (it is far above what
//! the model resolves).
//!
//! **Measures.** RMS = (∫ã²dt/T)^½ (3.8); VDV = (∫ã⁴dt)^¼ (3.9); MTVV = the largest running RMS
//! with a 1 s integration time (ISO 2631-1 §6.3.1); jerk j = da/dt (3.10) as the first difference
//! of the model's acceleration over a fixed 10 ms period, so that it does not depend on the
//! integrator step; the seed's peak acceleration/deceleration (its "MTVV" columns of Table 5.2)
//! are reported as `accel_peak_m_s2` and `decel_peak_m_s2`.
//!
//! **Tip-in** (seed Fig. 3.5), from the change Δa of the acceleration after a pedal step at t0,
//! with the steady change Δa_ss the mean over the last second of the response window:
//! delay = time until Δa first reaches 10 % of Δa_ss; overshoot = (max Δa − Δa_ss)/Δa_ss;
//! sag = (Δa_ss − min Δa after the first peak)/Δa_ss (the dip after the first rise), both in %.

use serde::Serialize;

/// Which weighting the headline RMS/VDV/MTVV use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Weighting {
    /// ISO 2631-1 Wd (horizontal axes).
    Wd,
    /// The seed's 1–32 Hz band-pass.
    BandPass,
}

impl Weighting {
    pub fn parse(s: &str) -> Option<Weighting> {
        match s {
            "wd" | "iso-wd" => Some(Weighting::Wd),
            "bandpass" | "band-pass" | "1-32hz" => Some(Weighting::BandPass),
            _ => None,
        }
    }
}

/// A discrete second-order section y = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²) x, in
/// transposed direct form II.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
    z1: f64,
    z2: f64,
}

impl Biquad {
    /// Bilinear transform of the analog section (n0 + n1·s + n2·s²)/(d0 + d1·s + d2·s²) at sample
    /// rate `fs`, pre-warped so that the response at `f_warp` (Hz) is exact.
    pub fn bilinear(num: [f64; 3], den: [f64; 3], fs: f64, f_warp: f64) -> Biquad {
        let w = 2.0 * std::f64::consts::PI * f_warp;
        let k = w / (w / (2.0 * fs)).tan();
        let k2 = k * k;
        let [n0, n1, n2] = num;
        let [d0, d1, d2] = den;
        let a0 = d0 + d1 * k + d2 * k2;
        Biquad {
            b: [
                (n0 + n1 * k + n2 * k2) / a0,
                (2.0 * n0 - 2.0 * n2 * k2) / a0,
                (n0 - n1 * k + n2 * k2) / a0,
            ],
            a: [
                (2.0 * d0 - 2.0 * d2 * k2) / a0,
                (d0 - d1 * k + d2 * k2) / a0,
            ],
            z1: 0.0,
            z2: 0.0,
        }
    }

    pub fn process(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z1;
        self.z1 = self.b[1] * x - self.a[0] * y + self.z2;
        self.z2 = self.b[2] * x - self.a[1] * y;
        y
    }

    /// Gain of the discrete section at frequency `f` (Hz) for sample rate `fs`.
    pub fn gain(&self, f: f64, fs: f64) -> f64 {
        let th = 2.0 * std::f64::consts::PI * f / fs;
        let (c1, s1, c2, s2) = (th.cos(), th.sin(), (2.0 * th).cos(), (2.0 * th).sin());
        let nr = self.b[0] + self.b[1] * c1 + self.b[2] * c2;
        let ni = -self.b[1] * s1 - self.b[2] * s2;
        let dr = 1.0 + self.a[0] * c1 + self.a[1] * c2;
        let di = -self.a[0] * s1 - self.a[1] * s2;
        ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
    }
}

/// A cascade of second-order sections.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    pub sections: Vec<Biquad>,
}

fn two_pi(f: f64) -> f64 {
    2.0 * std::f64::consts::PI * f
}

/// 2nd-order high-pass s²/(s² + ω/Q·s + ω²).
fn high_pass(f: f64, q: f64, fs: f64) -> Biquad {
    let w = two_pi(f);
    Biquad::bilinear([0.0, 0.0, 1.0], [w * w, w / q, 1.0], fs, f)
}

/// 2nd-order low-pass ω²/(s² + ω/Q·s + ω²).
fn low_pass(f: f64, q: f64, fs: f64) -> Option<Biquad> {
    if f >= 0.45 * fs {
        return None;
    }
    let w = two_pi(f);
    Some(Biquad::bilinear(
        [w * w, 0.0, 0.0],
        [w * w, w / q, 1.0],
        fs,
        f,
    ))
}

impl Filter {
    /// ISO 2631-1 Wd at sample rate `fs` (module docs).
    pub fn iso_wd(fs: f64) -> Filter {
        let q1 = std::f64::consts::FRAC_1_SQRT_2;
        let (f3, f4, q4) = (2.0, 2.0, 0.63);
        let (w3, w4) = (two_pi(f3), two_pi(f4));
        // (1 + s/ω3)/(1 + s/(Q4ω4) + s²/ω4²), warped at f4.
        let transition = Biquad::bilinear(
            [1.0, 1.0 / w3, 0.0],
            [1.0, 1.0 / (q4 * w4), 1.0 / (w4 * w4)],
            fs,
            f4,
        );
        let mut sections = vec![high_pass(0.4, q1, fs)];
        sections.extend(low_pass(100.0, q1, fs));
        sections.push(transition);
        Filter { sections }
    }

    /// The seed's 1–32 Hz band-pass at sample rate `fs` (module docs).
    pub fn band_pass_1_32(fs: f64) -> Filter {
        let q = std::f64::consts::FRAC_1_SQRT_2;
        let mut sections = vec![high_pass(1.0, q, fs)];
        sections.extend(low_pass(32.0, q, fs));
        Filter { sections }
    }

    pub fn new(w: Weighting, fs: f64) -> Filter {
        match w {
            Weighting::Wd => Filter::iso_wd(fs),
            Weighting::BandPass => Filter::band_pass_1_32(fs),
        }
    }

    pub fn process(&mut self, x: f64) -> f64 {
        self.sections.iter_mut().fold(x, |y, s| s.process(y))
    }

    /// Gain of the discrete cascade at `f` (Hz).
    pub fn gain(&self, f: f64, fs: f64) -> f64 {
        self.sections.iter().map(|s| s.gain(f, fs)).product()
    }
}

/// Running RMS, VDV and MTVV of a signal sampled every `dt` (after weighting).
#[derive(Debug, Clone)]
pub struct VibrationAccumulator {
    dt: f64,
    sum2: f64,
    sum4: f64,
    n: u64,
    window: Vec<f64>,
    head: usize,
    window_sum: f64,
    since_resum: usize,
    mtvv: f64,
    mtvv_time: f64,
}

impl VibrationAccumulator {
    /// Accumulator for samples every `dt`, MTVV integration time `tau` (1 s in ISO 2631-1).
    pub fn new(dt: f64, tau: f64) -> VibrationAccumulator {
        let n = ((tau / dt).round() as usize).max(1);
        VibrationAccumulator {
            dt,
            sum2: 0.0,
            sum4: 0.0,
            n: 0,
            window: vec![0.0; n],
            head: 0,
            window_sum: 0.0,
            since_resum: 0,
            mtvv: 0.0,
            mtvv_time: 0.0,
        }
    }

    /// Adds the sample at time `t`.
    pub fn push(&mut self, t: f64, x: f64) {
        let x2 = x * x;
        self.sum2 += x2;
        self.sum4 += x2 * x2;
        self.n += 1;
        let old = std::mem::replace(&mut self.window[self.head], x2);
        self.head = (self.head + 1) % self.window.len();
        self.window_sum += x2 - old;
        self.since_resum += 1;
        if self.since_resum >= self.window.len() {
            self.window_sum = self.window.iter().sum();
            self.since_resum = 0;
        }
        let tau = self.window.len() as f64 * self.dt;
        let running = (self.window_sum.max(0.0) * self.dt / tau).sqrt();
        if running > self.mtvv {
            self.mtvv = running;
            self.mtvv_time = t;
        }
    }

    /// RMS over all samples, (Σx²·dt/T)^½ with T = n·dt.
    pub fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum2 / self.n as f64).sqrt()
        }
    }

    /// VDV = (Σx⁴·dt)^¼.
    pub fn vdv(&self) -> f64 {
        (self.sum4 * self.dt).powf(0.25)
    }

    /// Largest running RMS and its time.
    pub fn mtvv(&self) -> (f64, f64) {
        (self.mtvv, self.mtvv_time)
    }
}

/// RMS, VDV and MTVV of one weighting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Vibration {
    pub rms_m_s2: f64,
    pub vdv_m_s1_75: f64,
    /// VDV normalised to an 8-hour exposure, VDV·(8 h/T)^¼, m/s^1.75 (as the seed quotes it).
    pub vdv_8h_m_s1_75: f64,
    pub mtvv_m_s2: f64,
    pub mtvv_time_s: f64,
}

impl Vibration {
    pub fn from(acc: &VibrationAccumulator, duration_s: f64) -> Vibration {
        let vdv = acc.vdv();
        let (mtvv, t) = acc.mtvv();
        Vibration {
            rms_m_s2: acc.rms(),
            vdv_m_s1_75: vdv,
            vdv_8h_m_s1_75: if duration_s > 0.0 {
                vdv * (8.0 * 3600.0 / duration_s).powf(0.25)
            } else {
                0.0
            },
            mtvv_m_s2: mtvv,
            mtvv_time_s: t,
        }
    }
}

/// A jerk spike: a local extremum of |j|.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JerkSpike {
    pub time_s: f64,
    pub jerk_m_s3: f64,
}

/// Jerk of an acceleration record sampled every `dt`: j_k = (a_k − a_{k−1})/dt at t_k.
pub fn jerk(accel: &[f64], dt: f64) -> Vec<f64> {
    let mut j = Vec::with_capacity(accel.len());
    j.push(0.0);
    for k in 1..accel.len() {
        j.push((accel[k] - accel[k - 1]) / dt);
    }
    j
}

/// The largest jerk spikes: local extrema with |j| ≥ `threshold`, at least `separation_s`
/// apart (the larger kept), at most `max` of them, in time order.
pub fn jerk_spikes(
    time: &[f64],
    jerk: &[f64],
    threshold: f64,
    separation_s: f64,
    max: usize,
) -> Vec<JerkSpike> {
    let mut cands: Vec<JerkSpike> = (0..jerk.len())
        .filter(|&k| {
            let a = jerk[k].abs();
            a >= threshold
                && (k == 0 || jerk[k - 1].abs() <= a)
                && (k + 1 == jerk.len() || jerk[k + 1].abs() < a)
        })
        .map(|k| JerkSpike {
            time_s: time[k],
            jerk_m_s3: jerk[k],
        })
        .collect();
    cands.sort_by(|a, b| b.jerk_m_s3.abs().total_cmp(&a.jerk_m_s3.abs()));
    let mut kept: Vec<JerkSpike> = Vec::new();
    for c in cands {
        if kept.len() >= max {
            break;
        }
        if kept
            .iter()
            .all(|k| (k.time_s - c.time_s).abs() >= separation_s)
        {
            kept.push(c);
        }
    }
    kept.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    kept
}

/// Tip-in response (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TipIn {
    /// Time of the pedal step, s.
    pub time_s: f64,
    /// Acceleration before the step, m/s².
    pub accel_before_m_s2: f64,
    /// Steady change of acceleration Δa_ss, m/s².
    pub accel_rise_m_s2: f64,
    pub delay_s: f64,
    pub overshoot_pct: f64,
    pub sag_pct: f64,
    /// Largest acceleration in the window, m/s².
    pub accel_peak_m_s2: f64,
}

/// Tip-in metrics of an acceleration record (`time`, `accel`) for a pedal step at `t0`, with the
/// response window [t0, t0 + `window_s`]. None when the record does not cover it or the steady
/// change is not positive.
pub fn tip_in(time: &[f64], accel: &[f64], t0: f64, window_s: f64) -> Option<TipIn> {
    let k0 = time.iter().position(|&t| t >= t0)?;
    let before: Vec<f64> = (0..k0)
        .filter(|&k| time[k] >= t0 - 0.5)
        .map(|k| accel[k])
        .collect();
    let a0 = if before.is_empty() {
        accel[k0]
    } else {
        before.iter().sum::<f64>() / before.len() as f64
    };
    let k_end = time.iter().rposition(|&t| t <= t0 + window_s)?;
    if k_end <= k0 || time[k_end] < t0 + window_s - 0.05 {
        return None;
    }
    let tail: Vec<f64> = (k0..=k_end)
        .filter(|&k| time[k] >= t0 + window_s - 1.0)
        .map(|k| accel[k] - a0)
        .collect();
    let ss = tail.iter().sum::<f64>() / tail.len() as f64;
    if ss <= 0.0 {
        return None;
    }
    let d: Vec<f64> = (k0..=k_end).map(|k| accel[k] - a0).collect();
    let t = &time[k0..=k_end];
    let i10 = d.iter().position(|&x| x >= 0.1 * ss)?;
    let delay = if i10 == 0 {
        0.0
    } else {
        // Interpolate the 10 % crossing.
        let (x0, x1) = (d[i10 - 1], d[i10]);
        t[i10 - 1] + (0.1 * ss - x0) / (x1 - x0) * (t[i10] - t[i10 - 1]) - t0
    };
    let (i_max, &d_max) = d
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .expect("non-empty window");
    // First peak: the first local maximum at or above Δa_ss.
    let i_first = (1..d.len().saturating_sub(1))
        .find(|&i| d[i] >= ss && d[i] >= d[i - 1] && d[i] >= d[i + 1])
        .unwrap_or(i_max);
    let d_min_after = d[i_first..].iter().copied().fold(f64::INFINITY, f64::min);
    Some(TipIn {
        time_s: t0,
        accel_before_m_s2: a0,
        accel_rise_m_s2: ss,
        delay_s: delay.max(0.0),
        overshoot_pct: 100.0 * (d_max - ss) / ss,
        sag_pct: 100.0 * ((ss - d_min_after) / ss).max(0.0),
        accel_peak_m_s2: a0 + d_max,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gain of the filter measured by running a sinusoid through it (steady-state amplitude).
    fn measured_gain(mut f: Filter, freq: f64, fs: f64) -> f64 {
        let n_settle = (fs * (20.0 / freq).max(10.0)) as usize;
        let n_meas = (fs * 10.0 / freq) as usize; // 10 periods
        let w = two_pi(freq) / fs;
        for k in 0..n_settle {
            f.process((w * k as f64).sin());
        }
        let (mut sy, mut sx) = (0.0, 0.0);
        for k in n_settle..n_settle + n_meas {
            let x = (w * k as f64).sin();
            let y = f.process(x);
            sy += y * y;
            sx += x * x;
        }
        (sy / sx).sqrt()
    }

    #[test]
    fn iso_wd_gains_from_simulated_sinusoids() {
        // ISO 2631-1 Table 3, Wd: 0.5 Hz 0.853, 1 Hz 1.011, 2 Hz 0.890, 4 Hz 0.512,
        // 8 Hz 0.253, 16 Hz 0.125.
        let fs = 1000.0;
        for (f, g) in [
            (0.5, 0.853),
            (1.0, 1.011),
            (2.0, 0.890),
            (4.0, 0.512),
            (8.0, 0.253),
            (16.0, 0.125),
        ] {
            let m = measured_gain(Filter::iso_wd(fs), f, fs);
            assert!((m / g - 1.0).abs() < 0.02, "{f} Hz: measured {m}, ISO {g}");
            // And at half the step (2 kHz).
            let m2 = measured_gain(Filter::iso_wd(2.0 * fs), f, 2.0 * fs);
            assert!((m2 / g - 1.0).abs() < 0.02, "{f} Hz at 2 kHz: {m2}");
            let analytic = Filter::iso_wd(fs).gain(f, fs);
            assert!((analytic - m).abs() < 2e-3, "{f} Hz: {analytic} vs {m}");
        }
    }

    #[test]
    fn band_pass_corners() {
        let fs = 1000.0;
        // Butterworth corners: −3 dB (0.7071) at 1 Hz and, the two sections each at the
        // other's corner being ≈ 1, ≈ 0.7071 at 32 Hz; the middle is ≈ 1.
        let g1 = measured_gain(Filter::band_pass_1_32(fs), 1.0, fs);
        let g32 = measured_gain(Filter::band_pass_1_32(fs), 32.0, fs);
        let g6 = measured_gain(Filter::band_pass_1_32(fs), 5.66, fs);
        let half_power = std::f64::consts::FRAC_1_SQRT_2;
        assert!((g1 - half_power).abs() < 0.01, "{g1}");
        assert!((g32 - half_power).abs() < 0.01, "{g32}");
        assert!((g6 - 1.0).abs() < 0.01, "{g6}");
    }

    #[test]
    fn rms_vdv_mtvv_of_synthetic_signals() {
        // x = A·sin(2π f t) for T = 10 s (whole periods): RMS = A/√2, ∫x⁴dt = 3A⁴T/8, so
        // VDV = A·(3T/8)^¼. A = 2, T = 10: RMS 1.41421, VDV = 2·3.75^¼ = 2.78316.
        let dt = 1e-3;
        let mut acc = VibrationAccumulator::new(dt, 1.0);
        for k in 0..10_000 {
            let t = k as f64 * dt;
            acc.push(t, 2.0 * (two_pi(2.0) * t).sin());
        }
        assert!((acc.rms() - 2.0f64.sqrt()).abs() < 1e-6, "{}", acc.rms());
        assert!((acc.vdv() - 2.78316).abs() < 1e-4, "{}", acc.vdv());
        assert!((acc.mtvv().0 - 2.0f64.sqrt()).abs() < 1e-3);
        // A 0.5 s pulse of 3 m/s² in 20 s of zeros: RMS = 3·√(0.5/20) = 0.474342,
        // VDV = 3·0.5^¼ = 2.52269, MTVV (1 s window) = 3·√0.5 = 2.12132, reached at the pulse's
        // end and held to 1 s after its start.
        let mut acc = VibrationAccumulator::new(dt, 1.0);
        for k in 0..20_000 {
            let t = k as f64 * dt;
            acc.push(t, if (5.0..5.5).contains(&t) { 3.0 } else { 0.0 });
        }
        assert!((acc.rms() - 0.474342).abs() < 1e-4, "{}", acc.rms());
        assert!((acc.vdv() - 2.52269).abs() < 1e-4, "{}", acc.vdv());
        let (m, tm) = acc.mtvv();
        assert!((m - 2.12132).abs() < 1e-3, "{m}");
        assert!((tm - 5.4995).abs() < 2e-3, "{tm}");
    }

    #[test]
    fn jerk_and_spikes() {
        let t: Vec<f64> = (0..500).map(|k| k as f64 * 0.01).collect();
        // A 1 m/s² step at 1 s and a −2 m/s² step at 3 s: jerk spikes 100 and −300 m/s³.
        let a: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 1.0 {
                    0.0
                } else if t < 3.0 {
                    1.0
                } else {
                    -2.0
                }
            })
            .collect();
        let j = jerk(&a, 0.01);
        let s = jerk_spikes(&t, &j, 2.0, 0.3, 5);
        assert_eq!(s.len(), 2);
        assert!((s[0].time_s - 1.0).abs() < 1e-9 && (s[0].jerk_m_s3 - 100.0).abs() < 1e-9);
        assert!((s[1].time_s - 3.0).abs() < 1e-9 && (s[1].jerk_m_s3 + 300.0).abs() < 1e-9);
    }

    #[test]
    fn tip_in_of_a_second_order_step_response() {
        // Δa(t) = 2·(1 − e^{−ζω t}(cos ω_d t + ζω/ω_d·sin ω_d t)) after a dead time of 0.1 s,
        // ζ = 0.2, ω = 10 rad/s: overshoot exp(−πζ/√(1−ζ²)) = 52.66 %, and the dip after the
        // first peak reaches 2·(1 − e^{−2π ζ/√(1−ζ²)}) → sag 27.73 %.
        let (z, w) = (0.2, 10.0);
        let wd = w * (1.0f64 - z * z).sqrt();
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
        let a: Vec<f64> = t
            .iter()
            .map(|&t| {
                let tau = t - 2.0 - 0.1;
                if tau <= 0.0 {
                    0.5
                } else {
                    0.5 + 2.0
                        * (1.0
                            - (-z * w * tau).exp()
                                * ((wd * tau).cos() + z * w / wd * (wd * tau).sin()))
                }
            })
            .collect();
        let r = tip_in(&t, &a, 2.0, 5.0).unwrap();
        assert!((r.accel_before_m_s2 - 0.5).abs() < 1e-12);
        assert!(
            (r.accel_rise_m_s2 - 2.0).abs() < 1e-3,
            "{}",
            r.accel_rise_m_s2
        );
        let over = 100.0 * (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
        assert!(
            (r.overshoot_pct - over).abs() < 0.5,
            "{} vs {over}",
            r.overshoot_pct
        );
        let sag = 100.0 * (-2.0 * std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
        assert!((r.sag_pct - sag).abs() < 0.5, "{} vs {sag}", r.sag_pct);
        // 10 % of the rise: dead time plus the time of the 10 % crossing of the response.
        assert!(r.delay_s > 0.1 && r.delay_s < 0.16, "{}", r.delay_s);
    }
}
