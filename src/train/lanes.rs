//! Several cart-pole trainings at once, their physics in vector lanes.
//!
//! Each of the [`LANES`] lanes carries one run: its learner, its generators and where it is in
//! its budget (a training episode, or one start of a greedy evaluation). A tick chooses every
//! lane's action with the run's own scalar code (the learner's ε-greedy choice with advice, or
//! the greedy rule), advances all states with [`lanes::step`] and their boxes with
//! [`lanes::index`], then lets each lane learn and keep its counts. A lane whose run ends takes the next run from the
//! caller. Since every run draws only from its own generators and the lane arithmetic is the
//! scalar arithmetic bit for bit, each run's episodes and outcome are exactly those of
//! [`CartPoleTraining::run_until`] (tested in `tests/lanes.rs`), whatever lane it ran in and
//! whatever ran beside it.

use super::cartpole::{
    CartPoleEpisode, CartPoleEpisodeStats, CartPoleLearner, CartPoleOutcome, CartPoleTraining,
    Evaluation, Scores,
};
use crate::agent::QTable;
use crate::env::boxes::Boxes;
use crate::env::cartpole::{CartPoleParams, CartPoleState};
pub use crate::env::lanes::Isa;
use crate::env::lanes::{self, LANES, LaneStates};
use crate::seed::RunSeeds;

/// A run for the lanes: the caller's id for it, its training and its seeds.
pub type LaneRun<'t, 'a> = (u64, &'t CartPoleTraining<'a>, RunSeeds);

/// What the lanes ask for and report while they run.
pub trait LaneControl<'t, 'a> {
    /// The next run to start, or `None` to start no more. Every run of one call of
    /// [`run_lanes`] must have the same physics (`params`); the rest may differ (cells).
    fn next_run(&mut self) -> Option<LaneRun<'t, 'a>>;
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
pub fn run_lanes<'t, 'a: 't>(control: &mut dyn LaneControl<'t, 'a>) -> bool {
    run_lanes_on(Isa::best(), control)
}

/// [`run_lanes`] on the instruction set `isa`.
///
/// # Panics
/// If this processor lacks `isa` (see [`Isa::available`]).
pub fn run_lanes_on<'t, 'a: 't>(isa: Isa, control: &mut dyn LaneControl<'t, 'a>) -> bool {
    assert!(
        Isa::available().contains(&isa),
        "this processor has no {isa:?}"
    );
    match isa {
        Isa::Baseline => Group::default().run(control),
        // SAFETY: the processor has the instruction set (asserted above).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { run_avx2(control) },
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("x86-64 only"),
    }
}

/// The lanes compiled for AVX2: the same operations in 256-bit registers. (No FMA: Rust never
/// fuses a multiply and an add on its own, so the bits do not change.)
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<'t, 'a: 't>(control: &mut dyn LaneControl<'t, 'a>) -> bool {
    Group::default().run(control)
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
struct Lane<'t, 'a> {
    run: u64,
    learner: CartPoleLearner<'t, 'a>,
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

/// The lanes and their states.
struct Group<'t, 'a> {
    lanes: [Option<Lane<'t, 'a>>; LANES],
    states: LaneStates,
    /// The physics every run shares (from the first run).
    params: Option<CartPoleParams>,
    /// The boxes of every active lane when they all have the same, else `None` (each lane
    /// then finds its box on its own).
    shared_boxes: Option<&'t Boxes>,
}

impl Default for Group<'_, '_> {
    fn default() -> Self {
        Group {
            lanes: std::array::from_fn(|_| None),
            states: LaneStates::default(),
            params: None,
            shared_boxes: None,
        }
    }
}

/// The group was abandoned.
#[derive(Debug)]
struct Abandoned;

impl<'t, 'a: 't> Group<'t, 'a> {
    #[inline(always)]
    fn run(mut self, control: &mut dyn LaneControl<'t, 'a>) -> bool {
        for i in 0..LANES {
            if self.fill(i, control).is_err() {
                return false;
            }
        }
        let mut force = [0.0; LANES];
        let mut boxes = [0usize; LANES];
        while let Some(params) = self
            .params
            .filter(|_| self.lanes.iter().any(Option::is_some))
        {
            for (i, lane) in self.lanes.iter_mut().enumerate() {
                force[i] = match lane {
                    Some(lane) => {
                        let state = self.states.get(i);
                        lane.action = match lane.phase {
                            Phase::Training => lane.learner.choose(&state, lane.s),
                            Phase::Evaluating { .. } => lane.learner.q().greedy_first(lane.s),
                        };
                        lane.learner.training().force(lane.action)
                    }
                    None => 0.0,
                };
            }
            lanes::step(&params, &mut self.states, &force);
            match self.shared_boxes {
                Some(shared) => boxes = lanes::index(shared, &self.states),
                None => {
                    for (i, lane) in self.lanes.iter().enumerate() {
                        if let Some(lane) = lane {
                            boxes[i] = lane.learner.training().boxes.index(&self.states.get(i));
                        }
                    }
                }
            }
            for (i, &b) in boxes.iter().enumerate() {
                if self.advance(i, b, control).is_err() {
                    return false;
                }
            }
        }
        true
    }

    /// Puts the next run into lane `i`, or leaves it empty when there is none.
    fn fill(&mut self, i: usize, control: &mut dyn LaneControl<'t, 'a>) -> Result<(), Abandoned> {
        self.lanes[i] = None;
        // An idle lane keeps a harmless state (hanging at rest) so its arithmetic stays finite.
        self.states.set(i, &CartPoleState::hanging());
        while let Some((run, training, seeds)) = control.next_run() {
            let params = *self.params.get_or_insert(training.params);
            assert!(
                params == training.params,
                "the runs in one set of lanes share their physics"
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

    /// Lane `i` after its state moved into box `b`.
    #[inline(always)]
    fn advance(
        &mut self,
        i: usize,
        b: usize,
        control: &mut dyn LaneControl<'t, 'a>,
    ) -> Result<(), Abandoned> {
        let Some(lane) = &mut self.lanes[i] else {
            return Ok(());
        };
        let t = lane.learner.training();
        let step = t.arrive(self.states.get(i), b);
        if let Phase::Training = lane.phase {
            lane.learner.learn(lane.s, lane.action, &step);
        }
        lane.stats
            .record(&mut lane.upright_run, step.upright, step.reward);
        lane.s = b;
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
        control: &mut dyn LaneControl<'t, 'a>,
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
        self.states.set(i, &state);
        Ok(())
    }

    /// Reports lane `i`'s finished episode and starts its next one (or its next run).
    fn report(
        &mut self,
        i: usize,
        training: CartPoleEpisodeStats,
        evaluation: Option<Evaluation>,
        control: &mut dyn LaneControl<'t, 'a>,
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
        control: &mut dyn LaneControl<'t, 'a>,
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
        self.states.set(i, &state);
        Ok(true)
    }
}
