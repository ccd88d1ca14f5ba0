//! What a report summarises and compares: time-to-event metrics (censored at a horizon) and
//! value metrics of the cart-pole's final battery.

use crate::control::recovery::RECOVERY_STEPS;
use crate::spec::Task;
use crate::stats::TimeToEvent;
use crate::sweep::{Experiment, RunRecord};

/// A per-run time-to-event metric (a `runs.csv` column; empty = censored at its horizon).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Metric {
    /// Episodes to convergence (grid: every later evaluation optimal; cart-pole: sustained
    /// competence, 8 of 10 consecutive evaluations with score ≥ ½) (docs/method.md §4).
    EConv,
    /// Episodes to the first optimal path (grid) or successful evaluation (cart-pole).
    EFind,
    /// Steps to catch the pole after the 75°/s impulse (25 steps within 2°).
    Catch,
    /// Steps to recover within 2° after the 75°/s impulse.
    Recovery2Deg,
    /// Steps to recover within 5° after the 75°/s impulse.
    Recovery5Deg,
}
crate::named!(Metric, "metric", {
    EConv => "e_conv",
    EFind => "e_find",
    Catch => "catch_steps",
    Recovery2Deg => "recovery_2deg",
    Recovery5Deg => "recovery_5deg",
});

impl Metric {
    /// The metrics reported for `task`, in report order.
    pub fn for_task(task: Task) -> Vec<Metric> {
        match task {
            Task::Gridworld => vec![Metric::EConv, Metric::EFind],
            _ => vec![
                Metric::EConv,
                Metric::EFind,
                Metric::Catch,
                Metric::Recovery2Deg,
                Metric::Recovery5Deg,
            ],
        }
    }

    /// What it measures, in words.
    pub fn label(self, task: Task) -> &'static str {
        match (self, task) {
            (Metric::EConv, Task::Gridworld) => "episodes to convergence",
            (Metric::EConv, _) => "episodes to sustained competence (8 of 10 evaluations ≥ ½)",
            (Metric::EFind, Task::Gridworld) => "episodes to first optimal path",
            (Metric::EFind, _) => "episodes to first successful evaluation (score ≥ ½)",
            (Metric::Catch, _) => "impulse catch time (25 steps within 2°), steps",
            (Metric::Recovery2Deg, _) => "impulse recovery steps (2° band)",
            (Metric::Recovery5Deg, _) => "impulse recovery steps (5° band)",
        }
    }

    /// Unit of its values.
    pub fn unit(self) -> &'static str {
        match self {
            Metric::EConv | Metric::EFind => "episodes",
            _ => "steps",
        }
    }

    /// Its horizon: the training budget (for `e_conv` on the cart-pole, the last evaluation
    /// that can start a window), or the length of the impulse test.
    pub fn horizon(self, experiment: &Experiment) -> f64 {
        match self {
            Metric::EConv => f64::from(experiment.conv_horizon()),
            Metric::EFind => f64::from(experiment.spec().episodes),
            _ => RECOVERY_STEPS as f64,
        }
    }

    /// Its value in a run, `None` when censored.
    pub fn value(self, run: &RunRecord) -> Option<u32> {
        match self {
            Metric::EConv => run.e_conv,
            Metric::EFind => run.e_find,
            Metric::Catch => run.cartpole.and_then(|c| c.catch_steps),
            Metric::Recovery2Deg => run.cartpole.and_then(|c| c.recovery_2deg),
            Metric::Recovery5Deg => run.cartpole.and_then(|c| c.recovery_5deg),
        }
    }

    /// The observation of a run: an event, or censored at `horizon` (also when the event came
    /// after it: comparing sweeps with different budgets restricts both to the shorter one).
    pub fn observation(self, run: &RunRecord, horizon: f64) -> TimeToEvent {
        match self.value(run).map(f64::from) {
            Some(v) if v <= horizon => TimeToEvent::event(v),
            _ => TimeToEvent::censored(horizon),
        }
    }
}

/// A per-run value of the cart-pole (a `runs.csv` column), summarised by its mean and median
/// and compared in pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Measure {
    /// Mean evaluation score over the budget (area under the learning curve).
    Auc,
    /// The last evaluation's score.
    FinalScore,
    /// Balance test: median steps survived of 2 000 over 50 starts within ±5°.
    BalanceSteps,
    /// Impulse tolerance toward +θ (°/s).
    TolerancePos,
    /// Impulse tolerance toward −θ (°/s).
    ToleranceNeg,
    /// Steps in U of 1 000 from hanging.
    SwingupSteps,
    /// The LQ's largest |command| over its first 10 steps in U after a learned swing-up (N).
    EntryCommand,
}
crate::named!(Measure, "measure", {
    Auc => "auc",
    FinalScore => "final_score",
    BalanceSteps => "balance_steps",
    TolerancePos => "tolerance_pos",
    ToleranceNeg => "tolerance_neg",
    SwingupSteps => "swingup_steps_upright",
    EntryCommand => "entry_lq_command",
});

impl Measure {
    /// The measures reported for `task`, in report order.
    pub fn for_task(task: Task) -> Vec<Measure> {
        match task {
            Task::Gridworld => Vec::new(),
            _ => vec![
                Measure::Auc,
                Measure::FinalScore,
                Measure::BalanceSteps,
                Measure::TolerancePos,
                Measure::ToleranceNeg,
                Measure::SwingupSteps,
                Measure::EntryCommand,
            ],
        }
    }

    /// What it measures, in words.
    pub fn label(self) -> &'static str {
        match self {
            Measure::Auc => "mean evaluation score over the budget",
            Measure::FinalScore => "final evaluation score",
            Measure::BalanceSteps => "balance from ±5°: median steps survived of 2 000",
            Measure::TolerancePos => "impulse tolerance toward +θ (°/s)",
            Measure::ToleranceNeg => "impulse tolerance toward −θ (°/s)",
            Measure::SwingupSteps => "swing-up from hanging: steps in U of 1 000",
            Measure::EntryCommand => {
                "LQ command at entry into U after a learned swing-up, max |u| over 10 steps (N)"
            }
        }
    }

    /// Whether a larger value is better (and so compared in pairs); `None`: descriptive only.
    pub fn higher_is_better(self) -> Option<bool> {
        match self {
            Measure::EntryCommand => None,
            _ => Some(true),
        }
    }

    /// Its value in a run (`None`: not defined for this run).
    pub fn value(self, run: &RunRecord) -> Option<f64> {
        let c = run.cartpole?;
        match self {
            Measure::Auc => Some(c.auc),
            Measure::FinalScore => Some(c.final_score),
            Measure::BalanceSteps => Some(c.balance_steps),
            Measure::TolerancePos => Some(f64::from(c.tolerance_pos)),
            Measure::ToleranceNeg => Some(f64::from(c.tolerance_neg)),
            Measure::SwingupSteps => Some(f64::from(c.swingup_steps_upright)),
            Measure::EntryCommand => c.entry_lq_command,
        }
        .filter(|v| v.is_finite())
    }
}
