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

/// The cart-pole part of a run record: the endpoints of the evaluations and the final battery
/// of the greedy policy (docs/method.md §4). `None` is a censored value.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CartPoleRecord {
    /// Mean evaluation score over the budget.
    pub auc: f64,
    /// The last evaluation's score.
    pub final_score: f64,
    /// Balance test: median steps survived of 2 000 over 50 starts within ±5°.
    pub balance_steps: f64,
    /// The 75°/s impulse made the pole fall or the cart leave the track.
    pub impulse_failed: bool,
    /// Catch time after the impulse (25 steps within 2°); `None` = never.
    pub catch_steps: Option<u32>,
    /// Recovery steps at 2°; `None` = never.
    pub recovery_2deg: Option<u32>,
    /// Recovery steps at 5°; `None` = never.
    pub recovery_5deg: Option<u32>,
    /// Impulse tolerance toward +θ (°/s).
    pub tolerance_pos: u32,
    /// Impulse tolerance toward −θ (°/s).
    pub tolerance_neg: u32,
    /// Steps in U of 1 000 from hanging.
    pub swingup_steps_upright: u32,
    /// Hybrid run: the LQ's largest |command| (N) over its first 10 steps in U; `None` = the
    /// pole never reached U.
    pub entry_lq_command: Option<f64>,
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
    /// Cart-pole: the greedy evaluation's score (fraction of its fixed starts that succeed).
    EvalScore,
}
crate::named!(CurveMetric, "curve metric", {
    Steps => "steps",
    StepsUpright => "steps_upright",
    LongestUpright => "longest_upright",
    EvalScore => "eval_score",
});

impl CurveMetric {
    /// What the curve shows, for axis labels.
    pub fn label(self) -> &'static str {
        match self {
            CurveMetric::Steps => "steps per episode",
            CurveMetric::StepsUpright => "steps in U (|θ| ≤ 15°) per episode",
            CurveMetric::LongestUpright => "longest run in U per episode, steps",
            CurveMetric::EvalScore => "greedy evaluation score (fraction of starts that succeed)",
        }
    }

    /// Whether the curve has one value per evaluation (rather than per training episode).
    pub fn per_evaluation(self) -> bool {
        self == CurveMetric::EvalScore
    }

    /// Parses a name from `curves.csv`.
    pub fn parse(name: &str) -> Option<Self> {
        <Self as Named>::from_name(name)
    }
}
