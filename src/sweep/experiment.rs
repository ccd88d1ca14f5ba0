//! The experiment: a validated spec, its cells and its world, prepared once, and how any
//! replicate of any cell is computed — in a sweep, by `train`, and by `validate`'s calibration.
//! What is computed is the world's ([`crate::world::Prepared`]); the experiment lays the runs
//! out and dispatches.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use crate::error::Diagnostics;
use crate::seed::RunSeeds;
use crate::spec::{Cell, Spec, expand};
use crate::world::{
    Column, CurveInfo, CurveLayout, FinishedRun, Prepared, RunSpace, World, Worlds,
};

/// How many replicates each cell runs: a sweep's plan. Every cell runs replicates
/// 0..replicates(cell), so a plan is a count per cell.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    per_cell: Vec<u32>,
}

impl Plan {
    /// `replicates` in each of `cells` cells.
    pub fn uniform(cells: usize, replicates: u32) -> Self {
        Plan {
            per_cell: vec![replicates; cells],
        }
    }

    /// The plan with these counts per cell.
    pub fn from_counts(per_cell: Vec<u32>) -> Self {
        Plan { per_cell }
    }

    /// Replicates of cell `cell`.
    pub fn replicates(&self, cell: usize) -> u32 {
        self.per_cell[cell]
    }

    /// Replicates per cell, in cell order.
    pub fn per_cell(&self) -> &[u32] {
        &self.per_cell
    }

    /// Runs in all.
    pub fn total(&self) -> u64 {
        self.per_cell.iter().map(|&r| u64::from(r)).sum()
    }

    /// Whether every cell runs the same number of replicates.
    pub fn is_uniform(&self) -> bool {
        self.per_cell.windows(2).all(|w| w[0] == w[1])
    }
}

/// Everything a sweep needs to run any replicate of any cell.
#[derive(Debug, Clone)]
pub struct Experiment {
    spec: Spec,
    cells: Vec<Cell>,
    world: Arc<dyn Prepared>,
}

impl Experiment {
    /// Prepares the cells and the world of `spec` among the built-in worlds (see
    /// [`Experiment::new_in`]).
    pub fn new(spec: Spec) -> Result<Experiment, Diagnostics> {
        Experiment::new_in(spec, &Worlds::default())
    }

    /// Prepares the cells and the world of `spec`, a spec of a task of one of `worlds`,
    /// checking what needs the whole experiment: the world's own checks (the cart-pole's LQ
    /// design) and the run-count limit, each reported at its place in the spec.
    pub fn new_in(spec: Spec, worlds: &Worlds) -> Result<Experiment, Diagnostics> {
        let cells = expand(&spec);
        let width = spec
            .sequential
            .as_ref()
            .map_or(spec.replicates, |s| s.max_replicates.max(spec.replicates));
        let runs = cells.len() as u64 * u64::from(width);
        if runs > spec.max_runs {
            return Err(Diagnostics::one(spec.diagnostic(
                &["replicates", "max_runs"],
                format!(
                    "the sweep has {runs} runs, over the limit of {} (max_runs); reduce replicates or axes, or raise max_runs",
                    spec.max_runs
                ),
            )));
        }
        let world: Arc<dyn World> = worlds.of(spec.task);
        let world = Arc::from(world.prepare(&spec, &cells)?);
        Ok(Experiment { spec, cells, world })
    }

    /// The world, prepared.
    pub fn world(&self) -> &dyn Prepared {
        self.world.as_ref()
    }

    /// The world as its own type (e.g. [`crate::world::grid::Grid`], to build one cell's
    /// training); `None` when the experiment is of another world.
    pub fn world_as<T: Prepared>(&self) -> Option<&T> {
        let world: &dyn std::any::Any = self.world.as_ref();
        world.downcast_ref()
    }

    /// What every run shares: the spec, the cells and the layout of run ids.
    pub fn runs(&self) -> RunSpace<'_> {
        RunSpace {
            spec: &self.spec,
            cells: &self.cells,
            width: self.width(),
        }
    }

    /// The spec.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The cells, in order.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Runs of the spec's `replicates` per cell: the whole sweep, or the pilot of sequential
    /// replication.
    pub fn n_runs(&self) -> u64 {
        self.cells.len() as u64 * u64::from(self.spec.replicates)
    }

    /// The most replicates a cell can run: `replicates`, or `max_replicates` under sequential
    /// replication. Run ids are laid out cell by cell in blocks of this size.
    pub fn width(&self) -> u32 {
        self.spec
            .sequential
            .as_ref()
            .map_or(self.spec.replicates, |s| {
                s.max_replicates.max(self.spec.replicates)
            })
    }

    /// The number of possible run ids: cells × [`Self::width`].
    pub fn id_space(&self) -> u64 {
        self.cells.len() as u64 * u64::from(self.width())
    }

    /// The cell and replicate of `run_id` (< [`Self::id_space`]).
    pub fn locate(&self, run_id: u64) -> (&Cell, u32) {
        let r = u64::from(self.width());
        (&self.cells[(run_id / r) as usize], (run_id % r) as u32)
    }

    /// The run id of replicate `replicate` of `cell` (cell-major: the order of runs.csv).
    pub fn run_id(&self, cell: &Cell, replicate: u32) -> u64 {
        self.runs().run_id(cell, replicate)
    }

    /// The position of a run in the schedule, replicate-major (replicate 0 of every cell, then
    /// replicate 1, ...): what shards are dealt by, so that adding replicates keeps every run in
    /// its shard.
    pub fn schedule_index(&self, cell_id: usize, replicate: u32) -> u64 {
        u64::from(replicate) * self.cells.len() as u64 + cell_id as u64
    }

    /// The plan of the spec's `replicates` in every cell.
    pub fn base_plan(&self) -> Plan {
        Plan::uniform(self.cells.len(), self.spec.replicates)
    }

    /// The run ids of `plan` in schedule order.
    pub fn planned_ids(&self, plan: &Plan) -> Vec<(u64, u64)> {
        let mut ids: Vec<(u64, u64)> = self
            .cells
            .iter()
            .flat_map(|c| {
                (0..plan.replicates(c.id))
                    .map(move |r| (self.schedule_index(c.id, r), self.run_id(c, r)))
            })
            .collect();
        ids.sort_unstable();
        ids
    }

    /// The seeds of replicate `replicate` of `cell`.
    pub fn seeds(&self, cell: &Cell, replicate: u32) -> RunSeeds {
        self.runs().seeds(cell, replicate)
    }

    /// The learning curves of the world, in `curves.csv` order.
    pub fn curve_metrics(&self) -> &'static [CurveInfo] {
        self.world.curves()
    }

    /// The block layout of curve `curve` (an index into [`Self::curve_metrics`]).
    pub fn curve_layout(&self, curve: usize) -> CurveLayout {
        self.world.curve_layout(curve)
    }

    /// The world's columns of a run record.
    pub fn columns(&self) -> &'static [Column] {
        self.world.columns()
    }

    /// The horizon of `e_conv` in episodes: the budget for the grid world, the last evaluation
    /// that can start a window of 10 for the cart-pole (docs/method.md §4).
    pub fn conv_horizon(&self) -> u32 {
        self.world.conv_horizon()
    }

    /// Trains replicate `replicate` of `cell` from its seeds, handing every episode's row to
    /// `on_episode`: the one way a run is computed.
    pub fn replay(
        &self,
        cell: &Cell,
        replicate: u32,
        mut on_episode: impl FnMut(&[String]),
    ) -> FinishedRun {
        self.world
            .replay(
                &self.runs(),
                cell,
                replicate,
                &AtomicBool::new(false),
                &mut on_episode,
            )
            .expect("never abandoned")
    }

    /// Runs `run_id` as a sweep does: its metrics and its block-sum learning curves; `None` when
    /// `abandon` was set before it finished.
    pub fn run(&self, run_id: u64, abandon: &AtomicBool) -> Option<FinishedRun> {
        let runs = self.runs();
        let (cell, replicate) = runs.locate(run_id);
        self.world
            .replay(&runs, cell, replicate, abandon, &mut |_| {})
    }

    /// Runs runs as [`Self::run`] does, several at a time in lanes (the same results): each
    /// run id `next` hands out, until it hands out none, each finished run to `done`. Returns
    /// `false` when `abandon` was set (the runs in flight were dropped).
    pub fn run_lanes(
        &self,
        next: &mut dyn FnMut() -> Option<u64>,
        abandon: &AtomicBool,
        done: &mut dyn FnMut(FinishedRun),
    ) -> bool {
        self.world.run_lanes(&self.runs(), next, abandon, done)
    }
}
