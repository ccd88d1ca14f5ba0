//! Several cart-pole trainings at once, their physics in vector lanes.
//!
//! Each of the [`LANES`] lanes carries one run: its learner, its generators and where it is in
//! its budget (a training episode, or one start of a greedy evaluation). A tick chooses every
//! lane's action with the run's own scalar code (the learner's ε-greedy choice with advice, or
//! the greedy rule), advances all states with [`CartPoleParams::advance`] and finds their boxes
//! with [`Boxes::index_of`] (the scalar step's own code, over lanes), then lets each lane learn
//! and keep its counts. A lane whose run ends takes the next run from the caller. Since every run draws only from its own generators and the lane arithmetic is the
//! scalar arithmetic bit for bit, each run's episodes and outcome are exactly those of
//! [`CartPoleTraining::run_until`] (tested in `tests/lanes.rs`), whatever lane it ran in and
//! whatever ran beside it.

use super::cartpole::{
    CartPoleEpisode, CartPoleEpisodeStats, CartPoleLearner, CartPoleOutcome, CartPoleTraining,
    Evaluation, Scores, Transition,
};
use crate::agent::policy::{AdviceMode, Fraction, OneLane, choose};
use crate::agent::rule::{NextState, QLearning, Rule, target, update};
use crate::agent::{Chance, QTable};
use crate::env::boxes::Boxes;
use crate::env::cartpole::{CartPoleParams, CartPoleState};
pub use crate::lanes::Isa;
use crate::lanes::rng::Xoshiro;
use crate::lanes::{Code, Floats, Kernel, Lanes, Real, Wide, dispatch, dispatch_code};
use crate::lanes::{Mask, Word};
use crate::seed::RunSeeds;
use crate::seed::{Stream, xoshiro_state};

/// How many runs step at once: eight `f64`, two AVX2 registers, so two independent chains hide
/// each other's latency (benches/README.md: 8 lanes took 19% less CPU than 4, and 16 lanes,
/// whose eight Q-tables and registers no longer fit, 85% more).
pub const LANES: usize = 8;

/// [`LANES`] cart-pole states as `[x, ẋ, θ, θ̇]`, component by component.
pub type LaneStates = [Floats<LANES>; 4];

/// The state of lane `i`.
#[inline(always)]
fn state_of(s: &LaneStates, i: usize) -> CartPoleState {
    CartPoleState::from_array(s.map(|c| c.0[i]))
}

/// Sets lane `i` to `state`.
#[inline(always)]
fn set_state(s: &mut LaneStates, i: usize, state: &CartPoleState) {
    for (c, v) in s.iter_mut().zip(state.to_array()) {
        c.0[i] = v;
    }
}

/// A run for the lanes: the caller's id for it, its training and its seeds.
pub type LaneRun<'t, 'a, R = QLearning> = (u64, &'t CartPoleTraining<'a, R>, RunSeeds);

/// What the lanes ask for and report while they run.
pub trait LaneControl<'t, 'a, R = QLearning> {
    /// The next run to start, or `None` to start no more. Every run of one call of
    /// [`run_lanes`] must have the same physics (`params`); the rest may differ (cells).
    fn next_run(&mut self) -> Option<LaneRun<'t, 'a, R>>;
    /// Whether the runs in flight are to be dropped (checked before every training episode).
    fn abandoned(&self) -> bool;
    /// Run `run` finished `episode` (and the evaluation after it, when one was due).
    fn episode(&mut self, run: u64, episode: &CartPoleEpisode);
    /// Run `run` finished its budget.
    fn finished(&mut self, run: u64, outcome: CartPoleOutcome, q: QTable<3>);
}

/// Trains the runs `control` hands out, [`LANES`] at a time, until it hands out no more, on
/// the fastest instruction set there is. Returns `false` when abandoned (the runs in flight
/// are dropped; finished ones were reported).
pub fn run_lanes<'t, 'a: 't, R: Rule>(control: &mut dyn LaneControl<'t, 'a, R>) -> bool {
    run_lanes_on(Isa::best(), control)
}

/// [`run_lanes`] on the instruction set `isa`.
///
/// # Panics
/// If this processor lacks `isa` (see [`Isa::available`]).
pub fn run_lanes_on<'t, 'a: 't, R: Rule>(
    isa: Isa,
    control: &mut dyn LaneControl<'t, 'a, R>,
) -> bool {
    // Not through `dispatch_code`: the portable kernels are compiled only where they are asked
    // for (tests, benches).
    dispatch(isa, Run(control))
}

/// [`run_lanes_on`] with the lane code `code` (the portable lanes for tests and benches).
///
/// # Panics
/// As [`run_lanes_on`].
pub fn run_lanes_code<'t, 'a: 't, R: Rule>(
    isa: Isa,
    code: Code,
    control: &mut dyn LaneControl<'t, 'a, R>,
) -> bool {
    dispatch_code(isa, code, Run(control))
}

/// The lanes as a kernel, for the dispatch.
struct Run<'c, 't, 'a, R>(&'c mut dyn LaneControl<'t, 'a, R>);

impl<'t, 'a: 't, R: Rule> Kernel for Run<'_, 't, 'a, R> {
    type Output = bool;
    #[inline(always)]
    fn run<L: Lanes>(self) -> bool {
        Group::<L, R>::default().run(self.0)
    }
}

/// Where a lane's run stands.
#[derive(Debug, Clone, Copy)]
enum Phase {
    /// In a training episode.
    Training,
    /// Greedy evaluation after the training episode `training`, at start `start`.
    Evaluating {
        start: usize,
        successes: u32,
        training: CartPoleEpisodeStats,
    },
}

/// One lane's run.
struct Lane<'t, 'a, R> {
    run: u64,
    learner: CartPoleLearner<'t, 'a, R>,
    starts: Vec<CartPoleState>,
    scores: Scores,
    total_steps: u64,
    final_score: f64,
    episode: u32,
    phase: Phase,
    /// The box of the lane's current state.
    s: usize,
    stats: CartPoleEpisodeStats,
    upright_run: u32,
    action: usize,
}

/// The generators and parameters of four lanes, as lane vectors: what the policy and the
/// rule draw and compute from, four lanes at a time.
struct Half<L: Lanes> {
    explore: Xoshiro<L::U>,
    supervise: Xoshiro<L::U>,
    fraction: Fraction<L>,
    /// The threshold of ε ([`Chance::threshold`]).
    epsilon: L::U,
    alpha: L::F,
    gamma: L::F,
}

impl<L: Lanes> Half<L> {
    fn new() -> Self {
        Half {
            explore: Xoshiro::from_states(|_| [0; 4]),
            supervise: Xoshiro::from_states(|_| [0; 4]),
            fraction: Fraction::new(|_| 0.0),
            epsilon: L::U::splat(0),
            alpha: L::F::splat(0.0),
            gamma: L::F::splat(0.0),
        }
    }

    /// Lane `j` set to the run of `training` with `seeds`.
    fn set<R>(&mut self, j: usize, training: &CartPoleTraining<'_, R>, seeds: &RunSeeds) {
        let state = |s| xoshiro_state(seeds.rng_seed(s));
        self.explore.set_lane(j, state(Stream::Exploration));
        self.supervise.set_lane(j, state(Stream::Supervisor));
        self.fraction.set_lane(j, training.supervisor_fraction);
        let epsilon = Chance::new(training.agent.epsilon).threshold();
        self.epsilon = self.epsilon.with_lane(j, epsilon);
        self.alpha = self.alpha.with_lane(j, training.agent.alpha);
        self.gamma = self.gamma.with_lane(j, training.agent.gamma);
    }
}

/// A row of three zeros, for the lanes without a run.
const IDLE_ROW: [f64; 3] = [0.0; 3];

/// The lanes and their states.
struct Group<'t, 'a, L: Lanes, R> {
    lanes: [Option<Lane<'t, 'a, R>>; LANES],
    /// The lanes' parameters and generators, `L::WIDTH` lanes to each (the first
    /// `LANES / L::WIDTH` are used).
    halves: [Half<L>; LANES],
    states: LaneStates,
    /// The physics and the rule every run shares (from the first run).
    params: Option<CartPoleParams>,
    rule: Option<R>,
    /// The boxes of every active lane when they all have the same, else `None` (each lane
    /// then finds its box on its own).
    shared_boxes: Option<&'t Boxes>,
}

impl<L: Lanes, R> Default for Group<'_, '_, L, R> {
    fn default() -> Self {
        const {
            assert!(
                LANES.is_multiple_of(L::WIDTH),
                "the lanes split into parts of L's width"
            )
        };
        Group {
            lanes: std::array::from_fn(|_| None),
            halves: std::array::from_fn(|_| Half::new()),
            states: [Floats::splat(0.0); 4],
            params: None,
            rule: None,
            shared_boxes: None,
        }
    }
}

/// The group was abandoned.
#[derive(Debug)]
struct Abandoned;

impl<'t, 'a: 't, L: Lanes, R: Rule> Group<'t, 'a, L, R> {
    #[inline(always)]
    fn run(mut self, control: &mut dyn LaneControl<'t, 'a, R>) -> bool {
        for i in 0..LANES {
            if self.fill(i, control).is_err() {
                return false;
            }
        }
        let mut force = [0.0; LANES];
        let mut boxes = [0usize; LANES];
        let mut steps: [Option<Transition>; LANES] = [None; LANES];
        while let Some(params) = self
            .params
            .filter(|_| self.lanes.iter().any(Option::is_some))
        {
            for h in 0..LANES / L::WIDTH {
                self.choose(h, &mut force);
            }
            self.states = params.advance::<Wide<LANES>>(self.states, Floats(force));
            match self.shared_boxes {
                Some(shared) => {
                    boxes = shared
                        .index_of::<Wide<LANES>>(self.states)
                        .0
                        .map(|b| b as usize)
                }
                None => {
                    for (i, lane) in self.lanes.iter().enumerate() {
                        if let Some(lane) = lane {
                            boxes[i] = lane
                                .learner
                                .training()
                                .boxes
                                .index(&state_of(&self.states, i));
                        }
                    }
                }
            }
            for (i, lane) in self.lanes.iter().enumerate() {
                steps[i] = lane.as_ref().map(|lane| {
                    lane.learner
                        .training()
                        .arrive(state_of(&self.states, i), boxes[i])
                });
            }
            for h in 0..LANES / L::WIDTH {
                self.learn(h, &steps);
            }
            for (i, step) in steps.iter().enumerate() {
                if let Some(step) = step
                    && self.advance(i, step, control).is_err()
                {
                    return false;
                }
            }
        }
        true
    }

    /// The actions of part `h` (lanes `h·w .. (h + 1)·w`, w the width of `L`) and their forces: the behaviour policy in
    /// the training lanes, the greedy policy (lowest index on ties) in the evaluating ones.
    #[inline(always)]
    fn choose(&mut self, h: usize, force: &mut [f64; LANES]) {
        let width = L::WIDTH;
        let lanes = &mut self.lanes[h * width..(h + 1) * width];
        let rows: [&[f64; 3]; 4] = std::array::from_fn(|j| match lanes.get(j) {
            Some(Some(lane)) => lane.learner.q().row(lane.s),
            _ => &IDLE_ROW,
        });
        let q = L::columns(&rows[..width]);
        let training = L::M::from_fn(
            |j| matches!(&lanes[j], Some(lane) if matches!(lane.phase, Phase::Training)),
        );
        let advised =
            L::M::from_fn(|j| matches!(&lanes[j], Some(lane) if lane.learner.advised_in(lane.s)));
        let half = &mut self.halves[h];
        let choice = choose::<L, 3>(
            &q,
            training,
            advised,
            AdviceMode::Explore,
            OneLane::Selects,
            &half.fraction,
            half.epsilon,
            &mut half.explore,
            &mut half.supervise,
        );
        let mut action = [0u64; 4];
        L::U::select(training, choice.action, choice.first).store(&mut action[..width]);
        let follow = choice.follow.bits();
        for (j, lane) in lanes.iter_mut().enumerate() {
            let i = h * width + j;
            force[i] = match lane {
                Some(lane) => {
                    lane.action = if follow >> j & 1 != 0 {
                        // The LQ's command is computed only where its advice is taken.
                        lane.learner.supervisor_action(&state_of(&self.states, i))
                    } else {
                        action[j] as usize
                    };
                    lane.learner.training().force(lane.action)
                }
                None => 0.0,
            };
        }
    }

    /// The rule's update in the training lanes of part `h`, each lane having taken its action
    /// in its box and made the transition `steps[i]`.
    #[inline(always)]
    fn learn(&mut self, h: usize, steps: &[Option<Transition>; LANES]) {
        let width = L::WIDTH;
        let lanes = &mut self.lanes[h * width..(h + 1) * width];
        let steps = &steps[h * width..(h + 1) * width];
        let training =
            |j: usize| matches!(&lanes[j], Some(lane) if matches!(lane.phase, Phase::Training));
        if !(0..width).any(training) {
            return;
        }
        let Some(rule) = self.rule else {
            return;
        };
        let next: [&[f64; 3]; 4] = std::array::from_fn(|j| match (lanes.get(j), steps.get(j)) {
            (Some(Some(lane)), Some(Some(step))) => lane.learner.q().row(step.box_index),
            _ => &IDLE_ROW,
        });
        let value = rule.value::<L, 3>(&L::columns(&next[..width]), &NextState::unadvised());
        let reward = L::F::from_fn(|j| steps[j].map_or(0.0, |s| s.reward));
        let terminal = L::M::from_fn(|j| steps[j].is_some_and(|s| s.terminal));
        let old = L::F::from_fn(|j| match &lanes[j] {
            Some(lane) => lane.learner.q().get(lane.s, lane.action),
            None => 0.0,
        });
        let half = &self.halves[h];
        let new = update(old, half.alpha, target(reward, half.gamma, value, terminal));
        let mut values = [0.0; 4];
        new.store(&mut values[..width]);
        for (j, lane) in lanes.iter_mut().enumerate() {
            if let Some(lane) = lane
                && matches!(lane.phase, Phase::Training)
            {
                let (s, a) = (lane.s, lane.action);
                lane.learner.q_mut().set(s, a, values[j]);
            }
        }
    }

    /// Puts the next run into lane `i`, or leaves it empty when there is none.
    fn fill(
        &mut self,
        i: usize,
        control: &mut dyn LaneControl<'t, 'a, R>,
    ) -> Result<(), Abandoned> {
        self.lanes[i] = None;
        // An idle lane keeps a harmless state (hanging at rest) so its arithmetic stays finite.
        set_state(&mut self.states, i, &CartPoleState::hanging());
        while let Some((run, training, seeds)) = control.next_run() {
            let params = *self.params.get_or_insert(training.params);
            assert!(
                params == training.params,
                "the runs in one set of lanes share their physics"
            );
            let rule = *self.rule.get_or_insert(training.rule);
            assert!(
                rule == training.rule,
                "the runs in one set of lanes follow one rule"
            );
            if training.max_steps == 0 {
                // Every episode is empty: nothing to put in a lane (a lane moves by steps).
                let never = std::sync::atomic::AtomicBool::new(false);
                let (outcome, q) = training
                    .run_until(&seeds, &never, |e| control.episode(run, e))
                    .expect("never abandoned");
                control.finished(run, outcome, q);
                continue;
            }
            self.halves[i / L::WIDTH].set(i % L::WIDTH, training, &seeds);
            self.lanes[i] = Some(Lane {
                run,
                learner: training.learner(&seeds),
                starts: training.evaluation_starts(),
                scores: Scores::default(),
                total_steps: 0,
                final_score: f64::NAN,
                episode: 0,
                phase: Phase::Training,
                s: 0,
                stats: CartPoleEpisodeStats::default(),
                upright_run: 0,
                action: 0,
            });
            if self.next_episode(i, control)? {
                break;
            }
        }
        self.share_boxes();
        Ok(())
    }

    /// Notes whether every active lane uses the same boxes (then one vector index serves all).
    fn share_boxes(&mut self) {
        let mut active = self
            .lanes
            .iter()
            .flatten()
            .map(|l| l.learner.training().boxes);
        let first = active.next();
        self.shared_boxes = first.filter(|&b| active.all(|o| std::ptr::eq(o, b)));
    }

    /// Lane `i` after its transition `step` (learned from, if it was a training step).
    #[inline(always)]
    fn advance(
        &mut self,
        i: usize,
        step: &Transition,
        control: &mut dyn LaneControl<'t, 'a, R>,
    ) -> Result<(), Abandoned> {
        let Some(lane) = &mut self.lanes[i] else {
            return Ok(());
        };
        let t = lane.learner.training();
        lane.stats
            .record(&mut lane.upright_run, step.upright, step.reward);
        lane.s = step.box_index;
        if step.terminal {
            lane.stats.failed = true;
        }
        if step.terminal || lane.stats.steps >= t.max_steps {
            self.end_episode(i, control)?;
        }
        Ok(())
    }

    /// Lane `i`'s episode (training, or one evaluation start) is over.
    fn end_episode(
        &mut self,
        i: usize,
        control: &mut dyn LaneControl<'t, 'a, R>,
    ) -> Result<(), Abandoned> {
        let lane = self.lanes[i].as_mut().expect("an active lane");
        let t = lane.learner.training();
        let stats = std::mem::take(&mut lane.stats);
        let (training, successes, next_start) = match lane.phase {
            Phase::Training => {
                lane.total_steps += u64::from(stats.steps);
                if !lane.episode.is_multiple_of(t.eval_every) {
                    return self.report(i, stats, None, control);
                }
                (stats, 0, 0)
            }
            Phase::Evaluating {
                start,
                successes,
                training,
            } => (
                training,
                successes + u32::from(t.start_succeeded(&stats)),
                start + 1,
            ),
        };
        let Some(&state) = lane.starts.get(next_start) else {
            let e = Evaluation {
                successes,
                starts: lane.starts.len() as u32,
            };
            lane.scores.record(e);
            lane.final_score = e.score();
            return self.report(i, training, Some(e), control);
        };
        lane.phase = Phase::Evaluating {
            start: next_start,
            successes,
            training,
        };
        lane.s = t.boxes.index(&state);
        lane.upright_run = 0;
        set_state(&mut self.states, i, &state);
        Ok(())
    }

    /// Reports lane `i`'s finished episode and starts its next one (or its next run).
    fn report(
        &mut self,
        i: usize,
        training: CartPoleEpisodeStats,
        evaluation: Option<Evaluation>,
        control: &mut dyn LaneControl<'t, 'a, R>,
    ) -> Result<(), Abandoned> {
        let lane = self.lanes[i].as_mut().expect("an active lane");
        lane.phase = Phase::Training;
        let episode = CartPoleEpisode {
            episode: lane.episode,
            training,
            evaluation,
        };
        control.episode(lane.run, &episode);
        if !self.next_episode(i, control)? {
            self.fill(i, control)?;
        }
        Ok(())
    }

    /// Starts lane `i`'s next training episode (`true`), or finishes its run and frees the lane
    /// (`false`).
    fn next_episode(
        &mut self,
        i: usize,
        control: &mut dyn LaneControl<'t, 'a, R>,
    ) -> Result<bool, Abandoned> {
        let lane = self.lanes[i].as_mut().expect("an active lane");
        let t = lane.learner.training();
        if lane.episode >= t.episodes {
            let lane = self.lanes[i].take().expect("an active lane");
            let q = lane.learner.into_q();
            let outcome = t.finish(&q, &lane.scores, lane.total_steps, lane.final_score);
            control.finished(lane.run, outcome, q);
            return Ok(false);
        }
        if control.abandoned() {
            return Err(Abandoned);
        }
        lane.episode += 1;
        lane.learner.set_advising(t.advising_in(lane.episode));
        let state = lane.learner.start();
        lane.s = t.boxes.index(&state);
        lane.upright_run = 0;
        set_state(&mut self.states, i, &state);
        Ok(true)
    }
}
