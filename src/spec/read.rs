//! Reading: one line per key. Types and ranges are checked here; relations between values are
//! the [`super::validate`] pass's.

use std::path::Path;

use super::document::{Document, Loc, Node};
use super::table::{
    ANY, ANY_U64, COUNT, Collector, NON_NEGATIVE, OPEN_UNIT, POSITIVE, TableHelper, suggest,
};
use super::{
    Axis, AxisValues, PAPER, Section, Spec, SpecWorld, Task, default_bootstrap_seed, validate,
};
use crate::env::gridworld::{Action, GridMap};
use crate::error::Diagnostic;
use crate::named::Named;
use crate::supervisor::{Waypoint, WaypointSet};

/// Reads `document` into a spec and every problem found (reading and validation); the spec
/// may name the tasks of `worlds` and give their tables.
pub(super) fn read(
    document: &Document,
    path: &Path,
    worlds: &[&dyn SpecWorld],
) -> (Spec, Vec<(Section, Diagnostic)>) {
    let mut c = Collector::new(&document.sources);
    let mut spec = Spec::defaults();
    spec.tasks.extend(worlds.iter().flat_map(|w| w.tasks()));
    let mut root = TableHelper::root(&document.root);
    read_top(&mut root, &mut c, &mut spec, path);
    for world in worlds {
        if let Some(table) = world.read(&mut root, &mut c) {
            let name = world.tasks().first().map_or("", |t| t.world());
            spec.world_tables.insert(name, table);
        }
    }

    let agent = root.table(&mut c, "agent", Section::Agent);
    read_agent(agent, &mut c, &mut spec);
    let mut waypoints = root.table(&mut c, "waypoints", Section::Waypoints);
    read_waypoint_sets(&mut waypoints, &mut c, &mut spec);
    let grid = root.table(&mut c, "gridworld", Section::Gridworld);
    read_gridworld(grid, &mut c, &mut spec);
    let cartpole = root.table(&mut c, "cartpole", Section::Cartpole);
    read_cartpole(cartpole, &mut c, &mut spec);
    let lq = root.table(&mut c, "lq", Section::Lq);
    read_lq(lq, &mut c, &mut spec);
    let report = root.table(&mut c, "report", Section::Report);
    read_report(report, &mut c, &mut spec);
    let sweep = root.table(&mut c, "sweep", Section::Sweep);
    read_sweep(sweep, &mut c, &mut spec);
    root.finish(&mut c);

    validate::validate(&mut c, &spec);
    spec.origin.spans = c.spans;
    spec.origin.sources = document.sources.clone();
    (spec, c.errors)
}

fn read_top(t: &mut TableHelper<'_>, c: &mut Collector<'_>, spec: &mut Spec, path: &Path) {
    if let Some(stem) = path.file_stem() {
        spec.name = stem.to_string_lossy().into_owned();
    }
    t.set(c, "name", &mut spec.name);
    if let Some((name, loc)) = t.get::<String>(c, "task") {
        match Task::find(&name, &spec.tasks) {
            Some(task) => {
                spec.task = task;
                spec.task_given = true;
            }
            None => {
                let hint = suggest(&name, spec.tasks.iter().map(|t| t.name()))
                    .map(|n| format!("; did you mean {n:?}?"))
                    .unwrap_or_default();
                t.invalid(
                    c,
                    "task",
                    loc,
                    format!(
                        "unknown task {name:?} (expected {}){hint}",
                        Task::expected(&spec.tasks)
                    ),
                );
            }
        }
    }
    // Defaults that depend on the task, before any value that overrides them.
    spec.agent.params = spec.task.default_agent();
    spec.episodes = spec.task.default_episodes();
    if let Some(seed) = t.int_in(c, "seed", ANY_U64) {
        spec.seed = seed;
    }
    spec.report.bootstrap_seed = default_bootstrap_seed(spec.seed);
    t.set_u32(c, "replicates", &mut spec.replicates, COUNT);
    t.set_u32(c, "episodes", &mut spec.episodes, COUNT);
    t.set_u32(c, "curve_points", &mut spec.curve_points, 1..=100_000);
    if let Some(v) = t.int_in(c, "max_runs", 1..=u64::MAX) {
        spec.max_runs = v;
    }
}

fn read_agent(mut t: TableHelper<'_>, c: &mut Collector<'_>, spec: &mut Spec) {
    let a = &mut spec.agent;
    t.set_in(c, "alpha", &mut a.params.alpha, super::LEARNING_RATE);
    t.set_in(c, "gamma", &mut a.params.gamma, super::UNIT);
    t.set_in(c, "epsilon", &mut a.params.epsilon, super::UNIT);
    t.set_in(c, "q_init", &mut a.params.q_init, ANY);
    t.set_in(
        c,
        "supervisor_fraction",
        &mut a.supervisor_fraction,
        super::UNIT,
    );
    t.set_name(c, "rule", &mut a.rule);
    t.set_name(c, "bootstrap", &mut a.bootstrap);
    t.finish(c);
}

fn read_sweep(mut t: TableHelper<'_>, c: &mut Collector<'_>, spec: &mut Spec) {
    for &axis in Axis::ALL {
        let values = match axis.bounds() {
            Some(bounds) => t
                .numbers_in(c, axis.name(), bounds)
                .map(|(v, _)| AxisValues::Numbers(v.into_iter().map(|(x, _)| x).collect())),
            None => t
                .list::<String>(c, axis.name())
                .map(|(v, _)| AxisValues::Names(v.into_iter().map(|(x, _)| x).collect())),
        };
        if let Some(values) = values {
            spec.axes.set(axis, values);
        }
    }
    let target = t.item(c, "target_halfwidth").is_some();
    let max = t.int_in(c, "max_replicates", COUNT).map(|v| v as u32);
    if target {
        let mut h = t.table(c, "target_halfwidth", Section::Sweep);
        let names = super::time_metric_names(spec.task);
        let metric = match h.get::<String>(c, "metric") {
            Some((m, _)) if names.contains(&m.as_str()) => Some(m),
            Some((m, loc)) => {
                c.error(
                    Section::Sweep,
                    loc,
                    format!(
                        "sweep.target_halfwidth.metric: {m:?} is not a time-to-event metric of task {} (one of {})",
                        spec.task.name(),
                        names.join(", ")
                    ),
                );
                None
            }
            None => {
                let loc = c.spans.get("sweep.target_halfwidth");
                if let Some(loc) = loc {
                    c.error(
                        Section::Sweep,
                        loc,
                        format!(
                            "sweep.target_halfwidth: needs `metric` (one of {})",
                            names.join(", ")
                        ),
                    );
                }
                None
            }
        };
        let mut delta = f64::NAN;
        h.set_in(c, "delta_rmst", &mut delta, POSITIVE);
        if delta.is_nan()
            && h.item(c, "delta_rmst").is_none()
            && let Some(loc) = c.spans.get("sweep.target_halfwidth")
        {
            c.error(
                Section::Sweep,
                loc,
                "sweep.target_halfwidth: needs `delta_rmst`, the target half-width of the RMST difference's interval (in the metric's unit)",
            );
        }
        h.finish(c);
        let max_replicates = max.unwrap_or(spec.replicates.saturating_mul(10));
        if max_replicates < spec.replicates
            && let Some(loc) = c.spans.get("sweep.max_replicates")
        {
            c.error(
                Section::Sweep,
                loc,
                format!(
                    "sweep.max_replicates: {max_replicates} is below replicates = {} (the pilot); raise it, or lower replicates",
                    spec.replicates
                ),
            );
        } else if let Some(metric) = metric
            && delta.is_finite()
        {
            spec.sequential = Some(super::Sequential {
                metric,
                delta_rmst: delta,
                max_replicates,
            });
        }
    } else if max.is_some()
        && let Some(loc) = c.spans.get("sweep.max_replicates")
    {
        c.error(
            Section::Sweep,
            loc,
            "sweep.max_replicates: only means something with `target_halfwidth` (sequential replication); remove it, or add target_halfwidth = { metric = \"e_conv\", delta_rmst = 1.0 }",
        );
    }
    t.finish(c);
}

fn read_gridworld(mut t: TableHelper<'_>, c: &mut Collector<'_>, spec: &mut Spec) {
    if let Some(item) = t.item(c, "map") {
        match &item.node {
            Node::String(text) if text.trim() == PAPER => {}
            Node::String(text)
                if !text.contains('\n') && !text.contains('#') && !text.contains('.') =>
            {
                c.error(
                    Section::Gridworld,
                    item.loc,
                    format!(
                        "gridworld.map: unknown built-in map {:?} (the built-in map is \"paper\"; or give an ASCII block of S, G, '.' and '#')",
                        text.trim()
                    ),
                );
            }
            Node::String(text) => match GridMap::parse(text) {
                Ok(map) => spec.gridworld.map = map,
                Err(errors) => {
                    for e in errors {
                        map_error(c, item.loc, e);
                    }
                }
            },
            other => c.error(
                Section::Gridworld,
                item.loc,
                format!(
                    "gridworld.map: expected a map name or an ASCII block, found {}",
                    other.type_name()
                ),
            ),
        }
    }
    let g = &mut spec.gridworld;
    t.set_u32(c, "max_steps", &mut g.max_steps, COUNT);
    t.set_u32(c, "eval_max_steps", &mut g.eval_max_steps, COUNT);
    t.set(c, "waypoints", &mut g.waypoints);
    t.finish(c);
}

/// Reports a map problem at its place inside the string that holds the map.
fn map_error(c: &mut Collector<'_>, string: Loc, e: crate::env::gridworld::MapError) {
    let message = format!("gridworld.map: {}", e.message);
    if !c.sources.in_file(string) {
        c.error(Section::Gridworld, string, message);
        return;
    }
    // Map lines count from the line after an opening """ (TOML drops that newline).
    let raw = c.sources.text_from(string);
    let multiline = ["\"\"\"\n", "'''\n", "\"\"\"\r\n", "'''\r\n"]
        .iter()
        .any(|p| raw.starts_with(p));
    let (start_line, start_column) = c.sources.position(string);
    let (line, column) = if multiline {
        (start_line + e.line, e.column)
    } else {
        (start_line + e.line - 1, start_column + e.column)
    };
    let mut d = c.sources.diagnostic(string, message);
    if let crate::error::Origin::File {
        line: l, column: k, ..
    } = &mut d.origin
    {
        (*l, *k) = (line, column);
    }
    c.errors.push((Section::Gridworld, d));
}

fn read_waypoint_sets(t: &mut TableHelper<'_>, c: &mut Collector<'_>, spec: &mut Spec) {
    let names: Vec<(String, bool)> = t
        .entries()
        .iter()
        .map(|(k, v)| (k.name.clone(), matches!(v.node, Node::Table(_))))
        .collect();
    for (name, is_table) in names {
        let field = format!("waypoints.{name}");
        let mut set = t.table(c, &name, Section::Waypoints);
        if !is_table {
            continue;
        }
        let Some(advice) = set.item(c, "advice") else {
            let loc = c.spans.get(&field).unwrap_or(super::Sources::file_start());
            c.error(
                Section::Waypoints,
                loc,
                format!("{field}: missing `advice = [[row, col, \"action\"], ...]`"),
            );
            set.finish(c);
            continue;
        };
        let Node::Array(items) = &advice.node else {
            c.error(
                Section::Waypoints,
                advice.loc,
                format!("{field}.advice: expected an array of [row, col, \"action\"]"),
            );
            set.finish(c);
            continue;
        };
        let mut waypoints = Vec::with_capacity(items.len());
        for (i, item) in items.iter().enumerate() {
            c.record(format!("{field}.advice[{i}]"), item.loc);
            match waypoint(&item.node) {
                Ok(w) => waypoints.push(w),
                Err(message) => c.error(
                    Section::Waypoints,
                    item.loc,
                    format!("{field}.advice[{i}]: {message}"),
                ),
            }
        }
        if waypoints.len() == items.len() {
            spec.waypoint_sets
                .insert(name.clone(), WaypointSet { name, waypoints });
        }
        set.finish(c);
    }
}

/// One `[row, col, "action"]`.
fn waypoint(node: &Node) -> Result<Waypoint, String> {
    let shape = "expected [row, col, \"action\"]";
    let Node::Array(parts) = node else {
        return Err(shape.into());
    };
    if parts.len() != 3 {
        return Err(format!("{shape}, found {} elements", parts.len()));
    }
    let coordinate = |item: &super::document::Item, what: &str| match &item.node {
        Node::Integer(Some(v)) if *v >= 0 && *v <= i128::from(u32::MAX) => Ok(*v as usize),
        Node::Integer(_) => Err(format!("{what} must be a non-negative integer")),
        other => Err(format!(
            "{what}: expected an integer, found {}",
            other.type_name()
        )),
    };
    let row = coordinate(&parts[0], "row")?;
    let col = coordinate(&parts[1], "col")?;
    let action = match &parts[2].node {
        Node::String(a) => Action::from_name(&a.to_ascii_lowercase())
            .ok_or_else(|| format!("unknown action {a:?} (expected {})", Action::expected()))?,
        other => {
            return Err(format!(
                "action: expected a string, found {}",
                other.type_name()
            ));
        }
    };
    Ok(Waypoint { row, col, action })
}

/// Reads an edge list into `target` (the order is checked by validation).
fn edges(t: &mut TableHelper<'_>, c: &mut Collector<'_>, key: &str, target: &mut Vec<f64>) {
    if let Some((values, _)) = t.list::<f64>(c, key) {
        *target = values.into_iter().map(|(v, _)| v).collect();
    }
}

fn read_cartpole(mut t: TableHelper<'_>, c: &mut Collector<'_>, spec: &mut Spec) {
    let cp = &mut spec.cartpole;
    t.set_name(c, "boxes", &mut cp.boxes);
    cp.balance = crate::env::boxes::BalanceEdges::preset(cp.boxes);
    if let Some(v) = t.int_in(c, "eval_every", COUNT) {
        cp.eval_every = Some(v as u32);
    }
    t.set_u32(c, "eval_starts", &mut cp.eval_starts, 1..=1_000);
    t.set_in(
        c,
        "start_theta_dot_deg",
        &mut cp.start_theta_dot_deg,
        NON_NEGATIVE,
    );
    let p = &mut cp.params;
    t.set_name(c, "friction", &mut p.friction);
    t.set_name(c, "integrator", &mut p.integrator);
    t.set_in(c, "cart_mass", &mut p.cart_mass, POSITIVE);
    t.set_in(c, "pole_mass", &mut p.pole_mass, POSITIVE);
    t.set_in(c, "pole_half_length", &mut p.pole_half_length, POSITIVE);
    t.set_in(c, "gravity", &mut p.gravity, POSITIVE);
    t.set_in(c, "cart_friction", &mut p.cart_friction, NON_NEGATIVE);
    t.set_in(c, "pole_friction", &mut p.pole_friction, NON_NEGATIVE);
    t.set_in(c, "dt", &mut p.dt, POSITIVE);
    t.set_in(c, "force", &mut p.force_magnitude, POSITIVE);
    t.set_in(c, "track_limit", &mut p.track_limit, POSITIVE);
    if let Some(v) = t.int_in(c, "max_steps", COUNT) {
        cp.max_steps = Some(v as u32);
    }

    let mut b = t.table(c, "balance", Section::Cartpole);
    edges(&mut b, c, "x", &mut cp.balance.x);
    edges(&mut b, c, "x_dot", &mut cp.balance.x_dot);
    edges(&mut b, c, "theta_deg", &mut cp.balance.theta_deg);
    edges(&mut b, c, "theta_dot_deg", &mut cp.balance.theta_dot_deg);
    b.finish(c);

    let mut s = t.table(c, "swingup", Section::Cartpole);
    edges(&mut s, c, "x", &mut cp.swingup.x);
    edges(&mut s, c, "x_dot", &mut cp.swingup.x_dot);
    if let Some(bins) = s.int_in(c, "theta_bins", 1..=3_600) {
        cp.swingup.theta_bins = bins as usize;
    }
    edges(&mut s, c, "theta_dot", &mut cp.swingup.theta_dot);
    s.finish(c);
    t.finish(c);
}

fn read_lq(mut t: TableHelper<'_>, c: &mut Collector<'_>, spec: &mut Spec) {
    let s = Section::Lq;
    if let Some((values, loc)) = t.list::<f64>(c, "q_diag") {
        if values.len() != 4 {
            c.error(
                s,
                loc,
                format!(
                    "lq.q_diag: expected 4 weights for (x, x_dot, theta, theta_dot), found {}",
                    values.len()
                ),
            );
        } else {
            let negative: Vec<&(f64, Loc)> = values.iter().filter(|(v, _)| *v < 0.0).collect();
            for (v, vloc) in &negative {
                c.error(
                    s,
                    *vloc,
                    format!("lq.q_diag: {v} is negative; Q must be positive semidefinite"),
                );
            }
            if negative.is_empty() {
                spec.lq.q_diag = [values[0].0, values[1].0, values[2].0, values[3].0];
            }
        }
    }
    if let Some((r, loc)) = t.get::<f64>(c, "r") {
        if r > 0.0 {
            spec.lq.r = r;
        } else {
            c.error(
                s,
                loc,
                format!("lq.r: {r} must be > 0 (R must be positive definite)"),
            );
        }
    }
    t.finish(c);
}

fn read_report(mut t: TableHelper<'_>, c: &mut Collector<'_>, spec: &mut Spec) {
    let r = &mut spec.report;
    t.set_u32(
        c,
        "bootstrap_resamples",
        &mut r.bootstrap_resamples,
        10_000..=1_000_000,
    );
    t.set_in(c, "confidence", &mut r.confidence, OPEN_UNIT);
    if let Some(seed) = t.int_in(c, "bootstrap_seed", ANY_U64) {
        r.bootstrap_seed = seed;
    }
    t.set_u32(c, "aa_splits", &mut r.aa_splits, 10..=1_000_000);
    t.finish(c);
}
