//! Cells: one combination of the swept values, in a pinned order.

use std::fmt::Write as _;

use crate::env::boxes::BoxesPreset;
use crate::named::Named;

use super::{Axis, Spec, Task};

/// One combination of swept values. A cell with `supervisor_fraction = 0` is an unsupervised
/// baseline and has no waypoints.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    /// Position in the sweep's cell order.
    pub id: usize,
    /// Exploration probability ε of its runs.
    pub epsilon: f64,
    /// Learning rate α of its runs.
    pub alpha: f64,
    /// Discount γ of its runs.
    pub gamma: f64,
    /// Supervisor fraction f.
    pub supervisor_fraction: f64,
    /// Waypoint set (grid world, f > 0 only).
    pub waypoints: Option<String>,
    /// Advice in the first this many episodes only (f > 0 only); `None` = throughout.
    pub advice_episodes: Option<u32>,
    /// Box layout (cart-pole only).
    pub boxes: Option<BoxesPreset>,
}

impl Cell {
    /// Whether this is an unsupervised baseline.
    pub fn is_baseline(&self) -> bool {
        self.supervisor_fraction == 0.0
    }

    /// The value of a numeric `axis` (NaN for an axis of names, or advice throughout).
    pub fn number(&self, axis: Axis) -> f64 {
        match axis {
            Axis::Epsilon => self.epsilon,
            Axis::Alpha => self.alpha,
            Axis::Gamma => self.gamma,
            Axis::SupervisorFraction => self.supervisor_fraction,
            Axis::AdviceEpisodes => self.advice_episodes.map_or(f64::NAN, f64::from),
            Axis::Waypoints | Axis::Boxes => f64::NAN,
        }
    }

    /// The episodes with advice in a budget of `budget`: 0 for a baseline, the budget when
    /// advice is never withdrawn.
    pub fn advised_episodes(&self, budget: u32) -> u32 {
        if self.is_baseline() {
            0
        } else {
            self.advice_episodes.map_or(budget, |k| k.min(budget))
        }
    }

    /// The value of `axis` as a table field, never empty (so that a dataframe's `groupby`
    /// keeps every cell): numbers in Rust's shortest round-trip form with a `.0` on whole
    /// numbers (one dtype whatever the values), `none` for no waypoints, and for the advice
    /// axis the episodes with advice in a budget of `budget`.
    pub fn value_text(&self, axis: Axis, budget: u32) -> String {
        match axis {
            Axis::Waypoints => self.waypoints.clone().unwrap_or_else(|| "none".into()),
            Axis::Boxes => self.boxes.map_or("none".into(), |b| b.name().to_string()),
            Axis::AdviceEpisodes => self.advised_episodes(budget).to_string(),
            numeric => format!("{:?}", self.number(numeric)),
        }
    }

    /// The canonical text of the cell's parameters (hashed into the supervisor stream's seed).
    /// Changing it changes every supervised result.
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
        // Later parameters are appended only where they exist, so earlier cells keep their key.
        if let Some(b) = self.boxes {
            let _ = write!(s, ";boxes={}", b.name());
        }
        if let Some(k) = self.advice_episodes {
            let _ = write!(s, ";advice_episodes={k}");
        }
        s
    }

    /// The cell's unsupervised baseline: same values, f = 0, no waypoints.
    pub fn baseline(&self) -> Cell {
        Cell {
            id: usize::MAX,
            supervisor_fraction: 0.0,
            waypoints: None,
            advice_episodes: None,
            ..self.clone()
        }
    }

    /// Whether `other` has the same values (ids aside).
    pub fn same_values(&self, other: &Cell) -> bool {
        Axis::ALL.iter().all(|&a| match a {
            Axis::Waypoints => self.waypoints == other.waypoints,
            Axis::Boxes => self.boxes == other.boxes,
            Axis::AdviceEpisodes => self.advice_episodes == other.advice_episodes,
            numeric => self.number(numeric) == other.number(numeric),
        })
    }

    /// Whether `baseline` is this cell's baseline: f = 0 and the same ε, α, γ and boxes.
    pub fn has_baseline(&self, baseline: &Cell) -> bool {
        baseline.is_baseline()
            && Axis::ALL
                .iter()
                .filter(|a| a.shared_with_baseline())
                .all(|&a| match a {
                    Axis::Boxes => self.boxes == baseline.boxes,
                    numeric => self.number(numeric) == baseline.number(numeric),
                })
    }

    /// A cell's name in tables: its parameters, waypoints quoted.
    pub fn title(&self) -> String {
        let mut s = format!(
            "ε={} α={} γ={} f={}",
            self.epsilon, self.alpha, self.gamma, self.supervisor_fraction
        );
        if let Some(w) = &self.waypoints {
            let _ = write!(s, " waypoints `{w}`");
        }
        if let Some(k) = self.advice_episodes {
            let _ = write!(s, " advice for {k} episodes");
        }
        if let Some(b) = self.boxes {
            let _ = write!(s, " {b} boxes");
        }
        s
    }

    /// The shortest name of a cell, for legends: ε, f, waypoints, advice episodes, boxes.
    pub fn short(&self) -> String {
        let mut s = match &self.waypoints {
            Some(w) => format!("ε={} f={} {w}", self.epsilon, self.supervisor_fraction),
            None => format!("ε={} f={}", self.epsilon, self.supervisor_fraction),
        };
        if let Some(k) = self.advice_episodes {
            let _ = write!(s, " K={k}");
        }
        if let Some(b) = self.boxes.filter(|b| *b != Default::default()) {
            let _ = write!(s, " {b}");
        }
        s
    }

    /// A short label for tables and legends, e.g. `ε=0.1 α=1 γ=0.95 f=1 paper`.
    pub fn label(&self) -> String {
        let mut s = format!(
            "ε={} α={} γ={} f={}",
            self.epsilon, self.alpha, self.gamma, self.supervisor_fraction
        );
        if let Some(w) = &self.waypoints {
            let _ = write!(s, " {w}");
        }
        if let Some(k) = self.advice_episodes {
            let _ = write!(s, " advice for {k} episodes");
        }
        if let Some(b) = self.boxes.filter(|b| *b != BoxesPreset::Default) {
            let _ = write!(s, " {b} boxes");
        }
        s
    }
}

/// Expands the spec's axes into cells, adding each supervised cell's baseline when the spec does
/// not list it. Order: ε, α, γ, f, waypoints (the last varies fastest); a baseline comes just
/// before the first cell that needs it.
pub fn expand(spec: &Spec) -> Vec<Cell> {
    let numbers = |axis: Axis| {
        spec.axes
            .numbers(axis)
            .map_or_else(|| vec![axis.agent_value(&spec.agent)], <[f64]>::to_vec)
    };
    let (epsilons, alphas, gammas, fractions) = (
        numbers(Axis::Epsilon),
        numbers(Axis::Alpha),
        numbers(Axis::Gamma),
        numbers(Axis::SupervisorFraction),
    );
    let advice_episodes: Vec<Option<u32>> = spec.axes.numbers(Axis::AdviceEpisodes).map_or_else(
        || vec![spec.agent.advice_episodes],
        |v| v.iter().map(|&k| Some(k as u32)).collect(),
    );
    // The world-specific axes are those the task declares.
    let has = |axis: Axis| Axis::for_task(spec.task).contains(&axis);
    let boxes: Vec<Option<BoxesPreset>> = if has(Axis::Boxes) {
        spec.axes.names(Axis::Boxes).map_or_else(
            || vec![Some(spec.cartpole.boxes)],
            |v| {
                v.iter()
                    .map(|n| <BoxesPreset as Named>::from_name(n))
                    .collect()
            },
        )
    } else {
        vec![None]
    };
    let waypoint_sets: Vec<Option<String>> = if has(Axis::Waypoints) {
        spec.axes
            .names(Axis::Waypoints)
            .map_or_else(
                || vec![spec.gridworld.waypoints.clone()],
                <[String]>::to_vec,
            )
            .into_iter()
            .map(Some)
            .collect()
    } else {
        vec![None]
    };
    let mut cells: Vec<Cell> = Vec::new();
    let push = |cell: Cell, cells: &mut Vec<Cell>| {
        if !cells.iter().any(|c| c.same_values(&cell)) {
            let id = cells.len();
            cells.push(Cell { id, ..cell });
        }
    };
    // Axis order, the last varying fastest: ε, α, γ, f, advice episodes, waypoints, boxes.
    for &epsilon in &epsilons {
        for &alpha in &alphas {
            for &gamma in &gammas {
                for &f in &fractions {
                    for &k in &advice_episodes {
                        for w in &waypoint_sets {
                            for &b in &boxes {
                                let supervised = f > 0.0;
                                let cell = Cell {
                                    id: 0,
                                    epsilon,
                                    alpha,
                                    gamma,
                                    supervisor_fraction: f,
                                    waypoints: if supervised { w.clone() } else { None },
                                    advice_episodes: if supervised { k } else { None },
                                    boxes: b,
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
        }
    }
    cells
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
        assert!(cells[1].has_baseline(&cells[0]));
    }

    #[test]
    fn the_cell_key_text_is_pinned() {
        let s = spec("[sweep]\nsupervisor_fraction = [0.0, 1.0]\n");
        let cells = expand(&s);
        assert_eq!(
            cells[1].key_text(Task::GRIDWORLD),
            "task=gridworld;epsilon=0.1;alpha=1.0;gamma=0.95;supervisor_fraction=1.0;waypoints=paper"
        );
    }
}
