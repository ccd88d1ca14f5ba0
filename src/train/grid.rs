//! The grid world with waypoint advice (docs/method.md §2, §2, §4).

use std::sync::atomic::{AtomicBool, Ordering};

use crate::agent::{AgentParams, Chance, QTable, greedy_first};
use crate::env::gridworld::{GridWorld, N_ACTIONS};
use crate::seed::{RunSeeds, SrlRng, Stream};
use crate::supervisor::{NO_ADVICE, follows_advice};

pub mod lanes;

/// Tracks "first evaluation from which every later one succeeds" and "first success".
#[derive(Debug, Clone, Copy, Default)]
struct ConvergenceTracker {
    first_success: Option<u32>,
    streak_start: Option<u32>,
}

/// What a run reports while it runs: whether to go on, and each episode.
trait Watch {
    /// Whether the run is to be dropped (asked before every episode).
    fn abandoned(&self) -> bool;
    /// The run finished `episode` (and its evaluation).
    fn episode(&mut self, episode: &GridEpisode);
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

/// How the value of an advised next state is bootstrapped in override mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Bootstrap {
    /// V(s′) = f·Q(s′, advice) + (1 − f)·max Q(s′) at advised s′ (docs/method.md §1, the default).
    #[default]
    AdviceConsistent,
    /// V(s′) = max Q(s′) everywhere: the naive rule, kept to demonstrate the waypoint trap
    /// (untried actions at a waypoint keep Q = 0 and lure the agent into circling).
    PlainMax,
}

crate::named!(Bootstrap, "bootstrap rule", {
    AdviceConsistent => "advice-consistent",
    PlainMax => "plain-max",
});

/// Everything that defines a grid-world training run except its seeds.
#[derive(Debug, Clone)]
pub struct GridTraining<'a> {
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
    /// Bootstrap rule at advised next states.
    pub bootstrap: Bootstrap,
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

    #[inline]
    fn on_path(&self, state: usize) -> bool {
        self.path[state / 64] & (1 << (state % 64)) != 0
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

impl<'a> GridTraining<'a> {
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
    fn withdrawn(&self) -> GridTraining<'a> {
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

    /// A learner for this training: a fresh Q-table and the run's generators.
    pub fn learner(&self, seeds: &RunSeeds) -> GridLearner<'_, 'a> {
        GridLearner {
            training: self,
            q: QTable::new(self.world.n_states(), self.agent.q_init),
            explore: seeds.rng(Stream::Exploration),
            supervise: seeds.rng(Stream::Supervisor),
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
        struct Flag<'f, F> {
            abandon: &'f AtomicBool,
            on_episode: F,
        }
        impl<F: FnMut(&GridEpisode)> Watch for Flag<'_, F> {
            fn abandoned(&self) -> bool {
                self.abandon.load(Ordering::Relaxed)
            }
            fn episode(&mut self, episode: &GridEpisode) {
                (self.on_episode)(episode)
            }
        }
        self.run_watched(
            seeds,
            &mut Flag {
                abandon,
                on_episode,
            },
        )
        .map(|(outcome, _)| outcome)
    }

    /// The run itself: `watch` is asked before every episode whether to go on (`None` when
    /// not) and told of every episode; returns the outcome and the learned Q-table.
    fn run_watched(
        &self,
        seeds: &RunSeeds,
        watch: &mut impl Watch,
    ) -> Option<(GridOutcome, QTable<N_ACTIONS>)> {
        let mut learner = self.learner(seeds);
        let unadvised = self.withdrawn();
        let mut convergence = ConvergenceTracker::default();
        let mut total_steps = 0u64;
        let mut cache = self
            .evaluation_shortcuts
            .then(|| EvaluationCache::new(self.world.n_states()));
        for episode in 1..=self.episodes {
            if watch.abandoned() {
                return None;
            }
            let phase = if self.advising(episode) {
                self
            } else {
                &unadvised
            };
            if self.streams == Streams::PerEpisode {
                learner.explore = seeds.episode_rng(Stream::Exploration, episode);
                learner.supervise = seeds.episode_rng(Stream::Supervisor, episode);
            }
            let (steps, episode_return) = learner.episode_of(phase, cache.as_mut());
            total_steps += u64::from(steps);
            let eval_length = match cache.as_mut() {
                Some(cache) => {
                    phase.evaluate_cached(learner.q.rows(), cache, self.advising(episode))
                }
                None => phase.evaluate(&learner.q),
            };
            convergence.record(episode, eval_length == Some(self.world.optimal_length()));
            watch.episode(&GridEpisode {
                episode,
                steps,
                episode_return,
                eval_length,
            });
        }
        Some((convergence.outcome(total_steps), learner.q))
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

/// A grid-world agent in training: its Q-table and generators. [`GridTraining::run`] drives it
/// episode by episode; benchmarks drive it directly.
#[derive(Debug, Clone)]
pub struct GridLearner<'t, 'a> {
    training: &'t GridTraining<'a>,
    q: QTable<N_ACTIONS>,
    explore: SrlRng,
    supervise: SrlRng,
}

impl GridLearner<'_, '_> {
    /// The Q-table learned so far.
    pub fn q(&self) -> &QTable<N_ACTIONS> {
        &self.q
    }

    /// One training episode from S; returns (steps, return).
    pub fn episode(&mut self) -> (u32, f64) {
        let t = self.training;
        self.episode_of(t, None)
    }

    /// One training episode under the rules of `t` (the training, or it with advice withdrawn);
    /// marks `cache` dirty when an update changes the greedy action of a state on its path.
    fn episode_of(
        &mut self,
        t: &GridTraining<'_>,
        mut cache: Option<&mut EvaluationCache>,
    ) -> (u32, f64) {
        let AgentParams {
            alpha,
            gamma,
            epsilon,
            ..
        } = t.agent;
        let f = t.supervisor_fraction;
        let (explore, coin) = (Chance::new(epsilon), Chance::new(f));
        let world = t.world;
        let q = &mut self.q;
        let mut state = world.start();
        let mut steps = 0u32;
        let mut episode_return = 0.0;
        loop {
            // Override advice: at a waypoint the advised action with probability f.
            let action = match t.advised(state) {
                Some(advice) if follows_advice(f, coin, &mut self.supervise) => advice,
                _ => q.epsilon_greedy(state, explore, &mut self.explore),
            };
            let (next, reward, terminal) = world.step(state, action);
            let target = if terminal {
                reward
            } else {
                // Advice-consistent bootstrap: V(s′) = f·Q(s′, advice) + (1 − f)·max Q(s′).
                let value = match t.advised(next) {
                    Some(advice) if t.bootstrap == Bootstrap::AdviceConsistent => {
                        f * q.get(next, advice) + (1.0 - f) * q.max(next)
                    }
                    _ => q.max(next),
                };
                reward + gamma * value
            };
            match cache.as_deref_mut() {
                Some(c) if !c.dirty && c.on_path(state) => {
                    let before = q.greedy_first(state);
                    q.update(state, action, target, alpha);
                    c.dirty = q.greedy_first(state) != before;
                }
                _ => q.update(state, action, target, alpha),
            }
            steps += 1;
            episode_return += reward;
            state = next;
            if terminal || steps >= t.max_steps {
                return (steps, episode_return);
            }
        }
    }
}
