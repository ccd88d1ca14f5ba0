//! The metrics of one run, declared once: the ledger stores them, `runs.csv` shows them and the
//! report reads them back.

use serde::{Deserialize, Serialize};

use crate::named::Named;

/// The metrics of one run: one row of `runs.csv`. `None` is a censored value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// `cell_id * replicates + replicate`.
    pub run_id: u64,
    /// The cell.
    pub cell_id: usize,
    /// Replicate index within the cell.
    pub replicate: u32,
    /// The replicate's seed (from the master seed and the replicate).
    pub seed: u64,
    /// Episodes in the budget.
    pub episodes: u32,
    /// Episodes to convergence; `None` = censored at the budget.
    pub e_conv: Option<u32>,
    /// First optimal (grid) or successful (cart-pole) evaluation; `None` = censored.
    pub e_find: Option<u32>,
    /// Training steps.
    pub total_steps: u64,
    /// Cart-pole only: the trained policy's tests.
    pub cartpole: Option<CartPoleRecord>,
}

/// The cart-pole part of a run record.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CartPoleRecord {
    /// Recovery steps at 2°; `None` = never.
    pub recovery_2deg: Option<u32>,
    /// Recovery steps at 5°; `None` = never.
    pub recovery_5deg: Option<u32>,
    /// The pole fell or the cart left the track after the impulse.
    pub perturbation_failed: bool,
    /// Steps in U of the last greedy evaluation.
    pub final_steps_upright: u32,
    /// Longest run in U of the last greedy evaluation.
    pub final_longest_upright: u32,
}

/// A learning curve a sweep records per run and summarises per cell (`curves.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum CurveMetric {
    /// Grid world: training steps per episode (paper Fig. 3/4).
    Steps,
    /// Cart-pole: steps in the upright region per training episode (Fig. 6).
    StepsUpright,
    /// Cart-pole: the longest run of consecutive steps in U per training episode (Fig. 7).
    LongestUpright,
}
crate::named!(CurveMetric, "curve metric", {
    Steps => "steps",
    StepsUpright => "steps_upright",
    LongestUpright => "longest_upright",
});

impl CurveMetric {
    /// What the curve shows, for axis labels.
    pub fn label(self) -> &'static str {
        match self {
            CurveMetric::Steps => "steps per episode",
            CurveMetric::StepsUpright => "steps in U (|θ| ≤ 15°) per episode",
            CurveMetric::LongestUpright => "longest run in U per episode, steps",
        }
    }

    /// Parses a name from `curves.csv`.
    pub fn parse(name: &str) -> Option<Self> {
        <Self as Named>::from_name(name)
    }
}
