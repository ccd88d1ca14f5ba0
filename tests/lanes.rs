//! The lane version of the cart-pole (physics, boxes and whole trainings) gives the scalar
//! version's bits: state by state, box by box, and run by run (episodes, outcome, Q-table).

use std::sync::atomic::{AtomicBool, Ordering};

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use srl::agent::{AgentParams, QTable, rule::QLearning};
use srl::control::lq::{LqController, LqWeights, design};
use srl::env::boxes::{BalanceEdges, Boxes, BoxesPreset, SwingUpEdges};
use srl::env::cartpole::{CartPoleParams, CartPoleState, Friction, Integrator};
use srl::lanes::{Code, Floats, Isa, Kernel, Lanes, Wide, dispatch};
use srl::seed::{RunSeeds, stable_key};
use srl::train::lanes::{LANES, LaneControl, LaneRun, run_lanes, run_lanes_code};
use srl::train::{CartPoleEpisode, CartPoleOutcome, CartPoleTask, CartPoleTraining};

fn bits(s: &CartPoleState) -> [u64; 4] {
    s.to_array().map(f64::to_bits)
}

type States = [Floats<LANES>; 4];

/// One step of every lane and the boxes they land in, compiled for the instruction set it is
/// dispatched on (what the lane trainings do each tick).
struct StepAndIndex<'p> {
    params: &'p CartPoleParams,
    boxes: &'p Boxes,
    states: States,
    force: [f64; LANES],
}

impl Kernel for StepAndIndex<'_> {
    type Output = (States, [usize; LANES]);
    #[inline(always)]
    fn run<L: Lanes>(self) -> Self::Output {
        let next = self
            .params
            .advance::<Wide<LANES>>(self.states, Floats(self.force));
        let boxes = self.boxes.index_of::<Wide<LANES>>(next);
        (next, boxes.0.map(|b| b as usize))
    }
}

fn lane(s: &States, i: usize) -> CartPoleState {
    CartPoleState::from_array(s.map(|c| c.0[i]))
}

/// States of every kind: near upright and hanging, far-unwrapped angles, exact multiples of
/// π/4 and their neighbours, a cart at rest (sgn 0), and fast spins where the normal force
/// turns negative.
fn states(rng: &mut Xoshiro256PlusPlus, k: usize) -> CartPoleState {
    let u = |rng: &mut Xoshiro256PlusPlus, a: f64| (2.0 * rng.random::<f64>() - 1.0) * a;
    match k % 6 {
        0 => CartPoleState::new(u(rng, 2.5), u(rng, 4.0), u(rng, 0.4), u(rng, 3.0)),
        1 => CartPoleState::new(
            u(rng, 2.5),
            0.0,
            std::f64::consts::PI + u(rng, 1.0),
            u(rng, 2.0),
        ),
        2 => CartPoleState::new(u(rng, 1.0), u(rng, 8.0), u(rng, 600.0), u(rng, 40.0)),
        3 => {
            let m = f64::from(rng.random_range(-400i32..400)) * std::f64::consts::FRAC_PI_4;
            let m = f64::from_bits((m.to_bits() as i64 + rng.random_range(-2i64..=2)) as u64);
            CartPoleState::new(0.0, u(rng, 1.0), m, u(rng, 5.0))
        }
        4 => CartPoleState::new(u(rng, 3.0), u(rng, 2.0), u(rng, 7.0), u(rng, 25.0)),
        _ => CartPoleState::new(u(rng, 0.5), u(rng, 0.5), u(rng, 0.3), u(rng, 0.5)),
    }
}

#[test]
fn lane_physics_and_boxes_match_the_scalar_bits() {
    let fine = Boxes::new(
        &BalanceEdges::preset(BoxesPreset::Fine),
        &SwingUpEdges::default(),
    )
    .expect("fine boxes");
    let paper = Boxes::paper();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut negative_normals = 0;
    let isas = Isa::available();
    for friction in [Friction::Florian, Friction::Barto] {
        for integrator in [Integrator::Euler, Integrator::SemiImplicit] {
            let params = CartPoleParams {
                friction,
                integrator,
                ..CartPoleParams::default()
            };
            for round in 0..20_000 {
                let mut scalar = [CartPoleState::default(); LANES];
                let mut lanes: States = [Floats([0.0; LANES]); 4];
                let mut force = [0.0; LANES];
                for i in 0..LANES {
                    scalar[i] = states(&mut rng, round + i);
                    for (c, v) in lanes.iter_mut().zip(scalar[i].to_array()) {
                        c.0[i] = v;
                    }
                    force[i] = [-10.0, 0.0, 10.0][rng.random_range(0..3usize)];
                }
                // Several steps in a row, so each lane's own trajectory is followed too, on
                // every instruction set in turn.
                for step in 0..3 * isas.len() {
                    let isa = isas[step % isas.len()];
                    let kernel = StepAndIndex {
                        params: &params,
                        boxes: &paper,
                        states: lanes,
                        force,
                    };
                    let ip;
                    (lanes, ip) = dispatch(isa, kernel);
                    let if_ = fine.index_of::<Wide<LANES>>(lanes).0.map(|b| b as usize);
                    for i in 0..LANES {
                        let before = scalar[i];
                        scalar[i] = params.step(&before, force[i]);
                        let (_, thdd) = params.accelerations(&before, force[i]);
                        let (sin, cos) = before.theta.sin_cos();
                        let thd2 = before.theta_dot * before.theta_dot;
                        let normal = 1.1 * 9.8 - 0.05 * (thdd * sin + thd2 * cos);
                        negative_normals += usize::from(normal < 0.0);
                        assert_eq!(
                            bits(&lane(&lanes, i)),
                            bits(&scalar[i]),
                            "{before:?} {}",
                            force[i]
                        );
                        assert_eq!(ip[i], paper.index(&scalar[i]), "{:?}", scalar[i]);
                        assert_eq!(if_[i], fine.index(&scalar[i]), "{:?}", scalar[i]);
                    }
                }
            }
        }
    }
    assert!(
        negative_normals > 100,
        "the flipped-sign branch was exercised"
    );
}

/// Hands out runs of one or more trainings and records what the lanes report.
struct Recorder<'t, 'a> {
    runs: Vec<(&'t CartPoleTraining<'a>, RunSeeds)>,
    next: usize,
    episodes: Vec<Vec<String>>,
    outcomes: Vec<Option<(String, Vec<u64>)>>,
    start_limit: Option<usize>,
    abandon_after: Option<usize>,
    episodes_seen: usize,
}

fn q_bits(q: &QTable<3>) -> Vec<u64> {
    (0..q.n_states())
        .flat_map(|s| q.row(s).map(f64::to_bits))
        .collect()
}

impl<'t, 'a> LaneControl<'t, 'a> for Recorder<'t, 'a> {
    fn next_run(&mut self) -> Option<LaneRun<'t, 'a>> {
        if self.start_limit.is_some_and(|k| self.next >= k) {
            return None;
        }
        let (training, seeds) = *self.runs.get(self.next)?;
        self.next += 1;
        Some((self.next as u64 - 1, training, seeds))
    }
    fn abandoned(&self) -> bool {
        self.abandon_after.is_some_and(|k| self.episodes_seen >= k)
    }
    fn episode(&mut self, run: u64, episode: &CartPoleEpisode) {
        self.episodes_seen += 1;
        self.episodes[run as usize].push(format!("{episode:?}"));
    }
    fn finished(&mut self, run: u64, outcome: CartPoleOutcome, q: QTable<3>) {
        let slot = &mut self.outcomes[run as usize];
        assert!(slot.is_none(), "run {run} finished twice");
        *slot = Some((format!("{outcome:?}"), q_bits(&q)));
    }
}

fn recorder<'t, 'a>(runs: Vec<(&'t CartPoleTraining<'a>, RunSeeds)>) -> Recorder<'t, 'a> {
    let n = runs.len();
    Recorder {
        runs,
        next: 0,
        episodes: vec![Vec::new(); n],
        outcomes: vec![None; n],
        start_limit: None,
        abandon_after: None,
        episodes_seen: 0,
    }
}

/// `runs` of the trainings (in turn) through the lanes on every instruction set there is, and
/// one by one through `run_until`.
fn assert_lanes_match(trainings: &[&CartPoleTraining<'_>], runs: u64, label: &str) {
    let runs: Vec<(&CartPoleTraining<'_>, RunSeeds)> = (0..runs)
        .map(|r| {
            let t = trainings[r as usize % trainings.len()];
            (t, RunSeeds::derive(3, r, stable_key(label)))
        })
        .collect();
    let mut scalar = Vec::new();
    for &(t, s) in &runs {
        let mut episodes = Vec::new();
        let (outcome, q) = t
            .run_until(&s, &AtomicBool::new(false), |e| {
                episodes.push(format!("{e:?}"))
            })
            .expect("not abandoned");
        scalar.push((episodes, format!("{outcome:?}"), q_bits(&q)));
    }
    for (isa, code) in Isa::available()
        .into_iter()
        .flat_map(|isa| Code::ALL.map(|code| (isa, code)))
    {
        let mut lanes = recorder(runs.clone());
        assert!(run_lanes_code(isa, code, &mut lanes));
        for (r, (episodes, outcome, q)) in scalar.iter().enumerate() {
            assert_eq!(
                &lanes.episodes[r], episodes,
                "{label} {isa:?} {code:?}: run {r}'s episodes"
            );
            let (lane_outcome, lane_q) = lanes.outcomes[r].as_ref().expect("finished");
            assert_eq!(
                lane_outcome, outcome,
                "{label} {isa:?} {code:?}: run {r}'s outcome"
            );
            assert!(lane_q == q, "{label} {isa:?} {code:?}: run {r}'s Q-table");
        }
    }
}

fn lq(params: &CartPoleParams) -> LqController {
    LqController::new(
        &design(params, &LqWeights::default()).expect("default design"),
        params.force_magnitude,
    )
}

fn swingup<'a>(boxes: &'a Boxes, params: CartPoleParams) -> CartPoleTraining<'a> {
    let lq = lq(&params);
    CartPoleTraining {
        params,
        boxes,
        task: CartPoleTask::SwingUp,
        agent: AgentParams::CARTPOLE,
        rule: QLearning::default(),
        supervisor: Some(lq),
        supervisor_fraction: 1.0,
        lq,
        episodes: 120,
        max_steps: 400,
        eval_every: 20,
        eval_starts: 3,
        advice_episodes: None,
        start_theta_dot: 0.0,
    }
}

#[test]
fn swing_up_runs_in_lanes_are_the_scalar_runs() {
    let boxes = Boxes::paper();
    let base = swingup(&boxes, CartPoleParams::default());
    // 11 runs: more than one group of lanes, the last lanes idle at the end.
    assert_lanes_match(&[&base], 11, "lq f=1");
    let partial = CartPoleTraining {
        supervisor_fraction: 0.5,
        advice_episodes: Some(50),
        eval_starts: 1,
        ..base.clone()
    };
    assert_lanes_match(&[&partial], 9, "lq f=0.5, withdrawn");
    let plain = CartPoleTraining {
        supervisor: None,
        agent: AgentParams {
            epsilon: 0.3,
            ..AgentParams::CARTPOLE
        },
        ..base.clone()
    };
    assert_lanes_match(&[&plain], 5, "unsupervised");
    // Cells side by side in the lanes, as a sweep runs them.
    assert_lanes_match(&[&base, &plain, &partial], 13, "three cells");
    let fine = Boxes::new(
        &BalanceEdges::preset(BoxesPreset::Fine),
        &SwingUpEdges::default(),
    )
    .expect("fine boxes");
    let params = CartPoleParams {
        friction: Friction::Barto,
        integrator: Integrator::SemiImplicit,
        ..CartPoleParams::default()
    };
    let fine_training = swingup(&fine, params);
    assert_lanes_match(&[&fine_training], 8, "fine boxes, barto, semi-implicit");
    // Lanes with different boxes find their boxes one by one.
    let paper_training = swingup(&boxes, params);
    assert_lanes_match(&[&fine_training, &paper_training], 9, "mixed boxes");
}

#[test]
fn balance_runs_in_lanes_are_the_scalar_runs() {
    let boxes = Boxes::paper();
    let params = CartPoleParams::default();
    let lq = lq(&params);
    let balance = CartPoleTraining {
        params,
        boxes: &boxes,
        task: CartPoleTask::Balance,
        agent: AgentParams::CARTPOLE,
        rule: QLearning::default(),
        supervisor: Some(lq),
        supervisor_fraction: 0.7,
        lq,
        episodes: 200,
        max_steps: 600,
        eval_every: 25,
        eval_starts: 4,
        advice_episodes: None,
        start_theta_dot: 1.3,
    };
    assert_lanes_match(&[&balance], 10, "balance, perturbed starts");
    let single = CartPoleTraining {
        episodes: 7,
        eval_every: 7,
        max_steps: 1,
        ..balance.clone()
    };
    assert_lanes_match(&[&single], 3, "one-step episodes");
}

#[test]
fn lanes_stop_taking_runs_and_can_be_abandoned() {
    let boxes = Boxes::paper();
    let training = CartPoleTraining {
        episodes: 40,
        ..swingup(&boxes, CartPoleParams::default())
    };
    let runs: Vec<_> = (0..20)
        .map(|r| (&training, RunSeeds::derive(5, r, 1)))
        .collect();
    let mut limited = recorder(runs.clone());
    limited.start_limit = Some(12);
    assert!(run_lanes(&mut limited));
    let finished: Vec<usize> = (0..20).filter(|&r| limited.outcomes[r].is_some()).collect();
    assert_eq!(
        finished,
        (0..12).collect::<Vec<_>>(),
        "every started run finishes"
    );

    let mut abandoned = recorder(runs.clone());
    abandoned.abandon_after = Some(100);
    assert!(!run_lanes(&mut abandoned));
    assert!(
        abandoned.outcomes.iter().all(Option::is_none),
        "no run had finished"
    );
    assert_eq!(abandoned.episodes_seen, 100, "dropped at the next episode");
    let flag = AtomicBool::new(false);
    flag.store(true, Ordering::Relaxed);
    assert!(
        training.run_until(&runs[0].1, &flag, |_| {}).is_none(),
        "the scalar path is abandoned the same way"
    );
}

#[test]
fn the_instruction_sets_offered_are_those_the_processor_reports() {
    let isas = Isa::available();
    assert_eq!(isas[0], Isa::Baseline, "the baseline is always there");
    #[cfg(target_arch = "x86_64")]
    assert_eq!(
        isas.contains(&Isa::Avx2),
        std::arch::is_x86_feature_detected!("avx2")
            && !std::env::var(srl::lanes::ISA_VARIABLE)
                .is_ok_and(|v| v.eq_ignore_ascii_case("baseline")),
        "AVX2 is offered exactly when the processor has it (and SRL_ISA does not rule it out)"
    );
    assert_eq!(Isa::best(), *isas.last().unwrap());
    eprintln!("lanes run on {isas:?}");
}

#[test]
fn zero_step_episodes_and_zero_episode_budgets_are_run_too() {
    let boxes = Boxes::paper();
    let base = swingup(&boxes, CartPoleParams::default());
    let empty_episodes = CartPoleTraining {
        max_steps: 0,
        episodes: 30,
        eval_every: 10,
        ..base.clone()
    };
    let no_budget = CartPoleTraining {
        episodes: 0,
        ..base.clone()
    };
    assert_lanes_match(
        &[&empty_episodes, &base, &no_budget],
        6,
        "degenerate budgets",
    );
}
