//! Errors of parameter validation: which field, which value, which range.

use core::fmt;

/// The set of values a parameter may take.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Domain {
    /// A finite number greater than zero: (0, +∞).
    Positive,
    /// A finite number zero or greater: [0, +∞).
    NonNegative,
    /// Any finite number.
    Finite,
    /// A finite number in the closed interval [min, max].
    Closed {
        /// Lower bound, inclusive.
        min: f64,
        /// Upper bound, inclusive.
        max: f64,
    },
}

impl Domain {
    /// Whether `v` lies in this domain (NaN and infinities never do).
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && match *self {
                Domain::Positive => v > 0.0,
                Domain::NonNegative => v >= 0.0,
                Domain::Finite => true,
                Domain::Closed { min, max } => v >= min && v <= max,
            }
    }
}

impl Domain {
    /// The range in interval notation, as a table shows it: `(0, ∞)`, `[0, 10]`, `(−∞, ∞)`.
    pub fn interval(&self) -> Interval {
        Interval(*self)
    }
}

/// [`Domain::interval`]'s text.
#[derive(Debug, Clone, Copy)]
pub struct Interval(Domain);

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Domain::Positive => write!(f, "(0, ∞)"),
            Domain::NonNegative => write!(f, "[0, ∞)"),
            Domain::Finite => write!(f, "(−∞, ∞)"),
            Domain::Closed { min, max } => write!(f, "[{}, {}]", Short(min), Short(max)),
        }
    }
}

/// A number as a person writes it: `1e-6`, not `0.000001`; `1e300`, not 301 digits.
pub struct Short(pub f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if self.0 != 0.0 && !(1e-3..1e5).contains(&a) { write!(f, "{:e}", self.0) } else { write!(f, "{}", self.0) }
    }
}

impl fmt::Display for Domain {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Domain::Positive => write!(f, "a finite number > 0, i.e. in (0, +inf)"),
            Domain::NonNegative => write!(f, "a finite number >= 0, i.e. in [0, +inf)"),
            Domain::Finite => write!(f, "a finite number"),
            Domain::Closed { min, max } => write!(f, "a finite number in [{}, {}]", Short(*min), Short(*max)),
        }
    }
}

/// A parameter outside its allowed range.
///
/// `field` names the parameter as the struct that holds it does (e.g. `"mass"`); `unit` is
/// the SI unit `value` is given in. Front ends that read files map `field` to their own key.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{field} = {value} {unit}: must be {domain}")]
pub struct ParamError {
    /// The parameter's name.
    pub field: &'static str,
    /// The offending value, in `unit`.
    pub value: f64,
    /// The SI unit of the value ("" when dimensionless).
    pub unit: &'static str,
    /// What the value must be.
    pub domain: Domain,
}

/// Checks that `value` lies in `domain`.
pub fn check(field: &'static str, value: f64, unit: &'static str, domain: Domain) -> Result<(), ParamError> {
    if domain.contains(value) { Ok(()) } else { Err(ParamError { field, value, unit, domain }) }
}
