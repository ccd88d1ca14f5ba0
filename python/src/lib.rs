//! `srl._srl`: the Rust core of the Python package. Every transition, reward, box index and
//! piece of advice comes from the `srl` library itself (the same functions its trainings
//! call); this file only moves numbers between Python and Rust, in batches where it can, with
//! the GIL released while Rust works.
//!
//! Worlds are configured the way `srl-sweep --set` configures them: the Python keyword
//! arguments become `KEY=VALUE` overrides of an empty spec, so every `[gridworld]`,
//! `[cartpole]` and `[lq]` key is accepted and checked with the same messages.

use std::path::Path;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rand::SeedableRng;
use rayon::prelude::*;
use srl::env::cartpole::{CartPoleState, wrap_angle};
use srl::seed::{SrlRng, mix};
use srl::spec::{Override, Section, Spec};
use srl::supervisor::NO_ADVICE;
use srl::sweep::{Cell, Experiment};
use srl::train::cartpole::CartPoleTraining;
use srl::train::grid::GridTraining;
use srl::world::Worlds;
use srl::world::cartpole::CartPole;
use srl::world::grid::Grid;

mod sweep;

/// An experiment from a task and `KEY=VALUE` overrides (TOML values).
fn experiment(task: &str, sets: &[String]) -> PyResult<Experiment> {
    let mut overrides = vec![Override {
        label: format!("task={task:?}"),
        key: "task".into(),
        value: format!("{task:?}"),
    }];
    for s in sets {
        overrides.push(Override::parse_set(s).map_err(PyValueError::new_err)?);
    }
    let spec = Spec::parse("", Path::new("srl"), &Section::ALL, &overrides)
        .map_err(|d| PyValueError::new_err(d.to_string()))?;
    Experiment::new(spec).map_err(|d| PyValueError::new_err(d.to_string()))
}

/// The first supervised cell (the one whose advice a world's supervisor gives), else the first.
fn supervised(experiment: &Experiment) -> &Cell {
    let cells = experiment.cells();
    cells.iter().find(|c| !c.is_baseline()).unwrap_or(&cells[0])
}

/// Whether `experiment` is of the cart-pole, else a `ValueError` naming `task`.
fn require_cartpole(experiment: &Experiment, task: &str) -> PyResult<()> {
    match experiment.world_as::<CartPole>() {
        Some(_) => Ok(()),
        None => Err(PyValueError::new_err(format!(
            "{task:?} is not a cart-pole task"
        ))),
    }
}

fn cartpole(experiment: &Experiment) -> CartPoleTraining<'_> {
    experiment
        .world_as::<CartPole>()
        .expect("a cart-pole experiment")
        .training(experiment.spec(), supervised(experiment))
}

fn grid(experiment: &Experiment) -> GridTraining<'_> {
    experiment
        .world_as::<Grid>()
        .expect("a grid-world experiment")
        .training(experiment.spec(), supervised(experiment))
}

fn observe(s: &CartPoleState) -> [f64; 4] {
    [s.x, s.x_dot, wrap_angle(s.theta), s.theta_dot]
}

fn raw(s: &CartPoleState) -> [f64; 4] {
    [s.x, s.x_dot, s.theta, s.theta_dot]
}

fn state_of(v: [f64; 4]) -> CartPoleState {
    CartPoleState::new(v[0], v[1], v[2], v[3])
}

fn pool(threads: usize) -> PyResult<Option<rayon::ThreadPool>> {
    if threads <= 1 {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|e| PyRuntimeError::new_err(format!("starting {threads} threads: {e}")))
}

/// One cart-pole (swing-up or balance) as a step function.
#[pyclass(module = "srl._srl")]
struct CartPoleCore {
    experiment: Experiment,
    state: CartPoleState,
    steps: u32,
    rng: SrlRng,
}

#[pymethods]
impl CartPoleCore {
    #[new]
    fn new(task: &str, sets: Vec<String>) -> PyResult<Self> {
        let experiment = experiment(task, &sets)?;
        require_cartpole(&experiment, task)?;
        Ok(CartPoleCore {
            experiment,
            state: CartPoleState::hanging(),
            steps: 0,
            rng: SrlRng::seed_from_u64(0),
        })
    }

    /// Starts an episode: from `state` when given, else the task's start (hanging; or θ
    /// uniform in ±5° for balance, drawn from the generator `seed` reseeds). Returns the
    /// observation and the box index.
    #[pyo3(signature = (seed=None, state=None))]
    fn reset(&mut self, seed: Option<u64>, state: Option<[f64; 4]>) -> ([f64; 4], usize, [f64; 4]) {
        if let Some(seed) = seed {
            self.rng = SrlRng::seed_from_u64(seed);
        }
        let t = cartpole(&self.experiment);
        self.state = state.map_or_else(|| t.training_start(&mut self.rng), state_of);
        self.steps = 0;
        (
            observe(&self.state),
            t.boxes.index(&self.state),
            raw(&self.state),
        )
    }

    /// One step with action 0 (−F), 1 (0) or 2 (+F): (observation, reward, terminated,
    /// truncated, box index, raw state with θ unwrapped).
    #[allow(clippy::type_complexity)]
    fn step(&mut self, action: i64) -> PyResult<([f64; 4], f64, bool, bool, usize, [f64; 4])> {
        if !(0..3).contains(&action) {
            return Err(PyValueError::new_err(format!(
                "action {action}: the cart-pole's actions are 0 (-F), 1 (0) and 2 (+F)"
            )));
        }
        let t = cartpole(&self.experiment);
        let step = t.transition(&self.state, action as usize);
        self.state = step.next;
        self.steps += 1;
        let truncated = !step.terminal && self.steps >= t.max_steps;
        Ok((
            observe(&step.next),
            step.reward,
            step.terminal,
            truncated,
            step.box_index,
            raw(&step.next),
        ))
    }

    #[getter]
    fn max_steps(&self) -> u32 {
        cartpole(&self.experiment).max_steps
    }

    #[getter]
    fn n_boxes(&self) -> usize {
        cartpole(&self.experiment).boxes.n_states()
    }

    #[getter]
    fn n_balance_boxes(&self) -> usize {
        cartpole(&self.experiment).boxes.n_balance_states()
    }

    #[getter]
    fn force(&self) -> f64 {
        cartpole(&self.experiment).params.force_magnitude
    }

    #[getter]
    fn track_limit(&self) -> f64 {
        cartpole(&self.experiment).params.track_limit
    }

    /// The box index of a state (observation or raw).
    fn box_index(&self, state: [f64; 4]) -> usize {
        cartpole(&self.experiment).boxes.index(&state_of(state))
    }
}

/// Per-env state of a batch.
#[derive(Clone)]
struct Slot<S> {
    state: S,
    steps: u32,
    rng: SrlRng,
    /// The episode ended at the last step: the next step resets it (Gymnasium's NEXT_STEP
    /// autoreset).
    done: bool,
}

/// What one env's step returns.
#[derive(Clone, Copy, Default)]
struct Out {
    obs: [f64; 4],
    reward: f64,
    terminated: bool,
    truncated: bool,
    box_index: usize,
}

fn run_batch<S: Send, A: Sync>(
    pool: Option<&rayon::ThreadPool>,
    slots: &mut [Slot<S>],
    actions: &[A],
    f: impl Fn(&mut Slot<S>, &A) -> Out + Sync + Send,
) -> Vec<Out> {
    match pool {
        None => slots
            .iter_mut()
            .zip(actions)
            .map(|(s, a)| f(s, a))
            .collect(),
        Some(pool) => pool.install(|| {
            slots
                .par_iter_mut()
                .zip(actions.par_iter())
                .with_min_len(64)
                .map(|(s, a)| f(s, a))
                .collect()
        }),
    }
}

type Arrays<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<i64>>,
);

fn arrays(py: Python<'_>, out: Vec<Out>, width: usize) -> Arrays<'_> {
    let n = out.len();
    let mut obs = Vec::with_capacity(n * width);
    for o in &out {
        obs.extend_from_slice(&o.obs[..width]);
    }
    (
        Array2::from_shape_vec((n, width), obs)
            .expect("n × width")
            .into_pyarray(py),
        PyArray1::from_iter(py, out.iter().map(|o| o.reward)),
        PyArray1::from_iter(py, out.iter().map(|o| o.terminated)),
        PyArray1::from_iter(py, out.iter().map(|o| o.truncated)),
        PyArray1::from_iter(py, out.iter().map(|o| o.box_index as i64)),
    )
}

fn actions_of(actions: &PyReadonlyArray1<'_, i64>, n: usize, count: i64) -> PyResult<Vec<i64>> {
    let a = actions.as_slice()?;
    if a.len() != n {
        return Err(PyValueError::new_err(format!(
            "{} actions for {n} environments",
            a.len()
        )));
    }
    if let Some(bad) = a.iter().find(|&&x| !(0..count).contains(&x)) {
        return Err(PyValueError::new_err(format!(
            "action {bad}: actions are 0..{count}"
        )));
    }
    Ok(a.to_vec())
}

/// Starts a new episode in `slot`: the task's start, drawn from the slot's generator.
fn restart(t: &CartPoleTraining<'_>, slot: &mut Slot<CartPoleState>) -> Out {
    slot.state = t.training_start(&mut slot.rng);
    slot.steps = 0;
    slot.done = false;
    Out {
        obs: observe(&slot.state),
        box_index: t.boxes.index(&slot.state),
        ..Out::default()
    }
}

/// N cart-poles stepped in one call.
#[pyclass(module = "srl._srl")]
struct CartPoleBatch {
    experiment: Experiment,
    slots: Vec<Slot<CartPoleState>>,
    pool: Option<rayon::ThreadPool>,
}

#[pymethods]
impl CartPoleBatch {
    #[new]
    #[pyo3(signature = (task, sets, num_envs, threads=1))]
    fn new(task: &str, sets: Vec<String>, num_envs: usize, threads: usize) -> PyResult<Self> {
        let experiment = experiment(task, &sets)?;
        require_cartpole(&experiment, task)?;
        let slot = Slot {
            state: CartPoleState::hanging(),
            steps: 0,
            rng: SrlRng::seed_from_u64(0),
            done: false,
        };
        Ok(CartPoleBatch {
            experiment,
            slots: vec![slot; num_envs],
            pool: pool(threads)?,
        })
    }

    /// Resets every env (env i's generator seeded from mix(seed, i) when `seed` is given);
    /// returns the observations (N × 4) and box indices.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
    ) -> (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<i64>>) {
        let t = cartpole(&self.experiment);
        let out: Vec<Out> = self
            .slots
            .iter_mut()
            .enumerate()
            .map(|(i, s)| {
                if let Some(seed) = seed {
                    s.rng = SrlRng::seed_from_u64(mix(seed, i as u64));
                }
                restart(&t, s)
            })
            .collect();
        let (obs, _, _, _, boxes) = arrays(py, out, 4);
        (obs, boxes)
    }

    /// Steps every env with its action; an env whose episode ended at the previous step is
    /// reset instead (reward 0). Returns (observations, rewards, terminated, truncated, boxes).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'_, i64>,
    ) -> PyResult<Arrays<'py>> {
        let actions = actions_of(&actions, self.slots.len(), 3)?;
        let CartPoleBatch {
            experiment,
            slots,
            pool,
        } = self;
        let out = py.detach(|| {
            let t = cartpole(experiment);
            run_batch(pool.as_ref(), slots, &actions, |s, &a| {
                if s.done {
                    return restart(&t, s);
                }
                let step = t.transition(&s.state, a as usize);
                s.state = step.next;
                s.steps += 1;
                let truncated = !step.terminal && s.steps >= t.max_steps;
                s.done = step.terminal || truncated;
                Out {
                    obs: observe(&step.next),
                    reward: step.reward,
                    terminated: step.terminal,
                    truncated,
                    box_index: step.box_index,
                }
            })
        });
        Ok(arrays(py, out, 4))
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.slots.len()
    }

    #[getter]
    fn n_boxes(&self) -> usize {
        cartpole(&self.experiment).boxes.n_states()
    }
}

/// One grid world as a step function.
#[pyclass(module = "srl._srl")]
struct GridCore {
    experiment: Experiment,
    state: usize,
    steps: u32,
}

/// A grid-world experiment for an environment: no supervisor, so any map will do.
fn grid_experiment(sets: &[String]) -> PyResult<Experiment> {
    let mut sets = sets.to_vec();
    sets.push("agent.supervisor_fraction=0".into());
    experiment("gridworld", &sets)
}

#[pymethods]
impl GridCore {
    #[new]
    fn new(sets: Vec<String>) -> PyResult<Self> {
        let experiment = grid_experiment(&sets)?;
        let start = grid(&experiment).world.start();
        Ok(GridCore {
            experiment,
            state: start,
            steps: 0,
        })
    }

    /// Starts an episode at S (or at `state`); returns the state index.
    #[pyo3(signature = (state=None))]
    fn reset(&mut self, state: Option<usize>) -> PyResult<usize> {
        let t = grid(&self.experiment);
        let s = state.unwrap_or_else(|| t.world.start());
        if s >= t.world.n_states() {
            return Err(PyValueError::new_err(format!(
                "state {s}: the map has {} cells",
                t.world.n_states()
            )));
        }
        self.state = s;
        self.steps = 0;
        Ok(s)
    }

    /// One move (0 up, 1 down, 2 right, 3 left): (state, reward, terminated, truncated).
    fn step(&mut self, action: i64) -> PyResult<(usize, f64, bool, bool)> {
        if !(0..4).contains(&action) {
            return Err(PyValueError::new_err(format!(
                "action {action}: the grid world's actions are 0 (up), 1 (down), 2 (right), 3 (left)"
            )));
        }
        let t = grid(&self.experiment);
        let (next, reward, terminated) = t.world.step(self.state, action as usize);
        self.state = next;
        self.steps += 1;
        Ok((
            next,
            reward,
            terminated,
            !terminated && self.steps >= t.max_steps,
        ))
    }

    #[getter]
    fn n_states(&self) -> usize {
        grid(&self.experiment).world.n_states()
    }

    #[getter]
    fn cols(&self) -> usize {
        grid(&self.experiment).world.map().cols()
    }

    #[getter]
    fn max_steps(&self) -> u32 {
        grid(&self.experiment).max_steps
    }

    #[getter]
    fn optimal_length(&self) -> u32 {
        grid(&self.experiment).world.optimal_length()
    }

    /// The map as ASCII rows (`S`, `G`, `.`, `#`).
    #[getter]
    fn map(&self) -> String {
        grid(&self.experiment).world.map().to_ascii()
    }
}

/// N grid worlds stepped in one call.
#[pyclass(module = "srl._srl")]
struct GridBatch {
    experiment: Experiment,
    slots: Vec<Slot<usize>>,
    pool: Option<rayon::ThreadPool>,
}

#[pymethods]
impl GridBatch {
    #[new]
    #[pyo3(signature = (sets, num_envs, threads=1))]
    fn new(sets: Vec<String>, num_envs: usize, threads: usize) -> PyResult<Self> {
        let experiment = grid_experiment(&sets)?;
        let start = grid(&experiment).world.start();
        let slot = Slot {
            state: start,
            steps: 0,
            rng: SrlRng::seed_from_u64(0),
            done: false,
        };
        Ok(GridBatch {
            experiment,
            slots: vec![slot; num_envs],
            pool: pool(threads)?,
        })
    }

    /// Resets every env to S; returns the states.
    fn reset<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        let start = grid(&self.experiment).world.start();
        for s in &mut self.slots {
            s.state = start;
            s.steps = 0;
            s.done = false;
        }
        PyArray1::from_iter(py, self.slots.iter().map(|s| s.state as i64))
    }

    #[getter]
    fn n_states(&self) -> usize {
        grid(&self.experiment).world.n_states()
    }

    /// Steps every env (NEXT_STEP autoreset, as for the cart-pole): (states, rewards,
    /// terminated, truncated).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'_, i64>,
    ) -> PyResult<(
        Bound<'py, PyArray1<i64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
    )> {
        let actions = actions_of(&actions, self.slots.len(), 4)?;
        let GridBatch {
            experiment,
            slots,
            pool,
        } = self;
        let out = py.detach(|| {
            let t = grid(experiment);
            run_batch(pool.as_ref(), slots, &actions, |s, &a| {
                if s.done {
                    s.state = t.world.start();
                    s.steps = 0;
                    s.done = false;
                    return Out {
                        box_index: s.state,
                        ..Out::default()
                    };
                }
                let (next, reward, terminated) = t.world.step(s.state, a as usize);
                s.state = next;
                s.steps += 1;
                let truncated = !terminated && s.steps >= t.max_steps;
                s.done = terminated || truncated;
                Out {
                    obs: [0.0; 4],
                    reward,
                    terminated,
                    truncated,
                    box_index: next,
                }
            })
        });
        let (_, rewards, terminated, truncated, states) = arrays(py, out, 0);
        Ok((states, rewards, terminated, truncated))
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.slots.len()
    }
}

/// The LQ controller of a cart-pole spec, as a supervisor and as a controller.
#[pyclass(module = "srl._srl")]
struct LqCore {
    experiment: Experiment,
}

#[pymethods]
impl LqCore {
    #[new]
    fn new(sets: Vec<String>) -> PyResult<Self> {
        Ok(LqCore {
            experiment: experiment("cartpole-balance", &sets)?,
        })
    }

    /// The raw command u = −K·s (N), θ wrapped.
    fn command(&self, state: [f64; 4]) -> f64 {
        cartpole(&self.experiment).lq.command(&state_of(state))
    }

    /// The supervisor's advice: the action nearest to u in the balancing region, else None.
    fn advice(&self, state: [f64; 4]) -> Option<usize> {
        cartpole(&self.experiment).lq_advice(&state_of(state))
    }

    /// The gain K.
    #[getter]
    fn k(&self) -> [f64; 4] {
        cartpole(&self.experiment).lq.k
    }
}

/// A waypoint set on a map, as a supervisor.
#[pyclass(module = "srl._srl")]
struct WaypointCore {
    table: Vec<u8>,
}

#[pymethods]
impl WaypointCore {
    #[new]
    fn new(sets: Vec<String>) -> PyResult<Self> {
        let experiment = experiment("gridworld", &sets)?;
        Ok(WaypointCore {
            table: grid(&experiment).advice.to_vec(),
        })
    }

    /// The advised action in `state`, else None.
    fn advice(&self, state: usize) -> Option<usize> {
        self.table
            .get(state)
            .filter(|&&a| a != NO_ADVICE)
            .map(|&a| a as usize)
    }

    /// The advised states and their actions.
    fn advised(&self) -> Vec<(usize, usize)> {
        (0..self.table.len())
            .filter_map(|s| self.advice(s).map(|a| (s, a)))
            .collect()
    }
}

/// Runs the `srl-sweep` command line with `argv` (program name first); returns its exit code.
/// Meant for its own process (`python -m srl`), since it installs signal handlers.
#[pyfunction]
fn main(py: Python<'_>, argv: Vec<String>) -> i32 {
    i32::from(py.detach(|| srl::cli::main_with(argv, &Worlds::default())))
}

/// The steps per second of `n` cart-poles stepped `steps` times in Rust alone, the same loop
/// as `CartPoleBatch.step` without Python: the floor a batched call can approach.
#[pyfunction]
#[pyo3(signature = (task, sets, n, steps))]
fn rust_batch_rate(
    py: Python<'_>,
    task: &str,
    sets: Vec<String>,
    n: usize,
    steps: u32,
) -> PyResult<f64> {
    let experiment = experiment(task, &sets)?;
    Ok(py.detach(|| {
        let t = cartpole(&experiment);
        let mut states = vec![t.training_start(&mut SrlRng::seed_from_u64(0)); n];
        let mut rng = SrlRng::seed_from_u64(1);
        let started = std::time::Instant::now();
        for k in 0..steps {
            for (i, s) in states.iter_mut().enumerate() {
                let a = (i + k as usize) % 3;
                let step = t.transition(s, a);
                *s = if step.terminal {
                    t.training_start(&mut rng)
                } else {
                    step.next
                };
            }
        }
        std::hint::black_box(&states);
        (n as f64 * f64::from(steps)) / started.elapsed().as_secs_f64()
    }))
}

#[pymodule]
fn _srl(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<CartPoleCore>()?;
    m.add_class::<CartPoleBatch>()?;
    m.add_class::<GridCore>()?;
    m.add_class::<GridBatch>()?;
    m.add_class::<LqCore>()?;
    m.add_class::<WaypointCore>()?;
    m.add_function(wrap_pyfunction!(main, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::run_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(rust_batch_rate, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
