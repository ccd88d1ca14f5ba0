//! The experiment: a validated spec, its cells and its world, built once, and how any replicate
//! of any cell is computed — in a sweep, by `train`, and by the report when it replays a run
//! for a figure.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::agent::rule::QLearning;
use crate::agent::{AgentParams, QTable};
use crate::control::lq::LqController;
use crate::env::boxes::{Boxes, BoxesPreset};
use crate::env::gridworld::GridWorld;
use crate::error::Diagnostics;
use crate::seed::{RunSeeds, stable_key};
use crate::spec::{Spec, Task};
use crate::train::grid::lanes::{GridLaneControl, GridLaneRun, run_grid_lanes};
use crate::train::lanes::{LaneControl, LaneRun, run_lanes};
use crate::train::{
    CartPoleEpisode, CartPoleOutcome, CartPoleTask, CartPoleTraining, GridEpisode, GridOutcome,
    GridTraining,
};

use super::cell::{Cell, expand};
use super::curve::{CurveAccumulator, CurveLayout};
use super::record::{CartPoleRecord, CurveMetric, RunRecord};

/// The world every cell of an experiment trains in, prepared once.
#[derive(Debug, Clone)]
pub enum World {
    /// The grid world and the advice table of every waypoint set.
    Grid {
        /// The MDP.
        world: GridWorld,
        /// Per-state advice of each waypoint set, by name.
        advice: BTreeMap<String, Vec<u8>>,
    },
    /// The cart-pole, its discretisations and the LQ supervisor.
    CartPole {
        /// Which task.
        task: CartPoleTask,
        /// The boxes of each layout the cells use.
        boxes: BTreeMap<BoxesPreset, Boxes>,
        /// The LQ controller designed for the spec's cart-pole and weights.
        lq: LqController,
    },
}

/// One episode as a replay reports it.
#[derive(Debug, Clone, Copy)]
pub enum Episode<'a> {
    /// A grid-world episode.
    Grid(&'a GridEpisode),
    /// A cart-pole episode.
    CartPole(&'a CartPoleEpisode),
}

/// A replayed run: its metrics and, for the cart-pole, the learned Q-table.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The metrics, as in `runs.csv`.
    pub record: RunRecord,
    /// The final cart-pole Q-table (the greedy policy the tests use).
    pub policy: Option<QTable<3>>,
    /// Cart-pole: θ (degrees) and x (m) after the 75°/s impulse, state by state.
    pub impulse_trace: Option<Vec<(f32, f32)>>,
}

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

/// A finished sweep run: its metrics and block-mean learning curves.
#[derive(Debug, Clone, PartialEq)]
pub struct FinishedRun {
    /// The metrics.
    pub record: RunRecord,
    /// One curve of block sums per curve metric of the task.
    pub curves: Vec<Vec<u64>>,
    /// Cart-pole: θ (degrees) and x (m) after the 75°/s impulse, state by state.
    pub impulse_trace: Option<Vec<(f32, f32)>>,
}

/// Everything a sweep needs to run any replicate of any cell.
#[derive(Debug, Clone)]
pub struct Experiment {
    spec: Spec,
    cells: Vec<Cell>,
    world: World,
}

impl Experiment {
    /// Prepares the cells and the world of `spec`, checking what needs the whole experiment:
    /// the LQ design (cart-pole) and the run-count limit, each reported at its place in the spec.
    pub fn new(spec: Spec) -> Result<Experiment, Diagnostics> {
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
        let world = match spec.task.cartpole() {
            None => {
                let map = spec.gridworld.map.clone();
                let advice = spec
                    .waypoint_sets
                    .iter()
                    .filter_map(|(name, set)| {
                        set.advice_table(&map).ok().map(|t| (name.clone(), t))
                    })
                    .collect();
                World::Grid {
                    world: GridWorld::new(map),
                    advice,
                }
            }
            Some(task) => {
                let design = spec.lq_design()?;
                let boxes = cells
                    .iter()
                    .filter_map(|c| c.boxes)
                    .map(|b| (b, spec.cartpole.boxes(b)))
                    .collect();
                World::CartPole {
                    task,
                    boxes,
                    lq: LqController::new(&design, spec.cartpole.params.force_magnitude),
                }
            }
        };
        Ok(Experiment { spec, cells, world })
    }

    /// The spec.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The cells, in order.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Whether the world is the cart-pole.
    pub fn is_cartpole(&self) -> bool {
        matches!(self.world, World::CartPole { .. })
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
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
        cell.id as u64 * u64::from(self.width()) + u64::from(replicate)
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
        RunSeeds::derive(
            self.spec.seed,
            u64::from(replicate),
            stable_key(&cell.key_text(self.spec.task)),
        )
    }

    /// The learning-curve metrics of this task, in `curves.csv` order.
    pub fn curve_metrics(&self) -> &'static [CurveMetric] {
        match self.spec.task {
            Task::Gridworld => &[CurveMetric::Steps],
            _ => &[
                CurveMetric::EvalScore,
                CurveMetric::StepsUpright,
                CurveMetric::LongestUpright,
            ],
        }
    }

    /// The block layout of `metric`'s curve.
    pub fn curve_layout(&self, metric: CurveMetric) -> CurveLayout {
        let spec = &self.spec;
        match (metric.per_evaluation(), spec.task.cartpole()) {
            (true, Some(task)) => {
                let every = spec.cartpole_eval_every(task);
                CurveLayout::of_items(
                    spec.episodes / every,
                    spec.curve_points,
                    every,
                    spec.cartpole.eval_starts,
                )
            }
            _ => CurveLayout::new(spec.episodes, spec.curve_points),
        }
    }

    /// The horizon of `e_conv` in episodes: the budget for the grid world, the last evaluation
    /// that can start a window of 10 for the cart-pole (docs/method.md §4).
    pub fn conv_horizon(&self) -> u32 {
        match self.cells.first().and_then(|c| self.cartpole_training(c)) {
            Some(t) => t.conv_horizon(),
            None => self.spec.episodes,
        }
    }

    /// The learning rule every cell follows.
    fn rule(&self) -> QLearning {
        QLearning {
            bootstrap: self.spec.agent.bootstrap,
        }
    }

    fn agent(&self, cell: &Cell) -> AgentParams {
        AgentParams {
            alpha: cell.alpha,
            gamma: cell.gamma,
            epsilon: cell.epsilon,
            q_init: self.spec.agent.params.q_init,
        }
    }

    /// The grid-world training of `cell`.
    pub fn grid_training(&self, cell: &Cell) -> Option<GridTraining<'_>> {
        let World::Grid { world, advice } = &self.world else {
            return None;
        };
        let advice: &[u8] = match &cell.waypoints {
            Some(name) if !cell.is_baseline() => advice.get(name).map_or(&[], Vec::as_slice),
            _ => &[],
        };
        let g = &self.spec.gridworld;
        Some(GridTraining {
            world,
            advice,
            agent: self.agent(cell),
            supervisor_fraction: cell.supervisor_fraction,
            episodes: self.spec.episodes,
            max_steps: g.max_steps,
            eval_max_steps: g.eval_max_steps,
            rule: self.rule(),
            advice_episodes: cell.advice_episodes,
            streams: Default::default(),
            evaluation_shortcuts: true,
        })
    }

    /// The cart-pole training of `cell`.
    pub fn cartpole_training(&self, cell: &Cell) -> Option<CartPoleTraining<'_>> {
        let World::CartPole { task, boxes, lq } = &self.world else {
            return None;
        };
        let cp = &self.spec.cartpole;
        Some(CartPoleTraining {
            params: cp.params,
            boxes: boxes.get(&cell.boxes.unwrap_or_default())?,
            task: *task,
            agent: self.agent(cell),
            rule: self.rule(),
            supervisor: if cell.is_baseline() { None } else { Some(*lq) },
            supervisor_fraction: cell.supervisor_fraction,
            lq: *lq,
            episodes: self.spec.episodes,
            max_steps: self.spec.cartpole_max_steps(*task),
            eval_every: self.spec.cartpole_eval_every(*task),
            eval_starts: cp.eval_starts,
            advice_episodes: cell.advice_episodes,
            start_theta_dot: cp.start_theta_dot_deg.to_radians(),
        })
    }

    /// Trains replicate `replicate` of `cell` from its seeds, calling `on_episode` after every
    /// episode: the one way a run is computed.
    pub fn replay(
        &self,
        cell: &Cell,
        replicate: u32,
        on_episode: impl FnMut(Episode<'_>),
    ) -> Replay {
        self.replay_until(cell, replicate, &AtomicBool::new(false), on_episode)
            .expect("never abandoned")
    }

    /// [`Self::replay`], abandoned (`None`) within an episode of `abandon` being set.
    pub fn replay_until(
        &self,
        cell: &Cell,
        replicate: u32,
        abandon: &AtomicBool,
        mut on_episode: impl FnMut(Episode<'_>),
    ) -> Option<Replay> {
        let seeds = self.seeds(cell, replicate);
        let record = self.blank_record(cell, replicate, &seeds);
        if let Some(training) = self.grid_training(cell) {
            let outcome = training.run_until(&seeds, abandon, |e| on_episode(Episode::Grid(e)))?;
            return Some(grid_replay(record, outcome));
        }
        if let Some(training) = self.cartpole_training(cell) {
            let (outcome, q) =
                training.run_until(&seeds, abandon, |e| on_episode(Episode::CartPole(e)))?;
            return Some(cartpole_replay(record, outcome, q));
        }
        Some(Replay {
            record,
            policy: None,
            impulse_trace: None,
        })
    }

    /// An empty record of replicate `replicate` of `cell`, its metrics to be filled in.
    fn blank_record(&self, cell: &Cell, replicate: u32, seeds: &RunSeeds) -> RunRecord {
        RunRecord {
            run_id: self.run_id(cell, replicate),
            cell_id: cell.id,
            replicate,
            seed: seeds.replicate,
            episodes: self.spec.episodes,
            e_conv: None,
            e_find: None,
            total_steps: 0,
            cartpole: None,
        }
    }

    /// Fresh block-sum accumulators, one per curve metric of the task.
    fn curve_accumulators(&self) -> Vec<CurveAccumulator> {
        self.curve_metrics()
            .iter()
            .map(|&m| CurveAccumulator::new(self.curve_layout(m)))
            .collect()
    }

    /// Runs `run_id` as a sweep does: its metrics and its block-sum learning curves; `None` when
    /// `abandon` was set before it finished.
    pub fn run(&self, run_id: u64, abandon: &AtomicBool) -> Option<FinishedRun> {
        let (cell, replicate) = self.locate(run_id);
        let mut curves = self.curve_accumulators();
        let replay = self.replay_until(cell, replicate, abandon, |episode| {
            fold_episode(&mut curves, episode)
        })?;
        Some(FinishedRun {
            record: replay.record,
            curves: curves.into_iter().map(CurveAccumulator::finish).collect(),
            impulse_trace: replay.impulse_trace,
        })
    }

    /// The cart-pole training of every cell, in cell order (empty for the grid world).
    pub fn cartpole_trainings(&self) -> Vec<CartPoleTraining<'_>> {
        if !self.is_cartpole() {
            return Vec::new();
        }
        // Indexed by cell id, so every cell must have its training (a skipped one would shift
        // the rest onto the wrong cells).
        self.cells
            .iter()
            .map(|cell| {
                self.cartpole_training(cell)
                    .expect("every cell of a cart-pole experiment has its boxes")
            })
            .collect()
    }

    /// The grid-world training of every cell, in cell order (empty for the cart-pole).
    pub fn grid_trainings(&self) -> Vec<GridTraining<'_>> {
        // Indexed by cell id, as the cart-pole's.
        if self.is_cartpole() {
            return Vec::new();
        }
        self.cells
            .iter()
            .map(|cell| {
                self.grid_training(cell)
                    .expect("every cell of a grid experiment has its training")
            })
            .collect()
    }

    /// Runs grid-world runs as [`Self::run`] does, in lanes ([`run_grid_lanes`], the same
    /// results): each run id `next` hands out, until it hands out none, each finished run to
    /// `done`. `trainings` is [`Self::grid_trainings`]. Returns `false` when `abandon` was set
    /// (the runs in flight were dropped).
    pub fn run_grid_lanes(
        &self,
        trainings: &[GridTraining<'_>],
        next: &mut dyn FnMut() -> Option<u64>,
        abandon: &AtomicBool,
        done: &mut dyn FnMut(FinishedRun),
    ) -> bool {
        run_grid_lanes(&mut LaneRuns::new(self, trainings, next, abandon, done))
    }

    /// Runs cart-pole runs as [`Self::run`] does, [`LANES`](crate::env::lanes::LANES) at a time
    /// in vector lanes ([`run_lanes`], the same results): each run id `next` hands out, until
    /// it hands out none, each finished run to `done`. `trainings` is
    /// [`Self::cartpole_trainings`]. Returns `false` when `abandon` was set (the runs in flight
    /// were dropped).
    pub fn run_lanes(
        &self,
        trainings: &[CartPoleTraining<'_>],
        next: &mut dyn FnMut() -> Option<u64>,
        abandon: &AtomicBool,
        done: &mut dyn FnMut(FinishedRun),
    ) -> bool {
        run_lanes(&mut LaneRuns::new(self, trainings, next, abandon, done))
    }
}

/// Folds one episode into a run's learning-curve accumulators.
fn fold_episode(curves: &mut [CurveAccumulator], episode: Episode<'_>) {
    match episode {
        Episode::Grid(e) => curves[0].push(e.steps),
        Episode::CartPole(e) => {
            if let Some(evaluation) = e.evaluation {
                curves[0].push(evaluation.successes);
            }
            curves[1].push(e.training.steps_upright);
            curves[2].push(e.training.longest_upright);
        }
    }
}

/// The replay of a finished grid-world training: `record` with the outcome's metrics.
fn grid_replay(mut record: RunRecord, outcome: GridOutcome) -> Replay {
    record.e_conv = outcome.e_conv;
    record.e_find = outcome.e_find;
    record.total_steps = outcome.total_steps;
    Replay {
        record,
        policy: None,
        impulse_trace: None,
    }
}

/// The replay of a finished cart-pole training: `record` with the outcome's metrics.
fn cartpole_replay(mut record: RunRecord, outcome: CartPoleOutcome, q: QTable<3>) -> Replay {
    record.e_conv = outcome.e_conv;
    record.e_find = outcome.e_find;
    record.total_steps = outcome.total_steps;
    let b = &outcome.battery;
    record.cartpole = Some(CartPoleRecord {
        auc: outcome.auc,
        final_score: outcome.final_score,
        balance_steps: b.balance_steps,
        impulse_failed: b.impulse.failed,
        catch_steps: b.impulse.catch,
        recovery_2deg: b.impulse.steps_2deg,
        recovery_5deg: b.impulse.steps_5deg,
        tolerance_pos: b.tolerance_pos,
        tolerance_neg: b.tolerance_neg,
        swingup_steps_upright: b.swingup_steps_upright,
        entry_lq_command: outcome.entry_lq_command,
    });
    Replay {
        record,
        policy: Some(q),
        impulse_trace: Some(outcome.impulse_trace),
    }
}

/// The sweep's side of the lanes (of either world, trainings of type `T`): the runs to do,
/// their curves while they run, and the caller's callbacks.
struct LaneRuns<'e, 'c, T> {
    experiment: &'e Experiment,
    trainings: &'e [T],
    next: &'c mut dyn FnMut() -> Option<u64>,
    /// The curves of the runs in the lanes, by run id (as many as there are lanes, so a
    /// search of a short list: the lookup is made after every episode).
    curves: Vec<(u64, Vec<CurveAccumulator>)>,
    abandon: &'c AtomicBool,
    done: &'c mut dyn FnMut(FinishedRun),
}

impl<'e, 'c, T> LaneRuns<'e, 'c, T> {
    fn new(
        experiment: &'e Experiment,
        trainings: &'e [T],
        next: &'c mut dyn FnMut() -> Option<u64>,
        abandon: &'c AtomicBool,
        done: &'c mut dyn FnMut(FinishedRun),
    ) -> Self {
        LaneRuns {
            experiment,
            trainings,
            next,
            curves: Vec::new(),
            abandon,
            done,
        }
    }

    /// The next run: its id, its cell's training and its seeds, its curves started.
    fn next_run(&mut self) -> Option<(u64, &'e T, RunSeeds)> {
        let id = (self.next)()?;
        let e = self.experiment;
        let (cell, replicate) = e.locate(id);
        self.curves.push((id, e.curve_accumulators()));
        Some((id, &self.trainings[cell.id], e.seeds(cell, replicate)))
    }

    fn abandoned(&self) -> bool {
        self.abandon.load(Ordering::Relaxed)
    }

    fn episode(&mut self, run: u64, episode: Episode<'_>) {
        let (_, curves) = self
            .curves
            .iter_mut()
            .find(|(id, _)| *id == run)
            .expect("a started run");
        fold_episode(curves, episode);
    }

    /// Run `run` finished: `fill` completes its blank record; the replay goes to `done`.
    fn finished(&mut self, run: u64, fill: impl FnOnce(RunRecord) -> Replay) {
        let e = self.experiment;
        let (cell, replicate) = e.locate(run);
        let seeds = e.seeds(cell, replicate);
        let replay = fill(e.blank_record(cell, replicate, &seeds));
        let at = self
            .curves
            .iter()
            .position(|(id, _)| *id == run)
            .expect("a started run");
        let (_, curves) = self.curves.swap_remove(at);
        (self.done)(FinishedRun {
            record: replay.record,
            curves: curves.into_iter().map(CurveAccumulator::finish).collect(),
            impulse_trace: replay.impulse_trace,
        });
    }
}

impl<'e, 'b> LaneControl<'e, 'b> for LaneRuns<'e, '_, CartPoleTraining<'b>> {
    fn next_run(&mut self) -> Option<LaneRun<'e, 'b>> {
        LaneRuns::next_run(self)
    }

    fn abandoned(&self) -> bool {
        LaneRuns::abandoned(self)
    }

    fn episode(&mut self, run: u64, episode: &CartPoleEpisode) {
        LaneRuns::episode(self, run, Episode::CartPole(episode));
    }

    fn finished(&mut self, run: u64, outcome: CartPoleOutcome, q: QTable<3>) {
        LaneRuns::finished(self, run, |record| cartpole_replay(record, outcome, q));
    }
}

impl<'e, 'b> GridLaneControl<'e, 'b> for LaneRuns<'e, '_, GridTraining<'b>> {
    fn next_run(&mut self) -> Option<GridLaneRun<'e, 'b>> {
        LaneRuns::next_run(self)
    }

    fn abandoned(&self) -> bool {
        LaneRuns::abandoned(self)
    }

    fn episode(&mut self, run: u64, episode: &GridEpisode) {
        LaneRuns::episode(self, run, Episode::Grid(episode));
    }

    fn finished(&mut self, run: u64, outcome: GridOutcome, _: &[[f64; 4]]) {
        LaneRuns::finished(self, run, |record| grid_replay(record, outcome));
    }
}
