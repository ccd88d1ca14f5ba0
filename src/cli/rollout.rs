//! `srl-sweep rollout`: the cart-pole under an LQ variant or an open-loop force list, as CSV.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::control::recovery::FALL_DEG;
use crate::control::{LqController, LqVariant, RecoveryTracker, simulate};
use crate::env::cartpole::{CartPoleState, wrap_angle};
use crate::error::{Error, Result};
use crate::files::write_atomic;
use crate::spec::Section;
use clap::ValueEnum;

/// Controllers for `rollout`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Controller {
    /// LQ, unclamped.
    Lq,
    /// LQ clamped to ±force.
    LqClamped,
    /// LQ's nearest available action (−F, 0, +F).
    LqNearest,
    /// Forces read from --forces, one per line.
    OpenLoop,
}

/// Arguments of `rollout`.
#[derive(Debug, clap::Args)]
pub struct RolloutArgs {
    /// Spec file (`[cartpole]` and `[lq]` are read).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// The controller.
    #[arg(long, value_enum)]
    pub controller: Controller,
    /// Text file of forces (N), one per line, for open-loop.
    #[arg(long)]
    pub forces: Option<PathBuf>,
    /// Initial state X,XDOT,THETA,THETADOT in SI units and radians.
    #[arg(long, allow_hyphen_values = true)]
    pub init: String,
    /// Number of steps.
    #[arg(long)]
    pub steps: usize,
    /// Write the CSV here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn parse_init(text: &str) -> Result<CartPoleState> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 4 {
        return Err(Error::Input(format!(
            "--init: expected X,XDOT,THETA,THETADOT (four numbers), got {text:?}"
        )));
    }
    let mut v = [0.0; 4];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| {
                Error::Input(format!(
                    "--init: component {} ({p:?}) is not a finite number",
                    i + 1
                ))
            })?;
    }
    Ok(CartPoleState::new(v[0], v[1], v[2], v[3]))
}

fn read_forces(path: &Path, steps: usize) -> Result<Vec<f64>> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Error::Input(format!(
            "{}: cannot read the forces file: {e}",
            path.display()
        ))
    })?;
    let mut forces = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let f = t
            .parse::<f64>()
            .ok()
            .filter(|f| f.is_finite())
            .ok_or_else(|| {
                let column = line.len() - line.trim_start().len() + 1;
                Error::Input(format!(
                    "{}:{}:{column}: {t:?} is not a force in newtons",
                    path.display(),
                    i + 1
                ))
            })?;
        forces.push(f);
    }
    if forces.len() < steps {
        return Err(Error::Input(format!(
            "{}: has {} forces, but --steps {steps} needs one per step",
            path.display(),
            forces.len()
        )));
    }
    Ok(forces)
}

fn fmt_force(f: f64) -> String {
    if f.is_nan() {
        "nan".into()
    } else {
        format!("{f:?}")
    }
}

/// `srl-sweep rollout`.
pub fn rollout(args: &RolloutArgs) -> Result<()> {
    let spec = super::load_spec(
        args.spec.as_deref(),
        &Section::CONTROL,
        &[],
        &crate::world::Worlds::default(),
    )?;
    let params = spec.cartpole.params;
    let init = parse_init(&args.init)?;
    let forces = match (args.controller, &args.forces) {
        (Controller::OpenLoop, Some(path)) => Some(read_forces(path, args.steps)?),
        (Controller::OpenLoop, None) => {
            return Err(Error::Input(
                "--controller open-loop needs --forces FILE".into(),
            ));
        }
        (_, Some(_)) => {
            return Err(Error::Input(
                "--forces is only used with --controller open-loop".into(),
            ));
        }
        _ => None,
    };
    let lq = match args.controller {
        Controller::OpenLoop => None,
        _ => Some(LqController::new(
            &spec.lq_design()?,
            params.force_magnitude,
        )),
    };
    let variant = match args.controller {
        Controller::LqClamped => LqVariant::Clamped,
        Controller::LqNearest => LqVariant::Nearest,
        _ => LqVariant::Unclamped,
    };
    let mut csv = String::from("step,t,x,x_dot,theta,theta_dot,force");
    if lq.is_some() {
        csv.push_str(",u_lq_raw");
    }
    csv.push('\n');
    let mut tracker = RecoveryTracker::new(params.track_limit);
    simulate(&params, init, args.steps, |k, state| {
        tracker.observe(state);
        let (force, raw) = if k == args.steps {
            (f64::NAN, f64::NAN)
        } else if let Some(f) = &forces {
            (f[k], f64::NAN)
        } else {
            let c = lq.as_ref().expect("an LQ controller");
            (c.force(state, variant), c.command(state))
        };
        let t = k as f64 * params.dt;
        let _ = write!(
            csv,
            "{k},{t:?},{:?},{:?},{:?},{:?},{}",
            state.x,
            state.x_dot,
            state.theta,
            state.theta_dot,
            fmt_force(force)
        );
        if lq.is_some() {
            let _ = write!(csv, ",{}", fmt_force(raw));
        }
        csv.push('\n');
        Some(force)
    });
    let upright = wrap_angle(init.theta).abs() <= FALL_DEG.to_radians();
    let summary = upright.then(|| {
        let r = tracker.finish();
        let show = |v: Option<u32>| v.map_or("never".to_string(), |n| n.to_string());
        format!(
            "recovery (steps until |theta| stays within the band): 2 deg: {}, 5 deg: {}{}",
            show(r.steps_2deg),
            show(r.steps_5deg),
            if r.failed {
                " (failed: the pole passed 15 deg or the cart left the track)"
            } else {
                ""
            }
        )
    });
    match &args.out {
        Some(path) => {
            write_atomic(path, csv.as_bytes())?;
            let mut text = format!("wrote {} ({} steps)\n", path.display(), args.steps);
            if let Some(s) = summary {
                text.push_str(&s);
                text.push('\n');
            }
            super::write_stdout(text.as_bytes())
        }
        None => {
            super::write_stdout(csv.as_bytes())?;
            if let Some(s) = summary {
                eprintln!("{s}");
            }
            Ok(())
        }
    }
}
