//! How numbers and tables are written, in one place: every CSV and Markdown table of the
//! program goes through these helpers.

use std::time::SystemTime;

use crate::error::{Error, Result};

/// A float as a table field: Rust's shortest round-trip form, always with a `.0` or an
/// exponent (`26.0`, `0.1`, `1e-7`), so a column keeps one dtype and every reader recovers the
/// exact value; empty for NaN (undefined).
pub fn num(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        format!("{v:?}")
    }
}

/// An optional count as CSV text: empty when absent (a censored value), never a sentinel.
pub fn opt(v: Option<u32>) -> String {
    v.map_or(String::new(), |n| n.to_string())
}

/// A CSV document in memory: the header, then the rows.
pub fn csv_bytes<H: AsRef<[u8]>>(
    header: &[H],
    rows: impl IntoIterator<Item = Vec<String>>,
) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let fail = |e: csv::Error| Error::Failed(format!("formatting CSV: {e}"));
    w.write_record(header).map_err(fail)?;
    for row in rows {
        w.write_record(&row).map_err(fail)?;
    }
    w.into_inner()
        .map_err(|e| Error::Failed(format!("formatting CSV: {e}")))
}

/// A CSV document from serialisable rows (fixed columns: the struct's fields).
pub fn csv_records<T: serde::Serialize>(rows: &[T]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let fail = |e: csv::Error| Error::Failed(format!("formatting CSV: {e}"));
    for row in rows {
        w.serialize(row).map_err(fail)?;
    }
    w.into_inner()
        .map_err(|e| Error::Failed(format!("formatting CSV: {e}")))
}

/// A Markdown table: a header row, the separator, then the rows.
pub fn markdown_table<S: AsRef<str>>(header: &[S], rows: &[Vec<String>]) -> String {
    let mut s = String::new();
    let line = |cells: &mut dyn Iterator<Item = &str>| {
        let cells: Vec<&str> = cells.collect();
        format!("| {} |\n", cells.join(" | "))
    };
    s.push_str(&line(&mut header.iter().map(AsRef::as_ref)));
    s.push_str(&line(&mut header.iter().map(|_| "---")));
    for row in rows {
        s.push_str(&line(&mut row.iter().map(String::as_str)));
    }
    s
}

/// RFC 3339 UTC time of `t`, to the second.
pub fn utc_timestamp(t: SystemTime) -> String {
    let secs = t
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1_460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// A number for prose: integers without decimals, others with `decimals`.
pub fn prose(v: f64, decimals: usize) -> String {
    if v == f64::INFINITY {
        "∞".into()
    } else if v == f64::NEG_INFINITY {
        "−∞".into()
    } else if !v.is_finite() {
        "—".into()
    } else if v == v.round() && v.abs() < 1e12 {
        format!("{}", v as i64)
    } else {
        format!("{v:.decimals$}")
    }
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
    use std::time::Duration;

    #[test]
    fn timestamps_are_rfc3339_utc() {
        let t = SystemTime::UNIX_EPOCH + Duration::from_secs(1_797_138_037);
        assert_eq!(utc_timestamp(t), "2026-12-13T05:00:37Z");
        assert_eq!(
            utc_timestamp(SystemTime::UNIX_EPOCH),
            "1970-01-01T00:00:00Z"
        );
        let leap = SystemTime::UNIX_EPOCH + Duration::from_secs(951_782_400);
        assert_eq!(utc_timestamp(leap), "2000-02-29T00:00:00Z");
    }

    #[test]
    fn markdown_tables_have_a_separator_row() {
        let t = markdown_table(&["a", "b"], &[vec!["1".into(), "2".into()]]);
        assert_eq!(t, "| a | b |\n| --- | --- |\n| 1 | 2 |\n");
    }

    #[test]
    fn censored_values_are_empty_fields() {
        assert_eq!(opt(None), "");
        assert_eq!(opt(Some(3)), "3");
        assert_eq!(num(f64::NAN), "");
        assert_eq!(num(0.1 + 0.2), "0.30000000000000004");
        assert_eq!(num(26.0), "26.0");
        assert_eq!(num(1e-7), "1e-7");
        assert_eq!(num(1.5e300), "1.5e300");
    }
}
