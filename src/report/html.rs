//! report.html: report.md as one self-contained page — a table of contents, the tables styled,
//! every figure inlined as SVG beside the text that cites it, no network and no JavaScript.
//!
//! It is rendered from report.md itself (whose Markdown is a small, known subset written by
//! [`markdown`](super::markdown)), so the two always say the same thing.

use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The page's style: readable widths, tables with zebra rows and right-aligned numbers.
const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1100px;\
margin:2em auto;padding:0 1em;line-height:1.5;color:#222}\
h1{border-bottom:2px solid #1f77b4;padding-bottom:.2em}h2{margin-top:2em;border-bottom:1px solid #ccc}\
nav{background:#f6f8fa;border:1px solid #ddd;padding:.5em 1.5em;margin:1em 0}nav ul{margin:.2em 0}\
table{border-collapse:collapse;margin:1em 0;font-size:.9em;display:block;overflow-x:auto}\
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:left;vertical-align:top}\
th{background:#eef3f8;position:sticky;top:0}tr:nth-child(even) td{background:#fafafa}\
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}\
code{background:#f3f3f3;padding:0 .2em;border-radius:3px}\
figure{margin:1.5em 0;border:1px solid #eee;padding:.5em}figure svg{max-width:100%;height:auto}\
figcaption{font-style:italic;color:#444;font-size:.92em}\
@media(min-width:1000px){figure{display:inline-block;width:calc(50% - 3.2em);vertical-align:top;margin:.5em}}.draft{background:#fff3cd;padding:.5em}";

/// The HTML page of `markdown`, with `figures` (file name under `figures/` → SVG text)
/// inlined where the Markdown shows them.
pub fn render(title: &str, markdown: &str, figures: &BTreeMap<String, String>) -> String {
    let lines: Vec<&str> = markdown.lines().collect();
    let mut body = String::new();
    let mut toc: Vec<(u8, String, String)> = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if let Some((level, text)) = heading(line) {
            let id = slug(text, toc.len());
            if level > 1 {
                toc.push((level, id.clone(), text.to_string()));
            }
            let _ = writeln!(body, "<h{level} id=\"{id}\">{}</h{level}>", inline(text));
            i += 1;
        } else if line.starts_with('|') {
            let start = i;
            while i < lines.len() && lines[i].starts_with('|') {
                i += 1;
            }
            table(&mut body, &lines[start..i]);
        } else if line.starts_with("- ") {
            body.push_str("<ul>\n");
            while i < lines.len() && lines[i].starts_with("- ") {
                let _ = writeln!(body, "<li>{}</li>", inline(&lines[i][2..]));
                i += 1;
            }
            body.push_str("</ul>\n");
        } else if let Some(file) = image(line) {
            // The caption is the next non-empty line, in *emphasis*.
            let mut j = i + 1;
            while j < lines.len() && lines[j].trim().is_empty() {
                j += 1;
            }
            let caption = lines
                .get(j)
                .and_then(|l| l.strip_prefix('*'))
                .and_then(|l| l.strip_suffix('*'));
            body.push_str("<figure>\n");
            match figures.get(file) {
                Some(svg) => body.push_str(svg.trim()),
                None => {
                    let _ = write!(body, "<p>(figure {} missing)</p>", escape(file));
                }
            }
            if let Some(c) = caption {
                let _ = write!(body, "\n<figcaption>{}</figcaption>", inline(c));
                i = j + 1;
            } else {
                i += 1;
            }
            body.push_str("\n</figure>\n");
        } else if line.starts_with("```") {
            i += 1;
            body.push_str("<pre><code>");
            while i < lines.len() && !lines[i].starts_with("```") {
                let _ = writeln!(body, "{}", escape(lines[i]));
                i += 1;
            }
            body.push_str("</code></pre>\n");
            i += 1;
        } else if line.trim().is_empty() {
            i += 1;
        } else {
            let start = i;
            while i < lines.len() && paragraph_line(lines[i]) {
                i += 1;
            }
            let text = lines[start..i].join(" ");
            let class = if text.starts_with("**DRAFT**") {
                " class=\"draft\""
            } else {
                ""
            };
            let _ = writeln!(body, "<p{class}>{}</p>", inline(&text));
        }
    }
    let mut nav = String::from("<nav><strong>Contents</strong>\n<ul>\n");
    for (level, id, text) in &toc {
        let indent = if *level > 2 {
            " style=\"margin-left:1.5em\""
        } else {
            ""
        };
        let _ = writeln!(
            nav,
            "<li{indent}><a href=\"#{id}\">{}</a></li>",
            inline(text)
        );
    }
    nav.push_str("</ul></nav>\n");
    // The contents go after the title.
    let body = match body.find("</h1>\n") {
        Some(k) => format!("{}{nav}{}", &body[..k + 6], &body[k + 6..]),
        None => format!("{nav}{body}"),
    };
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n{body}</body>\n</html>\n",
        escape(title)
    )
}

fn paragraph_line(line: &str) -> bool {
    !(line.trim().is_empty()
        || line.starts_with('#')
        || line.starts_with('|')
        || line.starts_with("- ")
        || line.starts_with("```")
        || image(line).is_some())
}

fn heading(line: &str) -> Option<(u8, &str)> {
    let level = line.bytes().take_while(|&b| b == b'#').count();
    (1..=4).contains(&level).then_some(())?;
    let text = line[level..].strip_prefix(' ')?;
    Some((level as u8, text))
}

/// `![alt](figures/FILE)` alone on a line: FILE.
fn image(line: &str) -> Option<&str> {
    let rest = line.trim().strip_prefix("![")?;
    let k = rest.find("](figures/")?;
    rest[k + 10..].strip_suffix(')')
}

/// A heading's anchor: lower-case letters and digits joined by '-', made unique by its index.
fn slug(text: &str, index: usize) -> String {
    let mut s = String::new();
    for c in text.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') && !s.is_empty() {
            s.push('-');
        }
    }
    format!("{}-{index}", s.trim_end_matches('-'))
}

fn table(out: &mut String, rows: &[&str]) {
    let cells = |row: &str| -> Vec<String> {
        let inner = row.trim().trim_start_matches('|').trim_end_matches('|');
        inner.split(" | ").map(|c| c.trim().to_string()).collect()
    };
    out.push_str("<table>\n");
    for (r, row) in rows.iter().enumerate() {
        if r == 1 && row.contains("---") {
            continue;
        }
        let tag = if r == 0 { "th" } else { "td" };
        out.push_str("<tr>");
        for c in cells(row) {
            let class = if tag == "td" && numeric(&c) {
                " class=\"num\""
            } else {
                ""
            };
            let _ = write!(out, "<{tag}{class}>{}</{tag}>", inline(&c));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
}

/// Whether a table cell holds a number (with an interval or a sign), to right-align it.
fn numeric(c: &str) -> bool {
    let c = c.trim_start_matches(['-', '−', '<', '>', ' ']);
    c.chars().next().is_some_and(|ch| ch.is_ascii_digit())
}

fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            _ => out.push(c),
        }
    }
    out
}

/// Inline Markdown: `code`, **bold** and *emphasis*, everything else escaped.
fn inline(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while !rest.is_empty() {
        if let Some(after) = rest.strip_prefix('`')
            && let Some(end) = after.find('`')
        {
            let _ = write!(out, "<code>{}</code>", escape(&after[..end]));
            rest = &after[end + 1..];
            continue;
        }
        if let Some(after) = rest.strip_prefix("**")
            && let Some(end) = after.find("**")
        {
            let _ = write!(out, "<strong>{}</strong>", inline(&after[..end]));
            rest = &after[end + 2..];
            continue;
        }
        if let Some(after) = rest.strip_prefix('*')
            && let Some(end) = after.find('*').filter(|&e| e > 0)
        {
            let _ = write!(out, "<em>{}</em>", inline(&after[..end]));
            rest = &after[end + 1..];
            continue;
        }
        let first = rest.chars().next().map_or(1, char::len_utf8);
        let next = rest[first..]
            .find(['`', '*'])
            .map_or(rest.len(), |k| k + first);
        out.push_str(&escape(&rest[..next]));
        rest = &rest[next..];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headings_lists_tables_and_figures_become_html() {
        let md = "# T\n\n## A b\n\n- one `x` — é\n- **two**\n\n| k | v |\n| --- | --- |\n| a | 1 [0, 2] |\n\n![c](figures/f.svg)\n\n*c*\n\nplain < text\n";
        let mut figures = BTreeMap::new();
        figures.insert("f.svg".to_string(), "<svg></svg>".to_string());
        let html = render("T", md, &figures);
        assert!(html.contains("<h2 id=\"a-b-0\">A b</h2>"), "{html}");
        assert!(html.contains("<li>one <code>x</code> — é</li>"));
        assert!(html.contains("<li><strong>two</strong></li>"));
        assert!(html.contains("<th>k</th><th>v</th>"));
        assert!(html.contains("<td class=\"num\">1 [0, 2]</td>"));
        assert!(html.contains("<figure>\n<svg></svg>\n<figcaption>c</figcaption>"));
        assert!(html.contains("<p>plain &lt; text</p>"));
        assert!(html.contains("<a href=\"#a-b-0\">A b</a>"));
        assert!(!html.contains("<script"));
    }
}
