//! `srl-sweep validate`: checks a spec and prints its cells; computes nothing.

use std::fmt::Write as _;
use std::path::PathBuf;

use srl::error::Result;
use srl::named::Named;
use srl::sweep::Experiment;

/// Arguments of `srl-sweep validate`.
#[derive(Debug, clap::Args)]
pub struct ValidateArgs {
    /// The spec file.
    pub spec: PathBuf,
    /// Set a spec key, e.g. --set agent.epsilon=0.2 (TOML syntax; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// `srl-sweep validate`.
pub fn validate(args: &ValidateArgs) -> Result<()> {
    let overrides = super::run::overrides(&args.set)?;
    let experiment = Experiment::new(super::load_sweep_spec(&args.spec, &overrides)?)?;
    let spec = experiment.spec();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: ok — task {}, {} cells × {} replicates = {} runs of {} episodes (master seed {}, spec hash {})",
        args.spec.display(),
        spec.task.name(),
        experiment.cells().len(),
        spec.replicates,
        experiment.n_runs(),
        spec.episodes,
        spec.seed,
        srl::spec::canonical::hash(spec)
    );
    if let Some(seq) = &spec.sequential {
        let _ = writeln!(
            out,
            "sequential replication: the {} replicates are a pilot; batches follow until each comparison's 95% interval of Δ RMST on {} has a half-width of at most {} (at most {} replicates per cell, {} runs)",
            spec.replicates,
            seq.metric,
            seq.delta_rmst,
            experiment.width(),
            experiment.id_space()
        );
    }
    let _ = writeln!(
        out,
        "cell  epsilon  alpha  gamma  supervisor_fraction  waypoints  role"
    );
    for c in experiment.cells() {
        let _ = writeln!(
            out,
            "{:>4}  {:>7}  {:>5}  {:>5}  {:>19}  {:>9}  {}",
            c.id,
            c.epsilon,
            c.alpha,
            c.gamma,
            c.supervisor_fraction,
            c.waypoints.as_deref().unwrap_or("-"),
            if c.is_baseline() {
                "baseline"
            } else {
                "supervised"
            }
        );
    }
    super::write_stdout(out.as_bytes())
}
