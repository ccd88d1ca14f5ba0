//! The experiment spec: a TOML file read into typed, validated values (README "Spec files").
//!
//! Reading TOML by hand, rather than with `serde` derive, lets the reader report *every* problem
//! at once, each at its `path:line:column` (cargo-deny chose the same with toml-span). It happens
//! in three passes:
//!
//! 1. [`document`]: the file and any command-line overrides become one tree of values that
//!    remember where they were written;
//! 2. `read`: one line per key through the [`table::TableHelper`], which checks
//!    types and ranges, records where each value was written and reports unknown keys;
//! 3. `validate`: the checks that relate values to each other (axes, waypoint sets, edges).
//!
//! Checks that need the whole experiment (the LQ design, the run-count limit) run when the
//! experiment is built, positioned through the same record of locations.
//!
//! Each problem is tagged with its table, so commands that read only some tables (`lq`,
//! `rollout`, `train`) ignore problems elsewhere.

pub mod canonical;
pub mod cell;
pub mod document;
mod read;
pub mod table;
mod validate;
pub mod world;

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use crate::agent::AgentParams;
use crate::agent::rule::RuleName;
use crate::control::lq::{LqDesign, LqWeights, design};
use crate::env::boxes::{BalanceEdges, Boxes, BoxesPreset, SwingUpEdges};
use crate::env::cartpole::CartPoleParams;
use crate::env::gridworld::GridMap;
use crate::error::{Diagnostic, Diagnostics};
use crate::supervisor::WaypointSet;
use crate::train::{Bootstrap, CartPoleTask};

pub use cell::{Cell, expand};
pub use document::Override;
use document::{Document, Sources};
use table::{Bounds, LEARNING_RATE, Spans, UNIT};
pub use world::{SpecWorld, WorldTable};

/// What a sweep trains: one task of a world, as `task = "..."` names it. The world declares
/// it ([`TaskInfo`]); the three built-in tasks are constants.
#[derive(Clone, Copy)]
pub struct Task(&'static TaskInfo);

/// A task's name and what its cells and metrics are, declared once by its world.
#[derive(Debug)]
pub struct TaskInfo {
    /// The name a spec gives (`task = "gridworld"`).
    pub name: &'static str,
    /// The world that trains it.
    pub world: &'static str,
    /// Training budget in episodes when the spec gives none.
    pub default_episodes: u32,
    /// Learning hyperparameters when the spec gives none.
    pub default_agent: AgentParams,
    /// The axes of its cells, in order: the columns of every table that lists cells.
    pub axes: &'static [Axis],
    /// Its time-to-event metrics by name, in report order.
    pub time_metrics: &'static [&'static str],
}

/// The axes every task's cells have.
const COMMON_AXES: [Axis; 5] = [
    Axis::Epsilon,
    Axis::Alpha,
    Axis::Gamma,
    Axis::SupervisorFraction,
    Axis::AdviceEpisodes,
];

impl Task {
    /// The grid world with waypoint advice.
    pub const GRIDWORLD: Task = Task(&TaskInfo {
        name: "gridworld",
        world: "gridworld",
        default_episodes: 150,
        default_agent: AgentParams::GRIDWORLD,
        axes: &[
            COMMON_AXES[0],
            COMMON_AXES[1],
            COMMON_AXES[2],
            COMMON_AXES[3],
            COMMON_AXES[4],
            Axis::Waypoints,
        ],
        time_metrics: &["e_conv", "e_find"],
    });
    /// Cart-pole swing-up and balancing with LQ advice.
    pub const CARTPOLE_SWINGUP: Task = Task(&CARTPOLE_TASKS[0]);
    /// Cart-pole balancing from near upright with LQ advice.
    pub const CARTPOLE_BALANCE: Task = Task(&CARTPOLE_TASKS[1]);
    /// The built-in tasks.
    pub const BUILT_IN: [Task; 3] = [
        Task::GRIDWORLD,
        Task::CARTPOLE_SWINGUP,
        Task::CARTPOLE_BALANCE,
    ];

    /// The task `info` declares.
    pub const fn new(info: &'static TaskInfo) -> Task {
        Task(info)
    }

    /// Its declaration.
    pub fn info(self) -> &'static TaskInfo {
        self.0
    }

    /// Its name in specs and outputs.
    pub fn name(self) -> &'static str {
        self.0.name
    }

    /// The world that trains it.
    pub fn world(self) -> &'static str {
        self.0.world
    }

    /// The cart-pole task, if this is one.
    pub fn cartpole(self) -> Option<CartPoleTask> {
        if self == Task::CARTPOLE_SWINGUP {
            Some(CartPoleTask::SwingUp)
        } else if self == Task::CARTPOLE_BALANCE {
            Some(CartPoleTask::Balance)
        } else {
            None
        }
    }

    /// Default training budget in episodes.
    pub fn default_episodes(self) -> u32 {
        self.0.default_episodes
    }

    /// Default learning hyperparameters.
    pub fn default_agent(self) -> AgentParams {
        self.0.default_agent
    }

    /// The task called `name` among `tasks`.
    pub fn find(name: &str, tasks: &[Task]) -> Option<Task> {
        tasks.iter().copied().find(|t| t.name() == name)
    }

    /// `"a", "b" or "c"`: the names of `tasks` for an error message.
    pub fn expected(tasks: &[Task]) -> String {
        let names: Vec<String> = tasks.iter().map(|t| format!("{:?}", t.name())).collect();
        match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
            _ => names.join(""),
        }
    }
}

const CARTPOLE_AXES: [Axis; 6] = [
    COMMON_AXES[0],
    COMMON_AXES[1],
    COMMON_AXES[2],
    COMMON_AXES[3],
    COMMON_AXES[4],
    Axis::Boxes,
];

const CARTPOLE_METRICS: [&str; 5] = [
    "e_conv",
    "e_find",
    "catch_steps",
    "recovery_2deg",
    "recovery_5deg",
];

const CARTPOLE_TASKS: [TaskInfo; 2] = [
    TaskInfo {
        name: "cartpole-swingup",
        world: "cartpole",
        default_episodes: 2_000,
        default_agent: AgentParams::CARTPOLE,
        axes: &CARTPOLE_AXES,
        time_metrics: &CARTPOLE_METRICS,
    },
    TaskInfo {
        name: "cartpole-balance",
        world: "cartpole",
        default_episodes: 2_000,
        default_agent: AgentParams::CARTPOLE,
        axes: &CARTPOLE_AXES,
        time_metrics: &CARTPOLE_METRICS,
    },
];

impl PartialEq for Task {
    fn eq(&self, other: &Task) -> bool {
        self.name() == other.name()
    }
}

impl Eq for Task {}

impl std::fmt::Debug for Task {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Task({:?})", self.name())
    }
}

impl std::fmt::Display for Task {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Agent values shared by every cell unless an axis sweeps them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentSpec {
    /// Learning hyperparameters.
    pub params: AgentParams,
    /// Supervisor fraction f ∈ [0, 1].
    pub supervisor_fraction: f64,
    /// The learning rule (`q` unless the spec names another).
    pub rule: RuleName,
    /// Bootstrap rule at advised states (grid world).
    pub bootstrap: Bootstrap,
    /// Advice in the first this many episodes only, then withdrawn; `None` = throughout.
    pub advice_episodes: Option<u32>,
}

/// A dimension a sweep can vary. Cells vary in this order, the last fastest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Axis {
    /// Exploration probability ε.
    Epsilon,
    /// Learning rate α.
    Alpha,
    /// Discount γ.
    Gamma,
    /// Supervisor fraction f.
    SupervisorFraction,
    /// Episodes with advice before it is withdrawn.
    AdviceEpisodes,
    /// Waypoint set (grid world).
    Waypoints,
    /// Box layout (cart-pole).
    Boxes,
}
crate::named!(Axis, "axis", {
    Epsilon => "epsilon",
    Alpha => "alpha",
    Gamma => "gamma",
    SupervisorFraction => "supervisor_fraction",
    AdviceEpisodes => "advice_episodes",
    Waypoints => "waypoints",
    Boxes => "boxes",
});

impl Axis {
    /// The allowed range of a numeric axis; `None` for an axis of names.
    pub fn bounds(self) -> Option<Bounds> {
        match self {
            Axis::Epsilon | Axis::Gamma | Axis::SupervisorFraction => Some(UNIT),
            Axis::Alpha => Some(LEARNING_RATE),
            Axis::AdviceEpisodes => Some(table::NON_NEGATIVE),
            Axis::Waypoints | Axis::Boxes => None,
        }
    }

    /// The pandas dtype its `runs.csv` column reads back as (`srl.load`).
    pub fn dtype(self) -> &'static str {
        match self {
            Axis::Epsilon | Axis::Alpha | Axis::Gamma | Axis::SupervisorFraction => "float64",
            Axis::AdviceEpisodes => "Int64",
            Axis::Waypoints | Axis::Boxes => "string",
        }
    }

    /// The axes of `task`'s cells, in order: the columns of every table that lists cells.
    pub fn for_task(task: Task) -> &'static [Axis] {
        task.info().axes
    }

    /// The `[agent]` value a numeric axis takes when it is not swept (NaN: none).
    pub fn agent_value(self, agent: &AgentSpec) -> f64 {
        match self {
            Axis::Epsilon => agent.params.epsilon,
            Axis::Alpha => agent.params.alpha,
            Axis::Gamma => agent.params.gamma,
            Axis::SupervisorFraction => agent.supervisor_fraction,
            Axis::AdviceEpisodes => agent.advice_episodes.map_or(f64::NAN, f64::from),
            Axis::Waypoints | Axis::Boxes => f64::NAN,
        }
    }

    /// Whether the axis varies the learner's parameters (a supervised cell's baseline shares
    /// them), as opposed to the supervision (f, waypoints, advice episodes).
    pub fn shared_with_baseline(self) -> bool {
        matches!(
            self,
            Axis::Epsilon | Axis::Alpha | Axis::Gamma | Axis::Boxes
        )
    }
}

/// The values of one swept axis.
#[derive(Debug, Clone, PartialEq)]
pub enum AxisValues {
    /// A numeric axis.
    Numbers(Vec<f64>),
    /// An axis of names.
    Names(Vec<String>),
}

impl AxisValues {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            AxisValues::Numbers(v) => v.len(),
            AxisValues::Names(v) => v.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values as text, as they appear in CSV columns and labels.
    pub fn texts(&self) -> Vec<String> {
        match self {
            AxisValues::Numbers(v) => v.iter().map(|x| x.to_string()).collect(),
            AxisValues::Names(v) => v.clone(),
        }
    }
}

/// The swept axes, in [`Axis`] order; an axis not listed is not swept.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Axes {
    swept: Vec<(Axis, AxisValues)>,
}

impl Axes {
    /// The values of `axis`, if it is swept.
    pub fn get(&self, axis: Axis) -> Option<&AxisValues> {
        self.swept.iter().find(|(a, _)| *a == axis).map(|(_, v)| v)
    }

    /// The values of numeric `axis`, if it is swept.
    pub fn numbers(&self, axis: Axis) -> Option<&[f64]> {
        match self.get(axis)? {
            AxisValues::Numbers(v) => Some(v),
            AxisValues::Names(_) => None,
        }
    }

    /// The names of `axis`, if it is swept.
    pub fn names(&self, axis: Axis) -> Option<&[String]> {
        match self.get(axis)? {
            AxisValues::Names(v) => Some(v),
            AxisValues::Numbers(_) => None,
        }
    }

    /// Sets the values of `axis`.
    pub fn set(&mut self, axis: Axis, values: AxisValues) {
        self.swept.retain(|(a, _)| *a != axis);
        self.swept.push((axis, values));
        self.swept.sort_by_key(|(a, _)| *a);
    }

    /// The swept axes, in order.
    pub fn iter(&self) -> impl Iterator<Item = (Axis, &AxisValues)> {
        self.swept.iter().map(|(a, v)| (*a, v))
    }
}

/// The `[gridworld]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct GridSpec {
    /// The map.
    pub map: GridMap,
    /// Truncation of a training episode.
    pub max_steps: u32,
    /// Step limit of the greedy evaluation after each episode.
    pub eval_max_steps: u32,
    /// The waypoint set of supervised cells when `waypoints` is not swept.
    pub waypoints: String,
}

/// The `[cartpole]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct CartPoleSpec {
    /// Physics.
    pub params: CartPoleParams,
    /// Episode length limit (task default when not given).
    pub max_steps: Option<u32>,
    /// Greedy evaluation every this many episodes (task default when not given).
    pub eval_every: Option<u32>,
    /// Fixed starts of each greedy evaluation.
    pub eval_starts: u32,
    /// The box layout of every cell unless the `boxes` axis sweeps it.
    pub boxes: BoxesPreset,
    /// Balance task: half width of the uniform θ̇ at a training episode's start (°/s).
    pub start_theta_dot_deg: f64,
    /// Balancing-region edges.
    pub balance: BalanceEdges,
    /// Swing-up-region edges.
    pub swingup: SwingUpEdges,
}

impl CartPoleSpec {
    /// The discretiser of `preset`: the spec's own balancing edges for the preset it names (they
    /// default to the preset's), the preset's for another; the swing-up edges always the spec's.
    pub fn boxes(&self, preset: BoxesPreset) -> Boxes {
        let balance = if preset == self.boxes {
            self.balance.clone()
        } else {
            BalanceEdges::preset(preset)
        };
        Boxes::new(&balance, &self.swingup).expect("edges validated by the spec reader")
    }
}

/// Sequential replication (`[sweep] target_halfwidth`, `max_replicates`): a two-stage design.
/// The spec's `replicates` are a pilot; from the pilot's interval of each comparison's RMST
/// difference on `metric` the runs per cell that reach the target half-width are planned
/// (n = ⌈n₁·(h₁/target)²⌉, at most `max_replicates`), and run. The plan depends on the pilot
/// alone, so the same seeds give the same plan and the same bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequential {
    /// The time-to-event metric whose comparisons are planned (`e_conv`, ...).
    pub metric: String,
    /// Target half-width of the 95% interval of Δ RMST, in the metric's unit.
    pub delta_rmst: f64,
    /// The most replicates any cell runs.
    pub max_replicates: u32,
}

/// The time-to-event metrics of `task` by name, in report order.
pub fn time_metric_names(task: Task) -> &'static [&'static str] {
    task.info().time_metrics
}

/// The `[report]` table: how the statistics are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportSpec {
    /// Bootstrap resamples B (docs/method.md §6: at least 10 000).
    pub bootstrap_resamples: u32,
    /// Confidence level of every interval.
    pub confidence: f64,
    /// Seed of the bootstrap generator (recorded in report.json).
    pub bootstrap_seed: u64,
    /// Random half splits of the A/A check.
    pub aa_splits: u32,
}

/// Tables a diagnostic can belong to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Section {
    /// The TOML syntax itself (always reported).
    Syntax,
    /// Top-level keys.
    Top,
    /// `[agent]`.
    Agent,
    /// `[sweep]`.
    Sweep,
    /// `[gridworld]`.
    Gridworld,
    /// `[waypoints.*]`.
    Waypoints,
    /// `[cartpole]`.
    Cartpole,
    /// `[lq]`.
    Lq,
    /// `[report]`.
    Report,
    /// The tables of a world outside srl ([`SpecWorld::tables`]).
    World,
}

impl Section {
    /// Every section: what a sweep needs.
    pub const ALL: [Section; 9] = [
        Section::Top,
        Section::Agent,
        Section::Sweep,
        Section::Gridworld,
        Section::Waypoints,
        Section::Cartpole,
        Section::Lq,
        Section::Report,
        Section::World,
    ];
    /// What `lq` and `rollout` read.
    pub const CONTROL: [Section; 2] = [Section::Cartpole, Section::Lq];
    /// What `train` reads: everything but the axes and the statistics.
    pub const TRAINING: [Section; 7] = [
        Section::Top,
        Section::Agent,
        Section::Gridworld,
        Section::Waypoints,
        Section::Cartpole,
        Section::Lq,
        Section::World,
    ];
}

/// The default number of replicates when a spec gives none.
pub const DEFAULT_REPLICATES: u32 = 100;
/// The default run limit.
pub const DEFAULT_MAX_RUNS: u64 = 2_000_000;
/// The built-in waypoint set and map name.
pub const PAPER: &str = "paper";

/// A fully read spec.
#[derive(Debug, Clone)]
pub struct Spec {
    /// Output goes to `reports/<name>/` unless `--out`.
    pub name: String,
    /// What is trained.
    pub task: Task,
    /// Whether `task` was given (sweeps require it).
    pub task_given: bool,
    /// Master seed.
    pub seed: u64,
    /// Seeded trainings per cell.
    pub replicates: u32,
    /// Training budget per run (episodes).
    pub episodes: u32,
    /// Learning-curve resolution: at most this many episode blocks per run.
    pub curve_points: u32,
    /// Refuse sweeps with more runs than this.
    pub max_runs: u64,
    /// `[agent]`.
    pub agent: AgentSpec,
    /// `[sweep]`.
    pub axes: Axes,
    /// `[sweep] target_halfwidth`: sequential replication, when asked for.
    pub sequential: Option<Sequential>,
    /// `[gridworld]`.
    pub gridworld: GridSpec,
    /// Waypoint sets by name, the built-in `paper` included.
    pub waypoint_sets: BTreeMap<String, WaypointSet>,
    /// `[cartpole]`.
    pub cartpole: CartPoleSpec,
    /// `[lq]`.
    pub lq: LqWeights,
    /// `[report]`.
    pub report: ReportSpec,
    /// The tables of worlds outside srl, by world.
    pub world_tables: BTreeMap<&'static str, Arc<dyn WorldTable>>,
    /// The tasks the spec could name (the built-in ones and those of the worlds it was read
    /// with).
    pub tasks: Vec<Task>,
    /// Where each value was written, for messages about it.
    origin: SpecOrigin,
}

/// The texts of a spec and where each value came from.
#[derive(Debug, Clone, Default)]
struct SpecOrigin {
    sources: Sources,
    spans: Spans,
}

impl Spec {
    /// The spec of a file with no keys: every default.
    pub fn defaults() -> Spec {
        Spec {
            name: "srl".into(),
            task: Task::GRIDWORLD,
            task_given: false,
            seed: 0,
            replicates: DEFAULT_REPLICATES,
            episodes: Task::GRIDWORLD.default_episodes(),
            curve_points: 200,
            max_runs: DEFAULT_MAX_RUNS,
            agent: AgentSpec {
                params: Task::GRIDWORLD.default_agent(),
                supervisor_fraction: 1.0,
                rule: RuleName::Q,
                bootstrap: Bootstrap::AdviceConsistent,
                advice_episodes: None,
            },
            axes: Axes::default(),
            gridworld: GridSpec {
                map: GridMap::paper(),
                max_steps: 10_000,
                eval_max_steps: 200,
                waypoints: PAPER.into(),
            },
            waypoint_sets: BTreeMap::from([(PAPER.to_string(), WaypointSet::paper())]),
            cartpole: CartPoleSpec {
                params: CartPoleParams::default(),
                max_steps: None,
                eval_every: None,
                eval_starts: 10,
                boxes: BoxesPreset::Default,
                start_theta_dot_deg: 0.0,
                balance: BalanceEdges::default(),
                swingup: SwingUpEdges::default(),
            },
            lq: LqWeights::default(),
            sequential: None,
            report: ReportSpec {
                bootstrap_resamples: 10_000,
                confidence: 0.95,
                bootstrap_seed: default_bootstrap_seed(0),
                aa_splits: 1_000,
            },
            world_tables: BTreeMap::new(),
            tasks: Task::BUILT_IN.to_vec(),
            origin: SpecOrigin::default(),
        }
    }

    /// Reads the spec file at `path` with `overrides` applied; every problem in the sections
    /// `needed` (syntax always) is returned together.
    pub fn from_file(
        path: &Path,
        needed: &[Section],
        overrides: &[Override],
    ) -> Result<Spec, Diagnostics> {
        Spec::from_file_with(path, needed, overrides, &[])
    }

    /// [`Spec::from_file`], where the spec may also name the tasks of `worlds` and give their
    /// tables.
    pub fn from_file_with(
        path: &Path,
        needed: &[Section],
        overrides: &[Override],
        worlds: &[&dyn SpecWorld],
    ) -> Result<Spec, Diagnostics> {
        let text = Spec::read_text(path)?;
        Spec::parse_with(&text, path, needed, overrides, worlds)
    }

    /// A sweep's spec file, read once: the spec (which must name its task) with `overrides`
    /// applied, and the text as run (the overrides written into it, formatting and comments
    /// kept) that the sweep records as `spec.toml`.
    pub fn read_sweep(
        path: &Path,
        overrides: &[Override],
        worlds: &[&dyn SpecWorld],
    ) -> crate::error::Result<(Spec, String)> {
        let text = Spec::read_text(path)?;
        let spec = Spec::parse_with(&text, path, &Section::ALL, overrides, worlds)?;
        spec.require_task()?;
        let as_run = document::apply_overrides(&text, overrides)
            .map_err(|e| crate::error::Error::Input(format!("{}: {e}", path.display())))?;
        Ok((spec, as_run))
    }

    /// The text of the spec file at `path`; a file that cannot be read is a problem at its
    /// start.
    pub fn read_text(path: &Path) -> Result<String, Diagnostics> {
        std::fs::read_to_string(path).map_err(|e| {
            let message = if e.kind() == std::io::ErrorKind::NotFound {
                "no such spec file".to_string()
            } else {
                format!("cannot read the spec file: {e}")
            };
            Diagnostics::one(Diagnostic::in_file(path, 1, 1, message))
        })
    }

    /// Reads a spec from its text (`path` is only used in diagnostics and for the default name).
    pub fn parse(
        text: &str,
        path: &Path,
        needed: &[Section],
        overrides: &[Override],
    ) -> Result<Spec, Diagnostics> {
        Spec::parse_with(text, path, needed, overrides, &[])
    }

    /// [`Spec::parse`], where the spec may also name the tasks of `worlds` and give their
    /// tables.
    pub fn parse_with(
        text: &str,
        path: &Path,
        needed: &[Section],
        overrides: &[Override],
        worlds: &[&dyn SpecWorld],
    ) -> Result<Spec, Diagnostics> {
        let document = Document::parse(text, path, overrides).map_err(Diagnostics)?;
        let (spec, errors) = read::read(&document, path, worlds);
        let mut errors: Vec<Diagnostic> = errors
            .into_iter()
            .filter(|(section, _)| *section == Section::Syntax || needed.contains(section))
            .map(|(_, d)| d)
            .collect();
        errors.sort();
        errors.dedup();
        if errors.is_empty() {
            Ok(spec)
        } else {
            Err(Diagnostics(errors))
        }
    }

    /// A problem positioned at the first of `fields` the spec wrote (else its first line).
    pub fn diagnostic(&self, fields: &[&str], message: impl Into<String>) -> Diagnostic {
        let loc = self.origin.spans.first_of(fields);
        self.origin.sources.diagnostic(loc, message)
    }

    /// Requires `task` (a sweep cannot guess what to train).
    pub fn require_task(&self) -> Result<(), Diagnostics> {
        if self.task_given {
            return Ok(());
        }
        Err(Diagnostics::one(self.diagnostic(
            &[],
            format!(
                "task: missing; a sweep needs one of task = {}",
                Task::expected(&self.tasks)
            ),
        )))
    }

    /// The episode length limit of the spec's task.
    pub fn cartpole_max_steps(&self, task: CartPoleTask) -> u32 {
        self.cartpole.max_steps.unwrap_or(task.default_max_steps())
    }

    /// The evaluation period of the spec's task.
    pub fn cartpole_eval_every(&self, task: CartPoleTask) -> u32 {
        self.cartpole
            .eval_every
            .unwrap_or(task.default_eval_every())
    }

    /// The LQ design of the spec's cart-pole and weights; a failure is reported at `[lq]`.
    pub fn lq_design(&self) -> Result<LqDesign, Diagnostics> {
        design(&self.cartpole.params, &self.lq).map_err(|e| {
            Diagnostics::one(self.diagnostic(&["lq", "cartpole"], format!("LQ design: {e}")))
        })
    }

    /// Whether the map is the built-in `paper` map.
    pub fn paper_map(&self) -> bool {
        self.gridworld.map == GridMap::paper()
    }
}

/// What the master seed is mixed with to give the report's bootstrap seed: a constant of its
/// own, so the bootstrap's draws share no stream with any run's.
/// Changing it changes every report's intervals.
pub const BOOTSTRAP_SEED_KEY: u64 = 0x0B00_7575;

/// The bootstrap seed a spec uses unless `[report] bootstrap_seed` is given.
pub fn default_bootstrap_seed(master: u64) -> u64 {
    crate::seed::mix(master, BOOTSTRAP_SEED_KEY)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::AgentParams;

    fn parse(text: &str) -> Result<Spec, Diagnostics> {
        Spec::parse(text, Path::new("t.toml"), &Section::ALL, &[])
    }

    #[test]
    fn empty_spec_is_all_defaults() {
        let spec = parse("").unwrap();
        assert_eq!(spec.task, Task::GRIDWORLD);
        assert_eq!(spec.agent.params, AgentParams::GRIDWORLD);
        assert_eq!(spec.name, "t");
    }

    #[test]
    fn cartpole_task_takes_cartpole_defaults() {
        let spec = parse("task = \"cartpole-swingup\"").unwrap();
        assert_eq!(spec.agent.params.alpha, 0.2);
        assert_eq!(spec.episodes, 2_000);
    }

    #[test]
    fn every_problem_is_reported_with_its_line() {
        let text = "task = \"gridworld\"\nepisodez = 3\n[agent]\nepsilon = 1.5\nalpha = 0\n[sweep]\nsupervisor_fraction = []\n";
        let err = parse(text).unwrap_err();
        let msgs: Vec<String> = err.0.iter().map(|d| d.to_string()).collect();
        let has = |prefix: &str| msgs.iter().any(|m| m.starts_with(prefix));
        assert!(has("t.toml:2:1: unknown key `episodez`"), "{msgs:?}");
        assert!(msgs.iter().any(|m| m.contains("did you mean `episodes`")));
        assert!(
            has("t.toml:4:11: agent.epsilon: 1.5 is outside [0, 1]"),
            "{msgs:?}"
        );
        assert!(
            has("t.toml:5:9: agent.alpha: 0 is outside (0, 1]"),
            "{msgs:?}"
        );
        assert!(
            has("t.toml:7:23: sweep.supervisor_fraction: the axis is empty"),
            "{msgs:?}"
        );
    }

    #[test]
    fn map_errors_point_into_the_block() {
        let text = "[gridworld]\nmap = \"\"\"\nS..\n.x.\n..G\n\"\"\"\n";
        let err = parse(text).unwrap_err();
        assert_eq!(err.0[0].line(), Some(4));
        assert_eq!(err.0[0].column(), Some(2));
    }

    #[test]
    fn sections_not_needed_are_ignored() {
        let text = "[sweep]\nepsilon = []\n[lq]\nr = 0.5\n";
        assert!(Spec::parse(text, Path::new("t.toml"), &[Section::Lq], &[]).is_ok());
        assert!(Spec::parse(text, Path::new("t.toml"), &[Section::Sweep], &[]).is_err());
    }

    #[test]
    fn an_override_is_checked_like_the_file_and_reported_at_itself() {
        let o = Override::parse_set("agent.epsilon=1.5").unwrap();
        let err = Spec::parse("", Path::new("t.toml"), &Section::ALL, &[o]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "--set agent.epsilon=1.5: agent.epsilon: 1.5 is outside [0, 1]"
        );
        let o = Override::parse_set("sweep.epsilon=[0.2, 0.3]").unwrap();
        let spec = Spec::parse("", Path::new("t.toml"), &Section::ALL, &[o]).unwrap();
        assert_eq!(spec.axes.numbers(Axis::Epsilon), Some(&[0.2, 0.3][..]));
    }
}
