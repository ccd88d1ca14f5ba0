//! The experiment spec: a TOML file read into typed, validated values (README "Spec files").
//!
//! The reader walks the parsed document itself instead of using `serde` derive so that it can
//! report *every* problem at once, each at its `path:line:column`: unknown keys (with the nearest
//! known key), wrong types, values out of range, unknown names. Each diagnostic is tagged with
//! the table it came from, so commands that read only some tables (`lq`, `rollout`, `train`)
//! ignore problems elsewhere.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::agent::AgentParams;
use crate::control::lq::LqWeights;
use crate::env::boxes::{BalanceEdges, Boxes, SwingUpEdges};
use crate::env::cartpole::{CartPoleParams, Friction, Integrator};
use crate::env::gridworld::{Action, GridMap};
use crate::error::{Diagnostic, Diagnostics, LineIndex};
use crate::supervisor::{Waypoint, WaypointSet};
use crate::train::{Bootstrap, CartPoleTask};

/// What a sweep trains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Task {
    /// The grid world with waypoint advice.
    Gridworld,
    /// Cart-pole swing-up and balancing with LQ advice.
    CartpoleSwingup,
    /// Cart-pole balancing from near upright with LQ advice.
    CartpoleBalance,
}

impl Task {
    /// All tasks, in documentation order.
    pub const ALL: [Task; 3] = [
        Task::Gridworld,
        Task::CartpoleSwingup,
        Task::CartpoleBalance,
    ];

    /// The name used in specs and output.
    pub fn name(self) -> &'static str {
        match self {
            Task::Gridworld => "gridworld",
            Task::CartpoleSwingup => "cartpole-swingup",
            Task::CartpoleBalance => "cartpole-balance",
        }
    }

    /// Parses a task name.
    pub fn from_name(name: &str) -> Option<Task> {
        Task::ALL.into_iter().find(|t| t.name() == name)
    }

    /// The cart-pole task, if this is one.
    pub fn cartpole(self) -> Option<CartPoleTask> {
        match self {
            Task::Gridworld => None,
            Task::CartpoleSwingup => Some(CartPoleTask::SwingUp),
            Task::CartpoleBalance => Some(CartPoleTask::Balance),
        }
    }
}

/// Agent values shared by every cell unless an axis sweeps them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentSpec {
    /// Learning hyperparameters.
    pub params: AgentParams,
    /// Supervisor fraction f ∈ [0, 1].
    pub supervisor_fraction: f64,
    /// Bootstrap rule at advised states (grid world).
    pub bootstrap: Bootstrap,
}

/// The swept axes; `None` means "not swept" (the `[agent]` value is used).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Axes {
    /// ε values.
    pub epsilon: Option<Vec<f64>>,
    /// α values.
    pub alpha: Option<Vec<f64>>,
    /// γ values.
    pub gamma: Option<Vec<f64>>,
    /// Supervisor fractions.
    pub supervisor_fraction: Option<Vec<f64>>,
    /// Waypoint-set names (grid world only).
    pub waypoints: Option<Vec<String>>,
}

/// The `[gridworld]` table.
#[derive(Debug, Clone, PartialEq)]
pub struct GridSpec {
    /// The map.
    pub map: GridMap,
    /// `paper` for the built-in map, `custom` for an ASCII block.
    pub map_name: String,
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
    /// Greedy evaluation every this many episodes.
    pub eval_every: u32,
    /// Balancing-region edges.
    pub balance: BalanceEdges,
    /// Swing-up-region edges.
    pub swingup: SwingUpEdges,
}

impl CartPoleSpec {
    /// The discretiser (edges were validated when the spec was read).
    pub fn boxes(&self) -> Boxes {
        Boxes::new(&self.balance, &self.swingup).expect("edges validated by the spec reader")
    }
}

/// The `[report]` table: how the statistics are computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReportSpec {
    /// Bootstrap resamples B (SPEC §6: at least 10 000).
    pub bootstrap_resamples: u32,
    /// Confidence level of every interval.
    pub confidence: f64,
    /// Seed of the bootstrap generator (recorded in report.json).
    pub bootstrap_seed: u64,
    /// Random half splits of the A/A check.
    pub aa_splits: u32,
}

/// A fully read spec.
#[derive(Debug, Clone, PartialEq)]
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
}

/// The default number of replicates when a spec gives none.
pub const DEFAULT_REPLICATES: u32 = 100;
/// The default run limit.
pub const DEFAULT_MAX_RUNS: u64 = 2_000_000;

impl Spec {
    /// The spec of a file with no keys: every default.
    pub fn defaults() -> Spec {
        Spec {
            name: "srl".into(),
            task: Task::Gridworld,
            task_given: false,
            seed: 0,
            replicates: DEFAULT_REPLICATES,
            episodes: 150,
            curve_points: 200,
            max_runs: DEFAULT_MAX_RUNS,
            agent: AgentSpec {
                params: AgentParams::GRIDWORLD,
                supervisor_fraction: 1.0,
                bootstrap: Bootstrap::AdviceConsistent,
            },
            axes: Axes::default(),
            gridworld: GridSpec {
                map: GridMap::paper(),
                map_name: "paper".into(),
                max_steps: 10_000,
                eval_max_steps: 200,
                waypoints: "paper".into(),
            },
            waypoint_sets: BTreeMap::from([("paper".to_string(), WaypointSet::paper())]),
            cartpole: CartPoleSpec {
                params: CartPoleParams::default(),
                max_steps: None,
                eval_every: 100,
                balance: BalanceEdges::default(),
                swingup: SwingUpEdges::default(),
            },
            lq: LqWeights::default(),
            report: ReportSpec {
                bootstrap_resamples: 10_000,
                confidence: 0.95,
                bootstrap_seed: 0,
                aa_splits: 1_000,
            },
        }
    }

    /// Reads the spec file at `path`; every problem in the sections `needed` (syntax always) is
    /// returned together.
    pub fn from_file(path: &Path, needed: &[Section]) -> Result<Spec, Diagnostics> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            Diagnostics(vec![Diagnostic {
                path: path.to_path_buf(),
                line: 1,
                column: 1,
                message: format!("cannot read the spec file: {e}"),
            }])
        })?;
        Spec::parse(&text, path, needed)
    }

    /// Reads a spec from its text (`path` is only used in diagnostics).
    pub fn parse(text: &str, path: &Path, needed: &[Section]) -> Result<Spec, Diagnostics> {
        let mut reader = Reader::new(text, path);
        let spec = reader.read();
        let mut errors: Vec<Diagnostic> = reader
            .errors
            .into_iter()
            .filter(|(section, _)| *section == Section::Syntax || needed.contains(section))
            .map(|(_, d)| d)
            .collect();
        errors.sort();
        errors.dedup();
        match spec {
            Some(spec) if errors.is_empty() => Ok(spec),
            _ => Err(Diagnostics(errors)),
        }
    }

    /// Every section: what a sweep needs.
    pub const ALL_SECTIONS: [Section; 8] = [
        Section::Top,
        Section::Agent,
        Section::Sweep,
        Section::Gridworld,
        Section::Waypoints,
        Section::Cartpole,
        Section::Lq,
        Section::Report,
    ];

    /// The episode length limit of the spec's task.
    pub fn cartpole_max_steps(&self, task: CartPoleTask) -> u32 {
        self.cartpole.max_steps.unwrap_or(task.default_max_steps())
    }

    /// A canonical text of every resolved value: two specs run the same experiment exactly when
    /// their canonical texts are equal (comments, key order and spelling of numbers aside).
    pub fn canonical(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "srl-spec-v1");
        let _ = writeln!(s, "task={}", self.task.name());
        let _ = writeln!(s, "seed={}", self.seed);
        let _ = writeln!(s, "replicates={}", self.replicates);
        let _ = writeln!(s, "episodes={}", self.episodes);
        let _ = writeln!(s, "curve_points={}", self.curve_points);
        let _ = writeln!(s, "agent={:?}", self.agent);
        let _ = writeln!(s, "axes={:?}", self.axes);
        match self.task {
            Task::Gridworld => {
                let g = &self.gridworld;
                let _ = writeln!(
                    s,
                    "gridworld={:?};max_steps={};eval_max_steps={};waypoints={}",
                    g.map, g.max_steps, g.eval_max_steps, g.waypoints
                );
                for set in self.waypoint_sets.values() {
                    let _ = writeln!(s, "waypoints.{}={:?}", set.name, set.waypoints);
                }
            }
            Task::CartpoleSwingup | Task::CartpoleBalance => {
                let _ = writeln!(s, "cartpole={:?}", self.cartpole);
                let _ = writeln!(s, "lq={:?}", self.lq);
            }
        }
        s
    }
}

/// Levenshtein distance, for "did you mean" suggestions.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            let cost = usize::from(ca != cb);
            cur[j + 1] = (prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The known name nearest to `name`, if it is near enough to be a plausible typo.
pub fn suggest<'a>(name: &str, known: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    known
        .into_iter()
        .map(|k| (edit_distance(name, k), k))
        .filter(|(d, k)| *d <= (k.len().max(name.len()) / 3).max(2))
        .min()
        .map(|(_, k)| k)
}

type Value<'i> = Spanned<DeValue<'i>>;
/// A range check: `Err` carries the allowed range for the message.
type Check = fn(f64) -> Result<(), &'static str>;
/// Accessor of one numeric cart-pole parameter.
type ParamSlot = fn(&mut CartPoleParams) -> &mut f64;
/// Numbers of a list, each with its span, and the list's span.
type SpannedList = (Vec<(f64, Range<usize>)>, Range<usize>);

struct Reader<'a> {
    path: PathBuf,
    index: LineIndex<'a>,
    text: &'a str,
    errors: Vec<(Section, Diagnostic)>,
}

const TOP_KEYS: [&str; 14] = [
    "name",
    "task",
    "seed",
    "replicates",
    "episodes",
    "curve_points",
    "max_runs",
    "agent",
    "sweep",
    "gridworld",
    "waypoints",
    "cartpole",
    "lq",
    "report",
];
const AGENT_KEYS: [&str; 6] = [
    "alpha",
    "gamma",
    "epsilon",
    "q_init",
    "supervisor_fraction",
    "bootstrap",
];
const SWEEP_KEYS: [&str; 5] = [
    "epsilon",
    "alpha",
    "gamma",
    "supervisor_fraction",
    "waypoints",
];
const GRID_KEYS: [&str; 4] = ["map", "max_steps", "eval_max_steps", "waypoints"];
const CARTPOLE_KEYS: [&str; 15] = [
    "friction",
    "integrator",
    "max_steps",
    "eval_every",
    "cart_mass",
    "pole_mass",
    "pole_half_length",
    "gravity",
    "cart_friction",
    "pole_friction",
    "dt",
    "force",
    "track_limit",
    "balance",
    "swingup",
];
const BALANCE_KEYS: [&str; 4] = ["x", "x_dot", "theta_deg", "theta_dot_deg"];
const SWINGUP_KEYS: [&str; 4] = ["x", "x_dot", "theta_bins", "theta_dot"];
const LQ_KEYS: [&str; 2] = ["q_diag", "r"];
const REPORT_KEYS: [&str; 4] = [
    "bootstrap_resamples",
    "confidence",
    "bootstrap_seed",
    "aa_splits",
];

impl<'a> Reader<'a> {
    fn new(text: &'a str, path: &Path) -> Self {
        Reader {
            path: path.to_path_buf(),
            index: LineIndex::new(text),
            text,
            errors: Vec::new(),
        }
    }

    fn error(&mut self, section: Section, span: &Range<usize>, message: impl Into<String>) {
        let d = self.index.diagnostic(&self.path, span.start, message);
        self.errors.push((section, d));
    }

    fn read(&mut self) -> Option<Spec> {
        let text = self.text;
        let document = match DeTable::parse(text) {
            Ok(doc) => doc,
            Err(e) => {
                let span = e.span().unwrap_or(0..0);
                let message = format!("TOML syntax: {}", e.message().trim());
                self.error(Section::Syntax, &span, message);
                return None;
            }
        };
        let root = document.get_ref();
        let mut spec = Spec::defaults();
        self.check_keys(Section::Top, root, &TOP_KEYS, "");

        if let Some(stem) = self.path.file_stem().and_then(|s| s.to_str()) {
            spec.name = stem.to_string();
        }
        if let Some((name, span)) = self.string(Section::Top, root, "name", "") {
            if name.is_empty() || name.contains(['/', '\\']) || name.starts_with('.') {
                self.error(
                    Section::Top,
                    &span,
                    format!("name: {name:?} must be a plain directory name (no '/', not empty)"),
                );
            } else {
                spec.name = name;
            }
        }
        if let Some((task, span)) = self.string(Section::Top, root, "task", "") {
            match Task::from_name(&task) {
                Some(t) => {
                    spec.task = t;
                    spec.task_given = true;
                }
                None => {
                    let names: Vec<&str> = Task::ALL.iter().map(|t| t.name()).collect();
                    self.error(
                        Section::Top,
                        &span,
                        format!(
                            "task: unknown task {task:?} (expected one of {})",
                            names.join(", ")
                        ),
                    );
                }
            }
        }
        if spec.task != Task::Gridworld {
            spec.agent.params = AgentParams::CARTPOLE;
            spec.episodes = 2_000;
        }
        if let Some(v) = self.integer(Section::Top, root, "seed", "", 0, u64::MAX) {
            spec.seed = v;
        }
        spec.report.bootstrap_seed = crate::seed::mix(spec.seed, 0x0B00_7575);
        if let Some(v) = self.integer(Section::Top, root, "replicates", "", 1, u64::from(u32::MAX))
        {
            spec.replicates = v as u32;
        }
        if let Some(v) = self.integer(Section::Top, root, "episodes", "", 1, u64::from(u32::MAX)) {
            spec.episodes = v as u32;
        }
        if let Some(v) = self.integer(Section::Top, root, "curve_points", "", 1, 100_000) {
            spec.curve_points = v as u32;
        }
        if let Some(v) = self.integer(Section::Top, root, "max_runs", "", 1, u64::MAX) {
            spec.max_runs = v;
        }

        if let Some(agent) = self.table(Section::Agent, root, "agent") {
            self.read_agent(agent, &mut spec);
        }
        let mut waypoint_spans = BTreeMap::new();
        if let Some(sets) = self.table(Section::Waypoints, root, "waypoints") {
            self.read_waypoint_sets(sets, &mut spec, &mut waypoint_spans);
        }
        if let Some(grid) = self.table(Section::Gridworld, root, "gridworld") {
            self.read_gridworld(grid, &mut spec);
        }
        // Waypoint sets must fit the map (checked once both are known).
        if spec.task == Task::Gridworld {
            for (name, set) in &spec.waypoint_sets {
                for e in set.validate(&spec.gridworld.map) {
                    let span = waypoint_spans
                        .get(&(name.clone(), e.index))
                        .cloned()
                        .unwrap_or(0..0);
                    self.error(Section::Waypoints, &span, format!("waypoints.{name}: {e}"));
                }
            }
        }
        if let Some(cartpole) = self.table(Section::Cartpole, root, "cartpole") {
            self.read_cartpole(cartpole, &mut spec);
        }
        if let Some(lq) = self.table(Section::Lq, root, "lq") {
            self.read_lq(lq, &mut spec);
        }
        if let Some(report) = self.table(Section::Report, root, "report") {
            self.read_report(report, &mut spec);
        }
        if let Some(sweep) = self.table(Section::Sweep, root, "sweep") {
            self.read_sweep(sweep, &mut spec);
        }
        if spec.task == Task::Gridworld
            && spec.axes.waypoints.is_none()
            && !spec.waypoint_sets.contains_key(&spec.gridworld.waypoints)
        {
            let span = root
                .get("gridworld")
                .and_then(|g| g.get_ref().get("waypoints"))
                .map(|v| v.span())
                .unwrap_or(0..0);
            let name = spec.gridworld.waypoints.clone();
            let message = self.unknown_set_message(&name, &spec);
            self.error(
                Section::Gridworld,
                &span,
                format!("gridworld.waypoints: {message}"),
            );
        }
        // The LQ design must exist for these weights and this cart-pole (not only for sweeps:
        // `lq` and `rollout` need it too).
        if let Err(e) = crate::control::lq::design(&spec.cartpole.params, &spec.lq) {
            let span = root
                .iter()
                .find(|(k, _)| k.get_ref() == "lq" || k.get_ref() == "cartpole")
                .map(|(k, _)| k.span())
                .unwrap_or(0..0);
            self.error(Section::Lq, &span, format!("LQ design: {e}"));
        }
        let runs = crate::sweep::expand(&spec).len() as u64 * u64::from(spec.replicates);
        if runs > spec.max_runs {
            let span = root
                .get("replicates")
                .or_else(|| root.get("max_runs"))
                .map(|v| v.span())
                .unwrap_or(0..0);
            self.error(
                Section::Sweep,
                &span,
                format!(
                    "the sweep has {runs} runs, over the limit of {} (max_runs); reduce replicates or axes, or raise max_runs",
                    spec.max_runs
                ),
            );
        }
        Some(spec)
    }

    fn unknown_set_message(&self, name: &str, spec: &Spec) -> String {
        let known: Vec<&str> = spec.waypoint_sets.keys().map(String::as_str).collect();
        let hint = suggest(name, known.iter().copied())
            .map(|s| format!("; did you mean {s:?}?"))
            .unwrap_or_default();
        format!(
            "unknown waypoint set {name:?} (known: {}){hint}",
            known.join(", ")
        )
    }

    fn check_keys(&mut self, section: Section, table: &DeTable<'_>, known: &[&str], context: &str) {
        for (key, _) in table.iter() {
            let k: &str = key.get_ref();
            if !known.contains(&k) {
                let hint = suggest(k, known.iter().copied())
                    .map(|s| format!("; did you mean `{s}`?"))
                    .unwrap_or_else(|| format!(" (known keys: {})", known.join(", ")));
                let where_ = if context.is_empty() {
                    "at the top level".to_string()
                } else {
                    format!("in [{context}]")
                };
                self.error(
                    section,
                    &key.span(),
                    format!("unknown key `{k}` {where_}{hint}"),
                );
            }
        }
    }

    fn field(context: &str, key: &str) -> String {
        if context.is_empty() {
            key.to_string()
        } else {
            format!("{context}.{key}")
        }
    }

    fn table<'t, 'i>(
        &mut self,
        section: Section,
        parent: &'t DeTable<'i>,
        key: &str,
    ) -> Option<&'t DeTable<'i>> {
        let value = parent.get(key)?;
        match value.get_ref() {
            DeValue::Table(t) => Some(t),
            other => {
                self.error(
                    section,
                    &value.span(),
                    format!("{key}: expected a table, found {}", other.type_str()),
                );
                None
            }
        }
    }

    fn number_of(value: &Value<'_>) -> Option<f64> {
        match value.get_ref() {
            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|v| v as f64),
            _ => None,
        }
    }

    fn float(
        &mut self,
        section: Section,
        table: &DeTable<'_>,
        key: &str,
        context: &str,
    ) -> Option<(f64, Range<usize>)> {
        let value = table.get(key)?;
        match Self::number_of(value) {
            Some(v) if v.is_finite() => Some((v, value.span())),
            Some(_) => {
                self.error(
                    section,
                    &value.span(),
                    format!("{}: must be a finite number", Self::field(context, key)),
                );
                None
            }
            None => {
                self.error(
                    section,
                    &value.span(),
                    format!(
                        "{}: expected a number, found {}",
                        Self::field(context, key),
                        value.get_ref().type_str()
                    ),
                );
                None
            }
        }
    }

    /// A number checked against `check` (which returns the allowed range's description on failure).
    fn float_in(
        &mut self,
        section: Section,
        table: &DeTable<'_>,
        key: &str,
        context: &str,
        check: Check,
    ) -> Option<f64> {
        let (v, span) = self.float(section, table, key, context)?;
        match check(v) {
            Ok(()) => Some(v),
            Err(range) => {
                self.error(
                    section,
                    &span,
                    format!("{}: {v} is outside {range}", Self::field(context, key)),
                );
                None
            }
        }
    }

    fn integer(
        &mut self,
        section: Section,
        table: &DeTable<'_>,
        key: &str,
        context: &str,
        min: u64,
        max: u64,
    ) -> Option<u64> {
        let value = table.get(key)?;
        let field = Self::field(context, key);
        match value.get_ref() {
            DeValue::Integer(i) => match i128::from_str_radix(i.as_str(), i.radix()) {
                Ok(v) if v >= i128::from(min) && v <= i128::from(max) => Some(v as u64),
                Ok(v) => {
                    let msg = if max == u64::MAX {
                        format!("{field}: {v} must be at least {min}")
                    } else {
                        format!("{field}: {v} is outside {min}..={max}")
                    };
                    self.error(section, &value.span(), msg);
                    None
                }
                Err(_) => {
                    self.error(
                        section,
                        &value.span(),
                        format!("{field}: integer out of range"),
                    );
                    None
                }
            },
            other => {
                self.error(
                    section,
                    &value.span(),
                    format!("{field}: expected an integer, found {}", other.type_str()),
                );
                None
            }
        }
    }

    fn string(
        &mut self,
        section: Section,
        table: &DeTable<'_>,
        key: &str,
        context: &str,
    ) -> Option<(String, Range<usize>)> {
        let value = table.get(key)?;
        match value.get_ref() {
            DeValue::String(s) => Some((s.to_string(), value.span())),
            other => {
                self.error(
                    section,
                    &value.span(),
                    format!(
                        "{}: expected a string, found {}",
                        Self::field(context, key),
                        other.type_str()
                    ),
                );
                None
            }
        }
    }

    fn float_list(
        &mut self,
        section: Section,
        table: &DeTable<'_>,
        key: &str,
        context: &str,
    ) -> Option<SpannedList> {
        let value = table.get(key)?;
        let field = Self::field(context, key);
        let DeValue::Array(items) = value.get_ref() else {
            self.error(
                section,
                &value.span(),
                format!(
                    "{field}: expected an array of numbers, found {}",
                    value.get_ref().type_str()
                ),
            );
            return None;
        };
        let mut out = Vec::new();
        let mut ok = true;
        for item in items.iter() {
            match Self::number_of(item) {
                Some(v) if v.is_finite() => out.push((v, item.span())),
                _ => {
                    ok = false;
                    self.error(
                        section,
                        &item.span(),
                        format!(
                            "{field}: expected a number, found {}",
                            item.get_ref().type_str()
                        ),
                    );
                }
            }
        }
        ok.then_some((out, value.span()))
    }

    fn read_agent(&mut self, t: &DeTable<'_>, spec: &mut Spec) {
        let s = Section::Agent;
        self.check_keys(s, t, &AGENT_KEYS, "agent");
        if let Some(v) = self.float_in(s, t, "alpha", "agent", check_alpha) {
            spec.agent.params.alpha = v;
        }
        if let Some(v) = self.float_in(s, t, "gamma", "agent", check_unit) {
            spec.agent.params.gamma = v;
        }
        if let Some(v) = self.float_in(s, t, "epsilon", "agent", check_unit) {
            spec.agent.params.epsilon = v;
        }
        if let Some((v, _)) = self.float(s, t, "q_init", "agent") {
            spec.agent.params.q_init = v;
        }
        if let Some(v) = self.float_in(s, t, "supervisor_fraction", "agent", check_unit) {
            spec.agent.supervisor_fraction = v;
        }
        if let Some((name, span)) = self.string(s, t, "bootstrap", "agent") {
            match name.as_str() {
                "advice-consistent" => spec.agent.bootstrap = Bootstrap::AdviceConsistent,
                "plain-max" => spec.agent.bootstrap = Bootstrap::PlainMax,
                _ => self.error(s, &span, format!("agent.bootstrap: unknown rule {name:?} (expected \"advice-consistent\" or \"plain-max\")")),
            }
        }
    }

    fn read_sweep(&mut self, t: &DeTable<'_>, spec: &mut Spec) {
        let s = Section::Sweep;
        self.check_keys(s, t, &SWEEP_KEYS, "sweep");
        let axes: [(&str, Check); 4] = [
            ("epsilon", check_unit),
            ("alpha", check_alpha),
            ("gamma", check_unit),
            ("supervisor_fraction", check_unit),
        ];
        for (key, check) in axes {
            let Some((values, span)) = self.float_list(s, t, key, "sweep") else {
                continue;
            };
            let mut ok = true;
            if values.is_empty() {
                self.error(
                    s,
                    &span,
                    format!("sweep.{key}: the axis is empty; give at least one value or remove it"),
                );
                ok = false;
            }
            for (i, (v, vspan)) in values.iter().enumerate() {
                if let Err(range) = check(*v) {
                    self.error(s, vspan, format!("sweep.{key}: {v} is outside {range}"));
                    ok = false;
                }
                if values[..i].iter().any(|(w, _)| w == v) {
                    self.error(s, vspan, format!("sweep.{key}: {v} is listed twice"));
                    ok = false;
                }
            }
            if ok {
                let list = Some(values.into_iter().map(|(v, _)| v).collect());
                match key {
                    "epsilon" => spec.axes.epsilon = list,
                    "alpha" => spec.axes.alpha = list,
                    "gamma" => spec.axes.gamma = list,
                    _ => spec.axes.supervisor_fraction = list,
                }
            }
        }
        if let Some(value) = t.get("waypoints") {
            if spec.task != Task::Gridworld {
                self.error(s, &value.span(), format!("sweep.waypoints: waypoints are grid-world advice; the task {} is advised by the LQ controller", spec.task.name()));
                return;
            }
            let DeValue::Array(items) = value.get_ref() else {
                self.error(
                    s,
                    &value.span(),
                    format!(
                        "sweep.waypoints: expected an array of waypoint-set names, found {}",
                        value.get_ref().type_str()
                    ),
                );
                return;
            };
            if items.is_empty() {
                self.error(
                    s,
                    &value.span(),
                    "sweep.waypoints: the axis is empty; give at least one set name or remove it",
                );
                return;
            }
            let mut names = Vec::new();
            for item in items.iter() {
                match item.get_ref() {
                    DeValue::String(name) => {
                        let name = name.to_string();
                        if names.contains(&name) {
                            self.error(
                                s,
                                &item.span(),
                                format!("sweep.waypoints: {name:?} is listed twice"),
                            );
                        } else if !spec.waypoint_sets.contains_key(&name) {
                            let message = self.unknown_set_message(&name, spec);
                            self.error(s, &item.span(), format!("sweep.waypoints: {message}"));
                        }
                        names.push(name);
                    }
                    other => self.error(
                        s,
                        &item.span(),
                        format!(
                            "sweep.waypoints: expected a set name, found {}",
                            other.type_str()
                        ),
                    ),
                }
            }
            spec.axes.waypoints = Some(names);
        }
    }

    fn read_gridworld(&mut self, t: &DeTable<'_>, spec: &mut Spec) {
        let s = Section::Gridworld;
        self.check_keys(s, t, &GRID_KEYS, "gridworld");
        if let Some(value) = t.get("map") {
            match value.get_ref() {
                DeValue::String(text) if text.trim() == "paper" => {}
                DeValue::String(text)
                    if !text.contains('\n') && !text.contains('#') && !text.contains('.') =>
                {
                    self.error(s, &value.span(), format!("gridworld.map: unknown built-in map {:?} (the built-in map is \"paper\"; or give an ASCII block of S, G, '.' and '#')", text.trim()));
                }
                DeValue::String(text) => match GridMap::parse(text) {
                    Ok(map) => {
                        spec.gridworld.map = map;
                        spec.gridworld.map_name = "custom".into();
                    }
                    Err(errors) => {
                        // Map lines count from the line after an opening """ (TOML drops that newline).
                        let span = value.span();
                        let raw = &self.text[span.clone()];
                        let (start_line, _) = self.index.position(span.start);
                        let first = if raw.starts_with("\"\"\"\n")
                            || raw.starts_with("'''\n")
                            || raw.starts_with("\"\"\"\r\n")
                            || raw.starts_with("'''\r\n")
                        {
                            start_line + 1
                        } else {
                            start_line
                        };
                        let multiline = first != start_line;
                        for e in errors {
                            let line = first + e.line - 1;
                            let column = if multiline {
                                e.column
                            } else {
                                self.index.position(span.start).1 + e.column
                            };
                            self.errors.push((
                                s,
                                Diagnostic {
                                    path: self.path.clone(),
                                    line,
                                    column,
                                    message: format!("gridworld.map: {}", e.message),
                                },
                            ));
                        }
                    }
                },
                other => self.error(
                    s,
                    &value.span(),
                    format!(
                        "gridworld.map: expected a map name or an ASCII block, found {}",
                        other.type_str()
                    ),
                ),
            }
        }
        if let Some(v) = self.integer(s, t, "max_steps", "gridworld", 1, u64::from(u32::MAX)) {
            spec.gridworld.max_steps = v as u32;
        }
        if let Some(v) = self.integer(s, t, "eval_max_steps", "gridworld", 1, u64::from(u32::MAX)) {
            spec.gridworld.eval_max_steps = v as u32;
        }
        if let Some((name, span)) = self.string(s, t, "waypoints", "gridworld") {
            if spec.task != Task::Gridworld {
                self.error(
                    s,
                    &span,
                    "gridworld.waypoints: waypoints only apply to task = \"gridworld\"",
                );
            }
            spec.gridworld.waypoints = name;
        }
    }

    fn read_waypoint_sets(
        &mut self,
        t: &DeTable<'_>,
        spec: &mut Spec,
        spans: &mut BTreeMap<(String, usize), Range<usize>>,
    ) {
        let s = Section::Waypoints;
        for (key, value) in t.iter() {
            let name = key.get_ref().to_string();
            if spec.task != Task::Gridworld {
                self.error(s, &key.span(), format!("waypoints.{name}: waypoints are grid-world advice; the task {} is advised by the LQ controller", spec.task.name()));
                continue;
            }
            let DeValue::Table(set) = value.get_ref() else {
                self.error(s, &value.span(), format!("waypoints.{name}: expected a table with `advice = [[row, col, \"action\"], ...]`"));
                continue;
            };
            self.check_keys(s, set, &["advice"], &format!("waypoints.{name}"));
            let Some(advice) = set.get("advice") else {
                self.error(
                    s,
                    &key.span(),
                    format!("waypoints.{name}: missing `advice = [[row, col, \"action\"], ...]`"),
                );
                continue;
            };
            let DeValue::Array(items) = advice.get_ref() else {
                self.error(
                    s,
                    &advice.span(),
                    format!("waypoints.{name}.advice: expected an array of [row, col, \"action\"]"),
                );
                continue;
            };
            let mut waypoints = Vec::new();
            for (i, item) in items.iter().enumerate() {
                spans.insert((name.clone(), i), item.span());
                match self.waypoint(item) {
                    Ok(w) => waypoints.push(w),
                    Err(message) => self.error(
                        s,
                        &item.span(),
                        format!("waypoints.{name}.advice[{i}]: {message}"),
                    ),
                }
            }
            if waypoints.len() == items.len() {
                spec.waypoint_sets
                    .insert(name.clone(), WaypointSet { name, waypoints });
            }
        }
    }

    fn waypoint(&self, item: &Value<'_>) -> Result<Waypoint, String> {
        let shape = "expected [row, col, \"action\"]";
        let DeValue::Array(parts) = item.get_ref() else {
            return Err(shape.into());
        };
        if parts.len() != 3 {
            return Err(format!("{shape}, found {} elements", parts.len()));
        }
        let coord = |v: &Value<'_>, what: &str| match v.get_ref() {
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .filter(|&x| x >= 0)
                .map(|x| x as usize)
                .ok_or_else(|| format!("{what} must be a non-negative integer")),
            other => Err(format!(
                "{what}: expected an integer, found {}",
                other.type_str()
            )),
        };
        let row = coord(&parts[0], "row")?;
        let col = coord(&parts[1], "col")?;
        let action = match parts[2].get_ref() {
            DeValue::String(a) => Action::from_name(a).ok_or_else(|| {
                format!("unknown action {a:?} (expected up, down, right or left)")
            })?,
            other => {
                return Err(format!(
                    "action: expected a string, found {}",
                    other.type_str()
                ));
            }
        };
        Ok(Waypoint { row, col, action })
    }

    fn edges(&mut self, t: &DeTable<'_>, key: &str, context: &str, target: &mut Vec<f64>) {
        if let Some((values, span)) = self.float_list(Section::Cartpole, t, key, context) {
            let v: Vec<f64> = values.into_iter().map(|(v, _)| v).collect();
            if v.windows(2).any(|w| w[0] >= w[1]) {
                self.error(
                    Section::Cartpole,
                    &span,
                    format!("{context}.{key}: edges must be strictly increasing"),
                );
            } else {
                *target = v;
            }
        }
    }

    fn read_cartpole(&mut self, t: &DeTable<'_>, spec: &mut Spec) {
        let s = Section::Cartpole;
        let c = "cartpole";
        self.check_keys(s, t, &CARTPOLE_KEYS, c);
        let p = &mut spec.cartpole.params;
        if let Some((name, span)) = self.string(s, t, "friction", c) {
            match name.as_str() {
                "florian" => p.friction = Friction::Florian,
                "barto" => p.friction = Friction::Barto,
                _ => self.error(s, &span, format!("cartpole.friction: unknown model {name:?} (expected \"florian\" or \"barto\")")),
            }
        }
        let p = &mut spec.cartpole.params;
        if let Some((name, span)) = self.string(s, t, "integrator", c) {
            match name.as_str() {
                "euler" => p.integrator = Integrator::Euler,
                "semi-implicit" => p.integrator = Integrator::SemiImplicit,
                _ => self.error(s, &span, format!("cartpole.integrator: unknown integrator {name:?} (expected \"euler\" or \"semi-implicit\")")),
            }
        }
        let positive: [(&str, ParamSlot); 7] = [
            ("cart_mass", |p| &mut p.cart_mass),
            ("pole_mass", |p| &mut p.pole_mass),
            ("pole_half_length", |p| &mut p.pole_half_length),
            ("gravity", |p| &mut p.gravity),
            ("dt", |p| &mut p.dt),
            ("force", |p| &mut p.force_magnitude),
            ("track_limit", |p| &mut p.track_limit),
        ];
        for (key, slot) in positive {
            if let Some(v) = self.float_in(s, t, key, c, check_positive) {
                *slot(&mut spec.cartpole.params) = v;
            }
        }
        let non_negative: [(&str, ParamSlot); 2] = [
            ("cart_friction", |p| &mut p.cart_friction),
            ("pole_friction", |p| &mut p.pole_friction),
        ];
        for (key, slot) in non_negative {
            if let Some(v) = self.float_in(s, t, key, c, check_non_negative) {
                *slot(&mut spec.cartpole.params) = v;
            }
        }
        if let Some(v) = self.integer(s, t, "max_steps", c, 1, u64::from(u32::MAX)) {
            spec.cartpole.max_steps = Some(v as u32);
        }
        if let Some(v) = self.integer(s, t, "eval_every", c, 1, u64::from(u32::MAX)) {
            spec.cartpole.eval_every = v as u32;
        }
        if let Some(b) = self.table(s, t, "balance") {
            self.check_keys(s, b, &BALANCE_KEYS, "cartpole.balance");
            let ctx = "cartpole.balance";
            let e = &mut spec.cartpole.balance;
            let (mut x, mut xd, mut th, mut thd) = (
                e.x.clone(),
                e.x_dot.clone(),
                e.theta_deg.clone(),
                e.theta_dot_deg.clone(),
            );
            self.edges(b, "x", ctx, &mut x);
            self.edges(b, "x_dot", ctx, &mut xd);
            self.edges(b, "theta_deg", ctx, &mut th);
            self.edges(b, "theta_dot_deg", ctx, &mut thd);
            spec.cartpole.balance = BalanceEdges {
                x,
                x_dot: xd,
                theta_deg: th,
                theta_dot_deg: thd,
            };
        }
        if let Some(b) = self.table(s, t, "swingup") {
            self.check_keys(s, b, &SWINGUP_KEYS, "cartpole.swingup");
            let ctx = "cartpole.swingup";
            let e = spec.cartpole.swingup.clone();
            let (mut x, mut xd, mut thd) = (e.x, e.x_dot, e.theta_dot);
            self.edges(b, "x", ctx, &mut x);
            self.edges(b, "x_dot", ctx, &mut xd);
            self.edges(b, "theta_dot", ctx, &mut thd);
            let bins = self
                .integer(s, b, "theta_bins", ctx, 1, 3_600)
                .map_or(e.theta_bins, |v| v as usize);
            spec.cartpole.swingup = SwingUpEdges {
                x,
                x_dot: xd,
                theta_bins: bins,
                theta_dot: thd,
            };
        }
    }

    fn read_lq(&mut self, t: &DeTable<'_>, spec: &mut Spec) {
        let s = Section::Lq;
        self.check_keys(s, t, &LQ_KEYS, "lq");
        if let Some((values, span)) = self.float_list(s, t, "q_diag", "lq") {
            if values.len() != 4 {
                self.error(
                    s,
                    &span,
                    format!(
                        "lq.q_diag: expected 4 weights for (x, x_dot, theta, theta_dot), found {}",
                        values.len()
                    ),
                );
            } else {
                let mut ok = true;
                for (v, vspan) in &values {
                    if *v < 0.0 {
                        self.error(
                            s,
                            vspan,
                            format!("lq.q_diag: {v} is negative; Q must be positive semidefinite"),
                        );
                        ok = false;
                    }
                }
                if ok {
                    spec.lq.q_diag = [values[0].0, values[1].0, values[2].0, values[3].0];
                }
            }
        }
        if let Some((v, span)) = self.float(s, t, "r", "lq") {
            if v <= 0.0 {
                self.error(
                    s,
                    &span,
                    format!("lq.r: {v} must be > 0 (R must be positive definite)"),
                );
            } else {
                spec.lq.r = v;
            }
        }
    }

    fn read_report(&mut self, t: &DeTable<'_>, spec: &mut Spec) {
        let s = Section::Report;
        self.check_keys(s, t, &REPORT_KEYS, "report");
        if let Some(v) = self.integer(s, t, "bootstrap_resamples", "report", 10_000, 1_000_000) {
            spec.report.bootstrap_resamples = v as u32;
        }
        if let Some(v) = self.float_in(s, t, "confidence", "report", check_open_unit) {
            spec.report.confidence = v;
        }
        if let Some(v) = self.integer(s, t, "bootstrap_seed", "report", 0, u64::MAX) {
            spec.report.bootstrap_seed = v;
        }
        if let Some(v) = self.integer(s, t, "aa_splits", "report", 10, 1_000_000) {
            spec.report.aa_splits = v as u32;
        }
    }
}

fn check_unit(v: f64) -> Result<(), &'static str> {
    if (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err("[0, 1]")
    }
}

fn check_alpha(v: f64) -> Result<(), &'static str> {
    if v > 0.0 && v <= 1.0 {
        Ok(())
    } else {
        Err("(0, 1]")
    }
}

fn check_open_unit(v: f64) -> Result<(), &'static str> {
    if v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err("(0, 1)")
    }
}

fn check_positive(v: f64) -> Result<(), &'static str> {
    if v > 0.0 { Ok(()) } else { Err("(0, ∞)") }
}

fn check_non_negative(v: f64) -> Result<(), &'static str> {
    if v >= 0.0 { Ok(()) } else { Err("[0, ∞)") }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Spec, Diagnostics> {
        Spec::parse(text, Path::new("t.toml"), &Spec::ALL_SECTIONS)
    }

    #[test]
    fn empty_spec_is_all_defaults() {
        let spec = parse("").unwrap();
        assert_eq!(spec.task, Task::Gridworld);
        assert_eq!(spec.agent.params, AgentParams::GRIDWORLD);
        assert_eq!(spec.name, "t");
    }

    #[test]
    fn cartpole_task_takes_cartpole_defaults() {
        let spec = parse("task = \"cartpole-swingup\"").unwrap();
        assert_eq!(spec.agent.params.alpha, 0.2);
    }

    #[test]
    fn every_problem_is_reported_with_its_line() {
        let text = "task = \"gridworld\"\nepisodez = 3\n[agent]\nepsilon = 1.5\nalpha = 0\n[sweep]\nsupervisor_fraction = []\n";
        let err = parse(text).unwrap_err();
        let msgs: Vec<String> = err.0.iter().map(|d| d.to_string()).collect();
        assert!(
            msgs.iter()
                .any(|m| m.starts_with("t.toml:2:1: unknown key `episodez`")
                    && m.contains("did you mean `episodes`")),
            "{msgs:?}"
        );
        assert!(
            msgs.iter()
                .any(|m| m.starts_with("t.toml:4:11: agent.epsilon: 1.5 is outside [0, 1]")),
            "{msgs:?}"
        );
        assert!(
            msgs.iter()
                .any(|m| m.starts_with("t.toml:5:9: agent.alpha: 0 is outside (0, 1]")),
            "{msgs:?}"
        );
        assert!(msgs.iter().any(|m| m.starts_with("t.toml:7:23: sweep.supervisor_fraction: the axis is empty")), "{msgs:?}");
    }

    #[test]
    fn map_errors_point_into_the_block() {
        let text = "[gridworld]\nmap = \"\"\"\nS..\n.x.\n..G\n\"\"\"\n";
        let err = parse(text).unwrap_err();
        assert_eq!(err.0[0].line, 4);
        assert_eq!(err.0[0].column, 2);
    }

    #[test]
    fn sections_not_needed_are_ignored() {
        let text = "[sweep]\nepsilon = []\n[lq]\nr = 0.5\n";
        assert!(Spec::parse(text, Path::new("t.toml"), &[Section::Lq]).is_ok());
        assert!(Spec::parse(text, Path::new("t.toml"), &[Section::Sweep]).is_err());
    }
}
