//! How much does pairing a supervised run with its baseline of the same replicate buy?
//!
//! For each way of laying out the generators ([`Streams`]), trains N supervised / baseline pairs
//! of the paper's grid experiment (ε = 0.1, the `paper` waypoints at f = 1, budget 150) and
//! reports the correlation of the pairs' restricted episodes to convergence and to the first
//! optimal path, and the variance ratio Var(s − b) / (Var(s) + Var(b)): the paired standard error
//! of Δ RMST relative to the unpaired one (censoring is at the budget, so the restricted mean is
//! the mean of min(T, budget)). Run with `cargo bench --bench pairing` (N = 20 000 by default;
//! `SRL_PAIRS=200000` for the full study).

use std::path::Path;

use rayon::prelude::*;
use srl::spec::{Section, Spec};
use srl::sweep::Experiment;
use srl::train::Streams;
use srl::world::grid::Grid;

const SPEC: &str = "task = \"gridworld\"\nseed = 20261215\nreplicates = 1\nepisodes = 150\n\
[sweep]\nsupervisor_fraction = [0.0, 1.0]\nwaypoints = [\"paper\"]\n";

fn moments(s: &[f64], b: &[f64]) -> (f64, f64) {
    let n = s.len() as f64;
    let (ms, mb) = (s.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut vs, mut vb, mut c) = (0.0, 0.0, 0.0);
    for (x, y) in s.iter().zip(b) {
        vs += (x - ms) * (x - ms);
        vb += (y - mb) * (y - mb);
        c += (x - ms) * (y - mb);
    }
    let rho = c / (vs * vb).sqrt();
    let vd: f64 = s
        .iter()
        .zip(b)
        .map(|(x, y)| x - y)
        .map(|d| d * d)
        .sum::<f64>()
        / n
        - ((ms - mb) * (ms - mb));
    (rho, vd * n / (vs + vb))
}

fn main() {
    let pairs: u32 = std::env::var("SRL_PAIRS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    let spec = Spec::parse(SPEC, Path::new("pairing.toml"), &Section::ALL, &[]).expect("spec");
    let experiment = Experiment::new(spec).expect("experiment");
    let cells = experiment.cells();
    let (base, sup) = (&cells[0], &cells[1]);
    println!(
        "pairing study: {pairs} pairs, the paper's grid experiment (eps 0.1, paper waypoints f = 1, budget 150)"
    );
    println!("| streams | metric | correlation | Var(s - b) / (Var(s) + Var(b)) |");
    println!("| --- | --- | --- | --- |");
    for streams in [Streams::PerRun, Streams::PerEpisode] {
        let train = |cell| {
            let mut t = experiment
                .world_as::<Grid>()
                .expect("a grid experiment")
                .training(experiment.spec(), cell);
            t.streams = streams;
            t
        };
        let (ts, tb) = (train(sup), train(base));
        let results: Vec<[f64; 4]> = (0..pairs)
            .into_par_iter()
            .map(|r| {
                let s = ts.run(&experiment.seeds(sup, r), |_| {});
                let b = tb.run(&experiment.seeds(base, r), |_| {});
                let v = |x: Option<u32>| f64::from(x.unwrap_or(150));
                [v(s.e_conv), v(b.e_conv), v(s.e_find), v(b.e_find)]
            })
            .collect();
        for (name, i) in [("e_conv", 0), ("e_find", 2)] {
            let s: Vec<f64> = results.iter().map(|r| r[i]).collect();
            let b: Vec<f64> = results.iter().map(|r| r[i + 1]).collect();
            let (rho, ratio) = moments(&s, &b);
            println!("| {streams:?} | {name} | {rho:.4} | {ratio:.4} |");
        }
    }
}
