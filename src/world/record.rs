//! The record of one run, declared once: the common fields and the world's columns
//! ([`Column`]). The ledger's lines, `runs.csv`, its reader and Python's dtypes all derive from
//! it.

use std::fmt;

use serde::de::{self, DeserializeSeed, IgnoredAny, MapAccess, Visitor};
use serde::ser::{SerializeMap, Serializer};

use crate::format::{num, opt};

/// The metrics of one run: one row of `runs.csv`. `None` is a censored value.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// `cell_id × width + replicate`.
    pub run_id: u64,
    /// The cell.
    pub cell_id: usize,
    /// Replicate index within the cell.
    pub replicate: u32,
    /// The replicate's seed (from the master seed and the replicate).
    pub seed: u64,
    /// Episodes in the budget.
    pub episodes: u32,
    /// Episodes to convergence; `None` = censored at the horizon.
    pub e_conv: Option<u32>,
    /// First optimal (grid) or successful (cart-pole) evaluation; `None` = censored.
    pub e_find: Option<u32>,
    /// Training steps.
    pub total_steps: u64,
    /// The world's columns, in its order ([`Prepared::columns`](super::Prepared::columns)).
    pub values: Vec<Value>,
}

/// A column of a world's run records.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// Its name in `runs.csv` and the ledger.
    pub name: &'static str,
    /// What it holds.
    pub kind: ColumnKind,
}

/// What a [`Column`] holds, and so how it is written and what dtype it reads back as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// A count (`u32`).
    Count,
    /// A time to an event; empty when censored.
    Event,
    /// A real number.
    Real,
    /// A real number or nothing (empty).
    OptionalReal,
    /// A yes/no, written 1 or 0.
    Flag,
}

impl ColumnKind {
    /// The pandas dtype it reads back as (`srl.load`).
    pub fn dtype(self) -> &'static str {
        match self {
            ColumnKind::Count | ColumnKind::Event | ColumnKind::Flag => "Int64",
            ColumnKind::Real | ColumnKind::OptionalReal => "float64",
        }
    }
}

/// One value of a world's column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A count.
    Count(u32),
    /// A time to an event, `None` when censored.
    Event(Option<u32>),
    /// A real number.
    Real(f64),
    /// A real number or nothing.
    OptionalReal(Option<f64>),
    /// A yes/no.
    Flag(bool),
}

impl Value {
    /// The value as a `runs.csv` field: counts and events as integers (a censored event
    /// empty), reals in srl's number format, flags 1 or 0.
    pub fn field(self) -> String {
        match self {
            Value::Count(v) => v.to_string(),
            Value::Event(v) => opt(v),
            Value::Real(v) => num(v),
            Value::OptionalReal(v) => v.map_or(String::new(), num),
            Value::Flag(b) => u8::from(b).to_string(),
        }
    }

    /// The value as an event time (`None`: censored, or not an event).
    pub fn event(self) -> Option<u32> {
        match self {
            Value::Event(v) => v,
            _ => None,
        }
    }

    /// The value as a number (`None` where there is none).
    pub fn real(self) -> Option<f64> {
        match self {
            Value::Count(v) => Some(f64::from(v)),
            Value::Event(v) => v.map(f64::from),
            Value::Real(v) => Some(v),
            Value::OptionalReal(v) => v,
            Value::Flag(b) => Some(f64::from(u8::from(b))),
        }
    }

    /// Whether it is of `kind`.
    pub fn is(self, kind: ColumnKind) -> bool {
        matches!(
            (self, kind),
            (Value::Count(_), ColumnKind::Count)
                | (Value::Event(_), ColumnKind::Event)
                | (Value::Real(_), ColumnKind::Real)
                | (Value::OptionalReal(_), ColumnKind::OptionalReal)
                | (Value::Flag(_), ColumnKind::Flag)
        )
    }

    /// The value of `kind` in the text of a `runs.csv` field.
    pub fn parse(kind: ColumnKind, text: &str) -> Result<Value, String> {
        let int = |t: &str| t.parse::<u32>().map_err(|e| format!("{t:?}: {e}"));
        let real = |t: &str| t.parse::<f64>().map_err(|e| format!("{t:?}: {e}"));
        Ok(match kind {
            ColumnKind::Count => Value::Count(int(text)?),
            ColumnKind::Event if text.is_empty() => Value::Event(None),
            ColumnKind::Event => Value::Event(Some(int(text)?)),
            ColumnKind::Real => Value::Real(real(text)?),
            ColumnKind::OptionalReal if text.is_empty() => Value::OptionalReal(None),
            ColumnKind::OptionalReal => Value::OptionalReal(Some(real(text)?)),
            ColumnKind::Flag => match text {
                "0" => Value::Flag(false),
                "1" => Value::Flag(true),
                other => return Err(format!("{other:?}: expected 0 or 1")),
            },
        })
    }
}

/// The common columns of `runs.csv` after the cell's parameters, before the world's, each
/// with the pandas dtype it reads back as (`srl.load`; a censored time is `<NA>`).
pub const RUN_COLUMNS: [(&str, &str); 7] = [
    ("replicate", "Int64"),
    ("seed", "UInt64"),
    ("episodes", "Int64"),
    ("converged", "Int64"),
    ("e_conv", "Int64"),
    ("e_find", "Int64"),
    ("total_steps", "Int64"),
];

impl RunRecord {
    /// The fields of [`RUN_COLUMNS`] and then the world's values.
    pub fn fields(&self) -> Vec<String> {
        let mut row = vec![
            self.replicate.to_string(),
            self.seed.to_string(),
            self.episodes.to_string(),
            u8::from(self.e_conv.is_some()).to_string(),
            opt(self.e_conv),
            opt(self.e_find),
            self.total_steps.to_string(),
        ];
        row.extend(self.values.iter().map(|v| v.field()));
        row
    }

    /// The value of the world's column `name` among `columns`.
    pub fn value(&self, columns: &[Column], name: &str) -> Option<Value> {
        columns
            .iter()
            .position(|c| c.name == name)
            .and_then(|i| self.values.get(i).copied())
    }

    /// Whether the values are those of `columns`: as many, each of its column's kind.
    pub fn fits(&self, columns: &[Column]) -> bool {
        self.values.len() == columns.len()
            && self.values.iter().zip(columns).all(|(v, c)| v.is(c.kind))
    }

    /// Writes the record's fields into a JSON map being serialised (the ledger's line): the
    /// common fields, then each of the world's `columns` by name.
    pub fn serialize_into<M: SerializeMap>(
        &self,
        map: &mut M,
        columns: &[Column],
    ) -> Result<(), M::Error> {
        map.serialize_entry("run_id", &self.run_id)?;
        map.serialize_entry("cell_id", &self.cell_id)?;
        map.serialize_entry("replicate", &self.replicate)?;
        map.serialize_entry("seed", &self.seed)?;
        map.serialize_entry("episodes", &self.episodes)?;
        map.serialize_entry("e_conv", &self.e_conv)?;
        map.serialize_entry("e_find", &self.e_find)?;
        map.serialize_entry("total_steps", &self.total_steps)?;
        for (column, value) in columns.iter().zip(&self.values) {
            match *value {
                Value::Count(v) => map.serialize_entry(column.name, &v)?,
                Value::Event(v) => map.serialize_entry(column.name, &v)?,
                Value::Real(v) => map.serialize_entry(column.name, &v)?,
                Value::OptionalReal(v) => map.serialize_entry(column.name, &v)?,
                Value::Flag(v) => map.serialize_entry(column.name, &v)?,
            }
        }
        Ok(())
    }
}

/// A record being read from a ledger line: the fields seen so far.
#[derive(Debug, Default)]
pub struct RecordFields {
    run_id: Option<u64>,
    cell_id: Option<usize>,
    replicate: Option<u32>,
    seed: Option<u64>,
    episodes: Option<u32>,
    e_conv: Option<Option<u32>>,
    e_find: Option<Option<u32>>,
    total_steps: Option<u64>,
    values: Vec<Option<Value>>,
}

impl RecordFields {
    /// No field seen yet, for a world with `columns`.
    pub fn new(columns: &[Column]) -> Self {
        RecordFields {
            values: vec![None; columns.len()],
            ..RecordFields::default()
        }
    }

    /// Reads the value of `key` from `map` if it is a field of the record (a common one or one
    /// of `columns`, or `cartpole`, the nested object of the cart-pole's columns older ledgers
    /// wrote); returns whether it was.
    pub fn read<'de, A: MapAccess<'de>>(
        &mut self,
        key: &str,
        map: &mut A,
        columns: &[Column],
    ) -> Result<bool, A::Error> {
        match key {
            "run_id" => self.run_id = Some(map.next_value()?),
            "cell_id" => self.cell_id = Some(map.next_value()?),
            "replicate" => self.replicate = Some(map.next_value()?),
            "seed" => self.seed = Some(map.next_value()?),
            "episodes" => self.episodes = Some(map.next_value()?),
            "e_conv" => self.e_conv = Some(map.next_value()?),
            "e_find" => self.e_find = Some(map.next_value()?),
            "total_steps" => self.total_steps = Some(map.next_value()?),
            "cartpole" => map.next_value_seed(Nested {
                fields: self,
                columns,
            })?,
            _ => {
                let Some(i) = columns.iter().position(|c| c.name == key) else {
                    return Ok(false);
                };
                self.values[i] = Some(map.next_value_seed(ColumnValue(columns[i].kind))?);
            }
        }
        Ok(true)
    }

    /// The record, or the name of a field that is missing.
    pub fn finish(self, columns: &[Column]) -> Result<RunRecord, String> {
        let missing = |name: &str| format!("missing field `{name}`");
        let mut values = Vec::with_capacity(columns.len());
        for (v, c) in self.values.into_iter().zip(columns) {
            values.push(v.ok_or_else(|| missing(c.name))?);
        }
        Ok(RunRecord {
            run_id: self.run_id.ok_or_else(|| missing("run_id"))?,
            cell_id: self.cell_id.ok_or_else(|| missing("cell_id"))?,
            replicate: self.replicate.ok_or_else(|| missing("replicate"))?,
            seed: self.seed.ok_or_else(|| missing("seed"))?,
            episodes: self.episodes.ok_or_else(|| missing("episodes"))?,
            e_conv: self.e_conv.ok_or_else(|| missing("e_conv"))?,
            e_find: self.e_find.ok_or_else(|| missing("e_find"))?,
            total_steps: self.total_steps.ok_or_else(|| missing("total_steps"))?,
            values,
        })
    }
}

/// One column's value of `kind` in JSON.
struct ColumnValue(ColumnKind);

impl<'de> DeserializeSeed<'de> for ColumnValue {
    type Value = Value;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<Value, D::Error> {
        use serde::Deserialize;
        Ok(match self.0 {
            ColumnKind::Count => Value::Count(u32::deserialize(d)?),
            ColumnKind::Event => Value::Event(Option::<u32>::deserialize(d)?),
            ColumnKind::Real => Value::Real(f64::deserialize(d)?),
            ColumnKind::OptionalReal => Value::OptionalReal(Option::<f64>::deserialize(d)?),
            ColumnKind::Flag => Value::Flag(bool::deserialize(d)?),
        })
    }
}

/// The nested `"cartpole": {...}` object of older ledgers (or `null`), read as columns.
struct Nested<'f> {
    fields: &'f mut RecordFields,
    columns: &'f [Column],
}

impl<'de> DeserializeSeed<'de> for Nested<'_> {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_option(self)
    }
}

impl<'de> Visitor<'de> for Nested<'_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("null or an object of the world's columns")
    }
    fn visit_none<E: de::Error>(self) -> Result<(), E> {
        Ok(())
    }
    fn visit_unit<E: de::Error>(self) -> Result<(), E> {
        Ok(())
    }
    fn visit_some<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_map(self)
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(key) = map.next_key::<String>()? {
            let known = self.columns.iter().any(|c| c.name == key)
                && self.fields.read(&key, &mut map, self.columns)?;
            if !known {
                return Err(de::Error::unknown_field(&key, &[]));
            }
        }
        Ok(())
    }
}

/// Serialises a record alone as a JSON object (for tests and tools).
pub fn record_json(record: &RunRecord, columns: &[Column]) -> String {
    struct One<'r>(&'r RunRecord, &'r [Column]);
    impl serde::Serialize for One<'_> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let mut map = s.serialize_map(None)?;
            self.0.serialize_into(&mut map, self.1)?;
            map.end()
        }
    }
    serde_json::to_string(&One(record, columns)).expect("a record serialises")
}

/// Skips a value (an unknown key's).
pub fn skip<'de, A: MapAccess<'de>>(map: &mut A) -> Result<(), A::Error> {
    map.next_value::<IgnoredAny>().map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::*;

    const COLUMNS: [Column; 3] = [
        Column {
            name: "auc",
            kind: ColumnKind::Real,
        },
        Column {
            name: "catch_steps",
            kind: ColumnKind::Event,
        },
        Column {
            name: "impulse_failed",
            kind: ColumnKind::Flag,
        },
    ];

    #[test]
    fn fields_are_written_by_kind_and_read_back() {
        let values = [Value::Real(0.25), Value::Event(None), Value::Flag(true)];
        let fields: Vec<String> = values.iter().map(|v| v.field()).collect();
        assert_eq!(fields, ["0.25", "", "1"]);
        for ((v, f), c) in values.iter().zip(&fields).zip(&COLUMNS) {
            assert_eq!(Value::parse(c.kind, f).unwrap(), *v);
        }
        assert!(Value::parse(ColumnKind::Flag, "2").is_err());
    }
}
