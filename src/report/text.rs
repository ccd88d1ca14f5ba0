//! How numbers read in prose and Markdown tables.

use super::interval::Interval;

/// A number for prose: integers without decimals, others with `decimals`.
pub fn fmt(v: f64, decimals: usize) -> String {
    if !v.is_finite() {
        "—".into()
    } else if v == v.round() && v.abs() < 1e12 {
        format!("{}", v as i64)
    } else {
        format!("{v:.decimals$}")
    }
}

/// A p-value for prose.
pub fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        "—".into()
    } else if p == 0.0 {
        "< 1e-300".into()
    } else if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

/// `value [lo, hi]`.
pub fn interval(i: &Interval, decimals: usize) -> String {
    format!(
        "{} [{}, {}]",
        fmt(i.value, decimals),
        fmt(i.lo, decimals),
        fmt(i.hi, decimals)
    )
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

/// The text with its first letter in upper case.
pub fn capitalise(text: &str) -> String {
    let mut chars = text.chars();
    chars
        .next()
        .map_or(String::new(), |c| c.to_uppercase().chain(chars).collect())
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
        let i = Interval {
            value: 20.0,
            lo: 18.0,
            hi: f64::NAN,
        };
        assert_eq!(median(&i, 150.0), "20 [18, > 150]");
    }
}
