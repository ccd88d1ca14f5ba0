//! The grid world in lanes gives the scalar runs' bits: run by run, episode by episode
//! (steps, return, evaluation), outcome by outcome and Q-table bit by bit, on every instruction
//! set the processor has, whatever cells share the lanes.

use std::sync::atomic::AtomicBool;

use srl::agent::AgentParams;
use srl::agent::rule::QLearning;
use srl::env::gridworld::{GridMap, GridWorld};
use srl::lanes::{Code, Isa};
use srl::seed::{RunSeeds, stable_key};
use srl::supervisor::WaypointSet;
use srl::train::grid::lanes::{GridLaneControl, GridLaneRun, run_grid_lanes, run_grid_lanes_code};
use srl::train::{Bootstrap, GridEpisode, GridOutcome, GridTraining, Streams};

/// Hands out runs in order and records what the lanes report.
struct Recorder<'t, 'a> {
    runs: Vec<(&'t GridTraining<'a>, RunSeeds)>,
    next: usize,
    episodes: Vec<Vec<String>>,
    outcomes: Vec<Option<(String, Vec<u64>)>>,
    start_limit: Option<usize>,
    abandon_after: Option<usize>,
    episodes_seen: usize,
}

fn recorder<'t, 'a>(runs: Vec<(&'t GridTraining<'a>, RunSeeds)>) -> Recorder<'t, 'a> {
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

impl<'t, 'a> GridLaneControl<'t, 'a> for Recorder<'t, 'a> {
    fn next_run(&mut self) -> Option<GridLaneRun<'t, 'a>> {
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
    fn episode(&mut self, run: u64, episode: &GridEpisode) {
        self.episodes_seen += 1;
        self.episodes[run as usize].push(format!("{episode:?}"));
    }
    fn finished(&mut self, run: u64, outcome: GridOutcome, q: &[[f64; 4]]) {
        let slot = &mut self.outcomes[run as usize];
        assert!(slot.is_none(), "run {run} finished twice");
        let bits = q.iter().flat_map(|row| row.map(f64::to_bits)).collect();
        *slot = Some((format!("{outcome:?}"), bits));
    }
}

/// `runs` of the trainings (in turn) one by one through `run_until`, and through the lanes on
/// every instruction set there is: the same episodes and outcomes, and the same Q-tables on
/// every instruction set.
fn assert_lanes_match(trainings: &[&GridTraining<'_>], runs: u64, label: &str) {
    let runs: Vec<(&GridTraining<'_>, RunSeeds)> = (0..runs)
        .map(|r| {
            let t = trainings[r as usize % trainings.len()];
            (t, RunSeeds::derive(3, r, stable_key(label)))
        })
        .collect();
    let mut scalar = Vec::new();
    for &(t, s) in &runs {
        let mut episodes = Vec::new();
        let outcome = t
            .run_until(&s, &AtomicBool::new(false), |e| {
                episodes.push(format!("{e:?}"))
            })
            .expect("not abandoned");
        scalar.push((episodes, format!("{outcome:?}")));
    }
    let mut tables: Option<Vec<Vec<u64>>> = None;
    for (isa, code) in Isa::available()
        .into_iter()
        .flat_map(|isa| Code::ALL.map(|code| (isa, code)))
    {
        let mut lanes = recorder(runs.clone());
        assert!(run_grid_lanes_code(isa, code, &mut lanes));
        for (r, (episodes, outcome)) in scalar.iter().enumerate() {
            assert_eq!(
                &lanes.episodes[r], episodes,
                "{label} {isa:?} {code:?}: run {r}'s episodes"
            );
            let (lane_outcome, _) = lanes.outcomes[r].as_ref().expect("finished");
            assert_eq!(
                lane_outcome, outcome,
                "{label} {isa:?} {code:?}: run {r}'s outcome"
            );
        }
        let q: Vec<Vec<u64>> = lanes
            .outcomes
            .into_iter()
            .map(|o| o.expect("finished").1)
            .collect();
        match &tables {
            None => tables = Some(q),
            Some(first) => assert!(first == &q, "{label} {isa:?} {code:?}: the Q-tables"),
        }
    }
}

fn training<'a>(world: &'a GridWorld, advice: &'a [u8], f: f64) -> GridTraining<'a> {
    GridTraining {
        world,
        advice,
        agent: AgentParams::GRIDWORLD,
        supervisor_fraction: f,
        episodes: 60,
        max_steps: 10_000,
        eval_max_steps: 200,
        rule: QLearning::default(),
        advice_episodes: None,
        streams: Streams::PerRun,
        evaluation_shortcuts: true,
    }
}

fn paper() -> (GridWorld, Vec<u8>) {
    let map = GridMap::paper();
    let advice = WaypointSet::paper()
        .advice_table(&map)
        .expect("paper waypoints fit");
    (GridWorld::new(map), advice)
}

#[test]
fn the_paper_cells_in_lanes_are_the_scalar_runs() {
    let (world, advice) = paper();
    let unsupervised = training(&world, &[], 0.0);
    let supervised = training(&world, &advice, 1.0);
    // Cells side by side in one set of lanes, more runs than lanes so that lanes refill.
    assert_lanes_match(&[&unsupervised, &supervised], 22, "paper");
}

#[test]
fn partial_advice_withdrawal_and_the_plain_max_rule_are_the_scalar_runs() {
    let (world, advice) = paper();
    let half = training(&world, &advice, 0.5);
    let rare = GridTraining {
        advice_episodes: Some(12),
        ..training(&world, &advice, 0.2)
    };
    let plain = GridTraining {
        rule: QLearning {
            bootstrap: Bootstrap::PlainMax,
        },
        ..training(&world, &advice, 1.0)
    };
    let zero_f = training(&world, &advice, 0.0);
    assert_lanes_match(&[&half, &rare, &zero_f], 20, "partial");
    // One set of lanes follows one rule.
    assert_lanes_match(&[&plain], 10, "plain max");
}

#[test]
fn other_hyperparameters_streams_and_truncation_are_the_scalar_runs() {
    let (world, advice) = paper();
    let explorer = GridTraining {
        agent: AgentParams {
            epsilon: 1.0,
            alpha: 0.5,
            gamma: 0.9,
            q_init: -0.0,
        },
        max_steps: 40,
        ..training(&world, &advice, 0.7)
    };
    let greedy = GridTraining {
        agent: AgentParams {
            epsilon: 0.0,
            q_init: 0.5,
            ..AgentParams::GRIDWORLD
        },
        max_steps: 300,
        ..training(&world, &[], 0.0)
    };
    let per_episode = GridTraining {
        streams: Streams::PerEpisode,
        evaluation_shortcuts: false,
        eval_max_steps: 30,
        ..training(&world, &advice, 0.5)
    };
    let exploring = GridTraining {
        agent: AgentParams {
            epsilon: 0.3,
            ..AgentParams::GRIDWORLD
        },
        ..training(&world, &advice, 1.0)
    };
    assert_lanes_match(&[&explorer, &greedy, &per_episode, &exploring], 24, "hyper");
}

#[test]
fn one_step_episodes_and_zero_episode_budgets_are_run_too() {
    let (world, advice) = paper();
    let one_step = GridTraining {
        max_steps: 1,
        ..training(&world, &advice, 1.0)
    };
    let none = GridTraining {
        episodes: 0,
        ..training(&world, &advice, 1.0)
    };
    let single = GridTraining {
        episodes: 1,
        ..training(&world, &[], 0.0)
    };
    assert_lanes_match(&[&one_step, &none, &single], 15, "degenerate");
}

#[test]
fn another_map_in_lanes_is_the_scalar_runs() {
    let map = GridMap::parse("S....\n.##..\n...#.\n.#...\n....G\n").expect("a valid map");
    let world = GridWorld::new(map);
    let open = training(&world, &[], 0.0);
    assert_lanes_match(&[&open], 9, "small");
}

#[test]
fn lanes_refilled_with_other_advice_tables_and_a_short_one_are_the_scalar_runs() {
    // The lanes copy each run's advice into their own tables: runs that alternate between
    // two tables of the same length, one table that covers only the first states (the
    // others get no advice) and one run without advice must each see their own.
    let (world, advice) = paper();
    let every: Vec<u8> = (0..world.n_states()).map(|s| (s * 7 % 4) as u8).collect();
    let short = &advice[..world.n_states() / 2];
    let paper_half = training(&world, &advice, 0.5);
    let every_third = training(&world, &every, 0.3);
    let shortened = training(&world, short, 1.0);
    let none = training(&world, &[], 0.0);
    assert!(
        advice[world.n_states() / 2..]
            .iter()
            .any(|&a| a != srl::supervisor::NO_ADVICE),
        "the short table leaves out some waypoints"
    );
    assert_lanes_match(&[&paper_half, &every_third], 24, "two tables");
    assert_lanes_match(
        &[&paper_half, &every_third, &shortened, &paper_half, &none],
        23,
        "tables",
    );
}

#[test]
fn grid_lanes_stop_taking_runs_and_can_be_abandoned() {
    let (world, advice) = paper();
    let t = training(&world, &advice, 1.0);
    let runs: Vec<_> = (0..20).map(|r| (&t, RunSeeds::derive(5, r, 1))).collect();
    let mut limited = recorder(runs.clone());
    limited.start_limit = Some(12);
    assert!(run_grid_lanes(&mut limited));
    let finished: Vec<usize> = (0..20).filter(|&r| limited.outcomes[r].is_some()).collect();
    assert_eq!(
        finished,
        (0..12).collect::<Vec<_>>(),
        "every started run finishes"
    );

    for isa in Isa::available() {
        for code in Code::ALL {
            let mut abandoned = recorder(runs.clone());
            abandoned.abandon_after = Some(100);
            assert!(!run_grid_lanes_code(isa, code, &mut abandoned));
            assert_eq!(
                abandoned.episodes_seen, 100,
                "{isa:?} {code:?}: dropped at the next episode"
            );
            // A run finished before the stop is reported whole; the runs in flight are
            // dropped, their outcomes never reported.
            for (r, outcome) in abandoned.outcomes.iter().enumerate() {
                let seen = abandoned.episodes[r].len();
                match outcome {
                    Some(_) => assert_eq!(seen, 60, "{isa:?} {code:?}: run {r}"),
                    None => assert!(seen < 60, "{isa:?} {code:?}: run {r}"),
                }
            }
            // Eight side by side (four lanes, two groups), no run had finished its 60
            // episodes; one at a time (the one-wide lanes of x86-64's baseline), the first had.
            let finished = abandoned.outcomes.iter().filter(|o| o.is_some()).count();
            let side_by_side =
                code == Code::Portable || isa == Isa::Avx2 || !cfg!(target_arch = "x86_64");
            assert_eq!(finished, usize::from(!side_by_side), "{isa:?} {code:?}");
        }
    }
}
