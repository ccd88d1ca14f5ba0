//! The one helper every spec table is read through, in the manner of toml-span's `TableHelper`:
//! a typed `get` that records the value's location, named ranges, and a `finish` that reports
//! unknown keys with the nearest of the keys actually asked for. Problems are collected, never
//! returned early, so a spec's every problem is reported at once.

use std::collections::BTreeMap;
use std::ops::RangeInclusive;

use super::Section;
use super::document::{Item, Loc, Node, Sources, Table};
use crate::error::Diagnostic;
use crate::named::Named;

/// Where every value of a spec was written, by field path (`agent.epsilon`, `sweep.epsilon[2]`,
/// and tables by their name, e.g. `lq`): what the validation pass and the experiment's checks use
/// to position their messages.
#[derive(Debug, Clone, Default)]
pub struct Spans {
    locs: BTreeMap<String, Loc>,
}

impl Spans {
    /// Where `field` was written, if it was.
    pub fn get(&self, field: &str) -> Option<Loc> {
        self.locs.get(field).copied()
    }

    /// The first of `fields` that was written, else the start of the spec file.
    pub fn first_of(&self, fields: &[&str]) -> Loc {
        fields
            .iter()
            .find_map(|f| self.get(f))
            .unwrap_or_else(Sources::file_start)
    }

    fn insert(&mut self, field: String, loc: Loc) {
        self.locs.insert(field, loc);
    }
}

/// The problems found so far and the locations of what was read.
#[derive(Debug)]
pub struct Collector<'d> {
    /// The texts.
    pub sources: &'d Sources,
    /// Problems, each tagged with its table.
    pub errors: Vec<(Section, Diagnostic)>,
    /// Locations of the values read.
    pub spans: Spans,
}

impl<'d> Collector<'d> {
    /// An empty collector over `sources`.
    pub fn new(sources: &'d Sources) -> Self {
        Collector {
            sources,
            errors: Vec::new(),
            spans: Spans::default(),
        }
    }

    /// Records that `field` was written at `loc`.
    pub fn record(&mut self, field: String, loc: Loc) {
        self.spans.insert(field, loc);
    }

    /// Records a problem at `loc`.
    pub fn error(&mut self, section: Section, loc: Loc, message: impl Into<String>) {
        let d = self.sources.diagnostic(loc, message);
        self.errors.push((section, d));
    }
}

/// Why a value could not be converted.
#[derive(Debug, Clone, PartialEq)]
pub enum Mismatch {
    /// The wrong TOML type.
    Type {
        /// What was expected, e.g. "a number".
        expected: &'static str,
        /// The TOML type found.
        found: &'static str,
    },
    /// The right type but not a valid value.
    Invalid(String),
}

/// A type that a spec value can be read as.
pub trait FromNode: Sized {
    /// What is expected, for messages: "a number".
    const EXPECTED: &'static str;
    /// The plural, for arrays: "numbers".
    const PLURAL: &'static str;
    /// Converts `node`.
    fn from_node(node: &Node) -> Result<Self, Mismatch>;
}

fn mismatch<T: FromNode>(node: &Node) -> Mismatch {
    Mismatch::Type {
        expected: T::EXPECTED,
        found: node.type_name(),
    }
}

impl FromNode for f64 {
    const EXPECTED: &'static str = "a number";
    const PLURAL: &'static str = "numbers";
    fn from_node(node: &Node) -> Result<Self, Mismatch> {
        let v = match node {
            Node::Float(f) => *f,
            Node::Integer(Some(i)) => *i as f64,
            Node::Integer(None) => return Err(Mismatch::Invalid("integer out of range".into())),
            other => return Err(mismatch::<f64>(other)),
        };
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Mismatch::Invalid("must be a finite number".into()))
        }
    }
}

impl FromNode for i128 {
    const EXPECTED: &'static str = "an integer";
    const PLURAL: &'static str = "integers";
    fn from_node(node: &Node) -> Result<Self, Mismatch> {
        match node {
            Node::Integer(Some(i)) => Ok(*i),
            Node::Integer(None) => Err(Mismatch::Invalid("integer out of range".into())),
            other => Err(mismatch::<i128>(other)),
        }
    }
}

impl FromNode for String {
    const EXPECTED: &'static str = "a string";
    const PLURAL: &'static str = "strings";
    fn from_node(node: &Node) -> Result<Self, Mismatch> {
        match node {
            Node::String(s) => Ok(s.clone()),
            other => Err(mismatch::<String>(other)),
        }
    }
}

/// A [`Named`] enum read from its name.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Name<T>(pub T);

impl<T: Named> FromNode for Name<T> {
    const EXPECTED: &'static str = "a string";
    const PLURAL: &'static str = "strings";
    fn from_node(node: &Node) -> Result<Self, Mismatch> {
        let Node::String(s) = node else {
            return Err(mismatch::<Self>(node));
        };
        T::from_name(s).map(Name).ok_or_else(|| {
            let hint = suggest(s, T::ALL.iter().map(|v| v.name()))
                .map(|n| format!("; did you mean {n:?}?"))
                .unwrap_or_default();
            Mismatch::Invalid(format!(
                "unknown {} {s:?} (expected {}){hint}",
                T::KIND,
                T::expected()
            ))
        })
    }
}

/// An interval of allowed numbers, named for messages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    lo: f64,
    lo_closed: bool,
    hi: f64,
    hi_closed: bool,
    text: &'static str,
}

impl Bounds {
    /// Whether `v` is allowed.
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_closed {
            v >= self.lo
        } else {
            v > self.lo
        };
        let below = if self.hi_closed {
            v <= self.hi
        } else {
            v < self.hi
        };
        above && below
    }

    /// `"{v} is outside [0, 1]"`, or `None` when `v` is allowed.
    pub fn check(&self, v: f64) -> Option<String> {
        (!self.contains(v)).then(|| format!("{v} is outside {}", self.text))
    }
}

impl Bounds {
    const fn new(lo: f64, lo_closed: bool, hi: f64, hi_closed: bool, text: &'static str) -> Self {
        Bounds {
            lo,
            lo_closed,
            hi,
            hi_closed,
            text,
        }
    }
}

/// [0, 1]: probabilities and fractions (ε, f, γ).
pub const UNIT: Bounds = Bounds::new(0.0, true, 1.0, true, "[0, 1]");
/// (0, 1]: the learning rate α.
pub const LEARNING_RATE: Bounds = Bounds::new(0.0, false, 1.0, true, "(0, 1]");
/// (0, 1): a confidence level.
pub const OPEN_UNIT: Bounds = Bounds::new(0.0, false, 1.0, false, "(0, 1)");
/// (0, ∞): masses, lengths, times.
pub const POSITIVE: Bounds = Bounds::new(0.0, false, f64::INFINITY, false, "(0, ∞)");
/// [0, ∞): friction coefficients.
pub const NON_NEGATIVE: Bounds = Bounds::new(0.0, true, f64::INFINITY, false, "[0, ∞)");
/// Every finite number.
pub const ANY: Bounds = Bounds::new(f64::NEG_INFINITY, false, f64::INFINITY, false, "(−∞, ∞)");

/// At least one, up to `u32::MAX`: counts of episodes, steps, replicates.
pub const COUNT: RangeInclusive<u64> = 1..=u32::MAX as u64;
/// Any `u64`: seeds.
pub const ANY_U64: RangeInclusive<u64> = 0..=u64::MAX;

/// The known name nearest to `name`, if it is near enough to be a plausible typo.
pub fn suggest<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    known
        .into_iter()
        .map(|k| (strsim::levenshtein(name, k), k))
        .filter(|(d, k)| *d <= (k.len().max(name.len()) / 3).max(2))
        .min()
        .map(|(_, k)| k)
}

/// An empty table, standing in for one the spec does not have.
static EMPTY: Table = Table {
    entries: Vec::new(),
};

/// Reads one table of the spec.
#[derive(Debug)]
pub struct TableHelper<'t> {
    table: &'t Table,
    path: String,
    section: Section,
    asked: Vec<String>,
}

impl<'t> TableHelper<'t> {
    /// The root table.
    pub fn root(table: &'t Table) -> Self {
        TableHelper {
            table,
            path: String::new(),
            section: Section::Top,
            asked: Vec::new(),
        }
    }

    /// The full field name of `key` (`agent.epsilon`).
    pub fn field(&self, key: &str) -> String {
        if self.path.is_empty() {
            key.to_string()
        } else {
            format!("{}.{key}", self.path)
        }
    }

    /// The entry `key`, marked as asked for.
    pub fn item(&mut self, c: &mut Collector<'_>, key: &str) -> Option<&'t Item> {
        self.asked.push(key.to_string());
        let item = self.table.get(key)?;
        c.spans.insert(self.field(key), item.loc);
        Some(item)
    }

    /// Records that the value of `key` at `loc` is invalid, with `message` (`field: message`).
    pub fn invalid(&self, c: &mut Collector<'_>, key: &str, loc: Loc, message: String) {
        self.report(c, key, loc, Mismatch::Invalid(message));
    }

    fn report(&self, c: &mut Collector<'_>, key: &str, loc: Loc, m: Mismatch) {
        let message = match m {
            Mismatch::Type { expected, found } => format!("expected {expected}, found {found}"),
            Mismatch::Invalid(message) => message,
        };
        c.error(self.section, loc, format!("{}: {message}", self.field(key)));
    }

    /// The value of `key` as a `T` with its location; `None` when absent or wrong (the problem
    /// is recorded).
    pub fn get<T: FromNode>(&mut self, c: &mut Collector<'_>, key: &str) -> Option<(T, Loc)> {
        let item = self.item(c, key)?;
        match T::from_node(&item.node) {
            Ok(v) => Some((v, item.loc)),
            Err(m) => {
                self.report(c, key, item.loc, m);
                None
            }
        }
    }

    /// Sets `target` to the value of `key`, when present and valid.
    pub fn set<T: FromNode>(&mut self, c: &mut Collector<'_>, key: &str, target: &mut T) {
        if let Some((v, _)) = self.get(c, key) {
            *target = v;
        }
    }

    /// Sets `target` to the enum named by `key`.
    pub fn set_name<T: Named>(&mut self, c: &mut Collector<'_>, key: &str, target: &mut T) {
        if let Some((Name(v), _)) = self.get::<Name<T>>(c, key) {
            *target = v;
        }
    }

    /// Sets `target` to the number at `key` when it lies within `bounds`.
    pub fn set_in(&mut self, c: &mut Collector<'_>, key: &str, target: &mut f64, bounds: Bounds) {
        if let Some((v, loc)) = self.get::<f64>(c, key) {
            match bounds.check(v) {
                None => *target = v,
                Some(m) => self.report(c, key, loc, Mismatch::Invalid(m)),
            }
        }
    }

    /// The integer at `key` when it lies within `range`.
    pub fn int_in(
        &mut self,
        c: &mut Collector<'_>,
        key: &str,
        range: RangeInclusive<u64>,
    ) -> Option<u64> {
        let (v, loc) = self.get::<i128>(c, key)?;
        if v >= i128::from(*range.start()) && v <= i128::from(*range.end()) {
            return Some(v as u64);
        }
        let message = if *range.end() == u64::MAX {
            format!("{v} must be at least {}", range.start())
        } else {
            format!("{v} is outside {}..={}", range.start(), range.end())
        };
        self.report(c, key, loc, Mismatch::Invalid(message));
        None
    }

    /// Sets a `u32` target to the integer at `key` within `range`.
    pub fn set_u32(
        &mut self,
        c: &mut Collector<'_>,
        key: &str,
        target: &mut u32,
        range: RangeInclusive<u64>,
    ) {
        if let Some(v) = self.int_in(c, key, range) {
            *target = v as u32;
        }
    }

    /// The array at `key`, each element read as a `T` with its location; `None` when absent or
    /// when any element is wrong (every problem is recorded).
    pub fn list<T: FromNode>(
        &mut self,
        c: &mut Collector<'_>,
        key: &str,
    ) -> Option<(Vec<(T, Loc)>, Loc)> {
        let item = self.item(c, key)?;
        let Node::Array(items) = &item.node else {
            let m = Mismatch::Invalid(format!(
                "expected an array of {}, found {}",
                T::PLURAL,
                item.node.type_name()
            ));
            self.report(c, key, item.loc, m);
            return None;
        };
        let mut out = Vec::with_capacity(items.len());
        let mut ok = true;
        for (i, element) in items.iter().enumerate() {
            c.spans
                .insert(format!("{}[{i}]", self.field(key)), element.loc);
            match T::from_node(&element.node) {
                Ok(v) => out.push((v, element.loc)),
                Err(m) => {
                    ok = false;
                    self.report(c, key, element.loc, m);
                }
            }
        }
        ok.then_some((out, item.loc))
    }

    /// The numbers at `key`, each within `bounds`.
    pub fn numbers_in(
        &mut self,
        c: &mut Collector<'_>,
        key: &str,
        bounds: Bounds,
    ) -> Option<(Vec<(f64, Loc)>, Loc)> {
        let (values, loc) = self.list::<f64>(c, key)?;
        let mut ok = true;
        for &(v, vloc) in &values {
            if let Some(m) = bounds.check(v) {
                self.report(c, key, vloc, Mismatch::Invalid(m));
                ok = false;
            }
        }
        ok.then_some((values, loc))
    }

    /// The sub-table `key` in `section` (an empty one when absent; a problem when not a table).
    pub fn table(&mut self, c: &mut Collector<'_>, key: &str, section: Section) -> TableHelper<'t> {
        self.asked.push(key.to_string());
        let field = self.field(key);
        let table = match self.table.get(key) {
            None => &EMPTY,
            Some(item) => {
                let key_loc = self.table.key_loc(key).unwrap_or(item.loc);
                c.spans.insert(field.clone(), key_loc);
                match &item.node {
                    Node::Table(t) => t,
                    other => {
                        c.error(
                            section,
                            item.loc,
                            format!("{field}: expected a table, found {}", other.type_name()),
                        );
                        &EMPTY
                    }
                }
            }
        };
        TableHelper {
            table,
            path: field,
            section,
            asked: Vec::new(),
        }
    }

    /// The entries of the table, for tables whose keys are names (waypoint sets).
    pub fn entries(&self) -> &'t [(super::document::Key, Item)] {
        &self.table.entries
    }

    /// Reports every key that was not asked for, with the nearest asked-for key.
    pub fn finish(self, c: &mut Collector<'_>) {
        for (key, _) in &self.table.entries {
            if self.asked.contains(&key.name) {
                continue;
            }
            let hint = suggest(&key.name, self.asked.iter().map(String::as_str))
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_else(|| format!(" (known keys: {})", self.asked.join(", ")));
            let place = if self.path.is_empty() {
                "at the top level".to_string()
            } else {
                format!("in [{}]", self.path)
            };
            c.error(
                self.section,
                key.loc,
                format!("unknown key `{}` {place}{hint}", key.name),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_name_their_interval() {
        assert_eq!(UNIT.check(1.5).as_deref(), Some("1.5 is outside [0, 1]"));
        assert_eq!(UNIT.check(1.0), None);
        assert!(!LEARNING_RATE.contains(0.0));
        assert!(!OPEN_UNIT.contains(1.0));
        assert!(NON_NEGATIVE.contains(0.0) && !POSITIVE.contains(0.0));
    }

    #[test]
    fn suggestions_are_near_misses_only() {
        assert_eq!(suggest("episodez", ["episodes", "seed"]), Some("episodes"));
        assert_eq!(suggest("zzz", ["episodes", "seed"]), None);
    }
}
