//! How numbers read in prose and Markdown tables.

use super::interval::Interval;
use crate::stats::power::{NoPower, SeedsForPower};

pub use crate::format::{capitalise, prose as fmt};

/// The smallest p-value a report prints or writes: the χ² and t approximations behind the
/// p-values support nothing finer, and a CSV reader may round a smaller number to 0.
pub const P_FLOOR: f64 = 1e-15;

/// A p-value for prose: "< 1e-15" below [`P_FLOOR`].
pub fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        "—".into()
    } else if p < P_FLOOR {
        "< 1e-15".into()
    } else if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

/// `value [lo, hi]`, with the interval's caveat in parentheses when it has one.
pub fn interval(i: &Interval, decimals: usize) -> String {
    let mut s = format!(
        "{} [{}, {}]",
        fmt(i.value, decimals),
        fmt(i.lo, decimals),
        fmt(i.hi, decimals)
    );
    if let Some(c) = i.caveat {
        s.push_str(&format!(" ({})", c.short()));
    }
    s
}

/// Replicates for 80% power in words.
pub fn power(p: SeedsForPower) -> String {
    match p {
        SeedsForPower::Needed(n) => n.to_string(),
        SeedsForPower::Beyond(max) => format!("> {max}"),
        SeedsForPower::NotEstimable(why) => match why {
            NoPower::NoEvents => "— (no events)".into(),
            NoPower::NoDifference => "— (identical samples)".into(),
            NoPower::TooFewRuns => "— (one run)".into(),
        },
    }
}

/// A KM median with its interval, "> horizon" where undefined.
pub fn median(i: &Interval, horizon: f64) -> String {
    let open = format!("> {}", fmt(horizon, 0));
    let v = if i.value.is_finite() {
        fmt(i.value, 1)
    } else {
        open.clone()
    };
    let lo = if i.lo.is_finite() {
        fmt(i.lo, 1)
    } else if i.value.is_finite() {
        "—".into()
    } else {
        open.clone()
    };
    let hi = if i.hi.is_finite() { fmt(i.hi, 1) } else { open };
    format!("{v} [{lo}, {hi}]")
}

/// A confidence level as a percentage without float noise: 0.95 → "95".
pub fn percent(confidence: f64) -> String {
    let p = (confidence * 100.0 * 1e6).round() / 1e6;
    format!("{p}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentages_have_no_float_noise() {
        assert_eq!(percent(0.95), "95");
        assert_eq!(percent(0.9), "90");
        assert_eq!(percent(0.999), "99.9");
    }

    #[test]
    fn medians_show_open_intervals() {
        let i = Interval::new(20.0, 18.0, f64::NAN);
        assert_eq!(median(&i, 150.0), "20 [18, > 150]");
    }

    #[test]
    fn tiny_p_values_print_as_the_floor_and_caveats_beside_intervals() {
        assert_eq!(fmt_p(1e-302), "< 1e-15");
        assert_eq!(fmt_p(0.0), "< 1e-15");
        assert_eq!(fmt_p(2e-15), "2.0e-15");
        let i = Interval::new(25.0, 25.0, 25.0).flag_zero_width();
        assert_eq!(interval(&i, 1), "25 [25, 25] (all resamples equal)");
        assert_eq!(
            interval(&Interval::new(40.0, 30.0, f64::INFINITY), 1),
            "40 [30, ∞]"
        );
    }
}
