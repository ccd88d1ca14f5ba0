//! The ledger: the append-only record of finished runs, one JSON line each, written the moment a
//! run finishes. It is what `--resume` continues and `merge` collects.
//!
//! Every record carries what identifies it — the spec hash, run id, cell id, replicate, seed and
//! budget — and is checked against the spec's own expansion before it is believed, so results of
//! another sweep, or of an edited spec, are never mixed in. A run killed mid-write leaves at most
//! a partial last line, which is ignored and cut off before appending.

use std::fs::File;
use std::io::{BufRead, BufReader, Seek, Write};
use std::path::{Path, PathBuf};

use serde::ser::SerializeMap;

use crate::error::{Diagnostic, Diagnostics, Error, Result};
use crate::spec::canonical;
use crate::world::record::RecordFields;
use crate::world::{Column, FinishedRun, RunRecord};

use super::experiment::Experiment;
use super::shard::Shard;

/// One line of the ledger: a finished run's identity, metrics and block sums.
#[derive(Debug, Clone, PartialEq)]
pub struct LedgerEntry {
    /// The hash of the spec the run was computed for.
    pub spec_hash: String,
    /// The metrics (and the run's identity: run, cell, replicate, seed, episodes).
    pub record: RunRecord,
    /// One curve of block sums per curve of the world.
    pub curves: Vec<Vec<u64>>,
    /// The world's per-run trace (the cart-pole's θ and x after the impulse), if it has one.
    pub trace: Option<Vec<(f32, f32)>>,
}

impl LedgerEntry {
    /// The entry of a finished run of the spec with hash `spec_hash`.
    pub fn new(spec_hash: &str, run: FinishedRun) -> Self {
        LedgerEntry {
            spec_hash: spec_hash.to_string(),
            record: run.record,
            curves: run.curves,
            trace: run.trace,
        }
    }

    /// The entry as one ledger line, newline included: `spec_hash`, the record's fields (the
    /// world's `columns` by name), `curves` and `trace`.
    pub fn to_line(&self, columns: &[Column]) -> String {
        struct Line<'e>(&'e LedgerEntry, &'e [Column]);
        impl serde::Serialize for Line<'_> {
            fn serialize<S: serde::Serializer>(
                &self,
                s: S,
            ) -> std::result::Result<S::Ok, S::Error> {
                let e = self.0;
                let mut map = s.serialize_map(None)?;
                map.serialize_entry("spec_hash", &e.spec_hash)?;
                e.record.serialize_into(&mut map, self.1)?;
                map.serialize_entry("curves", &e.curves)?;
                if let Some(trace) = &e.trace {
                    map.serialize_entry("trace", trace)?;
                }
                map.end()
            }
        }
        // Sized once for the record and a few bytes per number, rather than grown (and
        // copied) from serde_json's 128 bytes several times per run.
        let values: usize = self.curves.iter().map(Vec::len).sum();
        let states = self.trace.as_ref().map_or(0, Vec::len);
        let mut line = Vec::with_capacity(512 + 6 * values + 32 * states);
        serde_json::to_writer(&mut line, &Line(self, columns)).expect("a ledger entry serialises");
        line.push(b'\n');
        String::from_utf8(line).expect("serde_json writes UTF-8")
    }

    /// Reads one ledger line of a world whose records have `columns`. Lines of older srl, whose
    /// cart-pole columns sit in a nested `cartpole` object and whose trace is `impulse`, read as
    /// well.
    pub fn parse(line: &str, columns: &[Column]) -> serde_json::Result<LedgerEntry> {
        use serde::de::{self, DeserializeSeed, MapAccess, Visitor};
        struct Seed<'c>(&'c [Column]);
        impl<'de> DeserializeSeed<'de> for Seed<'_> {
            type Value = LedgerEntry;
            fn deserialize<D: de::Deserializer<'de>>(
                self,
                d: D,
            ) -> std::result::Result<LedgerEntry, D::Error> {
                d.deserialize_map(self)
            }
        }
        impl<'de> Visitor<'de> for Seed<'_> {
            type Value = LedgerEntry;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a ledger record")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<LedgerEntry, A::Error> {
                let mut fields = RecordFields::new(self.0);
                let (mut spec_hash, mut curves, mut trace) = (None, None, None);
                while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
                    match key.as_ref() {
                        "spec_hash" => spec_hash = Some(map.next_value()?),
                        "curves" => curves = Some(map.next_value()?),
                        "trace" | "impulse" => trace = map.next_value()?,
                        other => {
                            if !fields.read(other, &mut map, self.0)? {
                                return Err(de::Error::unknown_field(other, &[]));
                            }
                        }
                    }
                }
                Ok(LedgerEntry {
                    spec_hash: spec_hash.ok_or_else(|| de::Error::missing_field("spec_hash"))?,
                    record: fields.finish(self.0).map_err(de::Error::custom)?,
                    curves: curves.ok_or_else(|| de::Error::missing_field("curves"))?,
                    trace,
                })
            }
        }
        Seed(columns).deserialize(&mut serde_json::Deserializer::from_str(line))
    }
}

/// What every record of a ledger must agree with: the experiment, and the shard when the ledger
/// is a shard's.
#[derive(Debug)]
pub struct Expectation<'a> {
    experiment: &'a Experiment,
    hash: String,
    shard: Option<Shard>,
}

impl<'a> Expectation<'a> {
    /// Records of `experiment` (of `shard`, if given).
    pub fn new(experiment: &'a Experiment, shard: Option<Shard>) -> Self {
        Expectation {
            experiment,
            hash: canonical::hash(experiment.spec()),
            shard,
        }
    }

    /// The problem with `entry`, naming the field that disagrees.
    fn check(&self, entry: &LedgerEntry) -> Option<String> {
        let e = self.experiment;
        let r = &entry.record;
        if entry.spec_hash != self.hash {
            return Some(format!(
                "spec_hash: this run was computed for spec {}, but the directory's spec is {}; it belongs to another sweep",
                entry.spec_hash, self.hash
            ));
        }
        if r.cell_id >= e.cells().len() {
            return Some(format!(
                "cell_id: {} is outside this sweep's cells 0..{}",
                r.cell_id,
                e.cells().len()
            ));
        }
        if r.replicate >= e.width() {
            return Some(format!(
                "replicate: {} is beyond this spec's replicates 0..{}; the directory holds more replicates than the spec asks for (raise replicates, or use another --out)",
                r.replicate,
                e.width()
            ));
        }
        if let Some(s) = self.shard
            && !s.owns(e.schedule_index(r.cell_id, r.replicate))
        {
            return Some(format!(
                "replicate: replicate {} of cell {} does not belong to shard {}/{}",
                r.replicate, r.cell_id, s.k, s.n
            ));
        }
        let (cell, replicate) = (&e.cells()[r.cell_id], r.replicate);
        let seed = e.seeds(cell, replicate).replicate;
        let spec = e.spec();
        let checks = [
            ("seed", r.seed, seed),
            ("episodes", u64::from(r.episodes), u64::from(spec.episodes)),
        ];
        for (field, found, expected) in checks {
            if found != expected {
                return Some(format!(
                    "{field}: {found}, but replicate {} of cell {} in this spec has {field} {expected}",
                    r.replicate, r.cell_id
                ));
            }
        }
        if !r.fits(e.columns()) {
            let names: Vec<&str> = e.columns().iter().map(|c| c.name).collect();
            return Some(format!(
                "the record's metrics are not those of task {} (its columns: {})",
                spec.task.name(),
                if names.is_empty() {
                    "none beyond the common ones".to_string()
                } else {
                    names.join(", ")
                }
            ));
        }
        let curves = e.curve_metrics().len();
        let blocks = |c: usize| e.curve_layout(c).blocks as usize;
        let shape_ok = entry.curves.len() == curves
            && entry
                .curves
                .iter()
                .enumerate()
                .all(|(i, c)| c.len() == blocks(i));
        if !shape_ok {
            return Some(format!(
                "curves: expected {curves} curves of {} blocks",
                (0..curves)
                    .map(|c| blocks(c).to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        if entry.trace.is_some() != e.world().trace().is_some() {
            return Some("trace: the record's trace does not match the task".into());
        }
        None
    }
}

/// What a scan of a ledger found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Scan {
    /// Bytes of complete lines (a partial last line is not counted).
    pub complete_len: u64,
    /// Records read.
    pub records: u64,
}

/// Reads the ledger at `path` line by line, checking every record against `expect` and handing
/// each to `visit`; a missing file is an empty ledger. A record that disagrees with the spec, a
/// corrupt line or a run recorded twice is an error at its line (exit code 2).
pub fn scan(
    path: &Path,
    expect: &Expectation<'_>,
    mut visit: impl FnMut(LedgerEntry) -> Result<()>,
) -> Result<Scan> {
    let file = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Scan::default()),
        Err(e) => return Err(Error::io(format!("reading {}", path.display()), e)),
    };
    let mut seen = vec![0u64; expect.experiment.id_space().div_ceil(64) as usize];
    let mut reader = BufReader::new(file);
    let mut scan = Scan::default();
    let mut line = String::new();
    let mut number = 0usize;
    let at = |number: usize, column: usize, message: String| -> Error {
        Diagnostics::one(Diagnostic::in_file(path, number, column, message)).into()
    };
    loop {
        line.clear();
        let n = reader
            .read_line(&mut line)
            .map_err(|e| Error::io(format!("reading {}", path.display()), e))?;
        if n == 0 || !line.ends_with('\n') {
            // End of file, or a partial last line from a run killed mid-write.
            break;
        }
        number += 1;
        scan.complete_len += n as u64;
        if line.trim().is_empty() {
            continue;
        }
        let mut entry = LedgerEntry::parse(&line, expect.experiment.columns()).map_err(|e| {
            at(
                number,
                e.column().max(1),
                format!("not a ledger record ({e}); the ledger is corrupt"),
            )
        })?;
        if let Some(problem) = expect.check(&entry) {
            return Err(at(number, 1, problem));
        }
        // A run is (cell, replicate); its id is where it sits in this spec's layout, which
        // moves when the replicates do.
        let e = expect.experiment;
        let id = e.run_id(&e.cells()[entry.record.cell_id], entry.record.replicate);
        entry.record.run_id = id;
        let (word, bit) = ((id / 64) as usize, 1u64 << (id % 64));
        if seen[word] & bit != 0 {
            return Err(at(
                number,
                1,
                format!(
                    "replicate: replicate {} of cell {} is recorded twice in this ledger",
                    entry.record.replicate, entry.record.cell_id
                ),
            ));
        }
        seen[word] |= bit;
        scan.records += 1;
        visit(entry)?;
    }
    Ok(scan)
}

/// The run ids a ledger holds, as a bit set over the experiment's runs, and the scan.
pub fn finished_runs(path: &Path, expect: &Expectation<'_>) -> Result<(Vec<bool>, Scan)> {
    let mut done = vec![false; expect.experiment.id_space() as usize];
    let scan = scan(path, expect, |e| {
        done[e.record.run_id as usize] = true;
        Ok(())
    })?;
    Ok((done, scan))
}

/// Appends whole ledger lines, each batch in one `write` call (a short write is cut back, so
/// the file never ends in part of a line). [`execute()`](super::execute()) hands it each
/// worker's finished runs every [`FLUSH_EVERY`](super::execute::FLUSH_EVERY).
#[derive(Debug)]
pub struct LedgerWriter {
    file: File,
    path: PathBuf,
}

impl LedgerWriter {
    /// Opens `path` for appending after cutting it to `complete_len` bytes (dropping a partial
    /// last line). The file is opened in append mode and never through a symlink.
    pub fn open(path: &Path, complete_len: u64) -> Result<Self> {
        let context = |what: &str| format!("{what} {}", path.display());
        let mut file =
            crate::files::open_append(path).map_err(|e| Error::io(context("opening"), e))?;
        let len = file
            .seek(std::io::SeekFrom::End(0))
            .map_err(|e| Error::io(context("reading the length of"), e))?;
        if len != complete_len {
            file.set_len(complete_len)
                .map_err(|e| Error::io(context("truncating"), e))?;
        }
        Ok(LedgerWriter {
            file,
            path: path.to_path_buf(),
        })
    }

    /// The ledger's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends serialised lines (see [`LedgerEntry::to_line`]) in a single `write`.
    pub fn append(&mut self, lines: &str) -> std::io::Result<()> {
        let written = self.file.write(lines.as_bytes())?;
        if written == lines.len() {
            Ok(())
        } else {
            // A short write (disk full): never leave a partial record behind a complete one.
            let end = self.file.stream_position()?;
            let _ = self.file.set_len(end - written as u64);
            Err(std::io::Error::new(
                std::io::ErrorKind::WriteZero,
                format!("wrote {written} of {} bytes", lines.len()),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    use super::*;
    use crate::world::{ColumnKind, Value};

    const COLUMNS: [Column; 2] = [
        Column {
            name: "auc",
            kind: ColumnKind::Real,
        },
        Column {
            name: "entry_lq_command",
            kind: ColumnKind::OptionalReal,
        },
    ];

    fn entry(x: f64) -> LedgerEntry {
        LedgerEntry {
            spec_hash: "h".into(),
            record: RunRecord {
                run_id: 3,
                cell_id: 1,
                replicate: 0,
                seed: u64::MAX,
                episodes: 7,
                e_conv: None,
                e_find: Some(4),
                total_steps: 9,
                values: vec![Value::Real(x), Value::OptionalReal(Some(x))],
            },
            curves: vec![vec![1, 2]],
            trace: Some(vec![(0.5, -1.0)]),
        }
    }

    /// A merged sweep is byte-identical to an unsharded one only if every float survives the
    /// ledger's JSON exactly (serde_json's default parser is off by an ulp for some values,
    /// e.g. 92.47138982371365 came back as ...364 before `float_roundtrip`).
    #[test]
    fn every_float_survives_the_ledger_bit_for_bit() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut values = vec![92.47138982371365, 101.57464564178841, 27.326178744197158];
        while values.len() < 20_000 {
            let x = f64::from_bits(rng.next_u64());
            if x.is_finite() {
                values.push(x);
            }
            values.push((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 300.0);
        }
        for x in values {
            let line = entry(x).to_line(&COLUMNS);
            let back = LedgerEntry::parse(&line, &COLUMNS).unwrap();
            assert_eq!(back, entry(x), "{line}");
        }
    }

    #[test]
    fn older_lines_with_the_nested_cartpole_object_read_as_well() {
        let old = r#"{"spec_hash":"h","run_id":3,"cell_id":1,"replicate":0,"seed":18446744073709551615,"episodes":7,"e_conv":null,"e_find":4,"total_steps":9,"cartpole":{"auc":0.5,"entry_lq_command":0.5},"curves":[[1,2]],"impulse":[[0.5,-1.0]]}"#;
        assert_eq!(LedgerEntry::parse(old, &COLUMNS).unwrap(), entry(0.5));
        let grid = r#"{"spec_hash":"h","run_id":3,"cell_id":1,"replicate":0,"seed":1,"episodes":7,"e_conv":null,"e_find":4,"total_steps":9,"cartpole":null,"curves":[[1,2]]}"#;
        let e = LedgerEntry::parse(grid, &[]).unwrap();
        assert!(e.record.values.is_empty() && e.trace.is_none());
        let line = entry(0.5).to_line(&COLUMNS);
        assert!(
            line.contains(r#""auc":0.5"#) && line.ends_with("]]}\n"),
            "{line}"
        );
        assert!(LedgerEntry::parse(r#"{"spec_hash":"h","bogus":1}"#, &COLUMNS).is_err());
    }
}
