//! A third world, outside srl's sources: a chain walk (Sutton & Barto's random walk, made a
//! control task) with a supervisor that points right. It is registered beside the grid world
//! and the cart-pole and then runs through srl's own command line — `run`, `report`,
//! `validate`, `train`, `merge` — and its outputs load with `srl.load`, although no line of
//! srl knows it. docs/extending.md walks through it.
//!
//! The chain has `length` states in a row. Every episode starts at the left end, state 0; the
//! right end is the goal, reached with reward +1 (every other step gives 0, as in the random
//! walk). Action 0 steps left (staying put at the left end), action 1 steps right; with
//! γ < 1 the optimal policy walks right in `length − 1` steps. The supervisor advises "right"
//! in every state (override mode: with probability f the advice is taken before the ε test),
//! and the agent learns by srl's Q-learning rule and behaviour policy, the same functions the
//! grid world calls.
//!
//! What the shipped sweep (`examples/chain_walk.toml`) shows is a textbook fact: one-step
//! Q-learning carries the goal's value back one state per episode whoever chooses the actions,
//! so the advice saves steps (the learning curve, `left_steps`), not episodes.
//!
//! After each episode the greedy policy walks from state 0 (ties to the lowest action, at most
//! `max_steps`). `e_find` is the first episode after which it is optimal; `e_conv` the first
//! episode from which it stays optimal to the end of the budget (censored when the last one is
//! not). `left_steps` counts the steps left of a run's training, a value the report compares.
//!
//! ```text
//! cargo run --release --example chain_walk -- run examples/chain_walk.toml --out reports/chain
//! ```

use std::any::Any;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use srl::agent::policy::{AdviceMode, Fraction, OneLane, choose, greedy_first};
use srl::agent::rule::{NextState, QLearning, Rule, target, update};
use srl::agent::{AgentParams, Chance};
use srl::error::Diagnostics;
use srl::lanes::Scalar;
use srl::lanes::rng::Xoshiro;
use srl::seed::xoshiro_state;
use srl::spec::table::{Collector, TableHelper};
use srl::spec::{Axis, Cell, Section, Spec, SpecWorld, Task, TaskInfo, WorldTable};
use srl::world::{
    Column, ColumnKind, CurveAccumulator, CurveInfo, CurveLayout, FinishedRun, Horizon, Prepared,
    RunRecord, RunSpace, TimeMetric, Value, ValueMeasure, World, Worlds,
};

/// The one task of the world.
static CHAIN_WALK: TaskInfo = TaskInfo {
    name: "chain-walk",
    world: "chain",
    default_episodes: 60,
    default_agent: AgentParams {
        alpha: 0.5,
        gamma: 0.9,
        epsilon: 0.1,
        q_init: 0.0,
    },
    axes: &[
        Axis::Epsilon,
        Axis::Alpha,
        Axis::Gamma,
        Axis::SupervisorFraction,
        Axis::AdviceEpisodes,
    ],
    time_metrics: &["e_conv", "e_find"],
};

/// The world, as registered.
#[derive(Debug)]
struct ChainWalks;

/// The `[chain]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ChainTable {
    /// States in the chain (the goal is the last).
    length: u32,
    /// Steps after which an episode (or an evaluation) is cut off.
    max_steps: u32,
}

impl Default for ChainTable {
    fn default() -> Self {
        ChainTable {
            length: 10,
            max_steps: 200,
        }
    }
}

impl WorldTable for ChainTable {
    fn encode(&self) -> Vec<(String, String)> {
        vec![
            ("length".into(), self.length.to_string()),
            ("max_steps".into(), self.max_steps.to_string()),
        ]
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

impl SpecWorld for ChainWalks {
    fn tasks(&self) -> Vec<Task> {
        vec![Task::new(&CHAIN_WALK)]
    }

    fn tables(&self) -> &'static [&'static str] {
        &["chain"]
    }

    fn read(
        &self,
        root: &mut TableHelper<'_>,
        c: &mut Collector<'_>,
    ) -> Option<Arc<dyn WorldTable>> {
        let mut table = root.table(c, "chain", Section::World);
        let mut chain = ChainTable::default();
        table.set_u32(c, "length", &mut chain.length, 2..=1_000_000);
        table.set_u32(
            c,
            "max_steps",
            &mut chain.max_steps,
            1..=u64::from(u32::MAX),
        );
        table.finish(c);
        Some(Arc::new(chain))
    }
}

impl World for ChainWalks {
    fn prepare(&self, spec: &Spec, _: &[Cell]) -> Result<Box<dyn Prepared>, Diagnostics> {
        let table = spec
            .world_tables
            .get(CHAIN_WALK.world)
            .and_then(|t| t.as_any().downcast_ref::<ChainTable>())
            .copied()
            .unwrap_or_default();
        Ok(Box::new(Chain {
            table,
            episodes: spec.episodes,
            curve_points: spec.curve_points,
            rule: QLearning {
                bootstrap: spec.agent.bootstrap,
            },
            q_init: spec.agent.params.q_init,
        }))
    }
}

/// The chain prepared for an experiment.
#[derive(Debug)]
struct Chain {
    table: ChainTable,
    episodes: u32,
    curve_points: u32,
    rule: QLearning,
    q_init: f64,
}

const LEFT: usize = 0;
const RIGHT: usize = 1;

const COLUMNS: [Column; 1] = [Column {
    name: "left_steps",
    kind: ColumnKind::Count,
}];

const CURVES: [CurveInfo; 1] = [CurveInfo {
    name: "steps",
    label: "steps per episode",
    policy: "behaviour policy (ε-greedy, advice taken)",
    log_y: false,
    clip: true,
}];

const METRICS: [TimeMetric; 2] = [
    TimeMetric {
        name: "e_conv",
        label: "episodes to convergence",
        unit: "episodes",
        horizon: Horizon::Convergence,
        figures: true,
    },
    TimeMetric {
        name: "e_find",
        label: "episodes to the first optimal walk",
        unit: "episodes",
        horizon: Horizon::Budget,
        figures: true,
    },
];

const MEASURES: [ValueMeasure; 1] = [ValueMeasure {
    name: "left_steps",
    label: "steps to the left over the training",
    higher_is_better: Some(false),
}];

const EPISODE_COLUMNS: [&str; 3] = ["episode", "steps", "greedy_steps"];

/// One episode of a training.
struct Episode {
    episode: u32,
    steps: u32,
    /// The greedy walk's length after the episode (`None`: it never reached the goal).
    greedy: Option<u32>,
}

impl Chain {
    fn optimal(&self) -> u32 {
        self.table.length - 1
    }

    /// The greedy walk from state 0: its length, if it reaches the goal within `max_steps`.
    fn greedy_walk(&self, q: &[[f64; 2]]) -> Option<u32> {
        let goal = self.table.length as usize - 1;
        let mut s = 0;
        for step in 1..=self.table.max_steps {
            s = next_state(s, greedy_first::<Scalar, 2>(&q[s]) as usize);
            if s == goal {
                return Some(step);
            }
        }
        None
    }

    /// Trains replicate `replicate` of `cell`, each episode to `on_episode`; `None` when
    /// `abandon` was set first.
    fn train(
        &self,
        space: &RunSpace<'_>,
        cell: &Cell,
        replicate: u32,
        abandon: &AtomicBool,
        mut on_episode: impl FnMut(&Episode),
    ) -> Option<FinishedRun> {
        let seeds = space.seeds(cell, replicate);
        let mut explore = Xoshiro::<u64>::from_states(|_| xoshiro_state(seeds.exploration));
        let mut supervise = Xoshiro::<u64>::from_states(|_| xoshiro_state(seeds.supervisor));
        let fraction = Fraction::<Scalar>::new(|_| cell.supervisor_fraction);
        let epsilon = Chance::new(cell.epsilon).threshold();
        let advised_episodes = cell.advised_episodes(self.episodes);
        let goal = self.table.length as usize - 1;
        let mut q = vec![[self.q_init; 2]; self.table.length as usize];
        let mut curve = CurveAccumulator::new(CurveLayout::new(self.episodes, self.curve_points));
        let (mut e_find, mut last_miss) = (None, None);
        let (mut total_steps, mut left_steps) = (0u64, 0u32);
        for episode in 1..=self.episodes {
            if abandon.load(Ordering::Relaxed) {
                return None;
            }
            let advised = episode <= advised_episodes;
            let (mut s, mut steps) = (0usize, 0u32);
            loop {
                let choice = choose::<Scalar, 2>(
                    &q[s],
                    true,
                    advised,
                    AdviceMode::Override,
                    // The next state is the action's: one run branches on the comparison.
                    OneLane::Branches,
                    &fraction,
                    epsilon,
                    &mut explore,
                    &mut supervise,
                );
                let a = choice.taken(RIGHT as u64) as usize;
                let next = next_state(s, a);
                let terminal = next == goal;
                let value = self.rule.value::<Scalar, 2>(
                    &q[next],
                    &NextState {
                        advised: advised && !terminal,
                        advised_value: q[next][RIGHT],
                        fraction: cell.supervisor_fraction,
                    },
                );
                let reward = if terminal { 1.0 } else { 0.0 };
                let t = target(reward, cell.gamma, value, terminal);
                q[s][a] = update(q[s][a], cell.alpha, t);
                steps += 1;
                left_steps += u32::from(a == LEFT);
                s = next;
                if terminal || steps >= self.table.max_steps {
                    break;
                }
            }
            total_steps += u64::from(steps);
            curve.push(steps);
            let greedy = self.greedy_walk(&q);
            if greedy == Some(self.optimal()) {
                e_find.get_or_insert(episode);
            } else {
                last_miss = Some(episode);
            }
            on_episode(&Episode {
                episode,
                steps,
                greedy,
            });
        }
        // Converged from the episode after the last miss, when the last walk is optimal.
        let e_conv = match last_miss {
            None => Some(1),
            Some(m) if m < self.episodes => Some(m + 1),
            Some(_) => None,
        };
        let mut record = space.blank_record(cell, replicate);
        record.e_conv = e_conv;
        record.e_find = e_find;
        record.total_steps = total_steps;
        record.values = vec![Value::Count(left_steps)];
        Some(FinishedRun {
            record,
            curves: vec![curve.finish()],
            trace: None,
        })
    }
}

/// The state after action `a` in state `s`: one step left (the left end is a wall) or right.
fn next_state(s: usize, a: usize) -> usize {
    if a == RIGHT {
        s + 1
    } else {
        s.saturating_sub(1)
    }
}

impl Prepared for Chain {
    fn columns(&self) -> &'static [Column] {
        &COLUMNS
    }

    fn curves(&self) -> &'static [CurveInfo] {
        &CURVES
    }

    fn curve_layout(&self, _: usize) -> CurveLayout {
        CurveLayout::new(self.episodes, self.curve_points)
    }

    fn conv_horizon(&self) -> u32 {
        self.episodes
    }

    fn curve_references(&self, _: usize) -> Vec<(f64, String)> {
        let l = f64::from(self.optimal());
        vec![(l, format!("{l} steps (the optimal walk)"))]
    }

    fn run_lanes(
        &self,
        space: &RunSpace<'_>,
        next: &mut dyn FnMut() -> Option<u64>,
        abandon: &AtomicBool,
        done: &mut dyn FnMut(FinishedRun),
    ) -> bool {
        // One run at a time: a world needs no lanes to run in a sweep.
        while let Some(id) = next() {
            let (cell, replicate) = space.locate(id);
            match self.train(space, cell, replicate, abandon, |_| {}) {
                Some(run) => done(run),
                None => return false,
            }
        }
        true
    }

    fn replay(
        &self,
        space: &RunSpace<'_>,
        cell: &Cell,
        replicate: u32,
        abandon: &AtomicBool,
        on_episode: &mut dyn FnMut(&[String]),
    ) -> Option<FinishedRun> {
        self.train(space, cell, replicate, abandon, |e| {
            on_episode(&[
                e.episode.to_string(),
                e.steps.to_string(),
                e.greedy.map_or(String::new(), |n| n.to_string()),
            ]);
        })
    }

    fn episode_columns(&self) -> &'static [&'static str] {
        &EPISODE_COLUMNS
    }

    fn summary(&self, record: &RunRecord) -> Vec<(&'static str, String)> {
        let show = |v: Option<u32>| v.map_or("censored".to_string(), |n| n.to_string());
        vec![
            ("optimal_length", self.optimal().to_string()),
            ("e_find", show(record.e_find)),
            ("e_conv", show(record.e_conv)),
            ("total_steps", record.total_steps.to_string()),
        ]
    }

    fn time_metrics(&self) -> &'static [TimeMetric] {
        &METRICS
    }

    fn measures(&self) -> &'static [ValueMeasure] {
        &MEASURES
    }

    fn supervisor_label(&self, cell: &Cell) -> String {
        match cell.advice_episodes {
            Some(k) => format!(
                "the right-pointing supervisor (f = {}) for the first {k} episodes",
                cell.supervisor_fraction
            ),
            None => format!(
                "the right-pointing supervisor (f = {})",
                cell.supervisor_fraction
            ),
        }
    }
}

fn main() -> ExitCode {
    srl::cli::main(std::env::args_os(), &Worlds::builtin().with(ChainWalks))
}
