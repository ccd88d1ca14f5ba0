//! The grid world of paper §4.1 (docs/method.md §2).
//!
//! Cells are free or obstacle; outside the map is wall. A move into a free cell costs −1 and the
//! agent moves; a move into an obstacle or off the map costs −100 and the agent stays; entering
//! the goal costs −1 and ends the episode. Transitions are precomputed into flat tables so the
//! training loop does two loads per step.

use std::collections::VecDeque;
use std::fmt;

use crate::named::Named;

/// The four moves, in index order (the Q-table's column order).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Action {
    /// Row − 1.
    Up = 0,
    /// Row + 1.
    Down = 1,
    /// Column + 1.
    Right = 2,
    /// Column − 1.
    Left = 3,
}

/// Number of grid-world actions.
pub const N_ACTIONS: usize = 4;

/// Reward of a move into a free cell (or the goal).
pub const MOVE_REWARD: f64 = -1.0;
/// Reward of a move into an obstacle or off the map.
pub const BUMP_REWARD: f64 = -100.0;

crate::named!(Action, "action", {
    Up => "up",
    Down => "down",
    Right => "right",
    Left => "left",
});

impl Action {
    /// Row and column offsets of the move.
    pub fn delta(self) -> (isize, isize) {
        match self {
            Action::Up => (-1, 0),
            Action::Down => (1, 0),
            Action::Right => (0, 1),
            Action::Left => (0, -1),
        }
    }
}

/// A problem in a map, positioned within the map text (1-based line and column).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MapError {
    /// Line within the map block (1-based).
    pub line: usize,
    /// Column within the line (1-based).
    pub column: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "map line {}, column {}: {}",
            self.line, self.column, self.message
        )
    }
}

/// A grid map: obstacles, start S and goal G. Row 0 is the top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GridMap {
    rows: usize,
    cols: usize,
    obstacle: Vec<bool>,
    start: (usize, usize),
    goal: (usize, usize),
}

/// The built-in `paper` layout (docs/method.md §2): 72 free cells, a 22-move optimum, 19 optimal paths.
pub const PAPER_MAP: &str = "\
.........G
......##..
.###..#...
...#..#.#.
...#....#.
##.####.#.
......#...
.####.###.
....#.....
S...#.....
";

impl GridMap {
    /// The built-in `paper` map.
    pub fn paper() -> GridMap {
        GridMap::parse(PAPER_MAP).expect("the built-in map is valid")
    }

    /// Parses an ASCII block of `S`, `G`, `.` and `#`, one row per line.
    ///
    /// Surrounding whitespace of each line and blank lines are ignored, so a map can be indented
    /// inside a TOML string. Every problem is reported, not only the first.
    pub fn parse(text: &str) -> Result<GridMap, Vec<MapError>> {
        let mut errors = Vec::new();
        let mut grid: Vec<Vec<bool>> = Vec::new();
        let mut starts = Vec::new();
        let mut goals = Vec::new();
        let mut width: Option<(usize, usize)> = None;
        for (line_index, raw) in text.lines().enumerate() {
            let line_no = line_index + 1;
            let indent = raw.len() - raw.trim_start().len();
            let line = raw.trim();
            if line.is_empty() {
                continue;
            }
            let row = grid.len();
            let mut cells = Vec::with_capacity(line.len());
            for (col, ch) in line.chars().enumerate() {
                match ch {
                    '.' => cells.push(false),
                    '#' => cells.push(true),
                    'S' => {
                        starts.push(((row, col), line_no, indent + col + 1));
                        cells.push(false);
                    }
                    'G' => {
                        goals.push(((row, col), line_no, indent + col + 1));
                        cells.push(false);
                    }
                    other => {
                        errors.push(MapError {
                            line: line_no,
                            column: indent + col + 1,
                            message: format!(
                                "unknown character {other:?} (use '.' free, '#' obstacle, 'S' start, 'G' goal)"
                            ),
                        });
                        cells.push(true);
                    }
                }
            }
            match width {
                None => width = Some((cells.len(), line_no)),
                Some((w, first_line)) if w != cells.len() => errors.push(MapError {
                    line: line_no,
                    column: indent + 1,
                    message: format!(
                        "ragged row: {} cells, but line {first_line} has {w}",
                        cells.len()
                    ),
                }),
                Some(_) => {}
            }
            grid.push(cells);
        }
        if grid.is_empty() {
            errors.push(MapError {
                line: 1,
                column: 1,
                message: "the map is empty".into(),
            });
            return Err(errors);
        }
        for (what, found) in [("start 'S'", &starts), ("goal 'G'", &goals)] {
            match found.len() {
                0 => errors.push(MapError {
                    line: 1,
                    column: 1,
                    message: format!("the map has no {what}"),
                }),
                1 => {}
                n => {
                    let (_, line, column) = found[1];
                    errors.push(MapError {
                        line,
                        column,
                        message: format!(
                            "the map has {n} cells marked {what}; it needs exactly one"
                        ),
                    });
                }
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        let rows = grid.len();
        let cols = grid[0].len();
        let map = GridMap {
            rows,
            cols,
            obstacle: grid.into_iter().flatten().collect(),
            start: starts[0].0,
            goal: goals[0].0,
        };
        if map.shortest_path_length().is_none() {
            let (_, line, column) = goals[0];
            return Err(vec![MapError {
                line,
                column,
                message: "the goal 'G' cannot be reached from the start 'S'".into(),
            }]);
        }
        Ok(map)
    }

    /// The map as an ASCII block, one line per row ending in a newline (the form
    /// [`GridMap::parse`] reads).
    pub fn to_ascii(&self) -> String {
        let mut text = String::with_capacity((self.cols + 1) * self.rows);
        for r in 0..self.rows {
            for c in 0..self.cols {
                text.push(if (r, c) == self.start {
                    'S'
                } else if (r, c) == self.goal {
                    'G'
                } else if self.is_obstacle(r, c) {
                    '#'
                } else {
                    '.'
                });
            }
            text.push('\n');
        }
        text
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Number of cells (states), obstacles included.
    pub fn n_cells(&self) -> usize {
        self.rows * self.cols
    }

    /// Number of free cells (S and G included).
    pub fn n_free(&self) -> usize {
        self.obstacle.iter().filter(|&&o| !o).count()
    }

    /// The state index of `(row, col)`.
    pub fn state(&self, row: usize, col: usize) -> usize {
        row * self.cols + col
    }

    /// The start cell S as (row, col).
    pub fn start(&self) -> (usize, usize) {
        self.start
    }

    /// The goal cell G as (row, col).
    pub fn goal(&self) -> (usize, usize) {
        self.goal
    }

    /// Whether `(row, col)` is inside the map.
    pub fn contains(&self, row: i64, col: i64) -> bool {
        row >= 0 && col >= 0 && (row as usize) < self.rows && (col as usize) < self.cols
    }

    /// Whether `(row, col)` (inside the map) is an obstacle.
    pub fn is_obstacle(&self, row: usize, col: usize) -> bool {
        self.obstacle[self.state(row, col)]
    }

    /// Where `action` leads from `(row, col)`; `None` for a bump (obstacle or off the map).
    pub fn neighbour(&self, row: usize, col: usize, action: Action) -> Option<(usize, usize)> {
        let (dr, dc) = action.delta();
        let (r, c) = (row as isize + dr, col as isize + dc);
        if r < 0 || c < 0 || r as usize >= self.rows || c as usize >= self.cols {
            return None;
        }
        let (r, c) = (r as usize, c as usize);
        (!self.is_obstacle(r, c)).then_some((r, c))
    }

    /// Length of the shortest S → G path (breadth-first search); `None` if G is unreachable.
    pub fn shortest_path_length(&self) -> Option<u32> {
        let mut dist = vec![u32::MAX; self.n_cells()];
        let mut queue = VecDeque::new();
        dist[self.state(self.start.0, self.start.1)] = 0;
        queue.push_back(self.start);
        while let Some((r, c)) = queue.pop_front() {
            let d = dist[self.state(r, c)];
            if (r, c) == self.goal {
                return Some(d);
            }
            for &a in Action::ALL {
                if let Some((nr, nc)) = self.neighbour(r, c, a) {
                    let s = self.state(nr, nc);
                    if dist[s] == u32::MAX {
                        dist[s] = d + 1;
                        queue.push_back((nr, nc));
                    }
                }
            }
        }
        None
    }

    /// One shortest S → G path as its cells, S first (breadth-first search; ties go to the
    /// first action in index order), or `None` if G is unreachable.
    pub fn shortest_path(&self) -> Option<Vec<(usize, usize)>> {
        let mut parent = vec![usize::MAX; self.n_cells()];
        let s0 = self.state(self.start.0, self.start.1);
        parent[s0] = s0;
        let mut queue = VecDeque::from([self.start]);
        while let Some((r, c)) = queue.pop_front() {
            if (r, c) == self.goal {
                let mut path = vec![(r, c)];
                let mut s = self.state(r, c);
                while s != s0 {
                    s = parent[s];
                    path.push((s / self.cols, s % self.cols));
                }
                path.reverse();
                return Some(path);
            }
            for &a in Action::ALL {
                if let Some((nr, nc)) = self.neighbour(r, c, a) {
                    let n = self.state(nr, nc);
                    if parent[n] == usize::MAX {
                        parent[n] = self.state(r, c);
                        queue.push_back((nr, nc));
                    }
                }
            }
        }
        None
    }

    /// Number of distinct shortest S → G paths (counted by dynamic programming over BFS layers).
    pub fn count_shortest_paths(&self) -> u64 {
        let mut dist = vec![u32::MAX; self.n_cells()];
        let mut ways = vec![0u64; self.n_cells()];
        let mut queue = VecDeque::new();
        let s0 = self.state(self.start.0, self.start.1);
        dist[s0] = 0;
        ways[s0] = 1;
        queue.push_back(self.start);
        while let Some((r, c)) = queue.pop_front() {
            let s = self.state(r, c);
            for &a in Action::ALL {
                if let Some((nr, nc)) = self.neighbour(r, c, a) {
                    let n = self.state(nr, nc);
                    if dist[n] == u32::MAX {
                        dist[n] = dist[s] + 1;
                        queue.push_back((nr, nc));
                    }
                    if dist[n] == dist[s] + 1 {
                        ways[n] += ways[s];
                    }
                }
            }
        }
        ways[self.state(self.goal.0, self.goal.1)]
    }
}

/// The grid world as an MDP: flat transition and reward tables over `n_cells × 4` pairs.
#[derive(Debug, Clone)]
pub struct GridWorld {
    map: GridMap,
    next_state: Vec<u32>,
    reward: Vec<f64>,
    start: usize,
    goal: usize,
    optimal_length: u32,
}

impl GridWorld {
    /// Builds the MDP of a (validated) map.
    pub fn new(map: GridMap) -> GridWorld {
        let n = map.n_cells();
        let mut next_state = vec![0u32; n * N_ACTIONS];
        let mut reward = vec![0.0; n * N_ACTIONS];
        for r in 0..map.rows {
            for c in 0..map.cols {
                let s = map.state(r, c);
                for &a in Action::ALL {
                    let i = s * N_ACTIONS + a as usize;
                    match map.neighbour(r, c, a) {
                        Some((nr, nc)) => {
                            next_state[i] = map.state(nr, nc) as u32;
                            reward[i] = MOVE_REWARD;
                        }
                        None => {
                            next_state[i] = s as u32;
                            reward[i] = BUMP_REWARD;
                        }
                    }
                }
            }
        }
        let optimal_length = map
            .shortest_path_length()
            .expect("a validated map has a reachable goal");
        GridWorld {
            start: map.state(map.start.0, map.start.1),
            goal: map.state(map.goal.0, map.goal.1),
            map,
            next_state,
            reward,
            optimal_length,
        }
    }

    /// The map.
    pub fn map(&self) -> &GridMap {
        &self.map
    }

    /// Number of states (cells, obstacles included, so a state is `row * cols + col`).
    pub fn n_states(&self) -> usize {
        self.map.n_cells()
    }

    /// The start state S.
    pub fn start(&self) -> usize {
        self.start
    }

    /// The goal state G (terminal).
    pub fn goal(&self) -> usize {
        self.goal
    }

    /// L*, the length of the shortest S → G path.
    pub fn optimal_length(&self) -> u32 {
        self.optimal_length
    }

    /// The transition and reward tables [`Self::step`] reads, indexed by
    /// `state * N_ACTIONS + action`.
    pub fn tables(&self) -> (&[u32], &[f64]) {
        (&self.next_state, &self.reward)
    }

    /// One transition: `(next state, reward, terminal)`.
    #[inline]
    pub fn step(&self, state: usize, action: usize) -> (usize, f64, bool) {
        let i = state * N_ACTIONS + action;
        let next = self.next_state[i] as usize;
        (next, self.reward[i], next == self.goal)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_map_facts_from_spec() {
        let map = GridMap::paper();
        assert_eq!(map.to_ascii(), PAPER_MAP);
        assert_eq!((map.rows(), map.cols()), (10, 10));
        assert_eq!(map.n_free(), 72);
        assert_eq!(map.start(), (9, 0));
        assert_eq!(map.goal(), (0, 9));
        assert_eq!(map.shortest_path_length(), Some(22));
        assert_eq!(map.count_shortest_paths(), 19);
        let path = map.shortest_path().unwrap();
        assert_eq!(path.len(), 23, "22 moves visit 23 cells");
        assert_eq!((path[0], path[22]), ((9, 0), (0, 9)));
    }

    #[test]
    fn bump_costs_100_and_stays() {
        let world = GridWorld::new(GridMap::paper());
        let s = world.start();
        // From (9,0), Left leaves the map and Down leaves the map.
        assert_eq!(
            world.step(s, Action::Left as usize),
            (s, BUMP_REWARD, false)
        );
        assert_eq!(
            world.step(s, Action::Down as usize),
            (s, BUMP_REWARD, false)
        );
        // Up moves to (8,0).
        assert_eq!(world.step(s, Action::Up as usize), (80, MOVE_REWARD, false));
        // Entering G from (0,8) with Right costs −1 and terminates.
        assert_eq!(
            world.step(8, Action::Right as usize),
            (9, MOVE_REWARD, true)
        );
    }

    #[test]
    fn invalid_maps_are_rejected_with_positions() {
        let ragged = GridMap::parse("S..\n..\n..G").unwrap_err();
        assert!(
            ragged
                .iter()
                .any(|e| e.line == 2 && e.message.contains("ragged"))
        );
        let unknown = GridMap::parse("S.x\n..G").unwrap_err();
        assert_eq!((unknown[0].line, unknown[0].column), (1, 3));
        let two_starts = GridMap::parse("S.S\n..G").unwrap_err();
        assert!(two_starts[0].message.contains("exactly one"));
        let no_goal = GridMap::parse("S..\n...").unwrap_err();
        assert!(no_goal[0].message.contains("no goal"));
        let walled = GridMap::parse("S#.\n##G").unwrap_err();
        assert!(walled[0].message.contains("cannot be reached"));
        assert!(GridMap::parse("").is_err());
    }
}
