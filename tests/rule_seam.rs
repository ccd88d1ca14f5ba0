//! The learning rule is a seam: a rule written outside srl (here, in this file) is one type
//! implementing `Rule`, and every training loop runs it — the grid world's and the cart-pole's,
//! one run alone and in lanes on every instruction set — with the same bits. The spec names the
//! rule (`[agent] rule`), and naming today's rule changes nothing.

mod common;

use std::sync::atomic::AtomicBool;

use common::{Run, predicate, srl};
use srl::agent::rule::{NextState, Rule};
use srl::agent::{AgentParams, QTable};
use srl::control::LqController;
use srl::control::lq::{LqWeights, design};
use srl::env::boxes::Boxes;
use srl::env::cartpole::CartPoleParams;
use srl::env::gridworld::{GridMap, GridWorld};
use srl::lanes::{Isa, Lanes, Real};
use srl::seed::{RunSeeds, stable_key};
use srl::supervisor::WaypointSet;
use srl::train::grid::lanes::{GridLaneControl, GridLaneRun, run_grid_lanes_on};
use srl::train::lanes::{LaneControl, LaneRun, run_lanes_on};
use srl::train::{
    CartPoleEpisode, CartPoleOutcome, CartPoleTask, CartPoleTraining, GridEpisode, GridOutcome,
    GridTraining, Streams,
};

/// A myopic rule: V(s′) = 0, so the target is the reward alone.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Myopic;

impl Rule for Myopic {
    fn value<L: Lanes, const A: usize>(&self, _: &[L::F; A], _: &NextState<L>) -> L::F {
        L::F::splat(0.0)
    }
}

/// V(s′) = the mean of Q(s′, ·) (the value of the uniformly random policy's next step), mixed
/// with the advised action's value as Q-learning's advice-consistent rule does.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Mean;

impl Rule for Mean {
    fn value<L: Lanes, const A: usize>(&self, next: &[L::F; A], s: &NextState<L>) -> L::F {
        let sum = next.iter().fold(L::F::splat(0.0), |acc, &q| acc + q);
        let mean = sum * L::F::splat(1.0 / A as f64);
        let f = s.fraction;
        let mixed = f * s.advised_value + (L::F::splat(1.0) - f) * mean;
        L::F::select(s.advised, mixed, mean)
    }
}

fn grid_training<'a, R>(
    world: &'a GridWorld,
    advice: &'a [u8],
    f: f64,
    rule: R,
) -> GridTraining<'a, R> {
    GridTraining {
        world,
        advice,
        agent: AgentParams::GRIDWORLD,
        supervisor_fraction: f,
        episodes: 40,
        max_steps: 10_000,
        eval_max_steps: 200,
        rule,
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

fn q_bits(rows: &[[f64; 4]]) -> Vec<u64> {
    rows.iter().flat_map(|row| row.map(f64::to_bits)).collect()
}

/// Grid runs handed to the lanes in order, their outcomes and Q-tables kept.
struct GridRuns<'t, 'a, R> {
    runs: Vec<(&'t GridTraining<'a, R>, RunSeeds)>,
    next: usize,
    done: Vec<Option<(String, Vec<u64>)>>,
}

impl<'t, 'a, R: Rule> GridLaneControl<'t, 'a, R> for GridRuns<'t, 'a, R> {
    fn next_run(&mut self) -> Option<GridLaneRun<'t, 'a, R>> {
        let (training, seeds) = *self.runs.get(self.next)?;
        self.next += 1;
        Some((self.next as u64 - 1, training, seeds))
    }
    fn abandoned(&self) -> bool {
        false
    }
    fn episode(&mut self, _: u64, _: &GridEpisode) {}
    fn finished(&mut self, run: u64, outcome: GridOutcome, q: &[[f64; 4]]) {
        self.done[run as usize] = Some((format!("{outcome:?}"), q_bits(q)));
    }
}

/// Every run of `trainings` alone and in lanes on every instruction set: the same outcome and
/// the same Q-table bits.
fn assert_grid_lanes_match<R: Rule>(trainings: &[&GridTraining<'_, R>], runs: u64) {
    let runs: Vec<_> = (0..runs)
        .map(|r| {
            let t = trainings[r as usize % trainings.len()];
            (t, RunSeeds::derive(11, r, stable_key("rule seam")))
        })
        .collect();
    let alone: Vec<(String, Vec<u64>)> = runs
        .iter()
        .map(|(t, s)| {
            let (outcome, q) = t
                .run_with_table(s, &AtomicBool::new(false), |_| {})
                .expect("not abandoned");
            (format!("{outcome:?}"), q_bits(q.rows()))
        })
        .collect();
    for isa in Isa::available() {
        let mut lanes = GridRuns {
            runs: runs.clone(),
            next: 0,
            done: vec![None; runs.len()],
        };
        assert!(run_grid_lanes_on(isa, &mut lanes));
        for (r, expected) in alone.iter().enumerate() {
            let got = lanes.done[r].as_ref().expect("finished");
            assert!(
                got == expected,
                "{isa:?}: run {r} differs from the run alone"
            );
        }
    }
}

#[test]
fn a_rule_outside_srl_drives_the_grid_world_alone_and_in_lanes() {
    let (world, advice) = paper();
    let unsupervised = grid_training(&world, &[], 0.0, Mean);
    let half = grid_training(&world, &advice, 0.5, Mean);
    let advised = grid_training(&world, &advice, 1.0, Mean);
    assert_grid_lanes_match(&[&unsupervised, &half, &advised], 19);
}

#[test]
fn the_myopic_rule_learns_the_immediate_rewards_exactly() {
    // With V(s′) = 0 and α = 1 every tried pair's value is its reward: −1 for a move, −100 for a
    // bump (the reward of the grid world, fixed by SPEC §1); an untried pair keeps Q = 0.
    let (world, _) = paper();
    let training = GridTraining {
        episodes: 30,
        ..grid_training(&world, &[], 0.0, Myopic)
    };
    let seeds = RunSeeds::derive(5, 0, stable_key("myopic"));
    let (_, q) = training
        .run_with_table(&seeds, &AtomicBool::new(false), |_| {})
        .expect("not abandoned");
    let mut tried = 0;
    for (state, row) in q.rows().iter().enumerate() {
        for (action, &value) in row.iter().enumerate() {
            if value == 0.0 {
                continue;
            }
            tried += 1;
            let (_, reward, _) = world.step(state, action);
            assert_eq!(value, reward, "Q({state}, {action})");
            assert!(
                value == -1.0 || value == -100.0,
                "Q({state}, {action}) = {value}"
            );
        }
    }
    assert!(tried > 100, "30 episodes try many pairs ({tried})");
}

/// Cart-pole runs handed to the lanes in order, their outcomes and Q-tables kept.
struct CartPoleRuns<'t, 'a, R> {
    runs: Vec<(&'t CartPoleTraining<'a, R>, RunSeeds)>,
    next: usize,
    done: Vec<Option<(String, Vec<u64>)>>,
}

fn table_bits(q: &QTable<3>) -> Vec<u64> {
    q.rows()
        .iter()
        .flat_map(|row| row.map(f64::to_bits))
        .collect()
}

impl<'t, 'a, R: Rule> LaneControl<'t, 'a, R> for CartPoleRuns<'t, 'a, R> {
    fn next_run(&mut self) -> Option<LaneRun<'t, 'a, R>> {
        let (training, seeds) = *self.runs.get(self.next)?;
        self.next += 1;
        Some((self.next as u64 - 1, training, seeds))
    }
    fn abandoned(&self) -> bool {
        false
    }
    fn episode(&mut self, _: u64, _: &CartPoleEpisode) {}
    fn finished(&mut self, run: u64, outcome: CartPoleOutcome, q: QTable<3>) {
        self.done[run as usize] = Some((format!("{outcome:?}"), table_bits(&q)));
    }
}

#[test]
fn a_rule_outside_srl_drives_the_cart_pole_alone_and_in_lanes() {
    let params = CartPoleParams::default();
    let boxes = Boxes::paper();
    let lq = LqController::new(
        &design(&params, &LqWeights::default()).expect("default design"),
        params.force_magnitude,
    );
    let supervised = CartPoleTraining {
        params,
        boxes: &boxes,
        task: CartPoleTask::SwingUp,
        agent: AgentParams::CARTPOLE,
        rule: Mean,
        supervisor: Some(lq),
        supervisor_fraction: 0.5,
        lq,
        episodes: 60,
        max_steps: 300,
        eval_every: 20,
        eval_starts: 2,
        advice_episodes: None,
        start_theta_dot: 0.0,
    };
    let plain = CartPoleTraining {
        supervisor: None,
        ..supervised.clone()
    };
    let runs: Vec<_> = (0..7u64)
        .map(|r| {
            let t = if r % 2 == 0 { &supervised } else { &plain };
            (t, RunSeeds::derive(13, r, stable_key("rule seam")))
        })
        .collect();
    let alone: Vec<(String, Vec<u64>)> = runs
        .iter()
        .map(|(t, s)| {
            let (outcome, q) = t.run_with_table(s, |_| {});
            (format!("{outcome:?}"), table_bits(&q))
        })
        .collect();
    for isa in Isa::available() {
        let mut lanes = CartPoleRuns {
            runs: runs.clone(),
            next: 0,
            done: vec![None; runs.len()],
        };
        assert!(run_lanes_on(isa, &mut lanes));
        for (r, expected) in alone.iter().enumerate() {
            let got = lanes.done[r].as_ref().expect("finished");
            assert!(
                got == expected,
                "{isa:?}: run {r} differs from the run alone"
            );
        }
    }
}

#[test]
fn the_spec_names_the_rule_and_naming_q_changes_nothing() {
    let dir = tempfile::tempdir().expect("temp dir");
    let plain = dir.path().join("plain.toml");
    let named = dir.path().join("named.toml");
    let body = "task = \"gridworld\"\nname = \"rule\"\nepisodes = 30\nreplicates = 3\n";
    std::fs::write(&plain, format!("{body}[agent]\nepsilon = 0.1\n")).unwrap();
    std::fs::write(
        &named,
        format!("{body}[agent]\nepsilon = 0.1\nrule = \"q\"\n"),
    )
    .unwrap();
    let hash = |path: &std::path::Path| {
        let out = srl()
            .arg("validate")
            .arg(path)
            .output()
            .expect("validate runs");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).unwrap();
        let at = text
            .find("spec hash ")
            .unwrap_or_else(|| panic!("validate prints the spec hash:\n{text}"));
        text[at..].split([',', ')']).next().unwrap().to_string()
    };
    assert_eq!(hash(&plain), hash(&named));
    let wrong = dir.path().join("wrong.toml");
    std::fs::write(&wrong, format!("{body}[agent]\nrule = \"sarsa\"\n")).unwrap();
    srl()
        .arg("validate")
        .arg(&wrong)
        .assert()
        .failure()
        .stderr(predicate::str::contains("wrong.toml:6"))
        .stderr(predicate::str::contains("rule"))
        .stderr(predicate::str::contains("\"q\""));
}
