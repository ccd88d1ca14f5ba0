//! The time-to-event metrics a report summarises and compares.

use crate::control::recovery::RECOVERY_STEPS;
use crate::spec::Task;
use crate::stats::TimeToEvent;
use crate::sweep::RunRecord;

/// A per-run time-to-event metric (a `runs.csv` column; empty = censored at its horizon).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Metric {
    /// Episodes to convergence (SPEC §4).
    EConv,
    /// Episodes to the first optimal path (grid) or successful evaluation (cart-pole).
    EFind,
    /// Steps to recover within 2° after the 75°/s impulse.
    Recovery2Deg,
    /// Steps to recover within 5° after the 75°/s impulse.
    Recovery5Deg,
}
crate::named!(Metric, "metric", {
    EConv => "e_conv",
    EFind => "e_find",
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
                Metric::Recovery2Deg,
                Metric::Recovery5Deg,
            ],
        }
    }

    /// What it measures, in words.
    pub fn label(self, task: Task) -> &'static str {
        match (self, task) {
            (Metric::EConv, _) => "episodes to convergence",
            (Metric::EFind, Task::Gridworld) => "episodes to first optimal path",
            (Metric::EFind, _) => "episodes to first successful evaluation",
            (Metric::Recovery2Deg, _) => "impulse recovery steps (2° band)",
            (Metric::Recovery5Deg, _) => "impulse recovery steps (5° band)",
        }
    }

    /// Unit of its values.
    pub fn unit(self) -> &'static str {
        match self {
            Metric::EConv | Metric::EFind => "episodes",
            Metric::Recovery2Deg | Metric::Recovery5Deg => "steps",
        }
    }

    /// Its horizon: the training budget, or the length of the recovery test.
    pub fn horizon(self, episodes: u32) -> f64 {
        match self {
            Metric::EConv | Metric::EFind => f64::from(episodes),
            Metric::Recovery2Deg | Metric::Recovery5Deg => RECOVERY_STEPS as f64,
        }
    }

    /// Its value in a run, `None` when censored.
    pub fn value(self, run: &RunRecord) -> Option<u32> {
        match self {
            Metric::EConv => run.e_conv,
            Metric::EFind => run.e_find,
            Metric::Recovery2Deg => run.cartpole.and_then(|c| c.recovery_2deg),
            Metric::Recovery5Deg => run.cartpole.and_then(|c| c.recovery_5deg),
        }
    }

    /// The observation of a run: an event, or censored at `horizon`.
    pub fn observation(self, run: &RunRecord, horizon: f64) -> TimeToEvent {
        match self.value(run) {
            Some(v) => TimeToEvent::event(f64::from(v)),
            None => TimeToEvent::censored(horizon),
        }
    }
}
