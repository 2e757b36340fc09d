//! Co-state shooting as a state machine: it proposes one probe (λ(0) and a tie rule) at a time
//! and is fed the probe's final SOC. The CPU reference drives it with [`super::pmp::pmp_march`]
//! one probe after another; the GPU sweep drives one machine per design and evaluates the
//! probes of every design in one dispatch — so both backends shoot exactly alike.
//!
//! f(λ0) = SOC(t_f) − target falls as λ0 rises (a cheaper battery is drawn more), roughly as
//! [`SLOPE`] · ln(λ0 / λ0*) near the root λ0*, and flat where SOC runs into its window. Phases:
//! 1. the energy-equivalent guess; 2. a bracket grown geometrically from it, its first step
//!    what the slope says f asks for (half again, to bracket at once; [`SLOPE_DOWN`] below
//!    the guess), then tripling;
//! 3. Illinois false position on the bracket, bisecting every [`BISECT_EVERY`]th step (against
//!    stalling on a steppy f) and whenever the secant leaves it;
//! 4. when the bracket has shrunk to a jump of f across the band (candidates of several steps
//!    tied, as on a singular arc; [`JUMP_WIDTH`]) — λ0 held, bisection on the SOC that ties
//!    break toward, the band of ε-minimisers of H from [`TIE_FIRST_BAND_KG_S`] (1e-7 kg/s)
//!    widened tenfold up to 1e-6 kg/s, and only where those fail, the narrower bands from the
//!    probes' own (1e-9 kg/s by default) up to it.
//!    Each band probes the tie SOC at the target, then at its extreme on the side that moves f
//!    toward the root, and is given up for the next at once if even that leaves f on the same
//!    side; otherwise it bisects between the two — and, where f jumps across the bracket by
//!    more than [`TIE_WIDE_JUMP`], gives the band up once [`TIE_STALL_STEPS`] bisections in a
//!    row find f near the bracket's ends again.

use super::pmp::{March, Shot, Tie};

/// One probe to evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Probe {
    pub lambda0: f64,
    pub tie: Tie,
}

/// Where a band of the tie phase stands.
#[derive(Debug, Clone, Copy, PartialEq)]
enum TieStage {
    /// Probing the tie SOC at the target.
    Mid,
    /// Probing the tie SOC at its extreme below (`true`) or above the target.
    Extreme(bool),
    /// Bisecting the tie SOC on [t_lo, t_hi].
    Bisect,
}

/// Phase 2: the bracket grown upward (f > 0 so far) or downward (f < 0 so far) from `edge`,
/// the last λ0 probed, where f was `f_edge`.
#[derive(Debug, Clone)]
struct Expansion {
    up: bool,
    step: f64,
    edge: f64,
    f_edge: f64,
}

/// Phase 3: Illinois false position on the bracket [lo, hi].
#[derive(Debug, Clone)]
struct Bracket {
    lo: f64,
    f_lo: f64,
    hi: f64,
    f_hi: f64,
    /// The end moved last: −1 lo, 1 hi, 0 none yet.
    side: i8,
    /// False-position steps taken.
    n: u32,
    /// f as marched (not halved) at lo and hi.
    raw: (f64, f64),
}

/// Phase 4: one band of the tie phase, λ0 held at `lambda_star`, bisecting the tie SOC on
/// [t_lo, t_hi]; `lo` and `hi` are the bracket it started from.
#[derive(Debug, Clone)]
struct TieSearch {
    lambda_star: f64,
    band: f64,
    t_lo: f64,
    t_hi: f64,
    count: u32,
    lo: f64,
    hi: f64,
    stage: TieStage,
    /// In the bands narrower than [`TIE_FIRST_BAND_KG_S`], tried once the wider ones fail.
    narrow: bool,
    /// f as marched at the bracket's two ends, and how many of this band's bisections in a
    /// row have found f near one of them again (counted where f jumps by more than
    /// [`TIE_WIDE_JUMP`]; at [`TIE_STALL_STEPS`] the band is given up).
    ends: (f64, f64),
    stalled: u32,
}

#[derive(Debug, Clone)]
enum Phase {
    Start,
    Expand(Expansion),
    Illinois(Bracket),
    Tie(TieSearch),
    Done,
}

/// The shooting of one design.
#[derive(Debug, Clone)]
pub struct Shooter {
    target: f64,
    tol: f64,
    max_iterations: u32,
    guess: f64,
    scale: f64,
    tie_band: f64,
    phase: Phase,
    pending: Option<Probe>,
    iterations: u32,
    evaluations: u64,
    best: Option<(Probe, March)>,
    closest_tie: Option<(Probe, March)>,
    result: Option<Shot>,
}

/// Widest band of ε-minimisers the tie phase tries, kg/s.
pub const MAX_TIE_BAND_KG_S: f64 = 1e-6;
/// Band the tie phase starts at (or the probes' own band, if wider), kg/s; the bands below it,
/// from the probes' own up, come last, once the wider ones have failed: they seldom share out a
/// jump of f that the wider ones cannot, but now and then a design meets the tolerance only in
/// them. Within 1e-7 kg/s of the least H, ties move fuel by at most 0.14 g on UDDS.
pub const TIE_FIRST_BAND_KG_S: f64 = 1e-7;
/// Tie-SOC bisections per band: the tie SOC to 2⁻¹² of its half range (1.2e-4), finer than
/// the charge-sustaining tolerance; a band that helps at all typically meets the tolerance
/// within 10.
const TIE_STEPS_PER_BAND: u32 = 12;
/// Jump of f across the bracket, in SOC, past which a tie band's bisections that keep finding f
/// near one of the bracket's ends ([`TIE_STALL_F`], [`TIE_STALL_STEPS`] in a row) give the band
/// up for the next. Jumps that large mostly come of one side's SOC running into the window's
/// ceiling (packs of one or two strings), where the bisections find f only near the two ends;
/// on the analytic sliding arc (`tests/optimal.rs`) f jumps by 0.28 and the first band's
/// bisections find values between at once, so the band is kept. Only the band is given up,
/// not the whole tie phase: a later band may still share the jump out. A lower threshold leaves
/// hopeless bands sooner at the risk of leaving one that would have met the tolerance.
pub const TIE_WIDE_JUMP: f64 = 0.05;
/// How near f at one of the bracket's ends a bisection's f counts as found again (ten times the
/// default tolerance; f found near the ends typically lies within 0.004 of them).
const TIE_STALL_F: f64 = 0.01;
/// Bisections in a row finding f near the bracket's ends after which a band is given up.
pub const TIE_STALL_STEPS: u32 = 3;
/// Every how many false-position steps one bisects instead.
const BISECT_EVERY: u32 = 8;
/// Width of the bracket, relative to the guess, below which f is taken to jump across it:
/// eight f32 ulps of λ0, about the finest a GPU probe (λ0 in f32) resolves.
const JUMP_WIDTH: f64 = 1e-6;
/// dSOC(t_f)/d ln|λ0| near the root, typical of the designs of `random_designs` on UDDS
/// (0.66–0.76, `examples/shoot_trace`): sizes the bracket's first step.
pub const SLOPE: f64 = 0.7;
/// The same for roots below the guess (SOC(t_f) short of the target at the guess, typically
/// the larger engines): 2.6–3.1 from the guess to the root on UDDS (`examples/march_stats`
/// with DESIGNS=1). Sized by [`SLOPE`], the first step there would overshoot the root several
/// times over and run SOC into the window's ceiling, where the steps search every candidate.
pub const SLOPE_DOWN: f64 = 3.0;

/// f of the plain probe at λ*, at the tie SOC the target: of f at the bracket's two ends
/// (`ends`), the one nearer the root (λ* is that end).
fn f_star(ends: (f64, f64)) -> f64 {
    if ends.0.abs() < ends.1.abs() {
        ends.0
    } else {
        ends.1
    }
}

impl Expansion {
    /// The bracket's first step from the guess `l`, where f was `f`: f ≈ SLOPE · ln(λ0/λ0*),
    /// so the step that would reach the root, half again. Steeper below the guess (f < 0),
    /// where a step too long runs SOC into the window's ceiling.
    fn first(l: f64, f: f64, scale: f64) -> Expansion {
        let slope = if f > 0.0 { SLOPE } else { SLOPE_DOWN };
        let step = (1.5 * f.abs() / slope).clamp(0.02, 0.5) * scale;
        Expansion {
            up: f > 0.0,
            step,
            edge: l,
            f_edge: f,
        }
    }

    /// The λ0 to probe next: one step beyond the edge.
    fn next_lambda(&self) -> f64 {
        if self.up {
            self.edge + self.step
        } else {
            self.edge - self.step
        }
    }

    /// Whether f at the probe has changed sign from the edge's: the root is bracketed.
    fn crossed(&self, f: f64) -> bool {
        if self.up {
            f < 0.0
        } else {
            f > 0.0
        }
    }

    /// The bracket between the edge and the probe at `l` (f there `f`) that crossed.
    fn bracket(&self, l: f64, f: f64) -> Bracket {
        let (lo, f_lo, hi, f_hi) = if self.up {
            (self.edge, self.f_edge, l, f)
        } else {
            (l, f, self.edge, self.f_edge)
        };
        Bracket {
            lo,
            f_lo,
            hi,
            f_hi,
            side: 0,
            n: 0,
            raw: (f_lo, f_hi),
        }
    }

    /// The growth on from the probe at `l` (f there `f`), that did not cross: the step tripled.
    fn grown(&self, l: f64, f: f64) -> Expansion {
        Expansion {
            up: self.up,
            step: self.step * 3.0,
            edge: l,
            f_edge: f,
        }
    }
}

impl Bracket {
    /// Whether the bracket has shrunk to a jump of f across the band: narrower than
    /// [`JUMP_WIDTH`] relative to `scale`.
    fn is_jump(&self, scale: f64) -> bool {
        (self.hi - self.lo).abs() <= JUMP_WIDTH * scale
    }

    /// The end nearer the root (the smaller |f| as marched): λ* of the tie phase.
    fn lambda_star(&self) -> f64 {
        if self.raw.0.abs() < self.raw.1.abs() {
            self.lo
        } else {
            self.hi
        }
    }

    /// Counts a false-position step and gives its λ0: the secant's root, or the midpoint every
    /// [`BISECT_EVERY`]th step and whenever the secant leaves the bracket.
    fn next_lambda(&mut self) -> f64 {
        self.n += 1;
        let (lo, f_lo, hi, f_hi) = (self.lo, self.f_lo, self.hi, self.f_hi);
        let secant = hi - f_hi * (hi - lo) / (f_hi - f_lo);
        let inside = secant > lo.min(hi) && secant < lo.max(hi);
        if inside && !self.n.is_multiple_of(BISECT_EVERY) {
            secant
        } else {
            0.5 * (lo + hi)
        }
    }

    /// Moves the end on f's side to the probe at `l` (f there `f`); where the same end moves
    /// twice in a row, the other end's f is halved (Illinois).
    fn narrow(&mut self, l: f64, f: f64) {
        if f > 0.0 {
            if self.side == -1 {
                self.f_hi *= 0.5;
            }
            self.lo = l;
            self.f_lo = f;
            self.raw.0 = f;
            self.side = -1;
        } else {
            if self.side == 1 {
                self.f_lo *= 0.5;
            }
            self.hi = l;
            self.f_hi = f;
            self.raw.1 = f;
            self.side = 1;
        }
    }
}

impl TieSearch {
    /// Whether this band is over: its bisections spent, its tie-SOC interval closed, or its
    /// bisections stalled at the bracket's ends ([`TIE_STALL_STEPS`]).
    fn spent(&self) -> bool {
        self.count >= TIE_STEPS_PER_BAND
            || self.t_hi - self.t_lo <= 1e-9
            || self.stalled >= TIE_STALL_STEPS
    }

    /// The probe of this band's stage: λ* with the tie SOC at `target`, at an extreme, or
    /// halfway along [t_lo, t_hi].
    fn probe(&self, target: f64) -> Probe {
        let soc = match self.stage {
            TieStage::Mid => target,
            TieStage::Extreme(true) => self.t_lo,
            TieStage::Extreme(false) => self.t_hi,
            TieStage::Bisect => 0.5 * (self.t_lo + self.t_hi),
        };
        Probe {
            lambda0: self.lambda_star,
            tie: Tie {
                soc,
                band_kg_s: self.band,
            },
        }
    }

    /// Takes in f of the probe at tie SOC `t` (`target` the shooting's).
    fn fed(&mut self, target: f64, t: f64, f: f64) {
        let (stage, count) = match self.stage {
            // Ties broken the other way next, all the way.
            TieStage::Mid => (TieStage::Extreme(f > 0.0), self.count + 1),
            TieStage::Extreme(low) => {
                if (f > 0.0) == low {
                    // Even ties broken all the way leave f on the same side: this band cannot
                    // help.
                    (TieStage::Bisect, TIE_STEPS_PER_BAND)
                } else {
                    // The root lies between the extreme and the target.
                    if low {
                        self.t_hi = target;
                    } else {
                        self.t_lo = target;
                    }
                    (TieStage::Bisect, self.count + 1)
                }
            }
            TieStage::Bisect => {
                self.bisected(t, f);
                (TieStage::Bisect, self.count + 1)
            }
        };
        self.stage = stage;
        self.count = count;
    }

    /// Halves [t_lo, t_hi] at the bisection's tie SOC `t` by the sign of f there, and counts
    /// whether f was found near the bracket's ends again.
    fn bisected(&mut self, t: f64, f: f64) {
        if f > 0.0 {
            self.t_hi = t;
        } else {
            self.t_lo = t;
        }
        // Across a jump wider than ties share out here, bisections that keep finding f at the
        // bracket's ends find nothing between them: the band is given up (next_probe) after
        // TIE_STALL_STEPS of them.
        let ends = self.ends;
        let wide = (ends.0 - ends.1).abs() > TIE_WIDE_JUMP;
        let again = (f - ends.0).abs() <= TIE_STALL_F || (f - ends.1).abs() <= TIE_STALL_F;
        self.stalled = if wide && again { self.stalled + 1 } else { 0 };
    }
}

impl Shooter {
    /// A shooting toward `target` starting from `guess` (see `pmp_lambda_guess`), with the
    /// tolerance, iteration limit and tie band of `opt`.
    pub fn with_params(guess: f64, target: f64, opt: &super::OptimalParams) -> Shooter {
        Shooter::new(
            guess,
            target,
            opt.soc_tolerance,
            opt.max_iterations,
            opt.tie_kg_s,
        )
    }

    /// A shooting toward `target` starting from `guess` (see `pmp_lambda_guess`).
    pub fn new(guess: f64, target: f64, tol: f64, max_iterations: u32, tie_band: f64) -> Shooter {
        Shooter {
            target,
            tol,
            max_iterations,
            guess,
            scale: guess.abs().max(1e-6),
            tie_band,
            phase: Phase::Start,
            pending: None,
            iterations: 0,
            evaluations: 0,
            best: None,
            closest_tie: None,
            result: None,
        }
    }

    fn plain(&self, lambda0: f64) -> Probe {
        Probe {
            lambda0,
            tie: Tie {
                soc: self.target,
                band_kg_s: self.tie_band,
            },
        }
    }

    /// The tie phase at `band`, from its first probe (the tie SOC at the target), or from the
    /// extreme in the plain band, where the plain probe at λ* gave f at the target already (f at
    /// the bracket's end nearer the root, `ends`: f at lo and hi).
    fn tie_band_start(
        &self,
        lambda_star: f64,
        band: f64,
        (lo, hi): (f64, f64),
        narrow: bool,
        ends: (f64, f64),
    ) -> Phase {
        let stage = if band == self.tie_band {
            TieStage::Extreme(f_star(ends) > 0.0)
        } else {
            TieStage::Mid
        };
        Phase::Tie(TieSearch {
            narrow,
            lambda_star,
            band,
            t_lo: self.target - 0.5,
            t_hi: self.target + 0.5,
            count: 0,
            lo,
            hi,
            stage,
            ends,
            stalled: 0,
        })
    }

    /// The next probe to evaluate, or None when the shooting is over (see [`Shooter::shot`]).
    pub fn next_probe(&mut self) -> Option<Probe> {
        if self.result.is_some() {
            return None;
        }
        if let Some(p) = self.pending {
            return Some(p);
        }
        match self.phase.clone() {
            Phase::Start => self.propose(self.plain(self.guess)),
            Phase::Expand(e) => self.propose(self.plain(e.next_lambda())),
            Phase::Illinois(b) => self.next_in_bracket(b),
            Phase::Tie(s) => self.next_in_tie(s),
            Phase::Done => None,
        }
    }

    /// Holds `probe` as the pending one and returns it.
    fn propose(&mut self, probe: Probe) -> Option<Probe> {
        self.pending = Some(probe);
        Some(probe)
    }

    /// The next false-position probe on `b`; or, once the bracket has shrunk to a jump, the tie
    /// phase's first; or None where the iterations are spent.
    fn next_in_bracket(&mut self, mut b: Bracket) -> Option<Probe> {
        if self.iterations >= self.max_iterations {
            self.finish_bracket(b.lo, b.hi);
            return None;
        }
        if b.is_jump(self.scale) {
            let band = self.tie_band.max(TIE_FIRST_BAND_KG_S);
            self.phase = self.tie_band_start(b.lambda_star(), band, (b.lo, b.hi), false, b.raw);
            return self.next_probe();
        }
        let l = b.next_lambda();
        self.phase = Phase::Illinois(b);
        self.propose(self.plain(l))
    }

    /// The next probe of the tie band `s`; or the next band's first, once `s` is over; or None
    /// where the bands or the iterations are spent.
    fn next_in_tie(&mut self, s: TieSearch) -> Option<Probe> {
        // The wide bands, then (from the plain band) the narrow ones.
        let plain = self.tie_band.max(1e-12);
        let wide_done = s.band > MAX_TIE_BAND_KG_S * (1.0 + 1e-9);
        let narrow_done = s.narrow && s.band >= TIE_FIRST_BAND_KG_S * (1.0 - 1e-9);
        let no_narrow = plain >= TIE_FIRST_BAND_KG_S * (1.0 - 1e-9);
        if self.iterations >= self.max_iterations || narrow_done || (wide_done && no_narrow) {
            self.finish_tie(s.lo, s.hi, s.lambda_star);
            return None;
        }
        if wide_done {
            self.phase = self.tie_band_start(s.lambda_star, plain, (s.lo, s.hi), true, s.ends);
            return self.next_probe();
        }
        if s.spent() {
            let next =
                self.tie_band_start(s.lambda_star, s.band * 10.0, (s.lo, s.hi), s.narrow, s.ends);
            self.phase = next;
            return self.next_probe();
        }
        self.propose(s.probe(self.target))
    }

    /// Feeds the outcome of the probe last returned by [`Shooter::next_probe`].
    pub fn feed(&mut self, m: March) {
        let Some(p) = self.pending.take() else {
            return;
        };
        self.iterations += 1;
        self.evaluations += m.evaluations;
        let f = m.soc_final - self.target;
        self.keep_closest(p, m, f);
        if self.settled(p, m, f) {
            return;
        }
        let l = p.lambda0;
        match self.phase.clone() {
            Phase::Start => self.phase = Phase::Expand(Expansion::first(l, f, self.scale)),
            Phase::Expand(e) => self.expanded(e, l, f),
            Phase::Illinois(mut b) => {
                b.narrow(l, f);
                self.phase = Phase::Illinois(b);
            }
            Phase::Tie(mut s) => {
                s.fed(self.target, p.tie.soc, f);
                self.phase = Phase::Tie(s);
            }
            Phase::Done => {}
        }
    }

    /// Keeps the probe `p` (f there `f`) where it is the closest to the target so far: among
    /// the tie phase's probes (`closest_tie`) or among the others (`best`).
    fn keep_closest(&mut self, p: Probe, m: March, f: f64) {
        let in_tie = matches!(self.phase, Phase::Tie(_));
        let slot = if in_tie {
            &mut self.closest_tie
        } else {
            &mut self.best
        };
        if slot
            .as_ref()
            .is_none_or(|(_, b)| f.abs() < (b.soc_final - self.target).abs())
        {
            *slot = Some((p, m));
        }
    }

    /// Ends the shooting where the probe `p` settles it: no admissible control, or f within the
    /// tolerance. Returns whether it ended.
    fn settled(&mut self, p: Probe, m: March, f: f64) -> bool {
        if let Some(k) = m.stuck_at {
            let reason = format!("no admissible control at step {k} (battery voltage limit)");
            self.done(p, m, false, Some(reason));
            return true;
        }
        if f.abs() <= self.tol {
            self.done(p, m, true, None);
            return true;
        }
        false
    }

    /// Takes in the expansion's probe at `l` (f there `f`): the bracket found, or given up
    /// (too far from the guess, or the iterations spent), or grown on.
    fn expanded(&mut self, e: Expansion, l: f64, f: f64) {
        if e.crossed(f) {
            self.phase = Phase::Illinois(e.bracket(l, f));
        } else if (l - self.guess).abs() > 64.0 * self.scale
            || self.iterations >= self.max_iterations
        {
            self.finish_unbracketed(e.up, l, f);
        } else {
            self.phase = Phase::Expand(e.grown(l, f));
        }
    }

    /// Ends the shooting without a bracket: f kept its sign (`up`: above the target) out to
    /// the probe at `l` (f there `f`).
    fn finish_unbracketed(&mut self, up: bool, l: f64, f: f64) {
        let reason = if up {
            format!("cannot be made charge-sustaining: SOC(t_f) − SOC(0) stays at +{f:.4} or more even at λ0 = {l:.4} kg (the battery is barely used)")
        } else {
            format!("cannot be made charge-sustaining: SOC(t_f) − SOC(0) stays at {f:.4} or less even at λ0 = {l:.4} kg (the engine and ISA cannot recharge the battery on this cycle)")
        };
        let (bp, bm) = self.best.expect("a probe was fed");
        self.done(bp, bm, false, Some(reason));
    }

    fn done(&mut self, p: Probe, m: March, converged: bool, reason: Option<String>) {
        self.phase = Phase::Done;
        self.result = Some(Shot {
            lambda0: p.lambda0,
            tie: p.tie,
            iterations: self.iterations,
            converged,
            soc_final: m.soc_final,
            fuel_kg: m.fuel_kg,
            evaluations: self.evaluations,
            reason,
        });
    }

    fn finish_bracket(&mut self, lo: f64, hi: f64) {
        let (p, m) = self.best.expect("a probe was fed");
        let reason = format!(
            "shooting did not reach |SOC(t_f) − SOC(0)| ≤ {}: closest {:+.4} at λ0 = {:.6} kg after {} simulations (SOC(t_f) jumps across the band between λ0 = {lo:.6} and {hi:.6})",
            self.tol,
            m.soc_final - self.target,
            p.lambda0,
            self.iterations
        );
        self.done(p, m, false, Some(reason));
    }

    fn finish_tie(&mut self, lo: f64, hi: f64, lambda_star: f64) {
        let better = match (&self.closest_tie, &self.best) {
            (Some((_, t)), Some((_, b))) => {
                (t.soc_final - self.target).abs() < (b.soc_final - self.target).abs()
            }
            (Some(_), None) => true,
            _ => false,
        };
        if better {
            let (p, m) = self.closest_tie.expect("checked");
            let reason = format!(
                "shooting did not reach |SOC(t_f) − SOC(0)| ≤ {}: closest {:+.4} at λ0 = {lambda_star:.6} kg after {} simulations (SOC(t_f) jumps across the band there)",
                self.tol,
                m.soc_final - self.target,
                self.iterations
            );
            self.done(p, m, false, Some(reason));
        } else {
            self.finish_bracket(lo, hi);
        }
    }

    /// The result, once [`Shooter::next_probe`] has returned None.
    pub fn shot(&self) -> Option<&Shot> {
        self.result.as_ref()
    }

    /// Probes fed so far.
    pub fn iterations(&self) -> u32 {
        self.iterations
    }

    /// What the shooting would do next were the pending probe to end with SOC above (`above`)
    /// or below the target by more than the tolerance: the shooting so fed, and the probe it
    /// would ask for. None when there is no pending probe or it would end. The GPU sweep
    /// marches such probes on lanes that would otherwise idle; where the sign alone decides
    /// the next probe (growing the bracket, bisecting the tie SOC) the guess is right, and a
    /// probe is only ever used if the shooting asks for exactly it.
    pub fn speculate(&self, above: bool) -> Option<(Shooter, Probe)> {
        self.pending?;
        let mut s = self.clone();
        let off = 4.0 * self.tol.max(1e-12);
        s.feed(March {
            soc_final: if above {
                self.target + off
            } else {
                self.target - off
            },
            fuel_kg: 0.0,
            evaluations: 0,
            stuck_at: None,
        });
        let p = s.next_probe()?;
        Some((s, p))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A monotone f(λ0) with a jump across the band at λ0 = −0.5 (the tie phase is reached):
    /// speculating on the sign of each probe predicts the next probe whenever the phase's next
    /// step depends on the sign alone, and the shooting ends the same either way.
    #[test]
    fn speculation_predicts_sign_driven_probes() {
        let f = |p: &Probe| {
            let base = if p.lambda0 < -0.5 { 0.01 } else { -0.01 };
            // In the tie phase the tie SOC apportions the jump (elsewhere it is the target).
            0.7 + base + 0.2 * (p.tie.soc - 0.7)
        };
        let mut sh = Shooter::new(-1.0, 0.7, 1e-4, 150, 1e-9);
        let (mut tie_steps, mut predicted, mut probes) = (0, 0, 0);
        while let Some(p) = sh.next_probe() {
            probes += 1;
            let soc = f(&p);
            let guess = sh.speculate(soc > 0.7).map(|(_, q)| q);
            sh.feed(March {
                soc_final: soc,
                fuel_kg: 1.0,
                evaluations: 1,
                stuck_at: None,
            });
            if let Some(next) = sh.clone().next_probe() {
                // Within the tie phase the next probe follows from the sign alone (its first
                // probe follows from the values at the bracket's ends).
                let plain = p.tie.soc == 0.7 && p.tie.band_kg_s == 1e-9;
                if p.lambda0 == next.lambda0 && !plain {
                    tie_steps += 1;
                    if guess == Some(next) {
                        predicted += 1;
                    }
                }
            }
        }
        let shot = sh.shot().unwrap();
        assert!(shot.converged, "{shot:?}");
        assert!(tie_steps >= 3, "{tie_steps} tie steps of {probes} probes");
        assert_eq!(predicted, tie_steps);
    }

    /// Runs a shooting from guess −1 toward SOC 0.7 (tolerance 1e-3) on `f`; returns the shot
    /// and every probe.
    fn shoot(f: impl Fn(&Probe) -> f64) -> (Shot, Vec<Probe>) {
        shoot_in_band(f, 1e-9)
    }

    /// [`shoot`] with the probes' tie band `tie_band` kg/s.
    fn shoot_in_band(f: impl Fn(&Probe) -> f64, tie_band: f64) -> (Shot, Vec<Probe>) {
        let mut sh = Shooter::new(-1.0, 0.7, 1e-3, 150, tie_band);
        let mut probes = Vec::new();
        while let Some(p) = sh.next_probe() {
            probes.push(p);
            sh.feed(March {
                soc_final: f(&p),
                fuel_kg: 1.0,
                evaluations: 1,
                stuck_at: None,
            });
        }
        (sh.shot().unwrap().clone(), probes)
    }

    /// f = SLOPE · ln(λ0/λ0*) (SLOPE_DOWN for a root below the guess), flat beyond +0.1 and
    /// −0.2 where SOC runs into its window (the shape of a real design's): a root within 15 %
    /// above the guess, or 6 % below it (f at the guess within the window), is bracketed by the
    /// first step and met within 5 simulations.
    #[test]
    fn a_root_near_the_guess_is_met_within_five_probes() {
        for root in [-0.85, -0.88, -0.9, -0.95, -1.02, -1.04, -1.06] {
            let slope = if root > -1.0 { SLOPE } else { SLOPE_DOWN };
            let (shot, probes) =
                shoot(|p: &Probe| 0.7 + (slope * (p.lambda0 / root).ln()).clamp(-0.2, 0.1));
            assert!(shot.converged, "root {root}: {shot:?}");
            assert!(
                probes.len() <= 5,
                "root {root}: {} probes {probes:?}",
                probes.len()
            );
            assert!((shot.lambda0 / root - 1.0).abs() < 1e-3 / slope * 1.01);
        }
    }

    /// A jump of f across the band at λ0 = −0.9 that only the widest band's ties can share
    /// out: the tie phase starts at TIE_FIRST_BAND_KG_S (the plain band 1e-9 and 1e-8 are not
    /// tried once a wider one meets the tolerance), and each band that cannot help costs what
    /// shows it — two probes (at the target, then ties broken all the way), or one where the
    /// probes' own band is the first (f at the target known from the bracket) — before the
    /// widest one meets the tolerance.
    #[test]
    fn a_band_that_cannot_help_is_left_after_showing_it() {
        let f = |p: &Probe| {
            let base = if p.lambda0 < -0.9 { 0.01 } else { -0.01 };
            let share = if p.tie.band_kg_s > 5e-7 { 0.2 } else { 0.0 };
            0.7 + base + share * (p.tie.soc - 0.7)
        };
        for (plain, tried_first) in [(1e-9, 2), (1e-7, 1)] {
            let (shot, probes) = shoot_in_band(f, plain);
            assert!(shot.converged, "{shot:?}");
            assert_eq!(shot.tie.band_kg_s, 1e-6, "{shot:?}");
            let in_band = |b: f64| probes.iter().filter(|p| p.tie.band_kg_s == b).count();
            let tied = |b: f64| {
                probes
                    .iter()
                    .filter(|p| p.tie.band_kg_s == b && p.tie.soc != 0.7)
                    .count()
            };
            // No tie SOC other than the target in the plain band below the first; in the
            // first band, what shows it cannot help.
            assert_eq!(tied(plain), if plain < 1e-7 { 0 } else { 1 }, "{probes:?}");
            assert_eq!(in_band(1e-8), 0, "{probes:?}");
            let first = if plain < 1e-7 {
                in_band(1e-7)
            } else {
                tied(1e-7)
            };
            assert_eq!(first, tried_first, "{probes:?}");
            // f at tie SOC t: ±0.01 + 0.2 (t − 0.7) meets 1e-3 for |t − 0.7 ∓ 0.05| ≤ 0.005.
            assert!((shot.tie.soc - 0.7).abs() > 0.044 && (shot.tie.soc - 0.7).abs() < 0.056);
        }
    }

    /// A jump of f across the bracket wider than TIE_WIDE_JUMP (+0.10 / −0.02, SOC running into
    /// its ceiling on one side) that no tie SOC shares out: in each band whose extreme crosses
    /// the target, the bisections keep finding f at the ends, and after TIE_STALL_STEPS of them
    /// the band is given up, rather than after all 12 bisections. A jump as wide that the ties
    /// do share out (as on the analytic sliding arc) is still met, and so is a narrower one
    /// where they do only in a later band.
    #[test]
    fn a_wide_jump_ties_cannot_share_gives_each_band_up_early() {
        let steppy = |p: &Probe| {
            let high = p.lambda0 < -0.9 || (p.tie.band_kg_s > 5e-8 && p.tie.soc > 0.75);
            0.7 + if high { 0.1 } else { -0.02 }
        };
        let (shot, probes) = shoot(steppy);
        assert!(!shot.converged, "{shot:?}");
        let in_band = |b: f64| probes.iter().filter(|p| p.tie.band_kg_s == b).count();
        // Each wide band: its target and extreme, then TIE_STALL_STEPS bisections.
        for band in [1e-7, 1e-6] {
            assert_eq!(in_band(band), 2 + TIE_STALL_STEPS as usize, "{probes:?}");
        }
        // The same jump, shared out by the tie SOC: met in the first band.
        let (shot, _) = shoot(|p: &Probe| {
            let base = if p.lambda0 < -0.9 { 0.1 } else { -0.02 };
            let share = if p.tie.band_kg_s > 5e-8 { 0.5 } else { 0.0 };
            0.7 + base + share * (p.tie.soc - 0.7)
        });
        assert!(shot.converged, "{shot:?}");
        assert_eq!(shot.tie.band_kg_s, 1e-7, "{shot:?}");
        // A wide jump that only band 1e-6 shares out, the first band's bisections stalling.
        let (shot, probes) = shoot(|p: &Probe| {
            let base = if p.lambda0 < -0.9 { 0.1 } else { -0.02 };
            let share = if p.tie.band_kg_s > 5e-7 { 0.5 } else { 0.0 };
            let high = p.tie.band_kg_s > 5e-8 && p.tie.band_kg_s < 5e-7 && p.tie.soc > 0.75;
            0.7 + if high {
                0.1
            } else {
                base + share * (p.tie.soc - 0.7)
            }
        });
        assert!(shot.converged, "{shot:?} {probes:?}");
        assert_eq!(shot.tie.band_kg_s, 1e-6, "{shot:?}");
    }

    /// The same jump shared out only by the ties of band 1e-8: the wide bands fail first (two
    /// probes each), then the narrow ones are tried from the plain band up (one probe in it, f
    /// at the target known), and 1e-8 meets the tolerance.
    #[test]
    fn the_narrow_bands_come_last() {
        let (shot, probes) = shoot(|p: &Probe| {
            let base = if p.lambda0 < -0.9 { 0.01 } else { -0.01 };
            let share = if (p.tie.band_kg_s - 1e-8).abs() < 1e-12 {
                0.2
            } else {
                0.0
            };
            0.7 + base + share * (p.tie.soc - 0.7)
        });
        assert!(shot.converged, "{shot:?}");
        assert_eq!(shot.tie.band_kg_s, 1e-8, "{shot:?}");
        // The bands of the tie probes (those off the target, and every probe of a band other
        // than the plain one), in the order tried.
        let mut order: Vec<f64> = Vec::new();
        for p in &probes {
            let b = p.tie.band_kg_s;
            let tie = b != 1e-9 || p.tie.soc != 0.7;
            if tie && order.last() != Some(&b) {
                order.push(b);
            }
        }
        assert_eq!(order, [1e-7, 1e-6, 1e-9, 1e-8], "{probes:?}");
        let in_band = |b: f64| probes.iter().filter(|p| p.tie.band_kg_s == b).count();
        assert_eq!(in_band(1e-7), 2, "{probes:?}");
        assert_eq!(in_band(1e-6), 2, "{probes:?}");
        let tied_plain = probes
            .iter()
            .filter(|p| p.tie.band_kg_s == 1e-9 && p.tie.soc != 0.7)
            .count();
        assert_eq!(tied_plain, 1, "{probes:?}");
    }
}
