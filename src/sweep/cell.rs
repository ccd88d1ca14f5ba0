//! Cells (one combination of the swept values) and how one replicate of a cell is run.

use std::fmt::Write as _;

use crate::agent::AgentParams;
use crate::control::lq::{LqController, design};
use crate::env::boxes::Boxes;
use crate::env::gridworld::GridWorld;
use crate::error::{Error, Result};
use crate::seed::{RunSeeds, stable_key};
use crate::spec::{Spec, Task};
use crate::train::{CartPoleEpisode, CartPoleTraining, GridEpisode, GridTraining};

use super::curve::CurveAccumulator;

/// One combination of swept values. A cell with `supervisor_fraction = 0` is an unsupervised
/// baseline and has no waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Position in the sweep's cell order.
    pub id: usize,
    /// ε.
    pub epsilon: f64,
    /// α.
    pub alpha: f64,
    /// γ.
    pub gamma: f64,
    /// Supervisor fraction f.
    pub supervisor_fraction: f64,
    /// Waypoint set (grid world, f > 0 only).
    pub waypoints: Option<String>,
}

impl Cell {
    /// Whether this is an unsupervised baseline.
    pub fn is_baseline(&self) -> bool {
        self.supervisor_fraction == 0.0
    }

    /// The canonical text of the cell's parameters (hashed into the supervisor stream's seed).
    pub fn key_text(&self, task: Task) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "task={};epsilon={:?};alpha={:?};gamma={:?};supervisor_fraction={:?};waypoints={}",
            task.name(),
            self.epsilon,
            self.alpha,
            self.gamma,
            self.supervisor_fraction,
            self.waypoints.as_deref().unwrap_or("none")
        );
        s
    }

    /// The cell's unsupervised baseline: same values, f = 0, no waypoints.
    pub fn baseline(&self) -> Cell {
        Cell {
            id: usize::MAX,
            supervisor_fraction: 0.0,
            waypoints: None,
            ..self.clone()
        }
    }

    fn same_values(&self, other: &Cell) -> bool {
        self.epsilon == other.epsilon
            && self.alpha == other.alpha
            && self.gamma == other.gamma
            && self.supervisor_fraction == other.supervisor_fraction
            && self.waypoints == other.waypoints
    }

    /// A short label for tables and legends, e.g. `ε=0.1 f=1 paper`.
    pub fn label(&self) -> String {
        let mut s = format!(
            "ε={} α={} γ={} f={}",
            self.epsilon, self.alpha, self.gamma, self.supervisor_fraction
        );
        if let Some(w) = &self.waypoints {
            let _ = write!(s, " {w}");
        }
        s
    }
}

/// Expands the spec's axes into cells, adding each supervised cell's baseline when the spec does
/// not list it. Order: ε, α, γ, f, waypoints (the last varies fastest); a baseline comes just
/// before the first cell that needs it.
pub fn expand(spec: &Spec) -> Vec<Cell> {
    let a = &spec.agent.params;
    let one = |axis: &Option<Vec<f64>>, default: f64| axis.clone().unwrap_or_else(|| vec![default]);
    let epsilons = one(&spec.axes.epsilon, a.epsilon);
    let alphas = one(&spec.axes.alpha, a.alpha);
    let gammas = one(&spec.axes.gamma, a.gamma);
    let fractions = one(
        &spec.axes.supervisor_fraction,
        spec.agent.supervisor_fraction,
    );
    let waypoint_sets: Vec<Option<String>> = match spec.task {
        Task::Gridworld => spec
            .axes
            .waypoints
            .clone()
            .unwrap_or_else(|| vec![spec.gridworld.waypoints.clone()])
            .into_iter()
            .map(Some)
            .collect(),
        _ => vec![None],
    };
    let mut cells: Vec<Cell> = Vec::new();
    let push = |cell: Cell, cells: &mut Vec<Cell>| {
        if !cells.iter().any(|c| c.same_values(&cell)) {
            let id = cells.len();
            cells.push(Cell { id, ..cell });
        }
    };
    for &epsilon in &epsilons {
        for &alpha in &alphas {
            for &gamma in &gammas {
                for &f in &fractions {
                    for w in &waypoint_sets {
                        let cell = Cell {
                            id: 0,
                            epsilon,
                            alpha,
                            gamma,
                            supervisor_fraction: f,
                            waypoints: if f > 0.0 { w.clone() } else { None },
                        };
                        if !cell.is_baseline() {
                            push(cell.baseline(), &mut cells);
                        }
                        push(cell, &mut cells);
                    }
                }
            }
        }
    }
    cells
}

/// The metrics of one run: one row of `runs.csv`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunRecord {
    /// `cell_id * replicates + replicate`.
    pub run_id: u64,
    /// The cell.
    pub cell_id: usize,
    /// Replicate index within the cell.
    pub replicate: u32,
    /// The replicate's seed (from the master seed and the replicate).
    pub seed: u64,
    /// Episodes in the budget.
    pub episodes: u32,
    /// Episodes to convergence; `None` = censored at the budget.
    pub e_conv: Option<u32>,
    /// First optimal (grid) or successful (cart-pole) evaluation; `None` = censored.
    pub e_find: Option<u32>,
    /// Training steps.
    pub total_steps: u64,
    /// Cart-pole only: the trained policy's recovery metrics.
    pub cartpole: Option<CartPoleRecord>,
}

/// The cart-pole part of a run record.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CartPoleRecord {
    /// Recovery steps at 2°; `None` = never.
    pub recovery_2deg: Option<u32>,
    /// Recovery steps at 5°; `None` = never.
    pub recovery_5deg: Option<u32>,
    /// The pole fell or the cart left the track after the impulse.
    pub perturbation_failed: bool,
    /// Steps in U of the last greedy evaluation.
    pub final_steps_upright: u32,
    /// Longest run in U of the last greedy evaluation.
    pub final_longest_upright: u32,
}

/// Everything a sweep needs to run any replicate of any cell, built once.
#[derive(Debug, Clone)]
pub struct Experiment {
    spec: Spec,
    cells: Vec<Cell>,
    world: Option<GridWorld>,
    advice: Vec<(String, Vec<u8>)>,
    boxes: Option<Boxes>,
    lq: Option<LqController>,
}

impl Experiment {
    /// Prepares the worlds, advice tables, boxes and LQ design of `spec`.
    pub fn new(spec: Spec) -> Result<Experiment> {
        let cells = expand(&spec);
        let mut experiment = Experiment {
            cells,
            world: None,
            advice: Vec::new(),
            boxes: None,
            lq: None,
            spec,
        };
        match experiment.spec.task {
            Task::Gridworld => {
                let map = experiment.spec.gridworld.map.clone();
                for (name, set) in &experiment.spec.waypoint_sets {
                    if let Ok(table) = set.advice_table(&map) {
                        experiment.advice.push((name.clone(), table));
                    }
                }
                experiment.world = Some(GridWorld::new(map));
            }
            Task::CartpoleSwingup | Task::CartpoleBalance => {
                let params = experiment.spec.cartpole.params;
                let d = design(&params, &experiment.spec.lq)
                    .map_err(|e| Error::Input(format!("LQ design: {e}")))?;
                experiment.lq = Some(LqController::new(&d, params.force_magnitude));
                experiment.boxes = Some(experiment.spec.cartpole.boxes());
            }
        }
        Ok(experiment)
    }

    /// The spec.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The cells, in order.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// Total runs: cells × replicates.
    pub fn n_runs(&self) -> u64 {
        self.cells.len() as u64 * u64::from(self.spec.replicates)
    }

    /// The cell and replicate of `run_id`.
    pub fn locate(&self, run_id: u64) -> (&Cell, u32) {
        let r = u64::from(self.spec.replicates);
        (&self.cells[(run_id / r) as usize], (run_id % r) as u32)
    }

    /// The seeds of replicate `replicate` of `cell`.
    pub fn seeds(&self, cell: &Cell, replicate: u32) -> RunSeeds {
        RunSeeds::derive(
            self.spec.seed,
            u64::from(replicate),
            stable_key(&cell.key_text(self.spec.task)),
        )
    }

    fn agent(&self, cell: &Cell) -> AgentParams {
        AgentParams {
            alpha: cell.alpha,
            gamma: cell.gamma,
            epsilon: cell.epsilon,
            q_init: self.spec.agent.params.q_init,
        }
    }

    /// The grid-world training of `cell`.
    pub fn grid_training(&self, cell: &Cell) -> Option<GridTraining<'_>> {
        let world = self.world.as_ref()?;
        let advice: &[u8] = match &cell.waypoints {
            Some(name) if !cell.is_baseline() => self
                .advice
                .iter()
                .find(|(n, _)| n == name)
                .map(|(_, t)| t.as_slice())
                .unwrap_or(&[]),
            _ => &[],
        };
        let g = &self.spec.gridworld;
        Some(GridTraining {
            world,
            advice,
            agent: self.agent(cell),
            supervisor_fraction: cell.supervisor_fraction,
            episodes: self.spec.episodes,
            max_steps: g.max_steps,
            eval_max_steps: g.eval_max_steps,
            bootstrap: self.spec.agent.bootstrap,
        })
    }

    /// The cart-pole training of `cell`.
    pub fn cartpole_training(&self, cell: &Cell) -> Option<CartPoleTraining<'_>> {
        let task = self.spec.task.cartpole()?;
        Some(CartPoleTraining {
            params: self.spec.cartpole.params,
            boxes: self.boxes.as_ref()?,
            task,
            agent: self.agent(cell),
            supervisor: if cell.is_baseline() { None } else { self.lq },
            supervisor_fraction: cell.supervisor_fraction,
            episodes: self.spec.episodes,
            max_steps: self.spec.cartpole_max_steps(task),
            eval_every: self.spec.cartpole.eval_every,
        })
    }

    /// The learning-curve metrics of this task, in `curves.csv` order.
    pub fn curve_metrics(&self) -> &'static [&'static str] {
        match self.spec.task {
            Task::Gridworld => &["steps"],
            _ => &["steps_upright", "longest_upright"],
        }
    }

    /// Runs `run_id`, filling `curve` (one accumulator per curve metric).
    pub fn run(&self, run_id: u64, curves: &mut [CurveAccumulator]) -> RunRecord {
        let (cell, replicate) = self.locate(run_id);
        let seeds = self.seeds(cell, replicate);
        let mut record = RunRecord {
            run_id,
            cell_id: cell.id,
            replicate,
            seed: seeds.replicate,
            episodes: self.spec.episodes,
            e_conv: None,
            e_find: None,
            total_steps: 0,
            cartpole: None,
        };
        if let Some(training) = self.grid_training(cell) {
            let outcome = training.run(&seeds, |e: &GridEpisode| {
                curves[0].push(f64::from(e.steps));
            });
            record.e_conv = outcome.e_conv;
            record.e_find = outcome.e_find;
            record.total_steps = outcome.total_steps;
        } else if let Some(training) = self.cartpole_training(cell) {
            let outcome = training.run(&seeds, |e: &CartPoleEpisode| {
                curves[0].push(f64::from(e.training.steps_upright));
                curves[1].push(f64::from(e.training.longest_upright));
            });
            record.e_conv = outcome.e_conv;
            record.e_find = outcome.e_find;
            record.total_steps = outcome.total_steps;
            record.cartpole = Some(CartPoleRecord {
                recovery_2deg: outcome.recovery.steps_2deg,
                recovery_5deg: outcome.recovery.steps_5deg,
                perturbation_failed: outcome.recovery.failed,
                final_steps_upright: outcome.final_evaluation.steps_upright,
                final_longest_upright: outcome.final_evaluation.longest_upright,
            });
        }
        record
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn spec(text: &str) -> Spec {
        Spec::parse(text, Path::new("t.toml"), &Spec::ALL_SECTIONS).unwrap()
    }

    #[test]
    fn epsilon_sweep_expands_to_ten_cells_with_baselines_first() {
        let s = spec(
            "[sweep]\nepsilon = [0.01, 0.05, 0.1, 0.2, 0.3]\nsupervisor_fraction = [0.0, 1.0]\nwaypoints = [\"paper\"]\n",
        );
        let cells = expand(&s);
        assert_eq!(cells.len(), 10);
        let order: Vec<(f64, f64, Option<&str>)> = cells
            .iter()
            .map(|c| (c.epsilon, c.supervisor_fraction, c.waypoints.as_deref()))
            .collect();
        assert_eq!(order[0], (0.01, 0.0, None));
        assert_eq!(order[1], (0.01, 1.0, Some("paper")));
        assert_eq!(order[2], (0.05, 0.0, None));
        assert_eq!(order[9], (0.3, 1.0, Some("paper")));
        assert!(cells.iter().enumerate().all(|(i, c)| c.id == i));
    }

    #[test]
    fn a_missing_baseline_is_added_once() {
        let s = spec("[sweep]\nsupervisor_fraction = [0.5, 1.0]\n");
        let cells = expand(&s);
        assert_eq!(cells.len(), 3);
        assert!(cells[0].is_baseline());
    }
}
