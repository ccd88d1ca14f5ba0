//! Supervisors and the rule that mixes their advice into the learner's choice (docs/method.md §1).
//!
//! * [`WaypointSet`]: a human marks waypoint cells of the grid world with a preferred action;
//!   advice *overrides* the learner's choice there with probability f.
//! * The LQ controller ([`crate::control::LqController`]) advises the cart-pole near upright;
//!   advice replaces the random action of an *exploration* step with probability f.
//!
//! The supervisor fraction f ∈ [0, 1] is how much of the advice the agent receives; f = 0 is
//! plain Q-learning.

use std::fmt;

use rand::Rng;

use crate::agent::Chance;

use crate::env::gridworld::{Action, GridMap};

/// Marker for "no advice in this state" in a per-state advice table.
pub const NO_ADVICE: u8 = u8::MAX;

/// One waypoint: a cell and the action the human prefers there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Waypoint {
    /// Row (0 is the top).
    pub row: usize,
    /// Column.
    pub col: usize,
    /// The advised action.
    pub action: Action,
}

/// A named set of waypoints.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WaypointSet {
    /// Name used in specs and reports.
    pub name: String,
    /// The waypoints, in the order given.
    pub waypoints: Vec<Waypoint>,
}

/// A waypoint that does not fit its map.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WaypointError {
    /// Index of the waypoint in its set.
    pub index: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for WaypointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "waypoint {}: {}", self.index + 1, self.message)
    }
}

impl WaypointSet {
    /// The built-in `paper` set: the turning cells of one optimal path on the `paper` map.
    pub fn paper() -> WaypointSet {
        let w = |row, col, action| Waypoint { row, col, action };
        WaypointSet {
            name: "paper".into(),
            waypoints: vec![
                w(6, 0, Action::Right),
                w(6, 2, Action::Up),
                w(3, 2, Action::Left),
                w(3, 0, Action::Up),
                w(0, 0, Action::Right),
            ],
        }
    }

    /// Checks the set against `map` and returns every problem.
    pub fn validate(&self, map: &GridMap) -> Vec<WaypointError> {
        let mut errors = Vec::new();
        for (index, w) in self.waypoints.iter().enumerate() {
            if !map.contains(w.row as i64, w.col as i64) {
                errors.push(WaypointError {
                    index,
                    message: format!(
                        "({}, {}) is outside the {}×{} map",
                        w.row,
                        w.col,
                        map.rows(),
                        map.cols()
                    ),
                });
            } else if map.is_obstacle(w.row, w.col) {
                errors.push(WaypointError {
                    index,
                    message: format!("({}, {}) is an obstacle", w.row, w.col),
                });
            } else if let Some(prev) = self.waypoints[..index]
                .iter()
                .find(|p| (p.row, p.col) == (w.row, w.col) && p.action != w.action)
            {
                errors.push(WaypointError {
                    index,
                    message: format!(
                        "({}, {}) is advised twice, {} and {}",
                        w.row, w.col, prev.action, w.action
                    ),
                });
            }
        }
        errors
    }

    /// The per-state advice table (`NO_ADVICE` where there is none) for a map the set fits.
    pub fn advice_table(&self, map: &GridMap) -> Result<Vec<u8>, Vec<WaypointError>> {
        let errors = self.validate(map);
        if !errors.is_empty() {
            return Err(errors);
        }
        let mut table = vec![NO_ADVICE; map.n_cells()];
        for w in &self.waypoints {
            table[map.state(w.row, w.col)] = w.action as u8;
        }
        Ok(table)
    }
}

/// The supervisor-fraction coin: whether this piece of advice reaches the agent.
///
/// f = 1 and f = 0 decide without a draw, so the supervisor stream is only consumed when the
/// fraction is strictly between.
#[inline]
pub fn follows_advice<R: Rng + ?Sized>(fraction: f64, coin: Chance, rng: &mut R) -> bool {
    if fraction >= 1.0 {
        true
    } else if fraction <= 0.0 {
        false
    } else {
        coin.sample(rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_waypoints_fit_the_paper_map() {
        let map = GridMap::paper();
        let table = WaypointSet::paper().advice_table(&map).unwrap();
        assert_eq!(table[map.state(6, 0)], Action::Right as u8);
        assert_eq!(table.iter().filter(|&&a| a != NO_ADVICE).count(), 5);
    }

    #[test]
    fn waypoints_on_obstacles_or_outside_are_rejected() {
        let map = GridMap::paper();
        let set = WaypointSet {
            name: "bad".into(),
            waypoints: vec![
                Waypoint {
                    row: 1,
                    col: 6,
                    action: Action::Up,
                },
                Waypoint {
                    row: 10,
                    col: 0,
                    action: Action::Up,
                },
            ],
        };
        let errors = set.validate(&map);
        assert_eq!(errors.len(), 2);
        assert!(errors[0].message.contains("obstacle"));
        assert!(errors[1].message.contains("outside"));
    }
}
