//! One training run, read top to bottom: the grid world with waypoints ([`grid`]) and the
//! cart-pole with the LQ supervisor ([`cartpole`]) (docs/method.md §1 and §4).
//!
//! A run owns its generators (derived in [`crate::seed`]), calls `on_episode` after every
//! training episode (for learning curves or printing) and returns its per-run metrics. Nothing
//! here allocates per step or does I/O.

pub mod cartpole;
pub mod grid;
pub mod lanes;

pub use cartpole::{
    CartPoleEpisode, CartPoleEpisodeStats, CartPoleLearner, CartPoleOutcome, CartPoleTask,
    CartPoleTraining, Evaluation,
};
pub use grid::{Bootstrap, GridEpisode, GridLearner, GridOutcome, GridTraining, Streams};
