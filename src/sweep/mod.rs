//! The sweep engine: spec → cells → thousands of seeded runs in parallel, streamed to disk,
//! resumable and shardable, with output that never depends on threads, shards or resumes.

pub mod cell;
pub mod curve;

pub use cell::{Cell, Experiment, RunRecord, expand};
pub use curve::{CurveAccumulator, CurveLayout};
pub mod output;
pub mod runner;
pub mod shard;
