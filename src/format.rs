//! How numbers and tables are written, in one place: every CSV and Markdown table of the
//! program goes through these helpers.

use crate::error::{Error, Result};

/// A float as CSV text: shortest round-trip form, empty for NaN.
pub fn num(v: f64) -> String {
    if v.is_nan() {
        String::new()
    } else {
        v.to_string()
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

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
