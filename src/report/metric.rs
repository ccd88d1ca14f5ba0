//! What a report summarises and compares: the world's time-to-event metrics (censored at a
//! horizon) and value measures ([`crate::world::TimeMetric`], [`crate::world::ValueMeasure`]),
//! each addressed by name and read from the run records through its column.

use crate::stats::TimeToEvent;
use crate::sweep::{Experiment, RunRecord};
use crate::world::{Horizon, TimeMetric, ValueMeasure};

/// Where a metric's value sits in a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slot {
    EConv,
    EFind,
    /// A column of the world's.
    Column(usize),
}

/// A per-run time-to-event metric (a `runs.csv` column; empty = censored at its horizon).
#[derive(Debug, Clone, Copy)]
pub struct Metric {
    info: &'static TimeMetric,
    slot: Slot,
}

impl PartialEq for Metric {
    fn eq(&self, other: &Metric) -> bool {
        self.info.name == other.info.name
    }
}

impl Eq for Metric {}

impl Metric {
    /// Episodes to convergence, as a metric of its own: for the statistics outside a report
    /// (the coverage harness, benchmarks).
    pub const E_CONV: Metric = Metric {
        info: &TimeMetric {
            name: "e_conv",
            label: "episodes to convergence",
            unit: "episodes",
            horizon: Horizon::Convergence,
            figures: true,
        },
        slot: Slot::EConv,
    };

    /// The metrics of `experiment`'s world, in report order.
    pub fn of(experiment: &Experiment) -> Vec<Metric> {
        let columns = experiment.columns();
        experiment
            .world()
            .time_metrics()
            .iter()
            .map(|info| Metric {
                info,
                slot: match info.name {
                    "e_conv" => Slot::EConv,
                    "e_find" => Slot::EFind,
                    name => Slot::Column(
                        columns
                            .iter()
                            .position(|c| c.name == name)
                            .unwrap_or_else(|| panic!("metric {name} is a column of its world")),
                    ),
                },
            })
            .collect()
    }

    /// The metric called `name` of `experiment`'s world.
    pub fn named(experiment: &Experiment, name: &str) -> Option<Metric> {
        Metric::of(experiment)
            .into_iter()
            .find(|m| m.name() == name)
    }

    /// Its name (its column).
    pub fn name(self) -> &'static str {
        self.info.name
    }

    /// What it measures, in words.
    pub fn label(self) -> &'static str {
        self.info.label
    }

    /// Unit of its values.
    pub fn unit(self) -> &'static str {
        self.info.unit
    }

    /// Whether the report draws its Kaplan–Meier curves and its distribution per cell.
    pub fn has_figures(self) -> bool {
        self.info.figures
    }

    /// Its horizon: the horizon of `e_conv`, the training budget, or the length of a test.
    pub fn horizon(self, experiment: &Experiment) -> f64 {
        match self.info.horizon {
            Horizon::Convergence => f64::from(experiment.conv_horizon()),
            Horizon::Budget => f64::from(experiment.spec().episodes),
            Horizon::Steps(n) => f64::from(n),
        }
    }

    /// Its value in a run, `None` when censored.
    pub fn value(self, run: &RunRecord) -> Option<u32> {
        match self.slot {
            Slot::EConv => run.e_conv,
            Slot::EFind => run.e_find,
            Slot::Column(i) => run.values.get(i).and_then(|v| v.event()),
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

/// A per-run value of a world (a `runs.csv` column), summarised by its mean and median and
/// compared in pairs.
#[derive(Debug, Clone, Copy)]
pub struct Measure {
    info: &'static ValueMeasure,
    column: usize,
}

impl PartialEq for Measure {
    fn eq(&self, other: &Measure) -> bool {
        self.info.name == other.info.name
    }
}

impl Eq for Measure {}

impl Measure {
    /// The measures of `experiment`'s world, in report order.
    pub fn of(experiment: &Experiment) -> Vec<Measure> {
        let columns = experiment.columns();
        experiment
            .world()
            .measures()
            .iter()
            .map(|info| Measure {
                info,
                column: columns
                    .iter()
                    .position(|c| c.name == info.name)
                    .unwrap_or_else(|| panic!("measure {} is a column of its world", info.name)),
            })
            .collect()
    }

    /// Its name (its column).
    pub fn name(self) -> &'static str {
        self.info.name
    }

    /// What it measures, in words.
    pub fn label(self) -> &'static str {
        self.info.label
    }

    /// Whether a larger value is better (and so compared in pairs); `None`: descriptive only.
    pub fn higher_is_better(self) -> Option<bool> {
        self.info.higher_is_better
    }

    /// Its value in a run (`None`: not defined for this run).
    pub fn value(self, run: &RunRecord) -> Option<f64> {
        run.values
            .get(self.column)
            .and_then(|v| v.real())
            .filter(|v| v.is_finite())
    }
}
