//! The inner loop: one ε-greedy step plus its Q update, per world, as time per step.
//!
//! Each measurement trains real agents (fresh Q-tables, the default hyperparameters) and divides
//! the elapsed time by the number of environment steps taken, so the figure is the cost of a
//! training step over a realistic mix of early (exploring) and late (converged) episodes.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use srl::agent::AgentParams;
use srl::agent::QTable;
use srl::agent::rule::QLearning;
use srl::control::lq::{LqController, LqWeights, design};
use srl::env::boxes::Boxes;
use srl::env::cartpole::{CartPoleParams, CartPoleState};
use srl::env::gridworld::{GridMap, GridWorld};
use srl::lanes::{Code, Isa};
use srl::seed::{RunSeeds, stable_key};
use srl::supervisor::WaypointSet;
use srl::train::grid::lanes::{GridLaneControl, GridLaneRun, run_grid_lanes_code};
use srl::train::lanes::{LaneControl, LaneRun, run_lanes_code};
use srl::train::{
    CartPoleEpisode, CartPoleOutcome, CartPoleTask, CartPoleTraining, GridEpisode, GridOutcome,
    GridTraining, Streams,
};

/// Runs `episode` on fresh learners (a new one every `episodes_per_learner`) until `iters`
/// steps were taken; returns the time scaled to exactly `iters` steps.
fn time_per_step<L>(
    iters: u64,
    episodes_per_learner: u32,
    mut new_learner: impl FnMut(u64) -> L,
    mut episode: impl FnMut(&mut L) -> u32,
) -> Duration {
    let mut steps = 0u64;
    let mut replicate = 0u64;
    let start = Instant::now();
    'outer: loop {
        let mut learner = new_learner(replicate);
        replicate += 1;
        for _ in 0..episodes_per_learner {
            steps += u64::from(episode(&mut learner));
            if steps >= iters {
                break 'outer;
            }
        }
    }
    let elapsed = start.elapsed();
    Duration::from_secs_f64(elapsed.as_secs_f64() * iters as f64 / steps as f64)
}

fn gridworld(c: &mut Criterion) {
    let map = GridMap::paper();
    let advice = WaypointSet::paper()
        .advice_table(&map)
        .expect("paper waypoints fit");
    let world = GridWorld::new(map);
    let mut group = c.benchmark_group("gridworld_step");
    group.throughput(Throughput::Elements(1));
    for (name, fraction, table) in [
        ("unsupervised", 0.0, &[][..]),
        ("waypoints_f1", 1.0, &advice[..]),
    ] {
        let training = GridTraining {
            world: &world,
            advice: table,
            agent: AgentParams::GRIDWORLD,
            supervisor_fraction: fraction,
            episodes: 150,
            max_steps: 10_000,
            eval_max_steps: 200,
            rule: QLearning::default(),
            advice_episodes: None,
            streams: Streams::PerRun,
            evaluation_shortcuts: true,
        };
        let key = stable_key(name);
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                time_per_step(
                    iters,
                    150,
                    |r| training.learner(&RunSeeds::derive(7, r, key)),
                    |l| black_box(l.episode()).0,
                )
            })
        });
    }
    group.finish();
}

/// Grid-world trainings in lanes (train/grid/lanes.rs), eight at a time on AVX2, one after the
/// other by the scalar code on the baseline instruction set: time per training step of whole
/// 150-episode trainings, with the greedy evaluation after every episode (its exact shortcuts
/// on, as in a sweep) and without (`eval_max_steps = 0`: the training step alone, comparable
/// with `gridworld_step`).
fn gridworld_lanes(c: &mut Criterion) {
    let map = GridMap::paper();
    let advice = WaypointSet::paper()
        .advice_table(&map)
        .expect("paper waypoints fit");
    let world = GridWorld::new(map);
    let mut group = c.benchmark_group("gridworld_lanes");
    group.throughput(Throughput::Elements(1));
    for (name, fraction, table) in [
        ("unsupervised", 0.0, &[][..]),
        ("waypoints_f1", 1.0, &advice[..]),
    ] {
        for (label, eval_max_steps) in [("with_evaluation", 200), ("training_only", 0)] {
            let training = GridTraining {
                world: &world,
                advice: table,
                agent: AgentParams::GRIDWORLD,
                supervisor_fraction: fraction,
                episodes: 150,
                max_steps: 10_000,
                eval_max_steps,
                rule: QLearning::default(),
                advice_episodes: None,
                streams: Streams::PerRun,
                evaluation_shortcuts: true,
            };
            let key = stable_key(name);
            for (isa, code) in codes() {
                group.bench_function(format!("{name}/{label}/{}", code_name(isa, code)), |b| {
                    b.iter_custom(|iters| {
                        time_lanes(&training, key, iters, |control| {
                            run_grid_lanes_code(isa, code, control);
                        })
                    })
                });
            }
        }
    }
    group.finish();
}

/// Whole trainings of the reference grid experiment (150 episodes, the greedy evaluation after each),
/// with and without the exact evaluation shortcuts: time per training.
fn gridworld_training(c: &mut Criterion) {
    let map = GridMap::paper();
    let advice = WaypointSet::paper()
        .advice_table(&map)
        .expect("paper waypoints fit");
    let world = GridWorld::new(map);
    let mut group = c.benchmark_group("gridworld_training");
    group.throughput(Throughput::Elements(1));
    for (name, fraction, table) in [
        ("unsupervised", 0.0, &[][..]),
        ("waypoints_f1", 1.0, &advice[..]),
    ] {
        for shortcuts in [false, true] {
            let training = GridTraining {
                world: &world,
                advice: table,
                agent: AgentParams::GRIDWORLD,
                supervisor_fraction: fraction,
                episodes: 150,
                max_steps: 10_000,
                eval_max_steps: 200,
                rule: QLearning::default(),
                advice_episodes: None,
                streams: Streams::PerRun,
                evaluation_shortcuts: shortcuts,
            };
            let key = stable_key(name);
            let label = if shortcuts {
                "shortcuts"
            } else {
                "full_evaluation"
            };
            let mut r = 0u64;
            group.bench_function(format!("{name}/{label}"), |b| {
                b.iter(|| {
                    r += 1;
                    black_box(training.run(&RunSeeds::derive(7, r, key), |_| {}))
                })
            });
        }
    }
    group.finish();
}

/// The swing-up with the defaults (f = 1 when supervised), 2 000 episodes per learner.
fn swingup(
    boxes: &Boxes,
    supervisor: Option<LqController>,
    lq: LqController,
) -> CartPoleTraining<'_> {
    CartPoleTraining {
        params: CartPoleParams::default(),
        boxes,
        task: CartPoleTask::SwingUp,
        agent: AgentParams::CARTPOLE,
        rule: QLearning::default(),
        supervisor,
        supervisor_fraction: 1.0,
        lq,
        episodes: 2_000,
        max_steps: 1_000,
        eval_every: 100,
        eval_starts: 10,
        advice_episodes: None,
        start_theta_dot: 0.0,
    }
}

fn cartpole(c: &mut Criterion) {
    let params = CartPoleParams::default();
    let boxes = Boxes::paper();
    let lq = LqController::new(
        &design(&params, &LqWeights::default()).expect("default design"),
        params.force_magnitude,
    );
    let mut group = c.benchmark_group("cartpole_step");
    group.throughput(Throughput::Elements(1));
    for (name, supervisor) in [("swingup_unsupervised", None), ("swingup_lq_f1", Some(lq))] {
        let training = swingup(&boxes, supervisor, lq);
        let key = stable_key(name);
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                time_per_step(
                    iters,
                    2_000,
                    |r| training.learner(&RunSeeds::derive(7, r, key)),
                    |l| black_box(l.episode()).steps,
                )
            })
        });
    }
    group.finish();

    // The same training steps, eight learners at a time in vector lanes (train/lanes.rs), on
    // every instruction set this processor has. Fresh learners, no evaluations (as above);
    // the lanes are abandoned once `iters` steps were taken, so no run reaches its battery.
    let mut group = c.benchmark_group("cartpole_lanes");
    group.throughput(Throughput::Elements(1));
    for (name, supervisor) in [("swingup_unsupervised", None), ("swingup_lq_f1", Some(lq))] {
        let training = CartPoleTraining {
            episodes: u32::MAX,
            eval_every: u32::MAX,
            ..swingup(&boxes, supervisor, lq)
        };
        let key = stable_key(name);
        for (isa, code) in codes() {
            group.bench_function(format!("{name}/{}", code_name(isa, code)), |b| {
                b.iter_custom(|iters| {
                    time_lanes(&training, key, iters, |control| {
                        run_lanes_code(isa, code, control);
                    })
                })
            });
        }
    }
    group.finish();

    // The physics and discretisation alone, for comparison with the full step.
    let mut group = c.benchmark_group("cartpole_physics");
    group.throughput(Throughput::Elements(1));
    group.bench_function("step_and_boxes", |b| {
        let mut state = CartPoleState::hanging();
        let mut k = 0usize;
        b.iter(|| {
            k += 1;
            let force = [10.0, 0.0, -10.0][k % 3];
            state = params.step(&state, force);
            if params.off_track(&state) {
                state = CartPoleState::hanging();
            }
            black_box(boxes.index(&state))
        })
    });
    group.finish();
}

/// Hands out fresh runs of `training` (of either world) and asks the lanes to stop once
/// `budget` training steps were taken.
struct StepBudget<'t, T> {
    training: &'t T,
    key: u64,
    runs: u64,
    steps: u64,
    budget: u64,
}

impl<'t, T> StepBudget<'t, T> {
    fn next(&mut self) -> (u64, &'t T, RunSeeds) {
        self.runs += 1;
        (
            self.runs,
            self.training,
            RunSeeds::derive(7, self.runs, self.key),
        )
    }
}

/// Runs `run` on a fresh [`StepBudget`] of `iters` steps; returns its time scaled to exactly
/// Every instruction set with the lane code sweeps run on it and the portable lanes.
fn codes() -> Vec<(Isa, Code)> {
    Isa::available()
        .into_iter()
        .flat_map(|isa| Code::ALL.map(|code| (isa, code)))
        .collect()
}

/// `Avx2` for the code sweeps run there, `Avx2-portable` for the portable lanes of four.
fn code_name(isa: Isa, code: Code) -> String {
    match code {
        Code::Chosen => format!("{isa:?}"),
        Code::Portable => format!("{isa:?}-portable"),
    }
}

/// `iters` steps.
fn time_lanes<'t, T>(
    training: &'t T,
    key: u64,
    iters: u64,
    run: impl FnOnce(&mut StepBudget<'t, T>),
) -> Duration {
    let mut control = StepBudget {
        training,
        key,
        runs: 0,
        steps: 0,
        budget: iters,
    };
    let start = Instant::now();
    run(&mut control);
    let elapsed = start.elapsed();
    Duration::from_secs_f64(elapsed.as_secs_f64() * iters as f64 / control.steps as f64)
}

impl<'t, 'a> LaneControl<'t, 'a> for StepBudget<'t, CartPoleTraining<'a>> {
    fn next_run(&mut self) -> Option<LaneRun<'t, 'a>> {
        Some(self.next())
    }
    fn abandoned(&self) -> bool {
        self.steps >= self.budget
    }
    fn episode(&mut self, _: u64, episode: &CartPoleEpisode) {
        self.steps += u64::from(episode.training.steps);
    }
    fn finished(&mut self, _: u64, _: CartPoleOutcome, _: QTable<3>) {}
}

impl<'t, 'a> GridLaneControl<'t, 'a> for StepBudget<'t, GridTraining<'a>> {
    fn next_run(&mut self) -> Option<GridLaneRun<'t, 'a>> {
        Some(self.next())
    }
    fn abandoned(&self) -> bool {
        self.steps >= self.budget
    }
    fn episode(&mut self, _: u64, episode: &GridEpisode) {
        self.steps += u64::from(episode.steps);
    }
    fn finished(&mut self, _: u64, _: GridOutcome, _: &[[f64; 4]]) {}
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));
    targets = gridworld, gridworld_lanes, gridworld_training, cartpole
}
criterion_main!(benches);
