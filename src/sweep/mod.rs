//! The sweep engine: spec → cells → thousands of seeded runs in parallel, streamed to disk,
//! resumable and shardable, with output that never depends on threads, shards or resumes.
//!
//! * [`cell`]: the cells of a spec, in a pinned order;
//! * [`experiment`]: the validated spec, its world, and how any run is computed;
//! * [`record`]: the metrics of one run;
//! * [`ledger`]: the append-only record of finished runs;
//! * [`execute()`]: the parallel run of the pending runs;
//! * [`dir`], [`lock`], [`finalize`], [`outputs`], [`shard`], [`merge`]: the directory, its
//!   one writer, the files a sweep writes, and its shards.

pub mod cell;
pub mod curve;
pub mod dir;
pub mod execute;
pub mod experiment;
pub mod finalize;
pub mod ledger;
pub mod lock;
pub mod merge;
pub mod outputs;
pub mod record;
pub mod shard;

pub use cell::{Cell, expand};
pub use dir::SweepDir;
pub use execute::{CacheLine, Executed, Progress, StopFlags, WorkerEvent, execute};
pub use experiment::{Episode, Experiment, FinishedRun, Plan, Replay, World};
pub use record::{CartPoleRecord, CurveMetric, RunRecord};
