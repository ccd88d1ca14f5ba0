//! Statistics (SPEC §6). Every function documents its formula and its reference, and is tested
//! against values computed by an independent implementation (scipy, lifelines or by hand).

pub mod descriptive;

pub use descriptive::{ConfidenceInterval, Estimate, mean, quantile, t_interval};
