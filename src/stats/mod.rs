//! Statistics (docs/method.md §6). Every function documents its formula and its reference, and is tested
//! against values computed by an independent implementation (scipy, lifelines or by hand; see
//! `tests/stats_reference.rs` and `tests/stats_reference.py`).

pub mod bootstrap;
pub mod compare;
pub mod descriptive;
pub mod power;
pub mod proportion;
pub mod resample;
pub mod survival;

pub use descriptive::{
    ConfidenceInterval, Estimate, mean, quantile, t_interval, t_quantile, variance,
};
pub use proportion::{agresti_coull, clopper_pearson, wilson};
pub use survival::{KaplanMeier, LogRank, TimeToEvent, log_rank};
