//! One training run, read top to bottom: the grid world with waypoints and the cart-pole with
//! the LQ supervisor (SPEC §2 and §4).
//!
//! A run owns its generators (derived in [`crate::seed`]), calls `on_episode` after every
//! training episode (for learning curves or printing) and returns its per-run metrics. Nothing
//! here allocates per step or does I/O.

use crate::agent::{AgentParams, Chance, QTable};
use crate::control::{LqController, Recovery, run_recovery};
use crate::env::boxes::Boxes;
use crate::env::cartpole::{CartPoleParams, CartPoleState, forces};
use crate::env::gridworld::{GridWorld, N_ACTIONS};
use crate::seed::{RunSeeds, SrlRng, Stream};
use crate::supervisor::{NO_ADVICE, follows_advice};
use rand::RngExt;
use std::sync::atomic::{AtomicBool, Ordering};

/// Tracks "first evaluation from which every later one succeeds" and "first success".
#[derive(Debug, Clone, Copy, Default)]
struct ConvergenceTracker {
    first_success: Option<u32>,
    streak_start: Option<u32>,
}

impl ConvergenceTracker {
    fn record(&mut self, episode: u32, success: bool) {
        if success {
            self.first_success.get_or_insert(episode);
            self.streak_start.get_or_insert(episode);
        } else {
            self.streak_start = None;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Grid world
// ---------------------------------------------------------------------------------------------

/// How the value of an advised next state is bootstrapped in override mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Bootstrap {
    /// V(s′) = f·Q(s′, advice) + (1 − f)·max Q(s′) at advised s′ (SPEC §2, the default).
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

/// Per-run metrics of a grid-world training (SPEC §4); `None` = censored at the budget.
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
        mut on_episode: impl FnMut(&GridEpisode),
    ) -> Option<GridOutcome> {
        let mut learner = self.learner(seeds);
        let mut convergence = ConvergenceTracker::default();
        let mut total_steps = 0u64;
        for episode in 1..=self.episodes {
            if abandon.load(Ordering::Relaxed) {
                return None;
            }
            let (steps, episode_return) = learner.episode();
            total_steps += u64::from(steps);
            let eval_length = self.evaluate(&learner.q);
            convergence.record(episode, eval_length == Some(self.world.optimal_length()));
            on_episode(&GridEpisode {
                episode,
                steps,
                episode_return,
                eval_length,
            });
        }
        Some(GridOutcome {
            e_find: convergence.first_success,
            e_conv: convergence.streak_start,
            total_steps,
        })
    }

    /// The evaluation policy from S: greedy on Q (lowest index on ties), advice taken at advised
    /// states when f > 0. Returns the path length if G is reached within `eval_max_steps`.
    pub fn evaluate(&self, q: &QTable<N_ACTIONS>) -> Option<u32> {
        let mut state = self.world.start();
        for step in 1..=self.eval_max_steps {
            let action = self.advised(state).unwrap_or_else(|| q.greedy_first(state));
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
            q.update(state, action, target, alpha);
            steps += 1;
            episode_return += reward;
            state = next;
            if terminal || steps >= t.max_steps {
                return (steps, episode_return);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Cart-pole
// ---------------------------------------------------------------------------------------------

/// The two cart-pole tasks of SPEC §3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CartPoleTask {
    /// Start hanging, swing up and balance; ≤ 1000 steps.
    SwingUp,
    /// Start within ±5° of upright and stay within 15°; ≤ 10 000 steps.
    Balance,
}

impl CartPoleTask {
    /// Default episode length.
    pub fn default_max_steps(self) -> u32 {
        match self {
            CartPoleTask::SwingUp => 1_000,
            CartPoleTask::Balance => 10_000,
        }
    }
}

/// Consecutive steps in U an evaluation must reach for the swing-up to count as solved.
pub const SWINGUP_SUCCESS_RUN: u32 = 500;
/// Half width of the balance task's random start angle (degrees).
pub const BALANCE_START_DEG: f64 = 5.0;
/// Reward per step off the upright region in the swing-up.
pub const SWINGUP_STEP_REWARD: f64 = -1.0;
/// Reward (and termination) for leaving the track in the swing-up.
pub const OFF_TRACK_REWARD: f64 = -100.0;
/// Reward (and termination) for failing in the balance task.
pub const BALANCE_FAIL_REWARD: f64 = -1.0;

/// Everything that defines a cart-pole training run except its seeds.
#[derive(Debug, Clone)]
pub struct CartPoleTraining<'a> {
    /// Physics.
    pub params: CartPoleParams,
    /// The discretisation.
    pub boxes: &'a Boxes,
    /// Which task.
    pub task: CartPoleTask,
    /// Learning hyperparameters.
    pub agent: AgentParams,
    /// The LQ supervisor (explore mode); `None` for plain Q-learning.
    pub supervisor: Option<LqController>,
    /// Supervisor fraction f ∈ [0, 1].
    pub supervisor_fraction: f64,
    /// Training budget in episodes.
    pub episodes: u32,
    /// Episode length limit.
    pub max_steps: u32,
    /// Run the greedy policy every this many episodes.
    pub eval_every: u32,
}

/// What one episode (training or evaluation) did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CartPoleEpisodeStats {
    /// Steps taken.
    pub steps: u32,
    /// Sum of rewards.
    pub episode_return: f64,
    /// Steps whose resulting state is in U (|θ| ≤ 15°) (Fig. 6).
    pub steps_upright: u32,
    /// Longest run of consecutive steps in U (Fig. 7).
    pub longest_upright: u32,
    /// Whether the episode ended in a failure (off the track, or the pole fell in `balance`).
    pub failed: bool,
}

impl CartPoleEpisodeStats {
    /// Counts one step into the state `upright` or not, with `reward`; `run` is the current run
    /// of consecutive upright steps.
    #[inline]
    fn record(&mut self, run: &mut u32, upright: bool, reward: f64) {
        self.steps += 1;
        self.episode_return += reward;
        *run = if upright { *run + 1 } else { 0 };
        self.steps_upright += u32::from(upright);
        self.longest_upright = self.longest_upright.max(*run);
    }
}

/// One cart-pole transition as the learner sees it.
#[derive(Debug, Clone, Copy)]
struct Transition {
    next: CartPoleState,
    /// The box of `next`.
    box_index: usize,
    upright: bool,
    reward: f64,
    terminal: bool,
}

/// A training episode, with the evaluation that followed it when one was due.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleEpisode {
    /// Episode number, from 1.
    pub episode: u32,
    /// The training episode.
    pub training: CartPoleEpisodeStats,
    /// The greedy evaluation after it, every `eval_every` episodes.
    pub evaluation: Option<CartPoleEpisodeStats>,
}

/// Per-run metrics of a cart-pole training; `None` = censored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleOutcome {
    /// Episode of the first evaluation from which every later one succeeds.
    pub e_conv: Option<u32>,
    /// Episode of the first successful evaluation.
    pub e_find: Option<u32>,
    /// Training steps over all episodes.
    pub total_steps: u64,
    /// The trained greedy policy's perturbation recovery.
    pub recovery: Recovery,
    /// The last evaluation (or a final one when no evaluation was due).
    pub final_evaluation: CartPoleEpisodeStats,
}

impl<'a> CartPoleTraining<'a> {
    fn start_state(&self, rng: &mut impl rand::Rng) -> CartPoleState {
        match self.task {
            CartPoleTask::SwingUp => CartPoleState::hanging(),
            CartPoleTask::Balance => {
                let u: f64 = rng.random();
                let theta = (2.0 * u - 1.0) * BALANCE_START_DEG.to_radians();
                CartPoleState::new(0.0, 0.0, theta, 0.0)
            }
        }
    }

    /// Applies action `action` in `state`.
    #[inline]
    fn transition(&self, state: &CartPoleState, action: usize) -> Transition {
        // Action 0, 1, 2 is −F, 0, +F: (a − 1)·F is exactly `forces(F)[a]`, without the table.
        let force = (action as f64 - 1.0) * self.params.force_magnitude;
        let next = self.params.step(state, force);
        // The balancing boxes are exactly the upright region U and come first.
        let box_index = self.boxes.index(&next);
        let upright = box_index < self.boxes.n_balance_states();
        let (reward, terminal) = self.outcome(&next, upright);
        Transition {
            next,
            box_index,
            upright,
            reward,
            terminal,
        }
    }

    /// Reward and termination of the transition into `next`.
    #[inline]
    fn outcome(&self, next: &CartPoleState, upright: bool) -> (f64, bool) {
        let off_track = self.params.off_track(next);
        match self.task {
            CartPoleTask::SwingUp if off_track => (OFF_TRACK_REWARD, true),
            CartPoleTask::SwingUp if upright => (0.0, false),
            CartPoleTask::SwingUp => (SWINGUP_STEP_REWARD, false),
            CartPoleTask::Balance if off_track || !upright => (BALANCE_FAIL_REWARD, true),
            CartPoleTask::Balance => (0.0, false),
        }
    }

    fn success(&self, eval: &CartPoleEpisodeStats) -> bool {
        match self.task {
            CartPoleTask::SwingUp => eval.longest_upright >= SWINGUP_SUCCESS_RUN,
            CartPoleTask::Balance => !eval.failed && eval.steps >= self.max_steps,
        }
    }

    /// A learner for this training: a fresh Q-table and the run's generators.
    pub fn learner(&self, seeds: &RunSeeds) -> CartPoleLearner<'_, 'a> {
        CartPoleLearner {
            training: self,
            q: QTable::new(self.boxes.n_states(), self.agent.q_init),
            environment: seeds.rng(Stream::Environment),
            explore: seeds.rng(Stream::Exploration),
            supervise: seeds.rng(Stream::Supervisor),
        }
    }

    /// Trains and returns the metrics and the learned Q-table.
    pub fn run_with_table(
        &self,
        seeds: &RunSeeds,
        on_episode: impl FnMut(&CartPoleEpisode),
    ) -> (CartPoleOutcome, QTable<3>) {
        self.run_until(seeds, &AtomicBool::new(false), on_episode)
            .expect("never abandoned")
    }

    /// [`Self::run_with_table`], abandoned (`None`) at the next episode once `abandon` is set.
    pub fn run_until(
        &self,
        seeds: &RunSeeds,
        abandon: &AtomicBool,
        mut on_episode: impl FnMut(&CartPoleEpisode),
    ) -> Option<(CartPoleOutcome, QTable<3>)> {
        let mut learner = self.learner(seeds);
        let mut evaluation_rng = seeds.rng(Stream::Evaluation);
        let mut convergence = ConvergenceTracker::default();
        let mut total_steps = 0u64;
        let mut final_evaluation = None;
        for episode in 1..=self.episodes {
            if abandon.load(Ordering::Relaxed) {
                return None;
            }
            let stats = learner.episode();
            total_steps += u64::from(stats.steps);
            let evaluation = (self.eval_every > 0 && episode % self.eval_every == 0).then(|| {
                let eval = self.evaluate(&learner.q, &mut evaluation_rng);
                convergence.record(episode, self.success(&eval));
                eval
            });
            if evaluation.is_some() {
                final_evaluation = evaluation;
            }
            on_episode(&CartPoleEpisode {
                episode,
                training: stats,
                evaluation,
            });
        }
        let q = learner.q;
        let final_evaluation =
            final_evaluation.unwrap_or_else(|| self.evaluate(&q, &mut evaluation_rng));
        let recovery = self.recovery(&q, |_, _, _| {});
        let outcome = CartPoleOutcome {
            e_conv: convergence.streak_start,
            e_find: convergence.first_success,
            total_steps,
            recovery,
            final_evaluation,
        };
        Some((outcome, q))
    }

    /// Trains and returns the metrics.
    pub fn run(
        &self,
        seeds: &RunSeeds,
        on_episode: impl FnMut(&CartPoleEpisode),
    ) -> CartPoleOutcome {
        self.run_with_table(seeds, on_episode).0
    }

    /// One greedy episode (lowest index on ties; Q alone, no advice) from the task's start.
    pub fn evaluate(&self, q: &QTable<3>, rng: &mut impl rand::Rng) -> CartPoleEpisodeStats {
        let mut state = self.start_state(rng);
        let mut s = self.boxes.index(&state);
        let mut stats = CartPoleEpisodeStats::default();
        let mut run = 0u32;
        while stats.steps < self.max_steps {
            let step = self.transition(&state, q.greedy_first(s));
            stats.record(&mut run, step.upright, step.reward);
            state = step.next;
            s = step.box_index;
            if step.terminal {
                stats.failed = true;
                break;
            }
        }
        stats
    }

    /// The greedy policy's response to the 75°/s impulse; `on_step(k, state, force)` sees the
    /// trajectory.
    pub fn recovery(
        &self,
        q: &QTable<3>,
        on_step: impl FnMut(usize, &CartPoleState, f64),
    ) -> Recovery {
        let force = forces(self.params.force_magnitude);
        run_recovery(
            &self.params,
            |s| force[q.greedy_first(self.boxes.index(s))],
            on_step,
        )
    }
}

/// A cart-pole agent in training: its Q-table and generators.
#[derive(Debug, Clone)]
pub struct CartPoleLearner<'t, 'a> {
    training: &'t CartPoleTraining<'a>,
    q: QTable<3>,
    environment: SrlRng,
    explore: SrlRng,
    supervise: SrlRng,
}

impl CartPoleLearner<'_, '_> {
    /// The Q-table learned so far.
    pub fn q(&self) -> &QTable<3> {
        &self.q
    }

    /// One training episode from the task's start state.
    pub fn episode(&mut self) -> CartPoleEpisodeStats {
        let t = self.training;
        let AgentParams {
            alpha,
            gamma,
            epsilon,
            ..
        } = t.agent;
        let (explore, coin) = (Chance::new(epsilon), Chance::new(t.supervisor_fraction));
        let n_balance = t.boxes.n_balance_states();
        let q = &mut self.q;
        let mut state = t.start_state(&mut self.environment);
        let mut s = t.boxes.index(&state);
        let mut stats = CartPoleEpisodeStats::default();
        let mut run = 0u32;
        while stats.steps < t.max_steps {
            // Explore-mode advice: on an exploration step near upright, the LQ's nearest action
            // with probability f, else a uniformly random action.
            let action = if explore.sample(&mut self.explore) {
                match &t.supervisor {
                    Some(lq)
                        if s < n_balance
                            && follows_advice(t.supervisor_fraction, coin, &mut self.supervise) =>
                    {
                        lq.nearest_action(lq.command(&state))
                    }
                    _ => self.explore.random_range(0..3),
                }
            } else {
                q.greedy_random(s, &mut self.explore)
            };
            let step = t.transition(&state, action);
            let target = if step.terminal {
                step.reward
            } else {
                step.reward + gamma * q.max(step.box_index)
            };
            q.update(s, action, target, alpha);
            stats.record(&mut run, step.upright, step.reward);
            state = step.next;
            s = step.box_index;
            if step.terminal {
                stats.failed = true;
                break;
            }
        }
        stats
    }
}
