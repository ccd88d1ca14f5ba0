//! The canonical encoding of a spec: every resolved value that changes what runs compute,
//! written key by key in a fixed order and format. Two specs run the same experiment exactly
//! when their encodings are equal (comments, key order, spelling of numbers and the `[report]`
//! settings aside), and the spec hash recorded in every output is a stable key of it.
//!
//! How many replicates are run is not part of it (nor the sequential-replication settings that
//! plan them): replicate k of a cell is the same run whatever the count, so a sweep resumed with
//! more replicates keeps every run it has.
//!
//! The encoding is written by hand, never derived from `Debug`, so renaming a field does not
//! change it. Its hash is pinned for every shipped spec in a test: a change to this file that
//! alters one is a visible, value-breaking decision.

use std::fmt::Write as _;

use super::{AxisValues, Spec, Task};
use crate::agent::rule::RuleName;
use crate::named::Named;
use crate::seed::stable_key;

/// Version of the encoding; part of the encoded text.
pub const ENCODING: &str = "srl-spec v3";

fn number(v: f64) -> String {
    // `{:?}` is Rust's shortest round-trip form with a `.0` on integers: stable and exact.
    format!("{v:?}")
}

fn numbers(values: &[f64]) -> String {
    let parts: Vec<String> = values.iter().map(|&v| number(v)).collect();
    format!("[{}]", parts.join(", "))
}

fn string(text: &str) -> String {
    super::document::toml_string(text)
}

/// The canonical encoding of `spec`.
pub fn encode(spec: &Spec) -> String {
    let mut s = String::new();
    let mut line = |key: &str, value: String| {
        let _ = writeln!(s, "{key} = {value}");
    };
    line("encoding", string(ENCODING));
    line("task", string(spec.task.name()));
    line("seed", spec.seed.to_string());
    line("episodes", spec.episodes.to_string());
    line("curve_points", spec.curve_points.to_string());
    let a = &spec.agent;
    line("agent.alpha", number(a.params.alpha));
    line("agent.gamma", number(a.params.gamma));
    line("agent.epsilon", number(a.params.epsilon));
    line("agent.q_init", number(a.params.q_init));
    line("agent.supervisor_fraction", number(a.supervisor_fraction));
    // The rule only when it is not Q-learning, so every spec written before rules could be
    // named keeps its hash.
    if a.rule != RuleName::Q {
        line("agent.rule", string(a.rule.name()));
    }
    line("agent.bootstrap", string(a.bootstrap.name()));
    if let Some(k) = a.advice_episodes {
        line("agent.advice_episodes", k.to_string());
    }
    for (axis, values) in spec.axes.iter() {
        let value = match values {
            AxisValues::Numbers(v) => numbers(v),
            AxisValues::Names(v) => {
                let parts: Vec<String> = v.iter().map(|n| string(n)).collect();
                format!("[{}]", parts.join(", "))
            }
        };
        line(&format!("sweep.{}", axis.name()), value);
    }
    let task = spec.task;
    if task == Task::GRIDWORLD {
        {
            let g = &spec.gridworld;
            line("gridworld.map", string(&g.map.to_ascii()));
            line("gridworld.max_steps", g.max_steps.to_string());
            line("gridworld.eval_max_steps", g.eval_max_steps.to_string());
            line("gridworld.waypoints", string(&g.waypoints));
            for (name, set) in &spec.waypoint_sets {
                let advice: Vec<String> = set
                    .waypoints
                    .iter()
                    .map(|w| format!("[{}, {}, {}]", w.row, w.col, string(w.action.name())))
                    .collect();
                line(
                    &format!("waypoints.{}.advice", string(name)),
                    format!("[{}]", advice.join(", ")),
                );
            }
        }
    } else if let Some(cartpole_task) = task.cartpole() {
        {
            let c = &spec.cartpole;
            let p = &c.params;
            line("cartpole.friction", string(p.friction.name()));
            line("cartpole.integrator", string(p.integrator.name()));
            line(
                "cartpole.max_steps",
                spec.cartpole_max_steps(cartpole_task).to_string(),
            );
            line(
                "cartpole.eval_every",
                spec.cartpole_eval_every(cartpole_task).to_string(),
            );
            line("cartpole.eval_starts", c.eval_starts.to_string());
            line("cartpole.boxes", string(c.boxes.name()));
            line(
                "cartpole.start_theta_dot_deg",
                number(c.start_theta_dot_deg),
            );
            for (key, v) in [
                ("cart_mass", p.cart_mass),
                ("pole_mass", p.pole_mass),
                ("pole_half_length", p.pole_half_length),
                ("gravity", p.gravity),
                ("cart_friction", p.cart_friction),
                ("pole_friction", p.pole_friction),
                ("dt", p.dt),
                ("force", p.force_magnitude),
                ("track_limit", p.track_limit),
            ] {
                line(&format!("cartpole.{key}"), number(v));
            }
            let b = &c.balance;
            line("cartpole.balance.x", numbers(&b.x));
            line("cartpole.balance.x_dot", numbers(&b.x_dot));
            line("cartpole.balance.theta_deg", numbers(&b.theta_deg));
            line("cartpole.balance.theta_dot_deg", numbers(&b.theta_dot_deg));
            let w = &c.swingup;
            line("cartpole.swingup.x", numbers(&w.x));
            line("cartpole.swingup.x_dot", numbers(&w.x_dot));
            line("cartpole.swingup.theta_bins", w.theta_bins.to_string());
            line("cartpole.swingup.theta_dot", numbers(&w.theta_dot));
            line("lq.q_diag", numbers(&spec.lq.q_diag));
            line("lq.r", number(spec.lq.r));
        }
    } else if let Some(table) = spec.world_tables.get(task.world()) {
        // A world outside srl: its own table, as it encodes it.
        for (key, value) in table.encode() {
            line(&format!("{}.{key}", task.world()), value);
        }
    }
    s
}

/// The spec hash: 16 hex digits of the stable key of the canonical encoding.
pub fn hash(spec: &Spec) -> String {
    format!("{:016x}", stable_key(&encode(spec)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Section;
    use std::path::Path;

    fn spec(text: &str) -> Spec {
        Spec::parse(text, Path::new("t.toml"), &Section::ALL, &[]).unwrap()
    }

    #[test]
    fn formatting_and_order_of_the_file_do_not_matter() {
        let a = spec("task = \"gridworld\"\nseed = 1\n[agent]\nepsilon = 0.1\n");
        let b = spec("# a comment\nseed = 0x1\ntask = 'gridworld'\n[agent]\nepsilon = 1e-1\n");
        assert_eq!(encode(&a), encode(&b));
        let c = spec("task = \"gridworld\"\nseed = 2\n");
        assert_ne!(hash(&a), hash(&c));
    }

    #[test]
    fn report_settings_and_name_are_not_part_of_the_experiment() {
        let a = spec("task = \"gridworld\"\nname = \"a\"\n");
        let b = spec("task = \"gridworld\"\nname = \"b\"\n[report]\nbootstrap_resamples = 20000\n");
        assert_eq!(hash(&a), hash(&b));
    }

    #[test]
    fn the_number_of_replicates_is_not_part_of_the_experiment() {
        let a = spec("task = \"gridworld\"\nreplicates = 30\n");
        let b = spec(
            "task = \"gridworld\"\nreplicates = 100\n[sweep]\nsupervisor_fraction = [0.0, 1.0]\n",
        );
        let c = spec(
            "task = \"gridworld\"\nreplicates = 10\n[sweep]\nsupervisor_fraction = [0.0, 1.0]\ntarget_halfwidth = { metric = \"e_conv\", delta_rmst = 1.5 }\nmax_replicates = 400\n",
        );
        assert_ne!(hash(&a), hash(&b));
        assert_eq!(hash(&b), hash(&c));
        let s = c.sequential.expect("sequential replication");
        assert_eq!(
            (s.metric.as_str(), s.delta_rmst, s.max_replicates),
            ("e_conv", 1.5, 400)
        );
    }
}
