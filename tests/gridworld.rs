//! Grid-world behaviour against docs/method.md's independent facts (reference values computed outside
//! this project).

use srl::agent::AgentParams;
use srl::agent::rule::QLearning;
use srl::env::gridworld::{GridMap, GridWorld};
use srl::seed::{RunSeeds, stable_key};
use srl::supervisor::WaypointSet;
use srl::train::{Bootstrap, GridOutcome, GridTraining, Streams};

fn training<'a>(world: &'a GridWorld, advice: &'a [u8], f: f64) -> GridTraining<'a> {
    GridTraining {
        world,
        advice,
        agent: AgentParams::GRIDWORLD,
        supervisor_fraction: f,
        episodes: 150,
        max_steps: 10_000,
        eval_max_steps: 200,
        rule: QLearning::default(),
        advice_episodes: None,
        streams: Streams::PerRun,
        evaluation_shortcuts: true,
    }
}

fn outcomes(t: &GridTraining<'_>, seeds: u64, key: &str) -> Vec<GridOutcome> {
    (0..seeds)
        .map(|r| t.run(&RunSeeds::derive(4242, r, stable_key(key)), |_| {}))
        .collect()
}

fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let m = values.iter().sum::<f64>() / n;
    let v = values.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, v.sqrt())
}

#[test]
fn paper_map_optimum_is_22_moves() {
    let world = GridWorld::new(GridMap::paper());
    assert_eq!(world.optimal_length(), 22);
}

/// docs/method.md §4 reference (1000 seeds, α = 1, ε = 0.1, f = 1, budget 150): E_find mean 31.1 (median
/// 31) unsupervised, 18.9 (median 19) with the paper waypoints. Over 200 seeds our mean must lie
/// within 3 standard errors of the reference mean, and our median within ±2 episodes.
#[test]
fn e_find_over_200_seeds_lands_within_the_reference_spread() {
    let map = GridMap::paper();
    let advice = WaypointSet::paper().advice_table(&map).unwrap();
    let world = GridWorld::new(map);
    for (f, table, ref_mean, ref_median) in
        [(0.0, &[][..], 31.1, 31.0), (1.0, &advice[..], 18.9, 19.0)]
    {
        let runs = outcomes(&training(&world, table, f), 200, "e_find");
        let finds: Vec<f64> = runs
            .iter()
            .map(|o| {
                f64::from(
                    o.e_find
                        .expect("every run finds the optimum within 150 episodes"),
                )
            })
            .collect();
        let (m, sd) = mean_sd(&finds);
        let se = sd / (finds.len() as f64).sqrt();
        assert!(
            (m - ref_mean).abs() <= 3.0 * se,
            "f = {f}: mean {m:.2} vs reference {ref_mean} (se {se:.2})"
        );
        let mut sorted = finds.clone();
        sorted.sort_by(f64::total_cmp);
        let median = (sorted[99] + sorted[100]) / 2.0;
        assert!(
            (median - ref_median).abs() <= 2.0,
            "f = {f}: median {median} vs {ref_median}"
        );
    }
}

/// docs/method.md §1: with a plain max bootstrap and f = 1, the untried actions of a waypoint keep Q = 0 and
/// the agent circles; none of 10 000 reference runs converged within 200 episodes. The
/// advice-consistent bootstrap converges.
#[test]
fn waypoint_trap_plain_max_stalls_and_advice_consistent_converges() {
    let map = GridMap::paper();
    let advice = WaypointSet::paper().advice_table(&map).unwrap();
    let world = GridWorld::new(map);
    let mut t = training(&world, &advice, 1.0);
    t.episodes = 200;
    t.max_steps = 2_000;
    t.rule.bootstrap = Bootstrap::PlainMax;
    let mut capped = 0u32;
    let mut episodes = 0u32;
    for r in 0..20 {
        let o = t.run(&RunSeeds::derive(7, r, stable_key("trap")), |e| {
            episodes += 1;
            capped += u32::from(e.steps == 2_000 && e.episode >= 4);
        });
        assert_eq!(o.e_conv, None, "plain max converged on seed {r}");
    }
    assert!(
        capped as f64 >= 0.9 * episodes as f64 * 197.0 / 200.0,
        "{capped} of {episodes} episodes hit the cap"
    );
    t.rule.bootstrap = Bootstrap::AdviceConsistent;
    let converged = (0..20)
        .filter(|&r| {
            t.run(&RunSeeds::derive(7, r, stable_key("trap")), |_| {})
                .e_conv
                .is_some()
        })
        .count();
    assert_eq!(converged, 20);
}

#[test]
fn same_seed_gives_bit_identical_runs() {
    let map = GridMap::paper();
    let advice = WaypointSet::paper().advice_table(&map).unwrap();
    let world = GridWorld::new(map);
    let t = GridTraining {
        supervisor_fraction: 0.5,
        ..training(&world, &advice, 0.5)
    };
    let seeds = RunSeeds::derive(99, 3, stable_key("det"));
    let mut a = Vec::new();
    let mut b = Vec::new();
    let oa = t.run(&seeds, |e| a.push(*e));
    let ob = t.run(&seeds, |e| b.push(*e));
    assert_eq!(oa, ob);
    assert_eq!(a, b);
    // A different replicate gives a different run.
    let oc = t.run(&RunSeeds::derive(99, 4, stable_key("det")), |_| {});
    assert_ne!(oa, oc);
}

#[test]
fn evaluation_shortcuts_change_nothing_but_the_time() {
    // Cycle detection and path reuse are exact: the same metrics and the same evaluation after
    // every episode, for the baseline, full and partial advice, advice withdrawn, and a plain
    // max bootstrap (whose agents circle).
    let map = GridMap::paper();
    let advice = WaypointSet::paper().advice_table(&map).unwrap();
    let world = GridWorld::new(map);
    let cases = [
        training(&world, &[], 0.0),
        training(&world, &advice, 1.0),
        training(&world, &advice, 0.5),
        GridTraining {
            advice_episodes: Some(20),
            ..training(&world, &advice, 1.0)
        },
        GridTraining {
            rule: QLearning {
                bootstrap: Bootstrap::PlainMax,
            },
            ..training(&world, &advice, 0.75)
        },
        GridTraining {
            agent: AgentParams {
                epsilon: 0.3,
                ..AgentParams::GRIDWORLD
            },
            ..training(&world, &advice, 1.0)
        },
    ];
    for (i, fast) in cases.iter().enumerate() {
        let slow = GridTraining {
            evaluation_shortcuts: false,
            ..fast.clone()
        };
        for r in 0..300 {
            let seeds = RunSeeds::derive(17, r, stable_key(&format!("shortcuts{i}")));
            let (mut a, mut b) = (Vec::new(), Vec::new());
            let oa = fast.run(&seeds, |e| a.push(*e));
            let ob = slow.run(&seeds, |e| b.push(*e));
            assert_eq!(oa, ob, "case {i}, replicate {r}");
            assert!(a == b, "case {i}, replicate {r}: evaluations differ");
        }
    }
}
