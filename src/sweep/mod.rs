//! The sweep engine: spec → cells → thousands of seeded runs in parallel, streamed to disk,
//! resumable and shardable, with output that never depends on threads, shards or resumes.
//!
//! * [`experiment`]: the validated spec, its world, and how any run is computed;
//! * [`ledger`]: the append-only record of finished runs;
//! * [`run()`]: a whole sweep as one call, stage by stage, into its directory;
//! * [`execute()`]: the parallel run of the pending runs;
//! * [`dir`], [`lock`], [`finalize`], [`outputs`], [`shard`], [`merge`]: the directory, its
//!   one writer, the files a sweep writes, and its shards.

pub mod curve;
pub mod dir;
pub mod execute;
pub mod experiment;
pub mod finalize;
pub mod ledger;
pub mod lock;
pub mod merge;
pub mod outputs;
pub mod run;
pub mod shard;

pub use crate::spec::{Cell, expand};
pub use crate::world::{FinishedRun, RunRecord};
pub use dir::SweepDir;
pub use execute::{CacheLine, Executed, Progress, StopFlags, WorkerEvent, execute};
pub use experiment::{Experiment, Plan};
pub use run::{Event, Finish, Planner, RunOptions, Stage, run};
