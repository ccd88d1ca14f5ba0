//! The spec as a tree of TOML values that remember where each came from: the spec file, or a
//! command-line override (`--set agent.epsilon=0.2`, or a `train` flag). Overrides are merged into
//! the file's tree before anything is read, so reading, defaults, checks and messages have one
//! source, and a problem in an override is reported at the override.

use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};

use crate::error::{Diagnostic, LineIndex};

/// Where a value was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Loc {
    /// Index into [`Sources`].
    pub source: usize,
    /// Byte offset of the value (or key) in its source's text.
    pub offset: usize,
}

/// One text the tree was read from.
#[derive(Debug, Clone)]
struct Source {
    /// The file path, or the command-line argument as the user wrote it.
    label: PathBuf,
    /// Whether `label` is a file (diagnostics get `:line:column`) or an argument.
    is_file: bool,
    text: String,
}

/// The texts of a spec: the file first, then each override.
#[derive(Debug, Clone, Default)]
pub struct Sources {
    sources: Vec<Source>,
}

impl Sources {
    /// A diagnostic at `loc`.
    pub fn diagnostic(&self, loc: Loc, message: impl Into<String>) -> Diagnostic {
        let source = &self.sources[loc.source];
        let message = message.into();
        if source.is_file {
            let (line, column) = LineIndex::new(&source.text).position(loc.offset);
            Diagnostic::in_file(&source.label, line, column, message)
        } else {
            Diagnostic::in_argument(&source.label.to_string_lossy(), message)
        }
    }

    /// The (line, column) of `loc` in its source.
    pub fn position(&self, loc: Loc) -> (usize, usize) {
        LineIndex::new(&self.sources[loc.source].text).position(loc.offset)
    }

    /// The text of `loc`'s source from `loc` on.
    pub fn text_from(&self, loc: Loc) -> &str {
        &self.sources[loc.source].text[loc.offset..]
    }

    /// Whether `loc` is in the spec file (not an override).
    pub fn in_file(&self, loc: Loc) -> bool {
        self.sources[loc.source].is_file
    }

    /// The spec file's location at its very start.
    pub fn file_start() -> Loc {
        Loc {
            source: 0,
            offset: 0,
        }
    }
}

/// A TOML value with the location of its first character.
#[derive(Debug, Clone)]
pub struct Item {
    /// The value.
    pub node: Node,
    /// Where it was written.
    pub loc: Loc,
}

/// A key of a table with its location.
#[derive(Debug, Clone)]
pub struct Key {
    /// The key.
    pub name: String,
    /// Where it was written.
    pub loc: Loc,
}

/// A table: its entries in the order written.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Key and value of each entry.
    pub entries: Vec<(Key, Item)>,
}

impl Table {
    /// The entry `key`.
    pub fn get(&self, key: &str) -> Option<&Item> {
        self.entries
            .iter()
            .find(|(k, _)| k.name == key)
            .map(|(_, v)| v)
    }

    /// The location of key `key`.
    pub fn key_loc(&self, key: &str) -> Option<Loc> {
        self.entries
            .iter()
            .find(|(k, _)| k.name == key)
            .map(|(k, _)| k.loc)
    }

    fn get_mut(&mut self, key: &str) -> Option<&mut Item> {
        self.entries
            .iter_mut()
            .find(|(k, _)| k.name == key)
            .map(|(_, v)| v)
    }
}

/// A TOML value.
#[derive(Debug, Clone)]
pub enum Node {
    /// A string.
    String(String),
    /// An integer, or `None` when it does not fit 128 bits.
    Integer(Option<i128>),
    /// A float (possibly infinite or NaN, as TOML allows).
    Float(f64),
    /// A boolean.
    Boolean(bool),
    /// A date or time (never valid in a spec, but reported by its type).
    Datetime,
    /// An array.
    Array(Vec<Item>),
    /// A table.
    Table(Table),
}

impl Node {
    /// The TOML type name, for "expected X, found Y".
    pub fn type_name(&self) -> &'static str {
        match self {
            Node::String(_) => "string",
            Node::Integer(_) => "integer",
            Node::Float(_) => "float",
            Node::Boolean(_) => "boolean",
            Node::Datetime => "datetime",
            Node::Array(_) => "array",
            Node::Table(_) => "table",
        }
    }
}

fn convert_table(table: &DeTable<'_>, source: usize) -> Table {
    Table {
        entries: table
            .iter()
            .map(|(k, v)| {
                let key = Key {
                    name: k.get_ref().to_string(),
                    loc: Loc {
                        source,
                        offset: k.span().start,
                    },
                };
                (key, convert_value(v, source))
            })
            .collect(),
    }
}

fn convert_value(value: &toml::Spanned<DeValue<'_>>, source: usize) -> Item {
    let node = match value.get_ref() {
        DeValue::String(s) => Node::String(s.to_string()),
        DeValue::Integer(i) => Node::Integer(i128::from_str_radix(i.as_str(), i.radix()).ok()),
        DeValue::Float(f) => Node::Float(parse_float(f.as_str())),
        DeValue::Boolean(b) => Node::Boolean(*b),
        DeValue::Datetime(_) => Node::Datetime,
        DeValue::Array(items) => {
            Node::Array(items.iter().map(|v| convert_value(v, source)).collect())
        }
        DeValue::Table(t) => Node::Table(convert_table(t, source)),
    };
    Item {
        node,
        loc: Loc {
            source,
            offset: value.span().start,
        },
    }
}

fn parse_float(text: &str) -> f64 {
    match text {
        "inf" | "+inf" => f64::INFINITY,
        "-inf" => f64::NEG_INFINITY,
        "nan" | "+nan" | "-nan" => f64::NAN,
        _ => text.replace('_', "").parse().unwrap_or(f64::NAN),
    }
}

/// A command-line override of one spec key.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// How the user wrote it, for messages (`--set agent.epsilon=0.2`, `--epsilon 0.2`).
    pub label: String,
    /// The dotted key, e.g. `agent.epsilon`.
    pub key: String,
    /// The value in TOML syntax, e.g. `0.2`, `"paper"` or `[0.1, 0.2]`.
    pub value: String,
}

impl Override {
    /// Parses `KEY=VALUE` as given to `--set`. A value that is not TOML (`plain-max`,
    /// `cartpole-balance`) is taken as a string.
    pub fn parse_set(arg: &str) -> Result<Override, String> {
        let (key, value) = arg
            .split_once('=')
            .ok_or_else(|| format!("--set {arg:?}: expected KEY=VALUE, e.g. agent.epsilon=0.2"))?;
        let key = key.trim();
        let valid_key = !key.is_empty()
            && key.split('.').all(|part| {
                !part.is_empty()
                    && part
                        .chars()
                        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            });
        if !valid_key {
            return Err(format!(
                "--set {arg:?}: {key:?} is not a spec key (dotted names such as agent.epsilon)"
            ));
        }
        let value = value.trim();
        let as_toml = format!("v = {value}");
        let value = if DeTable::parse(&as_toml).is_ok() {
            value.to_string()
        } else {
            toml_string(value)
        };
        Ok(Override {
            label: format!("--set {arg}"),
            key: key.to_string(),
            value,
        })
    }

    /// An override from a command flag, e.g. `--epsilon 0.2` for `agent.epsilon`.
    pub fn flag(flag: &str, shown: &str, key: &str, value: String) -> Override {
        Override {
            label: format!("{flag} {shown}"),
            key: key.to_string(),
            value,
        }
    }

    /// The override as one TOML line, `key = value`.
    pub fn line(&self) -> String {
        format!("{} = {}", self.key, self.value)
    }
}

/// A TOML basic string literal of `text`.
pub fn toml_string(text: &str) -> String {
    toml::Value::String(text.to_string()).to_string()
}

/// A parsed spec file with its overrides merged in.
#[derive(Debug, Clone)]
pub struct Document {
    /// The merged root table.
    pub root: Table,
    /// The texts it came from.
    pub sources: Sources,
}

impl Document {
    /// Parses `text` (from `path`) and merges `overrides` into it. Syntax errors are returned
    /// as diagnostics.
    pub fn parse(
        text: &str,
        path: &Path,
        overrides: &[Override],
    ) -> Result<Document, Vec<Diagnostic>> {
        let mut sources = Sources::default();
        sources.sources.push(Source {
            label: path.to_path_buf(),
            is_file: true,
            text: text.to_string(),
        });
        let syntax = |sources: &Sources, source: usize, e: &toml::de::Error| {
            let offset = e.span().map_or(0, |s: Range<usize>| s.start);
            sources.diagnostic(
                Loc { source, offset },
                format!("TOML syntax: {}", e.message().trim()),
            )
        };
        let mut root = match DeTable::parse(text) {
            Ok(doc) => convert_table(doc.get_ref(), 0),
            Err(e) => return Err(vec![syntax(&sources, 0, &e)]),
        };
        let mut errors = Vec::new();
        for o in overrides {
            let source = sources.sources.len();
            let line = o.line();
            sources.sources.push(Source {
                label: PathBuf::from(&o.label),
                is_file: false,
                text: line.clone(),
            });
            match DeTable::parse(&line) {
                Ok(doc) => {
                    let table = convert_table(doc.get_ref(), source);
                    if let Err(message) = merge(&mut root, table, "") {
                        errors.push(sources.diagnostic(Loc { source, offset: 0 }, message));
                    }
                }
                Err(e) => errors.push(syntax(&sources, source, &e)),
            }
        }
        if errors.is_empty() {
            Ok(Document { root, sources })
        } else {
            Err(errors)
        }
    }
}

/// Merges `from` into `into`: tables merge key by key, anything else replaces.
fn merge(into: &mut Table, from: Table, context: &str) -> Result<(), String> {
    for (key, item) in from.entries {
        let path = if context.is_empty() {
            key.name.clone()
        } else {
            format!("{context}.{}", key.name)
        };
        match (into.get_mut(&key.name), item.node) {
            (Some(existing), Node::Table(sub)) => match &mut existing.node {
                Node::Table(target) => merge(target, sub, &path)?,
                other => {
                    return Err(format!(
                        "{path} is a {} in the spec, not a table",
                        other.type_name()
                    ));
                }
            },
            (Some(existing), node) => {
                *existing = Item {
                    node,
                    loc: item.loc,
                };
            }
            (None, node) => into.entries.push((
                key,
                Item {
                    node,
                    loc: item.loc,
                },
            )),
        }
    }
    Ok(())
}

/// Applies `overrides` to the spec text itself (formatting and comments kept), for the stored
/// `spec.toml` of a sweep run with `--set`.
pub fn apply_overrides(text: &str, overrides: &[Override]) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e: toml_edit::TomlError| e.to_string())?;
    for o in overrides {
        let value: toml_edit::Value = o
            .value
            .parse()
            .map_err(|e: toml_edit::TomlError| format!("{}: {e}", o.label))?;
        let parts: Vec<&str> = o.key.split('.').collect();
        let (last, tables) = parts.split_last().expect("a key has one part");
        let mut table: &mut dyn toml_edit::TableLike = doc.as_table_mut();
        for part in tables {
            if table.get(part).is_none() {
                let mut sub = toml_edit::Table::new();
                sub.set_implicit(true);
                table.insert(part, toml_edit::Item::Table(sub));
            }
            table = table
                .get_mut(part)
                .and_then(|i| i.as_table_like_mut())
                .ok_or_else(|| format!("{}: {part} is not a table", o.label))?;
        }
        table.insert(last, toml_edit::value(value));
    }
    Ok(doc.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_replace_values_and_remember_where_they_came_from() {
        let text = "seed = 1\n[agent]\nepsilon = 0.1\n";
        let o = Override::parse_set("agent.epsilon=0.3").unwrap();
        let doc = Document::parse(text, Path::new("s.toml"), &[o]).unwrap();
        let Node::Table(agent) = &doc.root.get("agent").unwrap().node else {
            panic!("agent is a table")
        };
        let eps = agent.get("epsilon").unwrap();
        assert!(matches!(eps.node, Node::Float(v) if v == 0.3));
        assert!(!doc.sources.in_file(eps.loc));
        let d = doc.sources.diagnostic(eps.loc, "bad");
        assert_eq!(d.to_string(), "--set agent.epsilon=0.3: bad");
        let seed = doc.root.get("seed").unwrap();
        assert_eq!(
            doc.sources.diagnostic(seed.loc, "x").to_string(),
            "s.toml:1:8: x"
        );
    }

    #[test]
    fn a_bare_word_is_a_string_and_new_tables_are_created() {
        let o = Override::parse_set("report.bootstrap = fast").unwrap();
        assert_eq!(o.value, "\"fast\"");
        let doc = Document::parse("", Path::new("s.toml"), &[o]).unwrap();
        let Node::Table(report) = &doc.root.get("report").unwrap().node else {
            panic!("report is a table")
        };
        assert!(matches!(&report.get("bootstrap").unwrap().node, Node::String(s) if s == "fast"));
        assert!(Override::parse_set("novalue").is_err());
        assert!(Override::parse_set("a..b=1").is_err());
    }

    #[test]
    fn applied_overrides_keep_the_rest_of_the_file() {
        let text = "# my sweep\nseed = 1 # the seed\n[agent]\nepsilon = 0.1\n";
        let overrides = [
            Override::parse_set("agent.epsilon=0.3").unwrap(),
            Override::parse_set("sweep.alpha=[0.5, 1.0]").unwrap(),
        ];
        let out = apply_overrides(text, &overrides).unwrap();
        assert!(
            out.starts_with("# my sweep\nseed = 1 # the seed\n"),
            "{out}"
        );
        assert!(out.contains("epsilon = 0.3"), "{out}");
        assert!(out.contains("[sweep]\nalpha = [0.5, 1.0]"), "{out}");
    }
}
