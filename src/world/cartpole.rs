//! The cart-pole with the LQ supervisor, as a world of sweeps (docs/method.md §3, §4): its
//! trainings in lanes, its records (the final battery of the greedy policy), curves and
//! impulse traces, its metrics, and its report's LQ comparisons (paper Figs. 8–9).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, Ordering};

use serde_json::json;

use crate::agent::rule::{QLearning, Rule, WithRule, with_rule};
use crate::agent::{AgentParams, QTable};
use crate::chart::{BandSeries, Chart, Figure, LegendPlace, Placement};
use crate::control::battery::{Battery, TOLERANCE_MAX_DEG, battery};
use crate::control::lq::{LqController, LqVariant};
use crate::control::recovery::RECOVERY_STEPS;
use crate::control::run_recovery;
use crate::env::boxes::{Boxes, BoxesPreset};
use crate::env::cartpole::{CartPoleParams, CartPoleState, wrap_angle};
use crate::error::Diagnostics;
use crate::format::{capitalise, prose};
use crate::spec::{Cell, Spec, SpecWorld, Task};
use crate::train::cartpole::entry_commands;
use crate::train::lanes::{LaneControl, LaneRun, run_lanes};
use crate::train::{CartPoleEpisode, CartPoleOutcome, CartPoleTask, CartPoleTraining};

use super::{
    Column, ColumnKind, CurveAccumulator, CurveInfo, CurveLayout, DistributionFigure, Entry,
    FinishedRun, Horizon, InFlight, LateFigure, Prepared, ReportInput, ReportParts, RunRecord,
    RunSpace, Table, TimeMetric, TraceInfo, TraceRow, Value, ValueMeasure, World,
};

/// The cart-pole (tasks `cartpole-swingup` and `cartpole-balance`).
#[derive(Debug, Clone, Copy)]
pub struct CartPoles;

impl SpecWorld for CartPoles {
    fn tasks(&self) -> Vec<Task> {
        vec![Task::CARTPOLE_SWINGUP, Task::CARTPOLE_BALANCE]
    }
}

impl World for CartPoles {
    fn prepare(&self, spec: &Spec, cells: &[Cell]) -> Result<Box<dyn Prepared>, Diagnostics> {
        let task = spec.task.cartpole().expect("a cart-pole task");
        let design = spec.lq_design()?;
        let boxes = cells
            .iter()
            .filter_map(|c| c.boxes)
            .map(|b| (b, spec.cartpole.boxes(b)))
            .collect();
        let params = spec.cartpole.params;
        let make = CartPole {
            task,
            boxes,
            lq: LqController::new(&design, params.force_magnitude),
            params,
            episodes: spec.episodes,
            curve_points: spec.curve_points,
            eval_every: spec.cartpole_eval_every(task),
            eval_starts: spec.cartpole.eval_starts,
            trace: TraceInfo {
                file: "impulse.csv",
                series: ["theta", "x"],
                steps: RECOVERY_STEPS,
                dt: params.dt,
            },
            rule: (),
        };
        Ok(with_rule(spec.agent.rule, spec.agent.bootstrap, make))
    }
}

/// The prepared cart-pole before its rule is known, made whole with the spec's rule.
impl WithRule for CartPole<()> {
    type Output = Box<dyn Prepared>;
    fn with<R: Rule>(self, rule: R) -> Box<dyn Prepared> {
        Box::new(CartPole {
            task: self.task,
            boxes: self.boxes,
            lq: self.lq,
            params: self.params,
            episodes: self.episodes,
            curve_points: self.curve_points,
            eval_every: self.eval_every,
            eval_starts: self.eval_starts,
            trace: self.trace,
            rule,
        })
    }
}

/// The cart-pole prepared for an experiment: its discretisations, the LQ supervisor and the
/// learning rule.
#[derive(Debug)]
pub struct CartPole<R = QLearning> {
    task: CartPoleTask,
    boxes: BTreeMap<BoxesPreset, Boxes>,
    lq: LqController,
    params: CartPoleParams,
    episodes: u32,
    curve_points: u32,
    eval_every: u32,
    eval_starts: u32,
    trace: TraceInfo,
    rule: R,
}

const COLUMNS: [Column; 11] = [
    Column {
        name: "auc",
        kind: ColumnKind::Real,
    },
    Column {
        name: "final_score",
        kind: ColumnKind::Real,
    },
    Column {
        name: "balance_steps",
        kind: ColumnKind::Real,
    },
    Column {
        name: "impulse_failed",
        kind: ColumnKind::Flag,
    },
    Column {
        name: "catch_steps",
        kind: ColumnKind::Event,
    },
    Column {
        name: "recovery_2deg",
        kind: ColumnKind::Event,
    },
    Column {
        name: "recovery_5deg",
        kind: ColumnKind::Event,
    },
    Column {
        name: "tolerance_pos",
        kind: ColumnKind::Count,
    },
    Column {
        name: "tolerance_neg",
        kind: ColumnKind::Count,
    },
    Column {
        name: "swingup_steps_upright",
        kind: ColumnKind::Count,
    },
    Column {
        name: "entry_lq_command",
        kind: ColumnKind::OptionalReal,
    },
];

/// The behaviour policy's curves say so: they include the supervisor's actions.
const BEHAVIOUR: &str =
    "behaviour policy (ε-greedy, the LQ's actions on advised exploration steps included)";

const CURVES: [CurveInfo; 3] = [
    CurveInfo {
        name: "eval_score",
        label: "greedy evaluation score (fraction of starts that succeed)",
        policy: "greedy policy (no exploration, no supervisor)",
        log_y: false,
        clip: false,
    },
    CurveInfo {
        name: "steps_upright",
        label: "steps in U (|θ| ≤ 15°) per episode",
        policy: BEHAVIOUR,
        log_y: false,
        clip: false,
    },
    CurveInfo {
        name: "longest_upright",
        label: "longest run in U per episode, steps",
        policy: BEHAVIOUR,
        log_y: false,
        clip: false,
    },
];

const METRICS: [TimeMetric; 5] = [
    TimeMetric {
        name: "e_conv",
        label: "episodes to sustained competence (8 of 10 evaluations ≥ ½)",
        unit: "episodes",
        horizon: Horizon::Convergence,
        figures: true,
    },
    TimeMetric {
        name: "e_find",
        label: "episodes to first successful evaluation (score ≥ ½)",
        unit: "episodes",
        horizon: Horizon::Budget,
        figures: true,
    },
    TimeMetric {
        name: "catch_steps",
        label: "impulse catch time (25 steps within 2°), steps",
        unit: "steps",
        horizon: Horizon::Steps(RECOVERY_STEPS as u32),
        figures: false,
    },
    TimeMetric {
        name: "recovery_2deg",
        label: "impulse recovery steps (2° band)",
        unit: "steps",
        horizon: Horizon::Steps(RECOVERY_STEPS as u32),
        figures: false,
    },
    TimeMetric {
        name: "recovery_5deg",
        label: "impulse recovery steps (5° band)",
        unit: "steps",
        horizon: Horizon::Steps(RECOVERY_STEPS as u32),
        figures: false,
    },
];

const MEASURES: [ValueMeasure; 7] = [
    ValueMeasure {
        name: "auc",
        label: "mean evaluation score over the budget",
        higher_is_better: Some(true),
    },
    ValueMeasure {
        name: "final_score",
        label: "final evaluation score",
        higher_is_better: Some(true),
    },
    ValueMeasure {
        name: "balance_steps",
        label: "balance from ±5°: median steps survived of 2 000",
        higher_is_better: Some(true),
    },
    ValueMeasure {
        name: "tolerance_pos",
        label: "impulse tolerance toward +θ (°/s)",
        higher_is_better: Some(true),
    },
    ValueMeasure {
        name: "tolerance_neg",
        label: "impulse tolerance toward −θ (°/s)",
        higher_is_better: Some(true),
    },
    ValueMeasure {
        name: "swingup_steps_upright",
        label: "swing-up from hanging: steps in U of 1 000",
        higher_is_better: Some(true),
    },
    ValueMeasure {
        name: "entry_lq_command",
        label: "LQ command at entry into U after a learned swing-up, max |u| over 10 steps (N)",
        higher_is_better: None,
    },
];

const EPISODE_COLUMNS: [&str; 6] = [
    "episode",
    "steps",
    "return",
    "steps_upright",
    "longest_upright",
    "eval_score",
];

impl<R: Rule> CartPole<R> {
    /// The training of `cell` of an experiment of `spec` (what a sweep runs for each of the
    /// cell's replicates, with its seeds).
    pub fn training<'c>(&'c self, spec: &Spec, cell: &Cell) -> CartPoleTraining<'c, R> {
        let cp = &spec.cartpole;
        CartPoleTraining {
            params: cp.params,
            boxes: &self.boxes[&cell.boxes.unwrap_or_default()],
            task: self.task,
            agent: AgentParams {
                alpha: cell.alpha,
                gamma: cell.gamma,
                epsilon: cell.epsilon,
                q_init: spec.agent.params.q_init,
            },
            rule: self.rule,
            supervisor: if cell.is_baseline() {
                None
            } else {
                Some(self.lq)
            },
            supervisor_fraction: cell.supervisor_fraction,
            lq: self.lq,
            episodes: spec.episodes,
            max_steps: spec.cartpole_max_steps(self.task),
            eval_every: self.eval_every,
            eval_starts: cp.eval_starts,
            advice_episodes: cell.advice_episodes,
            start_theta_dot: cp.start_theta_dot_deg.to_radians(),
        }
    }

    fn curves_of(&self) -> Vec<CurveAccumulator> {
        (0..CURVES.len())
            .map(|c| CurveAccumulator::new(self.curve_layout(c)))
            .collect()
    }

    /// The LQ variants alone, through the same battery and impulse test as the learned
    /// policies (docs/method.md §4).
    fn lq_results(&self) -> Vec<LqResult> {
        let params = self.params;
        let force = params.force_magnitude;
        [
            (LqVariant::Clamped, format!("LQ clamped to ±{force} N")),
            (LqVariant::Unclamped, "LQ unclamped".to_string()),
            (LqVariant::Nearest, "LQ nearest action".to_string()),
        ]
        .into_iter()
        .map(|(variant, label)| {
            let lq = self.lq;
            let (theta, x) = impulse_trace(&params, |s| lq.force(s, variant));
            LqResult {
                variant,
                label,
                battery: battery(&params, |s| lq.force(s, variant)),
                theta,
                x,
            }
        })
        .collect()
    }
}

/// Folds one episode into a run's curves: the evaluation's successes (when one ran), the steps
/// in U and the longest run in U.
fn fold(curves: &mut [CurveAccumulator], e: &CartPoleEpisode) {
    if let Some(evaluation) = e.evaluation {
        curves[0].push(evaluation.successes);
    }
    curves[1].push(e.training.steps_upright);
    curves[2].push(e.training.longest_upright);
}

/// The record and trace of a finished training (its curves to be added).
fn finished(mut record: RunRecord, outcome: CartPoleOutcome) -> FinishedRun {
    record.e_conv = outcome.e_conv;
    record.e_find = outcome.e_find;
    record.total_steps = outcome.total_steps;
    let b = &outcome.battery;
    record.values = vec![
        Value::Real(outcome.auc),
        Value::Real(outcome.final_score),
        Value::Real(b.balance_steps),
        Value::Flag(b.impulse.failed),
        Value::Event(b.impulse.catch),
        Value::Event(b.impulse.steps_2deg),
        Value::Event(b.impulse.steps_5deg),
        Value::Count(b.tolerance_pos),
        Value::Count(b.tolerance_neg),
        Value::Count(b.swingup_steps_upright),
        Value::OptionalReal(outcome.entry_lq_command),
    ];
    FinishedRun {
        record,
        curves: Vec::new(),
        trace: Some(outcome.impulse_trace),
    }
}

/// The sweep's side of the lanes (as the grid world's).
struct Runs<'c, 'x, R> {
    space: &'x RunSpace<'x>,
    trainings: &'c [CartPoleTraining<'c, R>],
    cartpole: &'c CartPole<R>,
    next: &'x mut dyn FnMut() -> Option<u64>,
    curves: InFlight<Vec<CurveAccumulator>>,
    abandon: &'x AtomicBool,
    done: &'x mut dyn FnMut(FinishedRun),
}

impl<'c, R: Rule> LaneControl<'c, 'c, R> for Runs<'c, '_, R> {
    fn next_run(&mut self) -> Option<LaneRun<'c, 'c, R>> {
        let id = (self.next)()?;
        let (cell, replicate) = self.space.locate(id);
        self.curves.start(id, self.cartpole.curves_of());
        Some((
            id,
            &self.trainings[cell.id],
            self.space.seeds(cell, replicate),
        ))
    }

    fn abandoned(&self) -> bool {
        self.abandon.load(Ordering::Relaxed)
    }

    fn episode(&mut self, run: u64, episode: &CartPoleEpisode) {
        fold(self.curves.get_mut(run), episode);
    }

    fn finished(&mut self, run: u64, outcome: CartPoleOutcome, _: QTable<3>) {
        let (cell, replicate) = self.space.locate(run);
        let curves = self.curves.finish(run);
        let mut run = finished(self.space.blank_record(cell, replicate), outcome);
        run.curves = curves.into_iter().map(CurveAccumulator::finish).collect();
        (self.done)(run);
    }
}

impl<R: Rule> Prepared for CartPole<R> {
    fn columns(&self) -> &'static [Column] {
        &COLUMNS
    }

    fn curves(&self) -> &'static [CurveInfo] {
        &CURVES
    }

    fn curve_layout(&self, curve: usize) -> CurveLayout {
        if curve == 0 {
            let every = self.eval_every;
            CurveLayout::of_items(
                self.episodes / every,
                self.curve_points,
                every,
                self.eval_starts,
            )
        } else {
            CurveLayout::new(self.episodes, self.curve_points)
        }
    }

    fn conv_horizon(&self) -> u32 {
        // The last evaluation that can start a window of 10 (docs/method.md §4).
        let evals = self.episodes / self.eval_every.max(1);
        let windows = evals
            .saturating_sub(crate::train::cartpole::CONV_WINDOW as u32 - 1)
            .max(1);
        windows * self.eval_every
    }

    fn trace(&self) -> Option<TraceInfo> {
        Some(self.trace)
    }

    fn run_lanes(
        &self,
        space: &RunSpace<'_>,
        next: &mut dyn FnMut() -> Option<u64>,
        abandon: &AtomicBool,
        done: &mut dyn FnMut(FinishedRun),
    ) -> bool {
        // Indexed by cell id, so every cell must have its training.
        let trainings: Vec<CartPoleTraining<'_, R>> = space
            .cells
            .iter()
            .map(|cell| self.training(space.spec, cell))
            .collect();
        run_lanes(&mut Runs {
            space,
            trainings: &trainings,
            cartpole: self,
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
        let (outcome, _) = training.run_until(&space.seeds(cell, replicate), abandon, |e| {
            fold(&mut curves, e);
            let t = &e.training;
            on_episode(&[
                e.episode.to_string(),
                t.steps.to_string(),
                t.episode_return.to_string(),
                t.steps_upright.to_string(),
                t.longest_upright.to_string(),
                e.evaluation
                    .map_or(String::new(), |v| format!("{:?}", v.score())),
            ]);
        })?;
        let mut run = finished(space.blank_record(cell, replicate), outcome);
        run.curves = curves.into_iter().map(CurveAccumulator::finish).collect();
        Some(run)
    }

    fn episode_columns(&self) -> &'static [&'static str] {
        &EPISODE_COLUMNS
    }

    fn summary(&self, r: &RunRecord) -> Vec<(&'static str, String)> {
        let show = |v: Option<u32>| v.map_or("censored".to_string(), |n| n.to_string());
        let never = |v: Option<u32>| v.map_or("never".to_string(), |n| n.to_string());
        let value = |name| r.value(&COLUMNS, name).expect("a cart-pole record");
        let real = |name| value(name).real().expect("a number").to_string();
        let event = |name| never(value(name).event());
        vec![
            ("e_find", show(r.e_find)),
            ("e_conv", show(r.e_conv)),
            ("auc", real("auc")),
            ("final_score", real("final_score")),
            ("total_steps", r.total_steps.to_string()),
            ("balance_steps", real("balance_steps")),
            (
                "impulse_failed",
                (value("impulse_failed") == Value::Flag(true)).to_string(),
            ),
            ("catch_steps", event("catch_steps")),
            ("recovery_2deg", event("recovery_2deg")),
            ("recovery_5deg", event("recovery_5deg")),
            ("tolerance_pos", real("tolerance_pos")),
            ("tolerance_neg", real("tolerance_neg")),
            ("swingup_steps_upright", real("swingup_steps_upright")),
            (
                "entry_lq_command",
                value("entry_lq_command")
                    .real()
                    .map_or("never in U".to_string(), |u| u.to_string()),
            ),
        ]
    }

    fn time_metrics(&self) -> &'static [TimeMetric] {
        &METRICS
    }

    fn measures(&self) -> &'static [ValueMeasure] {
        &MEASURES
    }

    fn supervisor_label(&self, cell: &Cell) -> String {
        let mut s = format!("LQ advice (f = {})", cell.supervisor_fraction);
        if let Some(k) = cell.advice_episodes {
            let _ = write!(s, " for the first {k} episodes");
        }
        if let Some(b) = cell.boxes.filter(|b| *b != Default::default()) {
            let _ = write!(s, ", {b} boxes");
        }
        s
    }

    fn report(&self, input: &ReportInput<'_>) -> ReportParts {
        let lq = self.lq_results();
        let mut late = impulse_figures(input, &lq)
            .into_iter()
            .map(LateFigure::Drawn)
            .collect::<Vec<_>>();
        let title = "Catch time after the 75°/s impulse per cell (greedy policies)".to_string();
        late.push(LateFigure::Distribution(DistributionFigure {
            metric: "catch_steps",
            file: "distribution_catch_steps.svg".into(),
            caption: format!("{title}; dashed: the LQ controllers"),
            title,
            y_label: None,
            horizon: None,
            references: lq
                .iter()
                .filter_map(|r| {
                    r.battery
                        .impulse
                        .catch
                        .map(|c| (f64::from(c), r.label.clone()))
                })
                .collect(),
        }));
        for (measure, label) in [
            ("tolerance_pos", MEASURES[3].label),
            ("tolerance_neg", MEASURES[4].label),
        ] {
            let title = format!("{} per cell (greedy policies)", capitalise(label));
            late.push(LateFigure::Distribution(DistributionFigure {
                metric: measure,
                file: format!("distribution_{measure}.svg"),
                caption: format!("{title}; dashed: the LQ controllers"),
                title,
                y_label: Some("°/s".into()),
                horizon: Some(f64::from(TOLERANCE_MAX_DEG)),
                references: lq
                    .iter()
                    .map(|r| {
                        let v = if measure == "tolerance_pos" {
                            r.battery.tolerance_pos
                        } else {
                            r.battery.tolerance_neg
                        };
                        (f64::from(v), r.label.clone())
                    })
                    .collect(),
            }));
        }
        late.extend(self.entry_figure(input).map(LateFigure::Drawn));
        let lq_json: Vec<serde_json::Value> = lq
            .iter()
            .map(|r| {
                let b = &r.battery;
                json!({
                    "controller": r.label,
                    "balance_steps": b.balance_steps,
                    "impulse_failed": b.impulse.failed,
                    "catch_steps": b.impulse.catch,
                    "recovery_2deg": b.impulse.steps_2deg,
                    "recovery_5deg": b.impulse.steps_5deg,
                    "tolerance_pos": b.tolerance_pos,
                    "tolerance_neg": b.tolerance_neg,
                    "swingup_steps_upright": b.swingup_steps_upright,
                })
            })
            .collect();
        ReportParts {
            early_figures: Vec::new(),
            late_figures: late,
            paper: Some(paper_table(input.runs.cells, &lq)),
            battery: Some(battery_table(input.runs.cells, &lq, input.percent)),
            json: vec![("lq_battery", serde_json::Value::Array(lq_json))],
        }
    }
}

impl<R: Rule> CartPole<R> {
    /// Paper Fig. 9: the LQ command over the first steps in U after a learned swing-up (the
    /// hybrid run of the median-seed policy of the most supervised cell), against ±force.
    fn entry_figure(&self, input: &ReportInput<'_>) -> Option<Figure> {
        let space = input.runs;
        let cell = space
            .cells
            .iter()
            .filter(|c| !c.is_baseline())
            .max_by(|a, b| {
                a.supervisor_fraction
                    .total_cmp(&b.supervisor_fraction)
                    .then(b.id.cmp(&a.id))
            })
            .or_else(|| space.cells.first())?;
        let entry = |r: &RunRecord| r.value(&COLUMNS, "entry_lq_command").and_then(Value::real);
        let mut mine: Vec<&RunRecord> = input
            .records
            .iter()
            .filter(|r| r.cell_id == cell.id && entry(r).is_some())
            .collect();
        mine.sort_by(|a, b| {
            let v = |r: &RunRecord| entry(r).unwrap_or(0.0);
            v(a).total_cmp(&v(b)).then(a.replicate.cmp(&b.replicate))
        });
        let run = mine.get(mine.len() / 2)?;
        let training = self.training(space.spec, cell);
        let never = AtomicBool::new(false);
        let (_, q) = training.run_until(&space.seeds(cell, run.replicate), &never, |_| {})?;
        let params = self.params;
        let commands = entry_commands(&params, |s| training.greedy_force(&q, s), &self.lq, 50)?;
        let dt = params.dt;
        let series = vec![(
            format!(
                "LQ command after a learned swing-up (cell {}, replicate {}, the median run)",
                cell.id, run.replicate
            ),
            commands
                .iter()
                .enumerate()
                .map(|(k, &u)| (k as f64 * dt, u))
                .collect(),
        )];
        let f = params.force_magnitude;
        Some(Figure {
            file: "entry_command.svg".into(),
            placement: Placement::Figures,
            caption: format!(
                "The LQ command at entry into U after a learned swing-up (paper Fig. 9): hybrid policy, the learned greedy policy outside U and the unclamped LQ inside; dashed: the ±{f} N the learner may use"
            ),
            chart: Chart::Lines {
                title: "LQ command at entry into U after a learned swing-up (Fig. 9)".into(),
                x_label: "time since entry into U (s)".into(),
                y_label: "force (N)".into(),
                series,
                reference_lines: vec![(f, format!("±{f} N")), (-f, String::new())],
                legend: LegendPlace::UpperRight,
            },
        })
    }
}

/// One LQ variant's battery and impulse response (computed once per report).
#[derive(Debug, Clone, PartialEq)]
struct LqResult {
    variant: LqVariant,
    label: String,
    battery: Battery,
    /// θ (degrees) against time after the 75°/s impulse.
    theta: Vec<(f64, f64)>,
    /// x (m) against time after the impulse.
    x: Vec<(f64, f64)>,
}

/// A series over time.
type Trace = Vec<(f64, f64)>;

fn impulse_trace(
    params: &CartPoleParams,
    policy: impl Fn(&CartPoleState) -> f64,
) -> (Trace, Trace) {
    let (mut theta, mut x) = (Vec::new(), Vec::new());
    run_recovery(params, policy, |k, s, _| {
        let t = k as f64 * params.dt;
        theta.push((t, wrap_angle(s.theta).to_degrees()));
        x.push((t, s.x));
    });
    (theta, x)
}

/// The response to the 75°/s impulse over each cell's policies, against the LQ variants'
/// (paper Fig. 8).
fn impulse_figures(input: &ReportInput<'_>, lq: &[LqResult]) -> Vec<Figure> {
    let mut theta: Vec<BandSeries> = Vec::new();
    let mut x: Vec<BandSeries> = Vec::new();
    for cell in input.runs.cells {
        let rows: Vec<&TraceRow> = input
            .trace
            .iter()
            .filter(|r| r.cell_id == cell.id)
            .collect();
        if rows.is_empty() {
            continue;
        }
        let label = format!("learned, {} (median, IQR)", cell.short());
        theta.push(BandSeries {
            label: label.clone(),
            points: rows
                .iter()
                .map(|r| (r.t, r.first[0], r.first[1], r.first[2]))
                .collect(),
        });
        x.push(BandSeries {
            label,
            points: rows
                .iter()
                .map(|r| (r.t, r.second[0], r.second[1], r.second[2]))
                .collect(),
        });
    }
    for r in lq {
        let line = |t: &[(f64, f64)]| -> Vec<(f64, f64, f64, f64)> {
            t.iter().map(|&(a, b)| (a, b, b, b)).collect()
        };
        theta.push(BandSeries {
            label: r.label.clone(),
            points: line(&r.theta),
        });
        x.push(BandSeries {
            label: r.label.clone(),
            points: line(&r.x),
        });
    }
    let caption = "greedy learned policies alone (no exploration, no supervisor); a run that fell keeps its last state; the LQ controllers alone";
    vec![
        Figure {
            file: "impulse_theta.svg".into(),
            placement: Placement::Figures,
            caption: format!(
                "Response to a 75°/s impulse: pole angle over seeds (paper Fig. 8); {caption}"
            ),
            chart: Chart::Bands {
                title: "Response to a 75°/s impulse: pole angle (Fig. 8)".into(),
                x_label: "time (s)".into(),
                y_label: "θ (degrees)".into(),
                series: theta,
                log_y: false,
                references: vec![(2.0, "±2° band".into()), (-2.0, String::new())],
            },
        },
        Figure {
            file: "impulse_x.svg".into(),
            placement: Placement::Figures,
            caption: format!("Response to a 75°/s impulse: cart position over seeds; {caption}"),
            chart: Chart::Bands {
                title: "Response to a 75°/s impulse: cart position".into(),
                x_label: "time (s)".into(),
                y_label: "x (m)".into(),
                series: x,
                log_y: false,
                references: vec![(2.0, "track end".into()), (-2.0, String::new())],
            },
        },
    ]
}

/// Paper vs here: recovery from the 75°/s impulse, the LQ variants' and each cell's learned
/// policies'.
fn paper_table(cells: &[Cell], lq: &[LqResult]) -> Table {
    let show = |v: Option<u32>| v.map_or("never".to_string(), |n| n.to_string());
    let mut rows: Vec<Vec<Entry>> = lq
        .iter()
        .map(|r| {
            let paper = match r.variant {
                LqVariant::Clamped => "250 (\"limited\" LQ)",
                LqVariant::Unclamped | LqVariant::Nearest => "—",
            };
            let i = &r.battery.impulse;
            vec![
                Entry::Text(r.label.clone()),
                Entry::Text(paper.into()),
                Entry::Text(show(i.catch)),
                Entry::Text(show(i.steps_2deg)),
                Entry::Text(show(i.steps_5deg)),
            ]
        })
        .collect();
    for cell in cells {
        let median = |metric| Entry::Median {
            cell: cell.id,
            metric,
        };
        rows.push(vec![
            Entry::Text(format!(
                "learned greedy policies of cell {} ({}), KM median over runs",
                cell.id,
                cell.title()
            )),
            Entry::Text("30".into()),
            median("catch_steps"),
            median("recovery_2deg"),
            median("recovery_5deg"),
        ]);
    }
    Table {
        heading: "Paper vs here: recovery from the 75°/s impulse (steps of 0.02 s)".into(),
        lead: None,
        header: [
            "controller",
            "paper",
            "here: catch (25 steps within 2°)",
            "here: recovery, 2° band",
            "here: recovery, 5° band",
        ]
        .map(String::from)
        .to_vec(),
        rows,
        note: Some("The paper's \"30 iterations\" for its RL agent is a time to catch the pole; its 250 for the \"limited\" LQ gives no weights (these are the Bryson weights of docs/method.md §3). The learned policies are the greedy policies at the end of the budget, without exploration or supervisor.".into()),
    }
}

/// The final battery (docs/method.md §4) per cell, and the same tests for the LQ variants.
fn battery_table(cells: &[Cell], lq: &[LqResult], pct: &str) -> Table {
    let mut header = vec!["cell".to_string()];
    header.extend(MEASURES.iter().map(|m| m.label.to_string()));
    let mut rows: Vec<Vec<Entry>> = cells
        .iter()
        .map(|cell| {
            let mut row = vec![Entry::CellTitle { cell: cell.id }];
            row.extend(MEASURES.iter().map(|m| Entry::MeanMedian {
                cell: cell.id,
                measure: m.name,
            }));
            row
        })
        .collect();
    for r in lq {
        let b = &r.battery;
        let mut row = vec![Entry::Text(r.label.clone())];
        for m in &MEASURES {
            row.push(Entry::Text(match m.name {
                "balance_steps" => prose(b.balance_steps, 1),
                "tolerance_pos" => b.tolerance_pos.to_string(),
                "tolerance_neg" => b.tolerance_neg.to_string(),
                "swingup_steps_upright" => b.swingup_steps_upright.to_string(),
                _ => "—".into(),
            }));
        }
        rows.push(row);
    }
    Table {
        heading: String::new(),
        lead: Some(format!(
            "**Final battery** (the greedy policy at the end of the budget, no exploration, no supervisor; mean [t {pct}%] and median [bootstrap {pct}%] over runs):"
        )),
        header,
        rows,
        note: None,
    }
}
