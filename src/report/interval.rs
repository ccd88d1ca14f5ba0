//! A number with its interval, the unit every table of a report is made of.

/// A number with its interval (NaN where undefined).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The estimate.
    pub value: f64,
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
}

impl Interval {
    /// An undefined number.
    pub fn nan() -> Self {
        Interval {
            value: f64::NAN,
            lo: f64::NAN,
            hi: f64::NAN,
        }
    }
}
