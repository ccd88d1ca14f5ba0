//! The cart-pole with the LQ supervisor (docs/method.md §3, §4).
//!
//! Training is ε-greedy Q-learning over the boxes; on an exploration step near upright the LQ's
//! nearest action is taken with probability f. Every `eval_every` episodes the greedy policy
//! (no exploration, no supervisor) is evaluated from fixed starts; the evaluation scores give
//! the endpoints (first success, sustained competence, mean score). At the end of the budget the
//! greedy policy faces the final battery.

use std::sync::atomic::{AtomicBool, Ordering};

use rand::RngExt;

use crate::agent::policy::{AdviceMode, Fraction, OneLane, choose};
use crate::agent::rule::{NextState, QLearning, Rule, target, update};
use crate::agent::{AgentParams, Chance, QTable};
use crate::control::battery::{Battery, battery, evenly_spaced};
use crate::control::{LqController, run_recovery, simulate};
use crate::env::boxes::{Boxes, UPRIGHT_LIMIT_DEG};
use crate::env::cartpole::{CartPoleParams, CartPoleState, forces, wrap_angle};
use crate::lanes::Scalar;
use crate::lanes::rng::Xoshiro;
use crate::seed::{RunSeeds, SrlRng, Stream, xoshiro_state};

/// The two cart-pole tasks of docs/method.md §3.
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

    /// Default evaluation period in episodes (docs/method.md §4).
    pub fn default_eval_every(self) -> u32 {
        match self {
            CartPoleTask::SwingUp => 100,
            CartPoleTask::Balance => 20,
        }
    }
}

/// Consecutive steps in U an evaluation start must reach for the swing-up to count as solved.
pub const SWINGUP_SUCCESS_RUN: u32 = 500;
/// Half width of the balance task's random start angle (degrees).
pub const BALANCE_START_DEG: f64 = 5.0;
/// Half width of the swing-up evaluation's start offsets from hanging (degrees).
pub const SWINGUP_EVAL_START_DEG: f64 = 1.0;
/// Reward per step off the upright region in the swing-up.
pub const SWINGUP_STEP_REWARD: f64 = -1.0;
/// Reward (and termination) for leaving the track in the swing-up.
pub const OFF_TRACK_REWARD: f64 = -100.0;
/// Reward (and termination) for failing in the balance task.
pub const BALANCE_FAIL_REWARD: f64 = -1.0;
/// An evaluation succeeds when at least this fraction of its starts succeed.
pub const SUCCESS_SCORE: f64 = 0.5;
/// Sustained competence: at least this many successful evaluations …
pub const CONV_SUCCESSES: usize = 8;
/// … among this many consecutive ones.
pub const CONV_WINDOW: usize = 10;
/// Steps in U over which the LQ command at entry is examined (docs/method.md §3, Fig. 9).
pub const ENTRY_STEPS: usize = 10;

/// Everything that defines a cart-pole training run except its seeds.
#[derive(Debug, Clone)]
pub struct CartPoleTraining<'a, R = QLearning> {
    /// Physics.
    pub params: CartPoleParams,
    /// The discretisation.
    pub boxes: &'a Boxes,
    /// Which task.
    pub task: CartPoleTask,
    /// Learning hyperparameters.
    pub agent: AgentParams,
    /// The learning rule.
    pub rule: R,
    /// The LQ supervisor (explore mode); `None` for plain Q-learning.
    pub supervisor: Option<LqController>,
    /// Supervisor fraction f ∈ [0, 1].
    pub supervisor_fraction: f64,
    /// The LQ controller of the hybrid entry test (whatever the supervisor).
    pub lq: LqController,
    /// Training budget in episodes.
    pub episodes: u32,
    /// Episode length limit.
    pub max_steps: u32,
    /// Run the greedy evaluation every this many episodes.
    pub eval_every: u32,
    /// Fixed starts of each evaluation.
    pub eval_starts: u32,
    /// Advice is given in the first this many episodes only; `None` = throughout.
    pub advice_episodes: Option<u32>,
    /// Balance task: half width of the uniform θ̇ at the start of a training episode (rad/s);
    /// 0 = start at rest.
    pub start_theta_dot: f64,
}

/// What one episode (training or greedy) did.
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
    #[inline(always)]
    pub(crate) fn record(&mut self, run: &mut u32, upright: bool, reward: f64) {
        self.steps += 1;
        self.episode_return += reward;
        *run = if upright { *run + 1 } else { 0 };
        self.steps_upright += u32::from(upright);
        self.longest_upright = self.longest_upright.max(*run);
    }
}

/// One greedy evaluation from the fixed starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Evaluation {
    /// Starts that succeeded.
    pub successes: u32,
    /// Starts tried.
    pub starts: u32,
}

impl Evaluation {
    /// The fraction of starts that succeeded.
    pub fn score(&self) -> f64 {
        f64::from(self.successes) / f64::from(self.starts.max(1))
    }

    /// Whether the score is at least ½ (exactly, in integers).
    pub fn succeeded(&self) -> bool {
        2 * self.successes >= self.starts
    }
}

/// One cart-pole transition as the learner sees it (and an agent outside srl, through the
/// Python package's environments).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// The state after the step.
    pub next: CartPoleState,
    /// The box of `next`.
    pub box_index: usize,
    /// Whether `next` is in the upright region U.
    pub upright: bool,
    /// The step's reward.
    pub reward: f64,
    /// Whether the episode ends (off the track; in `balance`, the pole fell).
    pub terminal: bool,
}

/// A training episode, with the evaluation that followed it when one was due.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleEpisode {
    /// Episode number, from 1.
    pub episode: u32,
    /// The training episode (the behaviour policy: exploration and advice included).
    pub training: CartPoleEpisodeStats,
    /// The greedy evaluation after it, every `eval_every` episodes.
    pub evaluation: Option<Evaluation>,
}

/// Per-run metrics of a cart-pole training (docs/method.md §4); `None` = censored.
#[derive(Debug, Clone, PartialEq)]
pub struct CartPoleOutcome {
    /// Sustained competence: the episode of the first evaluation e such that at least 8 of the
    /// evaluations e … e + 9 succeed.
    pub e_conv: Option<u32>,
    /// The episode of the first successful evaluation (score ≥ ½).
    pub e_find: Option<u32>,
    /// Mean evaluation score over the budget.
    pub auc: f64,
    /// The last evaluation's score.
    pub final_score: f64,
    /// Training steps over all episodes.
    pub total_steps: u64,
    /// The final greedy policy's battery.
    pub battery: Battery,
    /// Hybrid run from hanging (learned policy outside U, LQ inside): the LQ's largest |command|
    /// over its first 10 steps in U; `None` when the pole never reaches U.
    pub entry_lq_command: Option<f64>,
    /// θ (degrees) and x (m) after the 75°/s impulse, state by state until the end or a failure.
    pub impulse_trace: Vec<(f32, f32)>,
}

/// Follows the evaluation scores of a run and gives its endpoints.
#[derive(Debug, Clone, Default)]
pub(crate) struct Scores {
    good: Vec<bool>,
    successes: u64,
    trials: u64,
}

impl Scores {
    pub(crate) fn record(&mut self, e: Evaluation) {
        self.good.push(e.succeeded());
        self.successes += u64::from(e.successes);
        self.trials += u64::from(e.starts);
    }

    /// Index of the first successful evaluation.
    fn first(&self) -> Option<usize> {
        self.good.iter().position(|&g| g)
    }

    /// Index of the first evaluation that starts a window of 10 with at least 8 successes.
    fn sustained(&self) -> Option<usize> {
        if self.good.len() < CONV_WINDOW {
            return None;
        }
        let mut count = self.good[..CONV_WINDOW].iter().filter(|&&g| g).count();
        for start in 0..=self.good.len() - CONV_WINDOW {
            if start > 0 {
                count = count + usize::from(self.good[start + CONV_WINDOW - 1])
                    - usize::from(self.good[start - 1]);
            }
            if count >= CONV_SUCCESSES {
                return Some(start);
            }
        }
        None
    }

    fn mean(&self) -> f64 {
        self.successes as f64 / self.trials.max(1) as f64
    }
}

impl<'a, R: Rule> CartPoleTraining<'a, R> {
    /// Whether the supervisor advises in training episode `episode` (from 1).
    pub(crate) fn advising_in(&self, episode: u32) -> bool {
        self.advice_episodes.is_none_or(|k| episode <= k)
    }

    /// The greedy evaluation's fixed starts (docs/method.md §4): the same for every run.
    pub fn evaluation_starts(&self) -> Vec<CartPoleState> {
        let n = self.eval_starts as usize;
        match self.task {
            CartPoleTask::SwingUp => evenly_spaced(n, SWINGUP_EVAL_START_DEG.to_radians())
                .into_iter()
                .map(|d| CartPoleState::new(0.0, 0.0, std::f64::consts::PI + d, 0.0))
                .collect(),
            CartPoleTask::Balance => evenly_spaced(n, BALANCE_START_DEG.to_radians())
                .into_iter()
                .map(|t| CartPoleState::new(0.0, 0.0, t, 0.0))
                .collect(),
        }
    }

    /// The number of evaluations in the budget.
    pub fn evaluations(&self) -> u32 {
        self.episodes / self.eval_every.max(1)
    }

    /// The horizon of sustained competence: the episode of the last evaluation that can start a
    /// window of 10 (budget − 9·eval_every), where `e_conv` is censored.
    pub fn conv_horizon(&self) -> u32 {
        let evals = self.evaluations();
        let windows = evals.saturating_sub(CONV_WINDOW as u32 - 1).max(1);
        windows * self.eval_every
    }

    /// The start of a training episode: hanging (swing-up), or θ uniform in ±5° drawn from
    /// `rng` (balance).
    pub fn training_start(&self, rng: &mut impl rand::Rng) -> CartPoleState {
        match self.task {
            CartPoleTask::SwingUp => CartPoleState::hanging(),
            CartPoleTask::Balance => {
                let u: f64 = rng.random();
                let theta = (2.0 * u - 1.0) * BALANCE_START_DEG.to_radians();
                let theta_dot = if self.start_theta_dot > 0.0 {
                    let v: f64 = rng.random();
                    (2.0 * v - 1.0) * self.start_theta_dot
                } else {
                    0.0
                };
                CartPoleState::new(0.0, 0.0, theta, theta_dot)
            }
        }
    }

    /// Applies action `action` (0: −F, 1: 0, 2: +F) in `state`.
    #[inline(always)]
    pub fn transition(&self, state: &CartPoleState, action: usize) -> Transition {
        let next = self.params.step(state, self.force(action));
        self.arrive(next, self.boxes.index(&next))
    }

    /// The force of action `action`: (a − 1)·F is exactly `forces(F)[a]`, without the table.
    #[inline(always)]
    pub(crate) fn force(&self, action: usize) -> f64 {
        (action as f64 - 1.0) * self.params.force_magnitude
    }

    /// The transition into `next`, whose box is `box_index`.
    #[inline(always)]
    pub(crate) fn arrive(&self, next: CartPoleState, box_index: usize) -> Transition {
        // The balancing boxes are exactly the upright region U and come first.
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
    #[inline(always)]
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

    pub(crate) fn start_succeeded(&self, eval: &CartPoleEpisodeStats) -> bool {
        match self.task {
            CartPoleTask::SwingUp => eval.longest_upright >= SWINGUP_SUCCESS_RUN,
            CartPoleTask::Balance => !eval.failed && eval.steps >= self.max_steps,
        }
    }

    /// The LQ supervisor's advice in `state` (the same rule the training follows): the LQ's
    /// nearest action in the balancing boxes, `None` outside them.
    pub fn lq_advice(&self, state: &CartPoleState) -> Option<usize> {
        let lq = self.supervisor.as_ref().unwrap_or(&self.lq);
        (self.boxes.index(state) < self.boxes.n_balance_states())
            .then(|| lq.nearest_action(lq.command(state)))
    }

    /// A learner for this training: a fresh Q-table and the run's generators.
    pub fn learner(&self, seeds: &RunSeeds) -> CartPoleLearner<'_, 'a, R> {
        let stream = |s| Xoshiro::from_states(|_| xoshiro_state(seeds.rng_seed(s)));
        CartPoleLearner {
            training: self,
            q: QTable::new(self.boxes.n_states(), self.agent.q_init),
            environment: seeds.rng(Stream::Environment),
            explore: stream(Stream::Exploration),
            supervise: stream(Stream::Supervisor),
            advising: true,
            epsilon: Chance::new(self.agent.epsilon).threshold(),
            fraction: Fraction::new(|_| self.supervisor_fraction),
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
        let starts = self.evaluation_starts();
        let mut scores = Scores::default();
        let mut total_steps = 0u64;
        let mut final_score = f64::NAN;
        for episode in 1..=self.episodes {
            if abandon.load(Ordering::Relaxed) {
                return None;
            }
            learner.advising = self.advising_in(episode);
            let stats = learner.episode();
            total_steps += u64::from(stats.steps);
            let evaluation = (episode % self.eval_every == 0).then(|| {
                let e = self.evaluate(&learner.q, &starts);
                scores.record(e);
                final_score = e.score();
                e
            });
            on_episode(&CartPoleEpisode {
                episode,
                training: stats,
                evaluation,
            });
        }
        let q = learner.q;
        Some((self.finish(&q, &scores, total_steps, final_score), q))
    }

    /// The endpoints of a finished training, and the final battery of its greedy policy `q`.
    pub(crate) fn finish(
        &self,
        q: &QTable<3>,
        scores: &Scores,
        total_steps: u64,
        final_score: f64,
    ) -> CartPoleOutcome {
        let episode_of = |i: usize| (i as u32 + 1) * self.eval_every;
        let greedy = |s: &CartPoleState| self.greedy_force(q, s);
        let battery = battery(&self.params, greedy);
        let mut impulse_trace = Vec::with_capacity(501);
        run_recovery(&self.params, greedy, |_, s, _| {
            impulse_trace.push((wrap_angle(s.theta).to_degrees() as f32, s.x as f32));
        });
        let entry = entry_commands(&self.params, greedy, &self.lq, ENTRY_STEPS);
        CartPoleOutcome {
            e_conv: scores.sustained().map(episode_of),
            e_find: scores.first().map(episode_of),
            auc: scores.mean(),
            final_score,
            total_steps,
            battery,
            entry_lq_command: entry.map(|u| u.iter().fold(0.0, |m: f64, c| m.max(c.abs()))),
            impulse_trace,
        }
    }

    /// Trains and returns the metrics.
    pub fn run(
        &self,
        seeds: &RunSeeds,
        on_episode: impl FnMut(&CartPoleEpisode),
    ) -> CartPoleOutcome {
        self.run_with_table(seeds, on_episode).0
    }

    /// The greedy policy's force at `state` (lowest index on ties; Q alone).
    pub fn greedy_force(&self, q: &QTable<3>, state: &CartPoleState) -> f64 {
        forces(self.params.force_magnitude)[q.greedy_first(self.boxes.index(state))]
    }

    /// One greedy episode from `start`.
    pub fn greedy_episode(&self, q: &QTable<3>, start: CartPoleState) -> CartPoleEpisodeStats {
        let mut state = start;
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

    /// The greedy evaluation from `starts` (see [`Self::evaluation_starts`]).
    pub fn evaluate(&self, q: &QTable<3>, starts: &[CartPoleState]) -> Evaluation {
        let successes = starts
            .iter()
            .filter(|&&s| self.start_succeeded(&self.greedy_episode(q, s)))
            .count() as u32;
        Evaluation {
            successes,
            starts: starts.len() as u32,
        }
    }
}

/// The hybrid run from hanging: `policy` outside U, the LQ's unclamped command inside. Returns
/// the LQ's commands over its first `n` steps in U, or `None` when the pole never gets there
/// within 1 000 steps (paper Fig. 9: the command a linear design asks for at entry).
pub fn entry_commands(
    params: &CartPoleParams,
    policy: impl Fn(&CartPoleState) -> f64,
    lq: &LqController,
    n: usize,
) -> Option<Vec<f64>> {
    let limit = UPRIGHT_LIMIT_DEG.to_radians();
    let mut commands = Vec::with_capacity(n);
    simulate(params, CartPoleState::hanging(), 1_000, |_, s| {
        if params.off_track(s) || commands.len() >= n {
            return None;
        }
        if wrap_angle(s.theta).abs() <= limit {
            let u = lq.command(s);
            commands.push(u);
            Some(u)
        } else {
            Some(policy(s))
        }
    });
    (!commands.is_empty()).then_some(commands)
}

/// A cart-pole agent in training: its Q-table and generators.
#[derive(Debug, Clone)]
pub struct CartPoleLearner<'t, 'a, R = QLearning> {
    training: &'t CartPoleTraining<'a, R>,
    q: QTable<3>,
    environment: SrlRng,
    explore: Xoshiro<u64>,
    supervise: Xoshiro<u64>,
    /// Whether the supervisor still advises (advice may be withdrawn after some episodes).
    advising: bool,
    /// The exploration test's threshold (ε).
    epsilon: u64,
    /// The advice coin (f).
    fraction: Fraction<Scalar>,
}

impl<'t, 'a, R: Rule> CartPoleLearner<'t, 'a, R> {
    /// The training this learner follows.
    #[inline(always)]
    pub(crate) fn training(&self) -> &'t CartPoleTraining<'a, R> {
        self.training
    }

    /// The Q-table learned so far.
    pub fn q(&self) -> &QTable<3> {
        &self.q
    }

    /// Whether the supervisor still advises; set before each episode.
    pub(crate) fn set_advising(&mut self, advising: bool) {
        self.advising = advising;
    }

    /// Whether the LQ's advice is offered in box `s` (explore mode: on an exploration step).
    #[inline(always)]
    pub(crate) fn advised_in(&self, s: usize) -> bool {
        let t = self.training;
        t.supervisor.is_some() && self.advising && s < t.boxes.n_balance_states()
    }

    /// The supervisor's action in `state` (the LQ's nearest action).
    #[inline(always)]
    pub(crate) fn supervisor_action(&self, state: &CartPoleState) -> usize {
        let lq = self.training.supervisor.as_ref().expect("a supervised run");
        lq.nearest_action(lq.command(state))
    }

    /// The Q-table learned so far, to write.
    #[inline(always)]
    pub(crate) fn q_mut(&mut self) -> &mut QTable<3> {
        &mut self.q
    }

    /// The start of the next training episode (draws from the environment stream).
    #[inline(always)]
    pub(crate) fn start(&mut self) -> CartPoleState {
        self.training.training_start(&mut self.environment)
    }

    /// The behaviour policy's action in `state` (box `s`): ε-greedy, and on an exploration step
    /// near upright the LQ's nearest action with probability f (explore-mode advice), else a
    /// uniformly random action.
    #[inline(always)]
    pub(crate) fn choose(&mut self, state: &CartPoleState, s: usize) -> usize {
        let t = self.training;
        let advised = self.advised_in(s);
        let choice = choose::<Scalar, 3>(
            self.q.row(s),
            true,
            advised,
            AdviceMode::Explore,
            OneLane::Selects,
            &self.fraction,
            self.epsilon,
            &mut self.explore,
            &mut self.supervise,
        );
        match &t.supervisor {
            // The LQ's command is computed only where its advice is taken.
            Some(lq) if choice.follow => lq.nearest_action(lq.command(state)),
            _ => choice.action as usize,
        }
    }

    /// The rule's update for taking `action` in box `s` with the outcome `step`.
    #[inline(always)]
    pub(crate) fn learn(&mut self, s: usize, action: usize, step: &Transition) {
        let t = self.training;
        let AgentParams { alpha, gamma, .. } = t.agent;
        let next = self.q.row(step.box_index);
        let value = t.rule.value::<Scalar, 3>(next, &NextState::unadvised());
        let new = update(
            self.q.get(s, action),
            alpha,
            target(step.reward, gamma, value, step.terminal),
        );
        self.q.set(s, action, new);
    }

    /// Gives up the learned table.
    pub(crate) fn into_q(self) -> QTable<3> {
        self.q
    }

    /// One training episode from the task's start state.
    pub fn episode(&mut self) -> CartPoleEpisodeStats {
        let t = self.training;
        let mut state = self.start();
        let mut s = t.boxes.index(&state);
        let mut stats = CartPoleEpisodeStats::default();
        let mut run = 0u32;
        while stats.steps < t.max_steps {
            let action = self.choose(&state, s);
            let step = t.transition(&state, action);
            self.learn(s, action, &step);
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

#[cfg(test)]
mod tests {
    use super::*;

    fn scores(good: &[bool]) -> Scores {
        let mut s = Scores::default();
        for &g in good {
            s.record(Evaluation {
                successes: u32::from(g),
                starts: 1,
            });
        }
        s
    }

    #[test]
    fn sustained_competence_is_8_of_10_consecutive_evaluations() {
        let mut good = vec![false, true, false];
        good.extend([true, true, true, false, true, true, true, true, true, false]);
        // From index 0 the ten hold 7 successes, from index 1 (T F T T T F T T T T) 8.
        assert_eq!(scores(&good).sustained(), Some(1));
        assert_eq!(scores(&good).first(), Some(1));
        assert_eq!(
            scores(&[true; 9]).sustained(),
            None,
            "fewer than 10 evaluations"
        );
        let mut seven = vec![true; 7];
        seven.extend([false; 3]);
        assert_eq!(scores(&seven).sustained(), None);
    }

    #[test]
    fn half_the_starts_is_a_success_exactly() {
        assert!(
            Evaluation {
                successes: 5,
                starts: 10
            }
            .succeeded()
        );
        assert!(
            !Evaluation {
                successes: 4,
                starts: 9
            }
            .succeeded()
        );
    }
}
