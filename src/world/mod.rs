//! Worlds: what a sweep trains, as one trait that the experiment, the outputs, the report and the
//! Python bindings dispatch through. A world declares its tasks and reads its own spec tables
//! ([`SpecWorld`]), prepares an experiment ([`World::prepare`]) and then, as [`Prepared`],
//! trains its runs (in lanes or one alone), declares the columns of its run records, its
//! learning curves and its metrics, and adds its own figures and tables to the report.
//!
//! The built-in worlds are the grid world ([`grid`]) and the cart-pole ([`cartpole`]); a world
//! outside srl is registered beside them ([`Worlds::with`]) and then runs through `srl-sweep
//! run`, the report and `srl.load` like they do (`examples/chain_walk.rs`, and
//! docs/extending.md for the files a new world touches).

use std::any::Any;
use std::fmt::Debug;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use crate::chart::Figure;
use crate::error::Diagnostics;
use crate::seed::{RunSeeds, stable_key};
use crate::spec::{Cell, Spec, SpecWorld, Task};

pub mod cartpole;
pub mod curve;
pub mod grid;
pub mod record;

pub use curve::{CurveAccumulator, CurveLayout, InFlight};
pub use record::{Column, ColumnKind, RunRecord, Value};

/// A world: its part in reading specs ([`SpecWorld`]) and what it prepares for an experiment.
pub trait World: SpecWorld + Debug {
    /// The world of an experiment, prepared once from its validated spec and cells; checks that
    /// need the whole experiment (the LQ design of the cart-pole) are reported at their place in
    /// the spec.
    fn prepare(&self, spec: &Spec, cells: &[Cell]) -> Result<Box<dyn Prepared>, Diagnostics>;
}

/// A world prepared for one experiment: how any run of any cell is computed, what it records
/// and what the report shows of it.
pub trait Prepared: Any + Send + Sync + Debug {
    /// The columns of a run record beyond the common ones (run, cell, parameters, replicate,
    /// seed, episodes, `converged`, `e_conv`, `e_find`, `total_steps`), in `runs.csv` order.
    fn columns(&self) -> &'static [Column];
    /// The learning curves each run records, in `curves.csv` order.
    fn curves(&self) -> &'static [CurveInfo];
    /// The block layout of curve `curve` (an index into [`Prepared::curves`]).
    fn curve_layout(&self, curve: usize) -> CurveLayout;
    /// The horizon of `e_conv`, in episodes.
    fn conv_horizon(&self) -> u32;
    /// Dashed reference lines of curve `curve`'s figures (value, label).
    fn curve_references(&self, curve: usize) -> Vec<(f64, String)> {
        let _ = curve;
        Vec::new()
    }
    /// The per-run trace each run records for its cell's quantiles, if the world has one.
    fn trace(&self) -> Option<TraceInfo> {
        None
    }

    /// Trains runs as [`Prepared::replay`] does, several at a time: each run id `next` hands
    /// out, until it hands out none, each finished run to `done`. Returns `false` when `abandon`
    /// was set (the runs in flight are dropped).
    fn run_lanes(
        &self,
        runs: &RunSpace<'_>,
        next: &mut dyn FnMut() -> Option<u64>,
        abandon: &AtomicBool,
        done: &mut dyn FnMut(FinishedRun),
    ) -> bool;

    /// Trains replicate `replicate` of `cell` from its seeds, one episode at a time, handing
    /// each episode's row ([`Prepared::episode_columns`]) to `on_episode`; `None` when
    /// `abandon` was set before it finished. The one way a run is computed (the lanes give the
    /// same bits).
    fn replay(
        &self,
        runs: &RunSpace<'_>,
        cell: &Cell,
        replicate: u32,
        abandon: &AtomicBool,
        on_episode: &mut dyn FnMut(&[String]),
    ) -> Option<FinishedRun>;
    /// The columns of an episode's row (what `srl-sweep train` prints).
    fn episode_columns(&self) -> &'static [&'static str];
    /// What `srl-sweep train` prints of a finished run, as (name, value).
    fn summary(&self, record: &RunRecord) -> Vec<(&'static str, String)>;

    /// Its time-to-event metrics, in report order (`e_conv` first).
    fn time_metrics(&self) -> &'static [TimeMetric];
    /// Its value measures, in report order.
    fn measures(&self) -> &'static [ValueMeasure] {
        &[]
    }
    /// Who advises `cell`, for the findings ("waypoints `paper` (f = 1)").
    fn supervisor_label(&self, cell: &Cell) -> String;
    /// What a reader should know about a finding on `cell` of `spec` beyond its numbers.
    fn cell_notes(&self, cell: &Cell, spec: &Spec) -> Vec<String> {
        let _ = (cell, spec);
        Vec::new()
    }
    /// The world's own parts of the report: figures, tables, settings.
    fn report(&self, input: &ReportInput<'_>) -> ReportParts {
        let _ = input;
        ReportParts::default()
    }
}

/// A learning curve a world records per run and summarises per cell (`curves.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CurveInfo {
    /// Its name in `curves.csv` (`steps`).
    pub name: &'static str,
    /// What it shows, for axis labels.
    pub label: &'static str,
    /// Which policy it follows, for captions.
    pub policy: &'static str,
    /// Drawn on a logarithmic scale.
    pub log_y: bool,
    /// Drawn only as far as the runs of its cells converged (a little past the largest
    /// `e_conv` observed), where they stay flat after.
    pub clip: bool,
}

/// The trace a world records per run (the cart-pole's response to an impulse), summarised per
/// cell and step as quantiles in a file of its own.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceInfo {
    /// The file (`impulse.csv`).
    pub file: &'static str,
    /// The names of its two series (`theta`, `x`).
    pub series: [&'static str; 2],
    /// Steps recorded (the last is `steps`).
    pub steps: usize,
    /// Seconds per step.
    pub dt: f64,
}

/// A per-run time-to-event metric: a column of `runs.csv` (empty = censored at its horizon).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeMetric {
    /// The column (`e_conv`, `catch_steps`).
    pub name: &'static str,
    /// What it measures, in words.
    pub label: &'static str,
    /// Unit of its values.
    pub unit: &'static str,
    /// Its horizon.
    pub horizon: Horizon,
    /// Whether the report draws its Kaplan–Meier curves and its distribution per cell.
    pub figures: bool,
}

/// Where a time-to-event metric is censored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Horizon {
    /// At the horizon of `e_conv` ([`Prepared::conv_horizon`]).
    Convergence,
    /// At the training budget.
    Budget,
    /// At this many steps (the length of a test).
    Steps(u32),
}

/// A per-run value of a world (a `runs.csv` column), summarised by its mean and median and
/// compared in pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ValueMeasure {
    /// The column.
    pub name: &'static str,
    /// What it measures, in words.
    pub label: &'static str,
    /// Whether a larger value is better (and so compared in pairs); `None`: descriptive only.
    pub higher_is_better: Option<bool>,
}

/// What a world's part of the report is computed from.
#[derive(Debug)]
pub struct ReportInput<'r> {
    /// The runs.
    pub runs: &'r RunSpace<'r>,
    /// Every run record, in run-id order.
    pub records: &'r [RunRecord],
    /// The rows of the world's trace file ([`Prepared::trace`]), if it has one.
    pub trace: &'r [TraceRow],
    /// The confidence level of the report's intervals, as a percentage ("95").
    pub percent: &'r str,
}

/// One row of a trace file: a cell's two series at one step, over its runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceRow {
    /// Cell id.
    pub cell_id: usize,
    /// Step.
    pub step: u32,
    /// Time (s).
    pub t: f64,
    /// Runs not failed by this step.
    pub alive: u64,
    /// Median, first and third quartile of the first series.
    pub first: [f64; 3],
    /// Median, first and third quartile of the second series.
    pub second: [f64; 3],
}

/// A world's parts of the report, each in report order.
#[derive(Debug, Clone, Default)]
pub struct ReportParts {
    /// Figures after those across the swept axes (the grid world's map).
    pub early_figures: Vec<Figure>,
    /// Figures after every figure the report draws itself.
    pub late_figures: Vec<LateFigure>,
    /// The "paper vs here" section, after the findings.
    pub paper: Option<Table>,
    /// The table after the cells' summaries (the cart-pole's final battery).
    pub battery: Option<Table>,
    /// Entries of `report.json`.
    pub json: Vec<(&'static str, serde_json::Value)>,
}

/// A figure of a world's late part: drawn by the world, or the distribution of one of its
/// metrics or measures per cell, drawn by the report from its numbers.
#[derive(Debug, Clone)]
pub enum LateFigure {
    /// A figure the world drew.
    Drawn(Figure),
    /// The distribution of a metric or measure per cell.
    Distribution(DistributionFigure),
}

/// The distribution of a metric or measure per cell, with the world's reference lines.
#[derive(Debug, Clone, PartialEq)]
pub struct DistributionFigure {
    /// The metric or measure, by name.
    pub metric: &'static str,
    /// The file under `figures/`.
    pub file: String,
    /// Title.
    pub title: String,
    /// Caption.
    pub caption: String,
    /// y axis label (`None`: the metric's unit).
    pub y_label: Option<String>,
    /// Top of the y axis (`None`: the metric's horizon).
    pub horizon: Option<f64>,
    /// Dashed reference lines (value, label).
    pub references: Vec<(f64, String)>,
}

/// A table of a world's part of the report, its cells plain text or numbers the report fills
/// in from its estimates.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The heading above it.
    pub heading: String,
    /// The text before the table (none: it follows the heading).
    pub lead: Option<String>,
    /// Column headers.
    pub header: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<Entry>>,
    /// The text after it.
    pub note: Option<String>,
}

/// One entry of a [`Table`].
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    /// Text as it is.
    Text(String),
    /// The Kaplan–Meier median of a time-to-event metric in a cell, with its interval.
    Median {
        /// The cell.
        cell: usize,
        /// The metric, by name.
        metric: &'static str,
    },
    /// The mean and median of a value measure in a cell, with their intervals.
    MeanMedian {
        /// The cell.
        cell: usize,
        /// The measure, by name.
        measure: &'static str,
    },
    /// The title of a cell (its parameters).
    CellTitle {
        /// The cell.
        cell: usize,
    },
}

/// What every run of an experiment shares: the spec and the cells, and the layout of run ids.
#[derive(Debug, Clone, Copy)]
pub struct RunSpace<'e> {
    /// The spec.
    pub spec: &'e Spec,
    /// The cells, in order.
    pub cells: &'e [Cell],
    /// The most replicates a cell can run: run ids are laid out cell by cell in blocks of it.
    pub width: u32,
}

impl RunSpace<'_> {
    /// The cell and replicate of `run_id`.
    pub fn locate(&self, run_id: u64) -> (&Cell, u32) {
        let r = u64::from(self.width);
        (&self.cells[(run_id / r) as usize], (run_id % r) as u32)
    }

    /// The run id of replicate `replicate` of `cell` (cell-major: the order of runs.csv).
    pub fn run_id(&self, cell: &Cell, replicate: u32) -> u64 {
        cell.id as u64 * u64::from(self.width) + u64::from(replicate)
    }

    /// The seeds of replicate `replicate` of `cell`.
    pub fn seeds(&self, cell: &Cell, replicate: u32) -> RunSeeds {
        RunSeeds::derive(
            self.spec.seed,
            u64::from(replicate),
            stable_key(&cell.key_text(self.spec.task)),
        )
    }

    /// The record of replicate `replicate` of `cell` before its metrics are known.
    pub fn blank_record(&self, cell: &Cell, replicate: u32) -> RunRecord {
        RunRecord {
            run_id: self.run_id(cell, replicate),
            cell_id: cell.id,
            replicate,
            seed: self.seeds(cell, replicate).replicate,
            episodes: self.spec.episodes,
            e_conv: None,
            e_find: None,
            total_steps: 0,
            values: Vec::new(),
        }
    }
}

/// A finished run: its record, its learning curves as block sums (one per
/// [`Prepared::curves`]) and its trace.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedRun {
    /// The record.
    pub record: RunRecord,
    /// One curve of block sums per curve of the world.
    pub curves: Vec<Vec<u64>>,
    /// The run's trace ([`Prepared::trace`]): the two series, step by step.
    pub trace: Option<Vec<(f32, f32)>>,
}

/// The worlds a command knows: the built-in ones and any registered beside them.
#[derive(Debug, Clone)]
pub struct Worlds {
    worlds: Vec<Arc<dyn World>>,
    /// How many of them are built in (the first ones).
    builtin: usize,
}

/// The worlds srl ships: what `srl-sweep` and the Python package run. A world of srl's own
/// beyond the two built-in ones (whose tables every spec reads) is registered here, as a
/// program outside srl registers its own ([`Worlds::with`]).
impl Default for Worlds {
    fn default() -> Self {
        Worlds::builtin()
    }
}

impl Worlds {
    /// The grid world and the cart-pole.
    pub fn builtin() -> Self {
        let worlds: Vec<Arc<dyn World>> =
            vec![Arc::new(grid::GridWorlds), Arc::new(cartpole::CartPoles)];
        Worlds {
            builtin: worlds.len(),
            worlds,
        }
    }

    /// These worlds and `world` (its registration).
    pub fn with(mut self, world: impl World + 'static) -> Self {
        self.worlds.push(Arc::new(world));
        self
    }

    /// The worlds registered beside the built-in ones, for reading specs that may name their
    /// tasks and give their tables.
    pub fn spec_worlds(&self) -> Vec<&dyn SpecWorld> {
        self.worlds[self.builtin..]
            .iter()
            .map(|w| w.as_ref() as &dyn SpecWorld)
            .collect()
    }

    /// The world that trains `task`.
    ///
    /// # Panics
    /// If no world here trains it (a spec read with these worlds names only their tasks).
    pub fn of(&self, task: Task) -> Arc<dyn World> {
        self.worlds
            .iter()
            .find(|w| w.tasks().contains(&task))
            .cloned()
            .unwrap_or_else(|| panic!("no registered world trains task {task}"))
    }
}
