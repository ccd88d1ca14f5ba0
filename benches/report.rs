//! What a report costs: one bootstrap resample (as multiplicities), a cell's summary and a
//! comparison, at the sizes of `sweeps/epsilon.toml` (1 000 runs per cell) and of a
//! million-run sweep (100 000 per cell). The whole report is timed by `scripts/bench-report.sh`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use srl::report::Metric;
use srl::report::analysis::{compare, summarise};
use srl::seed::SrlRng;
use srl::stats::TimeToEvent;
use srl::stats::bootstrap::BootstrapConfig;
use srl::stats::resample::{Categories, JointResampler, Resampler};

/// `n` geometric episodes to convergence (p = 0.05) censored at 150: about 40 distinct values
/// at n = 1 000, like a cell of the epsilon sweep.
fn sample(n: usize, seed: u64) -> Vec<TimeToEvent> {
    let mut rng = SrlRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let u: f64 = 1.0 - rng.random::<f64>();
            let t = (u.ln() / 0.95f64.ln()).ceil().max(1.0) + 20.0;
            if t <= 150.0 {
                TimeToEvent::event(t)
            } else {
                TimeToEvent::censored(150.0)
            }
        })
        .collect()
}

fn resampling(c: &mut Criterion) {
    let mut group = c.benchmark_group("resample");
    for n in [1_000usize, 100_000] {
        let cats = Categories::new(&sample(n, 1));
        let resampler = Resampler::new(cats.counts());
        let mut rng = SrlRng::seed_from_u64(2);
        let mut out = vec![0; cats.len()];
        group.throughput(Throughput::Elements(1));
        group.bench_function(format!("n={n},categories={}", cats.len()), |b| {
            b.iter(|| {
                resampler.draw(&mut rng, &mut out);
                black_box(&out);
            })
        });
    }
    // Two metrics of the same runs drawn together (the grid world's e_conv and e_find).
    for n in [1_000usize, 100_000] {
        let (a, b) = (sample(n, 1), sample(n, 9));
        let cats = [Categories::new(&a), Categories::new(&b)];
        let category_of = [&a, &b]
            .iter()
            .zip(&cats)
            .map(|(obs, c)| obs.iter().map(|o| c.index_of(o) as u32).collect())
            .collect();
        let joint = JointResampler::new(&[&cats[0], &cats[1]], category_of);
        let mut rngs = [SrlRng::seed_from_u64(2), SrlRng::seed_from_u64(3)];
        let mut out = vec![0; *joint.offsets().last().unwrap()];
        group.bench_function(format!("joint,n={n},metrics=2"), |bch| {
            bch.iter(|| {
                joint.draw(&mut rngs, &mut out);
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn estimates(c: &mut Criterion) {
    let cfg = BootstrapConfig {
        resamples: 10_000,
        confidence: 0.95,
        seed: 3,
    };
    let mut group = c.benchmark_group("report");
    group.sample_size(10);
    for n in [1_000usize, 100_000] {
        let (a, b) = (sample(n, 4), sample(n, 5));
        group.bench_function(format!("summary,n={n},B=10000"), |bench| {
            bench.iter(|| black_box(summarise(&a, 150.0, &cfg, "cell=0;metric=e_conv")))
        });
        group.bench_function(format!("comparison,n={n},B=10000"), |bench| {
            bench.iter(|| black_box(compare((1, 0), &a, &b, (Metric::E_CONV, 150.0), &cfg, None)))
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    targets = resampling, estimates
}
criterion_main!(benches);
