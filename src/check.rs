//! The checks every input shares: what range a numeric key may take ([`Range`], documented with
//! each component's keys in `model::<component>`), and how a number is quoted in a message.

/// What a parameter may be.
#[derive(Debug, Clone, Copy)]
pub enum Range {
    Finite,
    Positive,
    NonNegative,
    /// In (0, 1].
    Fraction,
    /// In [0, 1].
    UnitInterval,
    /// In [lo, hi]: the range within which the model is plausible for the key (documented with
    /// the key).
    Within(f64, f64),
}

impl Range {
    /// Why `x` is out of range, or None.
    pub fn violated(self, x: f64) -> Option<String> {
        if !x.is_finite() {
            return Some("is not a finite number".into());
        }
        let why = match self {
            Range::Finite => return None,
            Range::Positive if x <= 0.0 => "must be greater than 0".to_string(),
            Range::NonNegative if x < 0.0 => "must not be negative".to_string(),
            Range::Fraction if !(x > 0.0 && x <= 1.0) => "must be in (0, 1]".to_string(),
            Range::UnitInterval if !(0.0..=1.0).contains(&x) => "must be in [0, 1]".to_string(),
            Range::Within(lo, hi) if !(lo..=hi).contains(&x) => format!(
                "is outside the plausible range [{}, {}] of the model",
                show(lo),
                show(hi)
            ),
            _ => return None,
        };
        Some(why)
    }
}

/// A number for a message: plain for everyday magnitudes, in exponent form for very large or
/// very small ones (1e30 rather than thirty-one digits).
pub fn show(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}
