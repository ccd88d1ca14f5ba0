//! A number with its interval, the unit every table of a report is made of, and what a reader
//! must know when the interval is not an ordinary one.

/// Why an interval is not an ordinary two-sided interval of its method. Printed beside the
/// interval and raised as a warning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Caveat {
    /// Every resample gave the same value: the data show no variation, so the zero-width
    /// interval says nothing about the sampling error.
    AllResamplesEqual,
    /// No run had the event: the restricted mean's interval is the Clopper–Pearson bound
    /// τ·(1 − p̂ᵤ) ≤ RMST ≤ τ (S(t) ≥ S(τ) below τ), and what divides by the events is undefined.
    NoEvents,
    /// Fewer than 5 events: the bootstrap sees too few to hold its coverage; the restricted
    /// mean's lower end is widened to the Clopper–Pearson bound.
    FewEvents,
    /// The estimate sits at the edge of its range (P near 0 or 1) where no interval method
    /// holds its coverage with this many runs.
    Boundary,
    /// One replicate: nothing to resample.
    OneReplicate,
    /// Undefined in too many resamples (a median not reached) or an infinite bias correction.
    Undefined,
}
crate::named!(Caveat, "caveat", {
    AllResamplesEqual => "all_resamples_equal",
    NoEvents => "no_events",
    FewEvents => "few_events",
    Boundary => "boundary",
    OneReplicate => "one_replicate",
    Undefined => "undefined",
});

impl Caveat {
    /// What it means, in a few words for a table.
    pub fn short(self) -> &'static str {
        match self {
            Caveat::AllResamplesEqual => "all resamples equal",
            Caveat::NoEvents => "no events: Clopper–Pearson bound",
            Caveat::FewEvents => "fewer than 5 events",
            Caveat::Boundary => "at the boundary",
            Caveat::OneReplicate => "one replicate",
            Caveat::Undefined => "undefined in resamples",
        }
    }

    /// What it means for the reader, as a warning.
    pub fn warning(self) -> &'static str {
        match self {
            Caveat::AllResamplesEqual => {
                "every resample gave the same value: the zero-width interval shows no variation in the data, not a precise estimate"
            }
            Caveat::NoEvents => {
                "no run had the event: the restricted mean's interval is a Clopper–Pearson bound, and what divides by the events is undefined"
            }
            Caveat::FewEvents => {
                "fewer than 5 events: bootstrap intervals undercover here; the restricted mean's lower end is widened to a Clopper–Pearson bound"
            }
            Caveat::Boundary => {
                "the estimate is at the edge of its range: with this many runs no interval method holds its 95% here, so the interval is not a confident one"
            }
            Caveat::OneReplicate => "one replicate per cell: no interval can be computed",
            Caveat::Undefined => {
                "undefined in too many resamples (a median not reached): no interval"
            }
        }
    }
}

/// A number with its interval (NaN where undefined; an end may be infinite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// The estimate.
    pub value: f64,
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Why the interval is not an ordinary one, when it is not.
    pub caveat: Option<Caveat>,
}

impl Interval {
    /// An estimate with its interval.
    pub fn new(value: f64, lo: f64, hi: f64) -> Self {
        Interval {
            value,
            lo,
            hi,
            caveat: None,
        }
    }

    /// An estimate without an interval.
    pub fn point(value: f64) -> Self {
        Interval::new(value, f64::NAN, f64::NAN)
    }

    /// An undefined number.
    pub fn nan() -> Self {
        Interval::point(f64::NAN)
    }

    /// The same with `caveat`.
    pub fn with(self, caveat: Caveat) -> Self {
        Interval {
            caveat: Some(caveat),
            ..self
        }
    }

    /// The same with `caveat` unless it already has one.
    pub fn or_with(self, caveat: Caveat) -> Self {
        Interval {
            caveat: self.caveat.or(Some(caveat)),
            ..self
        }
    }

    /// Marks a finite interval of zero width as showing no variation.
    pub fn flag_zero_width(self) -> Self {
        if self.lo.is_finite() && self.lo == self.hi {
            self.or_with(Caveat::AllResamplesEqual)
        } else {
            self
        }
    }
}
