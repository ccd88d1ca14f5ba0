//! The grid world with waypoint advice, as a world of sweeps (docs/method.md §1, §2, §4): its
//! trainings in lanes, its records and curves, its metrics, and the map and the "paper vs
//! here" table of its reports.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::atomic::AtomicBool;

use crate::agent::AgentParams;
use crate::agent::rule::{QLearning, Rule, WithRule, with_rule};
use crate::chart::{Chart, Figure, MapArrow, Placement};
use crate::env::gridworld::{GridWorld, N_ACTIONS};
use crate::error::Diagnostics;
use crate::named::Named;
use crate::spec::{Cell, PAPER, Spec, SpecWorld, Task};
use crate::train::grid::lanes::{GridLaneControl, GridLaneRun, run_grid_lanes};
use crate::train::{GridEpisode, GridOutcome, GridTraining};

use super::{
    Column, CurveAccumulator, CurveInfo, CurveLayout, Entry, FinishedRun, Horizon, InFlight,
    Prepared, ReportInput, ReportParts, RunRecord, RunSpace, Table, TimeMetric, World,
};

/// The grid world (task `gridworld`).
#[derive(Debug, Clone, Copy)]
pub struct GridWorlds;

impl SpecWorld for GridWorlds {
    fn tasks(&self) -> Vec<Task> {
        vec![Task::GRIDWORLD]
    }
}

impl World for GridWorlds {
    fn prepare(&self, spec: &Spec, cells: &[Cell]) -> Result<Box<dyn Prepared>, Diagnostics> {
        let map = spec.gridworld.map.clone();
        let mut advice = BTreeMap::new();
        let mut problems = Vec::new();
        // The sets the cells use (validation has checked them against the map; one that still
        // does not fit is an error here, never dropped). A set no cell uses is not needed.
        let used: std::collections::BTreeSet<&String> =
            cells.iter().filter_map(|c| c.waypoints.as_ref()).collect();
        for name in used {
            let Some(set) = spec.waypoint_sets.get(name) else {
                problems.push(spec.diagnostic(
                    &["sweep.waypoints", "gridworld.waypoints"],
                    format!("waypoints: no waypoint set {name:?}"),
                ));
                continue;
            };
            match set.advice_table(&map) {
                Ok(table) => {
                    advice.insert(name.clone(), table);
                }
                Err(errors) => problems.extend(errors.into_iter().map(|e| {
                    spec.diagnostic(
                        &[&format!("waypoints.{name}"), "gridworld.map"],
                        format!("waypoints.{name}: {e}"),
                    )
                })),
            }
        }
        if !problems.is_empty() {
            return Err(Diagnostics(problems));
        }
        let make = Grid {
            world: GridWorld::new(map),
            advice,
            episodes: spec.episodes,
            curve_points: spec.curve_points,
            paper: paper_cells(spec),
            rule: (),
        };
        Ok(with_rule(spec.agent.rule, spec.agent.bootstrap, make))
    }
}

/// The prepared grid world before its rule is known, made whole with the spec's rule.
impl WithRule for Grid<()> {
    type Output = Box<dyn Prepared>;
    fn with<R: Rule>(self, rule: R) -> Box<dyn Prepared> {
        Box::new(Grid {
            world: self.world,
            advice: self.advice,
            episodes: self.episodes,
            curve_points: self.curve_points,
            paper: self.paper,
            rule,
        })
    }
}

/// The grid world prepared for an experiment: the MDP, the advice table of every waypoint set
/// and the learning rule.
#[derive(Debug)]
pub struct Grid<R = QLearning> {
    world: GridWorld,
    advice: BTreeMap<String, Vec<u8>>,
    episodes: u32,
    curve_points: u32,
    /// Whether the "paper vs here" cells can be in the sweep (the paper map).
    paper: bool,
    rule: R,
}

const CURVES: [CurveInfo; 1] = [CurveInfo {
    name: "steps",
    label: "steps per episode",
    policy: "behaviour policy (ε-greedy, waypoint advice taken)",
    log_y: true,
    clip: true,
}];

const METRICS: [TimeMetric; 2] = [
    TimeMetric {
        name: "e_conv",
        label: "episodes to convergence",
        unit: "episodes",
        horizon: Horizon::Convergence,
        figures: true,
    },
    TimeMetric {
        name: "e_find",
        label: "episodes to first optimal path",
        unit: "episodes",
        horizon: Horizon::Budget,
        figures: true,
    },
];

const EPISODE_COLUMNS: [&str; 4] = ["episode", "steps", "return", "eval_length"];

impl<R: Rule> Grid<R> {
    /// The training of `cell` of an experiment of `spec` (what a sweep runs for each of the
    /// cell's replicates, with its seeds).
    pub fn training<'g>(&'g self, spec: &Spec, cell: &Cell) -> GridTraining<'g, R> {
        let advice: &[u8] = match &cell.waypoints {
            Some(name) if !cell.is_baseline() => self.advice.get(name).map_or(&[], Vec::as_slice),
            _ => &[],
        };
        let g = &spec.gridworld;
        GridTraining {
            world: &self.world,
            advice,
            agent: AgentParams {
                alpha: cell.alpha,
                gamma: cell.gamma,
                epsilon: cell.epsilon,
                q_init: spec.agent.params.q_init,
            },
            supervisor_fraction: cell.supervisor_fraction,
            episodes: spec.episodes,
            max_steps: g.max_steps,
            eval_max_steps: g.eval_max_steps,
            rule: self.rule,
            advice_episodes: cell.advice_episodes,
            streams: Default::default(),
            evaluation_shortcuts: true,
        }
    }

    fn curves_of(&self) -> Vec<CurveAccumulator> {
        vec![CurveAccumulator::new(self.curve_layout(0))]
    }
}

/// The record of a finished training: `record` with the outcome's metrics.
fn with_outcome(mut record: RunRecord, outcome: &GridOutcome) -> RunRecord {
    record.e_conv = outcome.e_conv;
    record.e_find = outcome.e_find;
    record.total_steps = outcome.total_steps;
    record
}

/// The sweep's side of the lanes: the runs to do, their curves while they run, and where
/// finished runs go.
struct Runs<'g, 'c, R> {
    space: &'c RunSpace<'c>,
    trainings: &'g [GridTraining<'g, R>],
    grid: &'g Grid<R>,
    next: &'c mut dyn FnMut() -> Option<u64>,
    /// The curves of the runs in the lanes.
    curves: InFlight<CurveAccumulator>,
    abandon: &'c AtomicBool,
    done: &'c mut dyn FnMut(FinishedRun),
}

impl<'g, R: Rule> GridLaneControl<'g, 'g, R> for Runs<'g, '_, R> {
    fn next_run(&mut self) -> Option<GridLaneRun<'g, 'g, R>> {
        let id = (self.next)()?;
        let (cell, replicate) = self.space.locate(id);
        self.curves
            .start(id, CurveAccumulator::new(self.grid.curve_layout(0)));
        Some((
            id,
            &self.trainings[cell.id],
            self.space.seeds(cell, replicate),
        ))
    }

    fn abandoned(&self) -> bool {
        self.abandon.load(std::sync::atomic::Ordering::Relaxed)
    }

    fn episode(&mut self, run: u64, episode: &GridEpisode) {
        self.curves.get_mut(run).push(episode.steps);
    }

    fn finished(&mut self, run: u64, outcome: GridOutcome, _: &[[f64; N_ACTIONS]]) {
        let (cell, replicate) = self.space.locate(run);
        let curve = self.curves.finish(run);
        (self.done)(FinishedRun {
            record: with_outcome(self.space.blank_record(cell, replicate), &outcome),
            curves: vec![curve.finish()],
            trace: None,
        });
    }
}

impl<R: Rule> Prepared for Grid<R> {
    fn columns(&self) -> &'static [Column] {
        &[]
    }

    fn curves(&self) -> &'static [CurveInfo] {
        &CURVES
    }

    fn curve_layout(&self, _: usize) -> CurveLayout {
        CurveLayout::new(self.episodes, self.curve_points)
    }

    fn conv_horizon(&self) -> u32 {
        self.episodes
    }

    fn curve_references(&self, _: usize) -> Vec<(f64, String)> {
        let l = f64::from(self.world.optimal_length());
        vec![(l, format!("L* = {l} (the optimal path)"))]
    }

    fn run_lanes(
        &self,
        space: &RunSpace<'_>,
        next: &mut dyn FnMut() -> Option<u64>,
        abandon: &AtomicBool,
        done: &mut dyn FnMut(FinishedRun),
    ) -> bool {
        let trainings: Vec<GridTraining<'_, R>> = space
            .cells
            .iter()
            .map(|cell| self.training(space.spec, cell))
            .collect();
        run_grid_lanes(&mut Runs {
            space,
            trainings: &trainings,
            grid: self,
            next,
            curves: InFlight::default(),
            abandon,
            done,
        })
    }

    fn replay(
        &self,
        space: &RunSpace<'_>,
        cell: &Cell,
        replicate: u32,
        abandon: &AtomicBool,
        on_episode: &mut dyn FnMut(&[String]),
    ) -> Option<FinishedRun> {
        let training = self.training(space.spec, cell);
        let mut curves = self.curves_of();
        let outcome = training.run_until(&space.seeds(cell, replicate), abandon, |e| {
            curves[0].push(e.steps);
            on_episode(&[
                e.episode.to_string(),
                e.steps.to_string(),
                e.episode_return.to_string(),
                e.eval_length.map_or(String::new(), |n| n.to_string()),
            ]);
        })?;
        Some(FinishedRun {
            record: with_outcome(space.blank_record(cell, replicate), &outcome),
            curves: curves.into_iter().map(CurveAccumulator::finish).collect(),
            trace: None,
        })
    }

    fn episode_columns(&self) -> &'static [&'static str] {
        &EPISODE_COLUMNS
    }

    fn summary(&self, record: &RunRecord) -> Vec<(&'static str, String)> {
        let show = |v: Option<u32>| v.map_or("censored".to_string(), |n| n.to_string());
        vec![
            ("optimal_length", self.world.optimal_length().to_string()),
            ("e_find", show(record.e_find)),
            ("e_conv", show(record.e_conv)),
            ("total_steps", record.total_steps.to_string()),
        ]
    }

    fn time_metrics(&self) -> &'static [TimeMetric] {
        &METRICS
    }

    fn supervisor_label(&self, cell: &Cell) -> String {
        let mut s = match &cell.waypoints {
            Some(w) => format!("waypoints `{w}` (f = {})", cell.supervisor_fraction),
            None => format!("f = {}", cell.supervisor_fraction),
        };
        if let Some(k) = cell.advice_episodes {
            let _ = write!(s, " for the first {k} episodes");
        }
        s
    }

    fn cell_notes(&self, cell: &Cell, spec: &Spec) -> Vec<String> {
        let partial = cell.supervisor_fraction > 0.0 && cell.supervisor_fraction < 1.0;
        if !partial {
            return Vec::new();
        }
        vec![format!(
            "partial advice: the result depends on the bootstrap rule, here {} (docs/method.md §1)",
            spec.agent.bootstrap.name()
        )]
    }

    fn report(&self, input: &ReportInput<'_>) -> ReportParts {
        let spec = input.runs.spec;
        ReportParts {
            early_figures: map_figures(spec, input.runs.cells),
            paper: self
                .paper
                .then(|| paper_table(input.runs.cells, input.percent))
                .flatten(),
            ..ReportParts::default()
        }
    }
}

/// Whether the sweep runs the built-in `paper` map, where the paper's figures apply.
fn paper_cells(spec: &Spec) -> bool {
    spec.paper_map()
}

/// The "paper vs here" table, when the sweep has the paper's cells (ε = 0.1, α = 1, γ = 0.95,
/// `paper` waypoints at f = 1, and its baseline).
fn paper_table(cells: &[Cell], percent: &str) -> Option<Table> {
    let default_grid = |c: &Cell| c.epsilon == 0.1 && c.alpha == 1.0 && c.gamma == 0.95;
    let supervised = cells.iter().find(|c| {
        default_grid(c)
            && c.supervisor_fraction == 1.0
            && c.waypoints.as_deref() == Some(PAPER)
            && c.advice_episodes.is_none()
    })?;
    let baseline = cells.iter().find(|c| default_grid(c) && c.is_baseline())?;
    let median = |cell: &Cell, metric| Entry::Median {
        cell: cell.id,
        metric,
    };
    Some(Table {
        heading: "Paper vs here (ε = 0.1, α = 1, γ = 0.95, `paper` waypoints, f = 1)".into(),
        lead: None,
        header: vec![
            "quantity".into(),
            "paper".into(),
            "here: supervised".into(),
            "here: unsupervised".into(),
        ],
        rows: vec![
            vec![
                Entry::Text(format!(
                    "episodes to find the optimal path (median E_find [{percent}%])"
                )),
                Entry::Text("20 vs 30".into()),
                median(supervised, "e_find"),
                median(baseline, "e_find"),
            ],
            vec![
                Entry::Text(format!(
                    "episodes to convergence (median E_conv [{percent}%])"
                )),
                Entry::Text("—".into()),
                median(supervised, "e_conv"),
                median(baseline, "e_conv"),
            ],
        ],
        note: Some(
            "The paper's 20 vs 30 comes from single Matlab runs without intervals; the 1 000-seed reference of tests/fixtures gives E_find means 18.9 vs 31.1 and E_conv means 26.4 vs 44.2.".into(),
        ),
    })
}

/// The map, with each waypoint set of the sweep, and one of its optimal paths.
fn map_figures(spec: &Spec, cells: &[Cell]) -> Vec<Figure> {
    let map = &spec.gridworld.map;
    let rows: Vec<String> = map.to_ascii().lines().map(String::from).collect();
    let path = map.shortest_path().unwrap_or_default();
    let mut sets: Vec<&String> = cells.iter().filter_map(|c| c.waypoints.as_ref()).collect();
    sets.dedup();
    if sets.is_empty() {
        return vec![Figure {
            file: "map.svg".into(),
            placement: Placement::Figures,
            caption: format!(
                "The grid map: walls, S, G and one of its {} optimal paths ({} moves)",
                map.count_shortest_paths(),
                path.len().saturating_sub(1)
            ),
            chart: Chart::Map {
                title: "The grid map and an optimal path".into(),
                rows,
                path,
                arrows: Vec::new(),
            },
        }];
    }
    sets.into_iter()
        .filter_map(|name| {
            let set = spec.waypoint_sets.get(name)?;
            Some(Figure {
                file: format!("map_{name}.svg"),
                placement: Placement::Figures,
                caption: format!(
                    "The grid map with the `{name}` waypoints (arrows: the advised action) and one of its {} optimal paths ({} moves)",
                    map.count_shortest_paths(),
                    path.len().saturating_sub(1)
                ),
                chart: Chart::Map {
                    title: format!("The grid map, waypoints `{name}`"),
                    rows: rows.clone(),
                    path: path.clone(),
                    arrows: set
                        .waypoints
                        .iter()
                        .map(|w| MapArrow {
                            row: w.row,
                            col: w.col,
                            action: w.action,
                        })
                        .collect(),
                },
            })
        })
        .collect()
}
