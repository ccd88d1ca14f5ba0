//! # srl — how much does a supervisor speed up Q-learning?
//!
//! A harness for the method of "Reinforcement Learning through Supervision for Autonomous
//! Agents": tabular Q-learning receives advice from a supervisor (waypoints in a grid world, an
//! LQ controller on a cart-pole), and seeded sweeps measure how much faster it converges, with
//! intervals that respect censoring.
//!
//! The library flows one way: the lane types ([`lanes`]), the environments ([`env`](mod@env)),
//! the learner ([`agent`]), the supervisors ([`supervisor`], [`control`]) and one training run
//! ([`train`]) know nothing of files; the [`spec`] reads an experiment; each [`world`] says how
//! its runs are trained, recorded and reported; the [`sweep`] engine runs an experiment into a
//! ledger ([`sweep::run()`], the library's sweep); [`stats`] and [`report`] turn runs into
//! intervals and reports. The command line ([`cli`]) is the only module that prints, draws
//! progress or handles signals; the `srl-sweep` binary is its three-line `main`.
//!
//! The main types:
//! * [`env::gridworld::GridWorld`] and [`env::cartpole::CartPoleParams`]: the two worlds;
//! * [`agent::QTable`]: the flat Q-table with ε-greedy choice;
//! * [`supervisor::WaypointSet`] and [`control::LqController`]: the supervisors;
//! * [`train::GridTraining`] and [`train::CartPoleTraining`]: one training run;
//! * [`seed::RunSeeds`]: the reproducibility contract;
//! * [`spec::Spec`]: an experiment file, read with positioned diagnostics;
//! * [`sweep::Experiment`]: the cells of a sweep and how any run of a cell is computed;
//!   [`sweep::execute()`] runs them in parallel into a resumable ledger;
//! * [`stats`]: censoring-aware estimators (Kaplan–Meier, RMST, log-rank, bootstrap);
//! * [`report::ReportModel`]: every number of a report, and its renderers.
//!
//! ```
//! use srl::env::gridworld::{GridMap, GridWorld};
//! use srl::supervisor::WaypointSet;
//! use srl::train::GridTraining;
//! use srl::agent::{AgentParams, rule::QLearning};
//! use srl::seed::{RunSeeds, stable_key};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let map = GridMap::paper();
//! let advice = WaypointSet::paper()
//!     .advice_table(&map)
//!     .map_err(|e| format!("{e:?}"))?;
//! let world = GridWorld::new(map);
//! let training = GridTraining {
//!     world: &world,
//!     advice: &advice,
//!     agent: AgentParams::GRIDWORLD,
//!     supervisor_fraction: 1.0,
//!     episodes: 150,
//!     max_steps: 10_000,
//!     eval_max_steps: 200,
//!     rule: QLearning::default(),
//!     advice_episodes: None,
//!     streams: Default::default(),
//!     evaluation_shortcuts: true,
//! };
//! let outcome = training.run(&RunSeeds::derive(1, 0, stable_key("example")), |_| {});
//! assert!(outcome.e_find.is_some());
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

pub mod agent;
pub mod chart;
pub mod cli;
pub mod control;
pub mod env;
pub mod error;
pub mod files;
pub mod format;
pub mod lanes;
pub mod named;
pub mod report;
pub mod seed;
pub mod spec;
pub mod stats;
pub mod supervisor;
pub mod sweep;
pub mod train;
pub mod world;
