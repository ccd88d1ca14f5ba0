//! The grid world with waypoint advice (docs/method.md §1, §2, §4): what defines a training,
//! the greedy evaluation after every episode and the endpoints. The training steps themselves
//! are [`lanes`]' code, at width 1 for a run alone.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::agent::rule::{QLearning, Rule};
use crate::agent::{AgentParams, QTable, greedy_first};
use crate::env::gridworld::{GridWorld, N_ACTIONS};
use crate::lanes::Scalar;
use crate::seed::RunSeeds;
use crate::supervisor::NO_ADVICE;

pub use crate::agent::rule::Bootstrap;

pub mod lanes;

use lanes::{GridLaneControl, GridLaneRun, Group, Tables};

/// Tracks "first evaluation from which every later one succeeds" and "first success".
#[derive(Debug, Clone, Copy, Default)]
struct ConvergenceTracker {
    first_success: Option<u32>,
    streak_start: Option<u32>,
}

impl ConvergenceTracker {
    /// The run's outcome after `total_steps` training steps.
    fn outcome(self, total_steps: u64) -> GridOutcome {
        GridOutcome {
            e_find: self.first_success,
            e_conv: self.streak_start,
            total_steps,
        }
    }

    fn record(&mut self, episode: u32, success: bool) {
        if success {
            self.first_success.get_or_insert(episode);
            self.streak_start.get_or_insert(episode);
        } else {
            self.streak_start = None;
        }
    }
}

/// Everything that defines a grid-world training run except its seeds.
#[derive(Debug, Clone)]
pub struct GridTraining<'a, R = QLearning> {
    /// The MDP.
    pub world: &'a GridWorld,
    /// Per-state advised action ([`NO_ADVICE`] where none); empty for no supervisor.
    pub advice: &'a [u8],
    /// Learning hyperparameters.
    pub agent: AgentParams,
    /// Supervisor fraction f ∈ [0, 1] (override mode).
    pub supervisor_fraction: f64,
    /// Training budget in episodes.
    pub episodes: u32,
    /// Truncation of a training episode (default 10 000).
    pub max_steps: u32,
    /// Step limit of the greedy evaluation after each episode (default 200).
    pub eval_max_steps: u32,
    /// The learning rule (Q-learning with its bootstrap at advised next states).
    pub rule: R,
    /// Advice is given in the first this many episodes only, then withdrawn (training and
    /// evaluation continue without it); `None` = throughout.
    pub advice_episodes: Option<u32>,
    /// How the run's generators are laid out (see [`Streams`]).
    pub streams: Streams,
    /// Exact shortcuts of the greedy evaluation (see `EvaluationCache`); the results are the
    /// same with or without them (tested), only faster.
    pub evaluation_shortcuts: bool,
}

/// What the greedy evaluation after each episode can skip, exactly. The grid world is
/// deterministic and so is the evaluation policy, so (1) an evaluation that revisits a state is
/// in a cycle and will never reach G — stop there; and (2) the path depends only on the greedy
/// actions along it, so if no update since the last evaluation changed the greedy action of a
/// state on its path, the next evaluation is the same path — reuse its result.
#[derive(Debug, Clone)]
pub(crate) struct EvaluationCache {
    /// States of the last evaluation path, as a bit set.
    path: Vec<u64>,
    /// Its result.
    result: Option<u32>,
    /// Whether an update changed the greedy action of a state on the path since.
    pub(crate) dirty: bool,
    /// Whether it was computed with advice (advice can be withdrawn mid-run).
    advised: bool,
    /// States visited by the evaluation in progress.
    visited: Vec<u64>,
}

impl EvaluationCache {
    pub(crate) fn new(states: usize) -> Self {
        let words = states.div_ceil(64);
        EvaluationCache {
            path: vec![0; words],
            result: None,
            dirty: true,
            advised: false,
            visited: vec![0; words],
        }
    }

    /// The states of the last evaluation path, as a bit set of `states.div_ceil(64)` words.
    pub(crate) fn path(&self) -> &[u64] {
        &self.path
    }
}

/// How a run's exploration and supervisor generators are laid out. It decides how long a
/// supervised run and its baseline of the same replicate draw the same numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Streams {
    /// One stream per run (docs/method.md §5): the pair shares its draws until its trajectories differ.
    #[default]
    PerRun,
    /// A fresh stream per (run, episode): the pair shares the first draws of every episode.
    PerEpisode,
}

/// What one grid-world training episode did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridEpisode {
    /// Episode number, from 1.
    pub episode: u32,
    /// Steps taken (≤ `max_steps`).
    pub steps: u32,
    /// Sum of rewards.
    pub episode_return: f64,
    /// Length of the evaluation path after this episode; `None` if it did not reach G.
    pub eval_length: Option<u32>,
}

/// Per-run metrics of a grid-world training (docs/method.md §4); `None` = censored at the budget.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridOutcome {
    /// First episode whose evaluation path is optimal.
    pub e_find: Option<u32>,
    /// First episode from which every evaluation to the end of the budget is optimal.
    pub e_conv: Option<u32>,
    /// Training steps over all episodes.
    pub total_steps: u64,
}

impl<'a, R: Rule> GridTraining<'a, R> {
    fn advised(&self, state: usize) -> Option<usize> {
        match self.advice.get(state) {
            Some(&a) if a != NO_ADVICE && self.supervisor_fraction > 0.0 => Some(a as usize),
            _ => None,
        }
    }

    /// Whether advice is given in (and after) episode `episode` (from 1).
    fn advising(&self, episode: u32) -> bool {
        self.advice_episodes.is_none_or(|k| episode <= k)
    }

    /// The training without advice, as after its withdrawal.
    fn withdrawn(&self) -> GridTraining<'a, R> {
        GridTraining {
            advice: &[],
            ..self.clone()
        }
    }

    /// The evaluation from S with the shortcuts of [`EvaluationCache`]: the same result as
    /// [`Self::evaluate`].
    pub(crate) fn evaluate_cached(
        &self,
        q: &[[f64; N_ACTIONS]],
        cache: &mut EvaluationCache,
        advised: bool,
    ) -> Option<u32> {
        if !cache.dirty && cache.advised == advised {
            return cache.result;
        }
        cache.visited.fill(0);
        let mut state = self.world.start();
        let mut result = None;
        for step in 1..=self.eval_max_steps {
            let (word, bit) = (state / 64, 1u64 << (state % 64));
            if cache.visited[word] & bit != 0 {
                break; // A cycle: G is never reached.
            }
            cache.visited[word] |= bit;
            let action = self
                .advised(state)
                .unwrap_or_else(|| greedy_first(&q[state]));
            let (next, _, terminal) = self.world.step(state, action);
            if terminal {
                result = Some(step);
                break;
            }
            state = next;
        }
        std::mem::swap(&mut cache.path, &mut cache.visited);
        cache.result = result;
        cache.dirty = false;
        cache.advised = advised;
        result
    }

    /// A learner for this training: a fresh Q-table and the run's generators, one episode
    /// at a time (no evaluations).
    pub fn learner(&self, seeds: &RunSeeds) -> GridLearner<'_, 'a, R> {
        let mut group = Group::new(self.world, self.rule, true);
        group.prepare(0, (0, self, *seeds));
        GridLearner {
            group,
            tables: Tables::new(self.world),
            episode: 0,
        }
    }

    /// Runs the training with `seeds`, calling `on_episode` after every episode.
    pub fn run(&self, seeds: &RunSeeds, on_episode: impl FnMut(&GridEpisode)) -> GridOutcome {
        self.run_until(seeds, &AtomicBool::new(false), on_episode)
            .expect("never abandoned")
    }

    /// [`Self::run`], abandoned (`None`) at the next episode once `abandon` is set.
    pub fn run_until(
        &self,
        seeds: &RunSeeds,
        abandon: &AtomicBool,
        on_episode: impl FnMut(&GridEpisode),
    ) -> Option<GridOutcome> {
        self.run_with_table(seeds, abandon, on_episode)
            .map(|(outcome, _)| outcome)
    }

    /// [`Self::run_until`], with the learned Q-table: the lanes' code at width 1.
    pub fn run_with_table(
        &self,
        seeds: &RunSeeds,
        abandon: &AtomicBool,
        on_episode: impl FnMut(&GridEpisode),
    ) -> Option<(GridOutcome, QTable<N_ACTIONS>)> {
        /// One run, handed to the lanes once.
        struct One<'t, 'a, R, F> {
            run: Option<GridLaneRun<'t, 'a, R>>,
            abandon: &'t AtomicBool,
            on_episode: F,
            done: Option<(GridOutcome, QTable<N_ACTIONS>)>,
        }
        impl<'t, 'a, R: Rule, F: FnMut(&GridEpisode)> GridLaneControl<'t, 'a, R> for One<'t, 'a, R, F> {
            fn next_run(&mut self) -> Option<GridLaneRun<'t, 'a, R>> {
                self.run.take()
            }
            fn abandoned(&self) -> bool {
                self.abandon.load(Ordering::Relaxed)
            }
            fn episode(&mut self, _: u64, episode: &GridEpisode) {
                (self.on_episode)(episode)
            }
            fn finished(&mut self, _: u64, outcome: GridOutcome, q: &[[f64; N_ACTIONS]]) {
                self.done = Some((outcome, QTable::from_rows(q.to_vec())));
            }
        }
        let mut one = One {
            run: Some((0, self, *seeds)),
            abandon,
            on_episode,
            done: None,
        };
        if !lanes::drive::<Scalar, R>(&mut one) {
            return None;
        }
        one.done
    }

    /// The evaluation policy from S: greedy on Q (lowest index on ties), advice taken at advised
    /// states when f > 0. Returns the path length if G is reached within `eval_max_steps`.
    pub fn evaluate(&self, q: &QTable<N_ACTIONS>) -> Option<u32> {
        self.evaluate_rows(q.rows())
    }

    /// [`Self::evaluate`] on a Q-table given as its rows.
    pub(crate) fn evaluate_rows(&self, q: &[[f64; N_ACTIONS]]) -> Option<u32> {
        let mut state = self.world.start();
        for step in 1..=self.eval_max_steps {
            let action = self
                .advised(state)
                .unwrap_or_else(|| greedy_first(&q[state]));
            let (next, _, terminal) = self.world.step(state, action);
            if terminal {
                return Some(step);
            }
            state = next;
        }
        None
    }
}

/// A grid-world agent in training, one episode at a time (benchmarks drive it; a run is
/// [`GridTraining::run`]).
pub struct GridLearner<'t, 'a, R> {
    group: Group<'t, 'a, Scalar, R>,
    tables: Tables<'t>,
    episode: u32,
}

impl<R: Rule> GridLearner<'_, '_, R> {
    /// The Q-table learned so far.
    pub fn q(&self) -> &[[f64; N_ACTIONS]] {
        self.group.q(0)
    }

    /// One training episode from S; returns (steps, return).
    pub fn episode(&mut self) -> (u32, f64) {
        self.episode += 1;
        self.group.begin_episode(0, self.episode);
        lanes::ticks(std::slice::from_mut(&mut self.group), &self.tables);
        self.group.so_far(0)
    }
}
