//! What reading a spec needs of a world outside srl: the tasks it trains and its own tables.
//! The built-in worlds' tables (`[gridworld]`, `[waypoints.*]`, `[cartpole]`, `[lq]`) are read
//! with every spec, since the `lq`, `rollout` and `train` commands and the Python environments
//! read them without a sweep; a registered world's are read through this trait, with the same
//! table helper and positioned messages.

use std::any::Any;
use std::fmt::Debug;
use std::sync::Arc;

use super::Task;
use super::table::{Collector, TableHelper};

/// A world's part in reading a spec.
pub trait SpecWorld: Send + Sync {
    /// The tasks it trains.
    fn tasks(&self) -> Vec<Task>;
    /// The top-level tables it reads (`["chain"]`); none by default.
    fn tables(&self) -> &'static [&'static str] {
        &[]
    }
    /// Reads its tables from the spec's root table (`root.table(c, name, Section::World)`,
    /// then one line per key), reporting problems in `c` with every other problem of the
    /// spec; returns what it read. Called for every spec the world is registered for, as the
    /// built-in tables are read for every spec.
    fn read(
        &self,
        root: &mut TableHelper<'_>,
        c: &mut Collector<'_>,
    ) -> Option<Arc<dyn WorldTable>> {
        let _ = (root, c);
        None
    }
}

/// A world's own table, as read.
pub trait WorldTable: Any + Send + Sync + Debug {
    /// Its canonical encoding, `(key, value)` pairs in a fixed order, each value in TOML
    /// syntax: part of the spec hash for the world's tasks.
    fn encode(&self) -> Vec<(String, String)>;
    /// The table as `Any`, for the world to take its own type back.
    fn as_any(&self) -> &dyn Any;
}
