//! Validation: the checks that relate values to each other, after every value has been read.
//! Each problem is positioned at the value it is about, through the locations the reader
//! recorded.

use super::document::Sources;
use super::table::{Collector, suggest};
use super::{Axis, AxisValues, PAPER, Section, Spec};
use crate::named::Named;

/// Runs every check and records the problems in `c`.
pub(super) fn validate(c: &mut Collector<'_>, spec: &Spec) {
    name(c, spec);
    axes(c, spec);
    waypoints(c, spec);
    edges(c, spec);
    cartpole(c, spec);
}

fn cartpole(c: &mut Collector<'_>, spec: &Spec) {
    let Some(task) = spec.task.cartpole() else {
        if let Some(loc) = c.spans.get("sweep.boxes") {
            let message = if spec.task == super::Task::GRIDWORLD {
                "sweep.boxes: box layouts are the cart-pole's; the grid world has none".to_string()
            } else {
                format!(
                    "sweep.boxes: box layouts are the cart-pole's; the task {} has none",
                    spec.task.name()
                )
            };
            c.error(Section::Sweep, loc, message);
        }
        return;
    };
    let every = spec.cartpole_eval_every(task);
    if every > spec.episodes {
        let loc = c.spans.first_of(&["cartpole.eval_every", "episodes"]);
        c.error(
            Section::Cartpole,
            loc,
            format!(
                "cartpole.eval_every: {every} is more than the {} episodes of the budget; no evaluation would run",
                spec.episodes
            ),
        );
    }
    if let Some(names) = spec.axes.names(Axis::Boxes) {
        for (i, name) in names.iter().enumerate() {
            if <crate::env::boxes::BoxesPreset as Named>::from_name(name).is_none() {
                let loc = c
                    .spans
                    .first_of(&[&format!("sweep.boxes[{i}]"), "sweep.boxes"]);
                c.error(
                    Section::Sweep,
                    loc,
                    format!(
                        "sweep.boxes: unknown box layout {name:?} (expected {})",
                        <crate::env::boxes::BoxesPreset as Named>::expected()
                    ),
                );
            }
        }
        if let Some(loc) = c.spans.get("cartpole.balance") {
            c.error(
                Section::Cartpole,
                loc,
                "cartpole.balance: edges cannot be given while sweep.boxes sweeps the box layouts",
            );
        }
    }
}

/// Why `name` cannot be a directory name under `reports/`, if it cannot.
pub fn directory_name_problem(name: &str) -> Option<&'static str> {
    if name.is_empty() {
        Some("is empty")
    } else if name == "." || name == ".." {
        Some("is not a directory name")
    } else if name.starts_with('.') {
        Some("starts with '.' (a hidden directory)")
    } else if name.contains(['/', '\\']) {
        Some("contains a path separator")
    } else if name.contains('\0') {
        Some("contains a NUL byte")
    } else if name.len() > 255 {
        Some("is longer than 255 bytes")
    } else {
        None
    }
}

fn name(c: &mut Collector<'_>, spec: &Spec) {
    let Some(problem) = directory_name_problem(&spec.name) else {
        return;
    };
    match c.spans.get("name") {
        Some(loc) => c.error(
            Section::Top,
            loc,
            format!(
                "name: {:?} {problem}; it must be a plain directory name",
                spec.name
            ),
        ),
        None => c.error(
            Section::Top,
            Sources::file_start(),
            format!(
                "name: the spec's file name gives the name {:?}, which {problem}; set `name = \"...\"` to a plain directory name",
                spec.name
            ),
        ),
    }
}

fn axes(c: &mut Collector<'_>, spec: &Spec) {
    let episodes = f64::from(spec.episodes);
    if let Some(k) = spec.agent.advice_episodes
        && k > spec.episodes
    {
        let loc = c.spans.first_of(&["agent.advice_episodes"]);
        c.error(
            Section::Agent,
            loc,
            format!(
                "agent.advice_episodes: {k} is more than the {} episodes of the budget",
                spec.episodes
            ),
        );
    }
    if let Some(values) = spec.axes.numbers(Axis::AdviceEpisodes) {
        for (i, &k) in values.iter().enumerate() {
            if k.fract() != 0.0 || k > episodes {
                let loc = c.spans.first_of(&[&format!("sweep.advice_episodes[{i}]")]);
                c.error(
                    Section::Sweep,
                    loc,
                    format!(
                        "sweep.advice_episodes: {k} is not a whole number of episodes in 0..={}",
                        spec.episodes
                    ),
                );
            }
        }
    }
    for (axis, values) in spec.axes.iter() {
        let field = format!("sweep.{}", axis.name());
        if values.is_empty() {
            let loc = c.spans.first_of(&[&field]);
            c.error(
                Section::Sweep,
                loc,
                format!("{field}: the axis is empty; give at least one value or remove it"),
            );
        }
        let repeated: Vec<(usize, String)> = match values {
            AxisValues::Numbers(v) => (0..v.len())
                .filter(|&i| v[..i].contains(&v[i]))
                .map(|i| (i, v[i].to_string()))
                .collect(),
            AxisValues::Names(v) => (0..v.len())
                .filter(|&i| v[..i].contains(&v[i]))
                .map(|i| (i, format!("{:?}", v[i])))
                .collect(),
        };
        for (i, text) in repeated {
            {
                let loc = c.spans.first_of(&[&format!("{field}[{i}]"), &field]);
                c.error(
                    Section::Sweep,
                    loc,
                    format!("{field}: {text} is listed twice"),
                );
            }
        }
    }
}

fn unknown_set(spec: &Spec, name: &str) -> String {
    let known: Vec<&str> = spec.waypoint_sets.keys().map(String::as_str).collect();
    let hint = suggest(name, known.iter().copied())
        .map(|s| format!("; did you mean {s:?}?"))
        .unwrap_or_default();
    format!(
        "unknown waypoint set {name:?} (known: {}){hint}",
        known.join(", ")
    )
}

fn waypoints(c: &mut Collector<'_>, spec: &Spec) {
    let user_sets: Vec<&String> = spec
        .waypoint_sets
        .keys()
        .filter(|n| c.spans.get(&format!("waypoints.{n}")).is_some())
        .collect();
    if let Some(loc) = c.spans.get(&format!("waypoints.{PAPER}")) {
        c.error(
            Section::Waypoints,
            loc,
            format!("waypoints.{PAPER}: {PAPER:?} is the built-in set of docs/method.md §2; give yours another name"),
        );
    }
    if !Axis::for_task(spec.task).contains(&Axis::Waypoints) {
        let advised_by = match spec.task.cartpole() {
            Some(_) => format!(
                "waypoints are grid-world advice; the task {} is advised by the LQ controller",
                spec.task.name()
            ),
            None => format!(
                "waypoints are grid-world advice; the task {} has none",
                spec.task.name()
            ),
        };
        if let Some(loc) = c.spans.get("sweep.waypoints") {
            c.error(
                Section::Sweep,
                loc,
                format!("sweep.waypoints: {advised_by}"),
            );
        }
        if let Some(loc) = c.spans.get("gridworld.waypoints") {
            c.error(
                Section::Gridworld,
                loc,
                "gridworld.waypoints: waypoints only apply to task = \"gridworld\"",
            );
        }
        for name in user_sets {
            let loc = c.spans.first_of(&[&format!("waypoints.{name}")]);
            c.error(
                Section::Waypoints,
                loc,
                format!("waypoints.{name}: {advised_by}"),
            );
        }
        return;
    }
    // The sets the cells use.
    let mut used: Vec<&str> = Vec::new();
    match spec.axes.names(Axis::Waypoints) {
        Some(names) => {
            for (i, name) in names.iter().enumerate() {
                if spec.waypoint_sets.contains_key(name) {
                    used.push(name);
                } else {
                    let loc = c.spans.first_of(&[&format!("sweep.waypoints[{i}]")]);
                    let message = unknown_set(spec, name);
                    c.error(Section::Sweep, loc, format!("sweep.waypoints: {message}"));
                }
            }
        }
        None => {
            let name = &spec.gridworld.waypoints;
            if spec.waypoint_sets.contains_key(name) {
                used.push(name);
            } else {
                let loc = c.spans.first_of(&["gridworld.waypoints"]);
                let message = unknown_set(spec, name);
                c.error(
                    Section::Gridworld,
                    loc,
                    format!("gridworld.waypoints: {message}"),
                );
            }
        }
    }
    let fractions = spec
        .axes
        .numbers(Axis::SupervisorFraction)
        .map_or_else(|| vec![spec.agent.supervisor_fraction], <[f64]>::to_vec);
    if fractions.iter().all(|&f| f == 0.0) {
        used.clear();
    }
    // Every set the user wrote must fit the map; the built-in one only where a cell uses it.
    for (name, set) in &spec.waypoint_sets {
        let written = user_sets.contains(&name);
        if !written && !used.contains(&name.as_str()) {
            continue;
        }
        for e in set.validate(&spec.gridworld.map) {
            if written {
                let loc = c
                    .spans
                    .first_of(&[&format!("waypoints.{name}.advice[{}]", e.index)]);
                c.error(Section::Waypoints, loc, format!("waypoints.{name}: {e}"));
            } else {
                let loc = c.spans.first_of(&["gridworld.map"]);
                c.error(
                    Section::Gridworld,
                    loc,
                    format!(
                        "gridworld.map: the built-in waypoint set {PAPER:?} does not fit this map ({e}); give the cells another set"
                    ),
                );
            }
        }
    }
}

fn edges(c: &mut Collector<'_>, spec: &Spec) {
    let b = &spec.cartpole.balance;
    let s = &spec.cartpole.swingup;
    let lists: [(&str, &[f64]); 7] = [
        ("cartpole.balance.x", &b.x),
        ("cartpole.balance.x_dot", &b.x_dot),
        ("cartpole.balance.theta_deg", &b.theta_deg),
        ("cartpole.balance.theta_dot_deg", &b.theta_dot_deg),
        ("cartpole.swingup.x", &s.x),
        ("cartpole.swingup.x_dot", &s.x_dot),
        ("cartpole.swingup.theta_dot", &s.theta_dot),
    ];
    for (field, values) in lists {
        if values.windows(2).any(|w| w[0] >= w[1]) {
            let loc = c.spans.first_of(&[field]);
            c.error(
                Section::Cartpole,
                loc,
                format!("{field}: edges must be strictly increasing"),
            );
        }
    }
}
