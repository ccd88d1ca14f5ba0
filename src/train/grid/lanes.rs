//! Grid-world trainings in lanes: `N` runs step together, their generators, choices, targets
//! and updates computed `N` at a time by the policy and the rule written once over lanes
//! ([`crate::agent::policy`], [`crate::agent::rule`]); only the table lookups are per lane.
//!
//! The same code runs one training alone (`N` = 1: [`GridTraining::run_until`]) and many side
//! by side ([`LANES`] in groups of four, compiled for every instruction set through
//! [`crate::lanes::dispatch`]; on the baseline of x86-64, whose lane type is one wide, one at a
//! time): each run draws only from its own generators and each lane
//! performs the scalar operations in the same order, so every run's episodes, evaluations,
//! outcome and Q-table are the same bits at either width, whatever ran beside it
//! (`tests/grid_lanes.rs`).
//!
//! The lookups are unchecked: the world's tables are checked once, and each lane keeps what it
//! looks up per state (its run's advice, the states it watches) in tables of its own, one entry
//! per state, so that no lookup needs a bounds check or an `Option`. The episode's end (the
//! greedy evaluation with its exact shortcuts, the convergence, the callbacks) is plain code.

use super::{ConvergenceTracker, EvaluationCache, GridEpisode, GridOutcome, GridTraining, Streams};
use crate::agent::Chance;
use crate::agent::policy::{AdviceMode, Fraction, OneLane, choose, greedy_first};
use crate::agent::rule::{NextState, QLearning, Rule, target, update};
use crate::env::gridworld::{GridWorld, N_ACTIONS};
pub use crate::lanes::Isa;
use crate::lanes::rng::Xoshiro;
use crate::lanes::{Code, Kernel, Lanes, Mask, Real, Word, dispatch, dispatch_code};
use crate::seed::{RunSeeds, Stream, xoshiro_state};
use crate::supervisor::NO_ADVICE;

/// A run for the lanes: the caller's id for it, its training and its seeds.
pub type GridLaneRun<'t, 'a, R = QLearning> = (u64, &'t GridTraining<'a, R>, RunSeeds);

/// How many runs step together in a sweep: two groups of four (an AVX2 register of each kind
/// per group), so that the per-lane loads of one group hide the other's latency.
pub const LANES: usize = GROUPS * GROUP_LANES;

/// Groups of four lanes ticked in turn.
const GROUPS: usize = 2;

/// The lanes of a group: the widest lane type's width.
const GROUP_LANES: usize = 4;

/// What the lanes ask for and report while they run.
pub trait GridLaneControl<'t, 'a, R: Rule = QLearning> {
    /// The next run to start, or `None` to start no more. Every run of one call of
    /// [`run_grid_lanes`] must be in the same world (the same
    /// [`GridWorld`]) and follow the same rule; the rest may
    /// differ (cells).
    fn next_run(&mut self) -> Option<GridLaneRun<'t, 'a, R>>;
    /// Whether the runs in flight are to be dropped (asked before every training episode).
    fn abandoned(&self) -> bool;
    /// Run `run` finished `episode` and the evaluation after it.
    fn episode(&mut self, run: u64, episode: &GridEpisode);
    /// Run `run` finished its budget with `outcome` and the Q-table `q` (its rows).
    fn finished(&mut self, run: u64, outcome: GridOutcome, q: &[[f64; N_ACTIONS]]);
}

/// Trains the runs `control` hands out until it hands out no more, [`LANES`] at a time on the
/// fastest instruction set there is. Returns `false` when abandoned (the runs in flight are
/// dropped; finished ones were reported).
pub fn run_grid_lanes<'t, 'a: 't, R: Rule>(control: &mut dyn GridLaneControl<'t, 'a, R>) -> bool {
    run_grid_lanes_on(Isa::best(), control)
}

/// [`run_grid_lanes`] on the instruction set `isa`.
///
/// # Panics
/// If this processor lacks `isa` (see [`Isa::available`]), or the runs are not all in one
/// world with one rule.
pub fn run_grid_lanes_on<'t, 'a: 't, R: Rule>(
    isa: Isa,
    control: &mut dyn GridLaneControl<'t, 'a, R>,
) -> bool {
    // Not through `dispatch_code`: the portable kernels are compiled only where they are asked
    // for (tests, benches).
    dispatch(isa, Run(control))
}

/// [`run_grid_lanes_on`] with the lane code `code` (the portable lanes for tests and benches).
///
/// # Panics
/// As [`run_grid_lanes_on`].
pub fn run_grid_lanes_code<'t, 'a: 't, R: Rule>(
    isa: Isa,
    code: Code,
    control: &mut dyn GridLaneControl<'t, 'a, R>,
) -> bool {
    dispatch_code(isa, code, Run(control))
}

/// The lanes as a kernel, for the dispatch.
struct Run<'c, 't, 'a, R: Rule>(&'c mut dyn GridLaneControl<'t, 'a, R>);

impl<'t, 'a: 't, R: Rule> Kernel for Run<'_, 't, 'a, R> {
    type Output = bool;
    #[inline(always)]
    fn run<L: Lanes>(self) -> bool {
        drive::<L, R>(self.0)
    }
}

/// The runs `control` hands out, [`GROUPS`] groups of lanes as wide as `L` at a time; where
/// `L` is one wide (one run alone, and the baseline instruction set of x86-64,
/// `lanes::dispatch`) one run at a time, which measured faster there than eight side by side
/// and than two one-wide groups in turn (benches/README.md).
#[inline(always)]
pub(super) fn drive<'t, 'a: 't, L: Lanes, R: Rule>(
    control: &mut dyn GridLaneControl<'t, 'a, R>,
) -> bool {
    let Some(first) = control.next_run() else {
        return true;
    };
    let world = first.1.world;
    let rule = first.1.rule;
    let tables = Tables::new(world);
    let used = if L::WIDTH == 1 { 1 } else { GROUPS };
    // An array, sliced to a length fixed for `L`, so that the loops over it unroll.
    let mut all: [Group<'t, 'a, L, R>; GROUPS] =
        std::array::from_fn(|g| Group::new(world, rule, g < used));
    let groups = &mut all[..used];
    let mut pending = Some(first);
    let mut exhausted = false;
    loop {
        // Every idle lane takes the next run.
        for group in groups.iter_mut() {
            for l in 0..L::WIDTH {
                while group.lanes[l].run.is_none() && !exhausted {
                    let Some(run) = pending.take().or_else(|| control.next_run()) else {
                        exhausted = true;
                        break;
                    };
                    assert!(
                        std::ptr::eq(run.1.world, world),
                        "the runs of one set of lanes share their world"
                    );
                    assert!(
                        run.1.rule == rule,
                        "the runs of one set of lanes follow one rule"
                    );
                    if !group.start(l, run, control) {
                        return false;
                    }
                }
            }
        }
        if groups
            .iter()
            .all(|g| g.lanes.iter().all(|l| l.run.is_none()))
        {
            return true;
        }
        let ended = ticks(groups, &tables);
        for (group, &ended) in groups.iter_mut().zip(ended.iter()) {
            if ended != 0 && !group.end(ended, world, control) {
                return false;
            }
        }
    }
}

/// Ticks `groups` in turn until an episode ends somewhere (only then can a lane need a run);
/// returns the lanes whose episode ended, as bits, per group. Meanwhile the lanes' states,
/// and for one lane also its generators, steps and return, are held in locals ([`Held`]),
/// which the compiler may keep in registers: in the groups, which the episode ends reach by
/// reference, each would be stored and loaded again every step, on the path from one step to
/// the next. (Across lanes the vectors stay in the groups: there they measured faster, the
/// registers being taken.)
#[inline(always)]
pub(super) fn ticks<L: Lanes, R: Rule>(
    groups: &mut [Group<'_, '_, L, R>],
    tables: &Tables<'_>,
) -> [u32; GROUPS] {
    let mut held: [Held<L>; GROUPS] = std::array::from_fn(|_| Held::default());
    for (group, held) in groups.iter_mut().zip(held.iter_mut()) {
        group.swap_held(held);
    }
    let mut ended = [0u32; GROUPS];
    loop {
        let mut any = 0;
        for ((group, ended), held) in groups.iter_mut().zip(ended.iter_mut()).zip(held.iter_mut()) {
            *ended = group.tick(tables, held);
            any |= *ended;
        }
        if any != 0 {
            break;
        }
    }
    for (group, held) in groups.iter_mut().zip(held.iter_mut()) {
        group.swap_held(held);
    }
    ended
}

/// What [`ticks`] holds in locals: the lanes' states, and for one lane ([`Held::ALL`]) its
/// generators, steps and return.
#[derive(Debug, Clone, Copy)]
pub(super) struct Held<L: Lanes> {
    states: [usize; GROUP_LANES],
    explore: Xoshiro<L::U>,
    supervise: Xoshiro<L::U>,
    steps: L::U,
    returns: L::F,
}

impl<L: Lanes> Held<L> {
    /// Whether the vectors are held too (one lane), not only the states.
    const ALL: bool = L::WIDTH == 1;
}

impl<L: Lanes> Default for Held<L> {
    #[inline(always)]
    fn default() -> Self {
        Held {
            states: [0; GROUP_LANES],
            explore: Xoshiro::from_states(|_| [0; 4]),
            supervise: Xoshiro::from_states(|_| [0; 4]),
            steps: L::U::splat(0),
            returns: L::F::splat(0.0),
        }
    }
}

/// Where one lane's run stands, beside what the lane vectors hold.
struct Lane<'t, 'a, R> {
    /// The run: its id, training and seeds; `None` while the lane is idle.
    run: Option<GridLaneRun<'t, 'a, R>>,
    /// The training episode in progress (from 1).
    episode: u32,
    /// Its Q-table, one row per state.
    q: Vec<[f64; N_ACTIONS]>,
    /// The current state.
    state: usize,
    /// Advice as taken in this episode, one entry per state ([`NO_ADVICE`] where none is
    /// given: everywhere without a supervisor, with f = 0 or once withdrawn); both tables hold
    /// exactly one entry per state, so that the ticks read them without a bounds check. The
    /// rule decides what the advice at the next state does to the target.
    taken: Vec<u8>,
    /// Whether any advice is taken in this episode, and which table `taken` was copied from
    /// (to copy again only when it changes).
    advised: bool,
    copied: Option<(*const u8, usize)>,
    convergence: ConvergenceTracker,
    total_steps: u64,
    cache: Option<EvaluationCache>,
    /// The states the ticks watch, as a bit set: the last evaluation path while the cache
    /// is clean (an update that changes a greedy action there makes it dirty), else none.
    watch: Vec<u64>,
}

impl<'t, 'a, R: Rule> Lane<'t, 'a, R> {
    fn idle(n_states: usize, start: usize) -> Self {
        Lane {
            run: None,
            episode: 0,
            q: vec![[0.0; N_ACTIONS]; n_states],
            state: start,
            taken: vec![NO_ADVICE; n_states],
            advised: false,
            copied: None,
            convergence: ConvergenceTracker::default(),
            total_steps: 0,
            cache: None,
            watch: vec![0; n_states.div_ceil(64)],
        }
    }

    /// The advice table of `training` in episode `episode`, as [`GridTraining::advised`]
    /// reads it (advice only when f > 0 and while it is given).
    fn set_advice(&mut self, training: &GridTraining<'a, R>, episode: u32) {
        let given = training.supervisor_fraction > 0.0 && training.advising(episode);
        let source = if given { training.advice } else { &[] };
        let key = (source.as_ptr(), source.len());
        if self.copied == Some(key) {
            return;
        }
        // An advice table shorter than the world advises only the states it holds.
        let n = source.len().min(self.taken.len());
        self.taken[..n].copy_from_slice(&source[..n]);
        self.taken[n..].fill(NO_ADVICE);
        self.advised = self.taken.iter().any(|&a| a != NO_ADVICE);
        self.copied = Some(key);
    }

    /// Watches the last evaluation path while the cache is clean, else nothing.
    fn sync_watch(&mut self) {
        match &self.cache {
            Some(cache) if !cache.dirty => self.watch.copy_from_slice(cache.path()),
            _ => self.watch.fill(0),
        }
    }

    /// Ends the episode that just ended after `steps` steps with return `episode_return`: the
    /// evaluation, the convergence, the report. Returns whether the run goes on to another
    /// episode.
    #[inline(never)]
    fn end_episode(
        &mut self,
        steps: u32,
        episode_return: f64,
        control: &mut dyn GridLaneControl<'t, 'a, R>,
    ) -> bool {
        let (id, t, _) = self.run.expect("an active lane");
        self.total_steps += u64::from(steps);
        let advising = t.advising(self.episode);
        let withdrawn;
        let phase = if advising {
            t
        } else {
            withdrawn = t.withdrawn();
            &withdrawn
        };
        let eval_length = match self.cache.as_mut() {
            Some(cache) => phase.evaluate_cached(&self.q, cache, advising),
            None => phase.evaluate_rows(&self.q),
        };
        self.sync_watch();
        self.convergence
            .record(self.episode, eval_length == Some(t.world.optimal_length()));
        control.episode(
            id,
            &GridEpisode {
                episode: self.episode,
                steps,
                episode_return,
                eval_length,
            },
        );
        if self.episode < t.episodes {
            return true;
        }
        control.finished(id, self.convergence.outcome(self.total_steps), &self.q);
        self.run = None;
        false
    }
}

/// `N` lanes (the width of `L`): the generators and parameters as lane vectors, the rest per
/// lane.
pub(super) struct Group<'t, 'a, L: Lanes, R> {
    /// The exploration and supervisor streams.
    explore: Xoshiro<L::U>,
    supervise: Xoshiro<L::U>,
    /// Supervisor fraction f and its coin.
    fraction: Fraction<L>,
    /// The threshold of ε ([`Chance::threshold`]).
    epsilon: L::U,
    alpha: L::F,
    gamma: L::F,
    rule: R,
    /// Steps and return of each lane's episode so far, and its truncation less one (an
    /// idle lane's is 0: it starts over every step).
    steps: L::U,
    returns: L::F,
    last_step: L::U,
    /// One per lane of `L` (the rest, up to [`GROUP_LANES`], unused and empty).
    lanes: [Lane<'t, 'a, R>; GROUP_LANES],
}

/// The world's transition and reward tables, checked once so that the ticks can index them
/// (and the lanes' Q-tables) without a bounds check each: every state a lane ever holds is the
/// start or an entry of `next_state`, all below `n_states`, which is the number of rows of
/// every lane's Q-table.
pub(super) struct Tables<'w> {
    next_state: &'w [u32],
    reward: &'w [f64],
    goal: usize,
}

impl<'w> Tables<'w> {
    pub(super) fn new(world: &'w GridWorld) -> Self {
        let (next_state, reward) = world.tables();
        let n = world.n_states();
        assert!(
            next_state.len() == n * N_ACTIONS
                && reward.len() == n * N_ACTIONS
                && world.start() < n
                && next_state.iter().all(|&s| (s as usize) < n),
            "a grid world's tables hold only its own states"
        );
        Tables {
            next_state,
            reward,
            goal: world.goal(),
        }
    }

    /// The state and reward after action `a` (< 4) in state `s`.
    ///
    /// # Safety
    /// `s` is below the world's number of states.
    #[inline(always)]
    unsafe fn step(&self, s: usize, a: usize) -> (usize, f64) {
        let i = s * N_ACTIONS + (a & 3);
        debug_assert!(i < self.next_state.len());
        // SAFETY: s < n_states and a & 3 < 4, so i < 4 · n_states, both tables' length.
        unsafe {
            (
                *self.next_state.get_unchecked(i) as usize,
                *self.reward.get_unchecked(i),
            )
        }
    }
}

/// Row `s` of a Q-table.
///
/// # Safety
/// `s < q.len()`.
#[inline(always)]
unsafe fn row(q: &[[f64; N_ACTIONS]], s: usize) -> &[f64; N_ACTIONS] {
    debug_assert!(s < q.len());
    // SAFETY: the caller's.
    unsafe { q.get_unchecked(s) }
}

impl<'t, 'a, L: Lanes, R: Rule> Group<'t, 'a, L, R> {
    pub(super) fn new(world: &GridWorld, rule: R, used: bool) -> Self {
        const {
            assert!(
                L::WIDTH <= GROUP_LANES,
                "a group holds one lane per lane of L"
            )
        };
        Group {
            explore: Xoshiro::from_states(|_| [0; 4]),
            supervise: Xoshiro::from_states(|_| [0; 4]),
            fraction: Fraction::new(|_| 0.0),
            epsilon: L::U::splat(0),
            alpha: L::F::splat(0.0),
            gamma: L::F::splat(0.0),
            rule,
            steps: L::U::splat(0),
            returns: L::F::splat(0.0),
            last_step: L::U::splat(0),
            // The lanes past the width of `L` (and those of an unused group) are never
            // touched: they hold no table.
            lanes: std::array::from_fn(|l| {
                let states = if used && l < L::WIDTH {
                    world.n_states()
                } else {
                    0
                };
                Lane::idle(states, world.start())
            }),
        }
    }

    /// Swaps what the ticks change with `held` ([`ticks`]: before the ticks, to hold it, and
    /// after them, to take it back).
    #[inline(always)]
    fn swap_held(&mut self, held: &mut Held<L>) {
        for (lane, state) in self.lanes.iter_mut().zip(held.states.iter_mut()) {
            std::mem::swap(&mut lane.state, state);
        }
        if Held::<L>::ALL {
            std::mem::swap(&mut self.explore, &mut held.explore);
            std::mem::swap(&mut self.supervise, &mut held.supervise);
            std::mem::swap(&mut self.steps, &mut held.steps);
            std::mem::swap(&mut self.returns, &mut held.returns);
        }
    }

    /// Seeds lane `l`'s generators with `explore` and `supervise`.
    #[inline(always)]
    fn seed(&mut self, l: usize, explore: u64, supervise: u64) {
        self.explore.set_lane(l, xoshiro_state(explore));
        self.supervise.set_lane(l, xoshiro_state(supervise));
    }

    /// Starts `run` in lane `l` (idle). Returns `false` when abandoned.
    fn start(
        &mut self,
        l: usize,
        run: GridLaneRun<'t, 'a, R>,
        control: &mut dyn GridLaneControl<'t, 'a, R>,
    ) -> bool {
        let (id, t, _) = run;
        self.prepare(l, run);
        if t.episodes == 0 {
            let lane = &mut self.lanes[l];
            control.finished(id, lane.convergence.outcome(0), &lane.q);
            lane.run = None;
            self.idle(l);
            return true;
        }
        self.begin(l, 1, control)
    }

    /// Puts `run` into lane `l`: a fresh table, its parameters and generators.
    pub(super) fn prepare(&mut self, l: usize, run: GridLaneRun<'t, 'a, R>) {
        let (_, t, seeds) = run;
        let lane = &mut self.lanes[l];
        lane.q.fill([t.agent.q_init; N_ACTIONS]);
        lane.convergence = ConvergenceTracker::default();
        lane.total_steps = 0;
        lane.cache = t
            .evaluation_shortcuts
            .then(|| EvaluationCache::new(t.world.n_states()));
        lane.sync_watch();
        self.last_step = self
            .last_step
            .with_lane(l, u64::from(t.max_steps).wrapping_sub(1));
        self.fraction.set_lane(l, t.supervisor_fraction);
        self.epsilon = self
            .epsilon
            .with_lane(l, Chance::new(t.agent.epsilon).threshold());
        self.alpha = self.alpha.with_lane(l, t.agent.alpha);
        self.gamma = self.gamma.with_lane(l, t.agent.gamma);
        self.seed(
            l,
            seeds.rng_seed(Stream::Exploration),
            seeds.rng_seed(Stream::Supervisor),
        );
        self.lanes[l].run = Some(run);
    }

    /// Lane `l` (its run finished) stepping idle: it starts over every step.
    #[inline(always)]
    fn idle(&mut self, l: usize) {
        self.last_step = self.last_step.with_lane(l, 0);
    }

    /// The steps and return of lane `l`'s episode so far.
    #[inline(always)]
    pub(super) fn so_far(&self, l: usize) -> (u32, f64) {
        (self.steps.lane(l) as u32, self.returns.lane(l))
    }

    /// After a tick whose episodes ended in the lanes of `ended` (bits): each run's episode
    /// end, and the next episode or the lane idle; an idle lane starts over. Returns `false`
    /// when abandoned.
    #[inline(always)]
    fn end(
        &mut self,
        ended: u32,
        world: &GridWorld,
        control: &mut dyn GridLaneControl<'t, 'a, R>,
    ) -> bool {
        for l in 0..L::WIDTH {
            if ended >> l & 1 == 0 {
                continue;
            }
            if self.lanes[l].run.is_none() {
                // An idle lane steps on its own rows; start it over.
                self.lanes[l].state = world.start();
                self.steps = self.steps.with_lane(l, 0);
                continue;
            }
            let (steps, episode_return) = self.so_far(l);
            let lane = &mut self.lanes[l];
            if lane.end_episode(steps, episode_return, control) {
                let episode = lane.episode + 1;
                if !self.begin(l, episode, control) {
                    return false;
                }
            } else {
                self.idle(l);
            }
        }
        true
    }

    /// Begins training episode `episode` in lane `l`. Returns `false` when abandoned.
    #[inline(always)]
    fn begin(
        &mut self,
        l: usize,
        episode: u32,
        control: &mut dyn GridLaneControl<'t, 'a, R>,
    ) -> bool {
        if control.abandoned() {
            return false;
        }
        self.begin_episode(l, episode);
        true
    }

    /// Lane `l` at the start of training episode `episode`: its advice, the start state,
    /// no steps yet, and its generators restarted if they are per episode.
    #[inline(always)]
    pub(super) fn begin_episode(&mut self, l: usize, episode: u32) {
        let (_, t, seeds) = self.lanes[l].run.expect("an active lane");
        let lane = &mut self.lanes[l];
        lane.episode = episode;
        lane.set_advice(t, episode);
        lane.state = t.world.start();
        self.steps = self.steps.with_lane(l, 0);
        self.returns = self.returns.with_lane(l, 0.0);
        if t.streams == Streams::PerEpisode {
            self.seed(
                l,
                seeds.episode_seed(Stream::Exploration, episode),
                seeds.episode_seed(Stream::Supervisor, episode),
            );
        }
    }

    /// The Q-table of lane `l`.
    pub(super) fn q(&self, l: usize) -> &[[f64; N_ACTIONS]] {
        &self.lanes[l].q
    }

    /// One step of every lane: choose, step, target, update, advance (CleanRL's order).
    /// Returns the lanes whose episode ended, as bits.
    #[inline(always)]
    fn tick(&mut self, tables: &Tables<'_>, held: &mut Held<L>) -> u32 {
        let all = Held::<L>::ALL;
        let states = &mut held.states;
        let (explore, supervise) = if all {
            (&mut held.explore, &mut held.supervise)
        } else {
            (&mut self.explore, &mut self.supervise)
        };
        let mut advice = [0u64; GROUP_LANES];
        let mut rows: [&[f64; N_ACTIONS]; GROUP_LANES] = [&[0.0; N_ACTIONS]; GROUP_LANES];
        let mut watched = 0u32;
        // One lane without advice in this episode (a run alone, unsupervised) looks none up.
        let unadvised = L::WIDTH == 1 && !self.lanes[0].advised;
        for (l, lane) in self.lanes[..L::WIDTH].iter().enumerate() {
            let s = states[l];
            // SAFETY: every state is below n_states (`Tables`), the rows of every lane's
            // table and the entries of its advice table and watch set.
            unsafe {
                advice[l] = if unadvised {
                    u64::from(NO_ADVICE)
                } else {
                    u64::from(*lane.taken.get_unchecked(s))
                };
                rows[l] = row(&lane.q, s);
                let word = *lane.watch.get_unchecked(s / 64);
                watched |= ((word >> (s % 64)) as u32 & 1) << l;
            }
        }
        // Override advice: at a waypoint the advised action with probability f; else
        // ε-greedy, ties broken at random.
        let advice = L::U::from_fn(|l| advice[l]);
        let advised = !advice.equal(L::U::splat(u64::from(NO_ADVICE)));
        let q = L::columns(&rows[..L::WIDTH]);
        let choice = choose::<L, N_ACTIONS>(
            &q,
            // Every lane chooses: an idle lane's draws are forgotten when it starts a run.
            L::M::splat(true),
            advised,
            AdviceMode::Override,
            // The next state is looked up by the action.
            OneLane::Branches,
            &self.fraction,
            self.epsilon,
            explore,
            supervise,
        );
        let chosen = choice.taken(advice);
        let mut action = [0u64; GROUP_LANES];
        chosen.store(&mut action[..L::WIDTH]);

        // The transition and the values the target needs, lane by lane.
        let mut reward = [0.0; GROUP_LANES];
        let mut next_rows: [&[f64; N_ACTIONS]; GROUP_LANES] = [&[0.0; N_ACTIONS]; GROUP_LANES];
        let mut advised_value = [0.0; GROUP_LANES];
        let mut advised_next = [false; GROUP_LANES];
        let mut old = [0.0; GROUP_LANES];
        let mut terminal = [false; GROUP_LANES];
        let mut next = [0usize; GROUP_LANES];
        for (l, lane) in self.lanes[..L::WIDTH].iter().enumerate() {
            let (s, a) = (states[l], action[l] as usize & 3);
            // SAFETY: s is a state (below n_states), and so is the state it leads to.
            let (n, r) = unsafe { tables.step(s, a) };
            next[l] = n;
            reward[l] = r;
            terminal[l] = n == tables.goal;
            // SAFETY: as above.
            let (here, there) = unsafe { (row(&lane.q, s), row(&lane.q, n)) };
            next_rows[l] = there;
            // SAFETY: as above.
            let b = if unadvised {
                NO_ADVICE
            } else {
                unsafe { *lane.taken.get_unchecked(n) }
            };
            advised_next[l] = b != NO_ADVICE;
            advised_value[l] = there[usize::from(b) % N_ACTIONS];
            old[l] = here[a];
        }
        let reward = L::F::from_fn(|l| reward[l]);
        let value = self.rule.value::<L, N_ACTIONS>(
            &L::columns(&next_rows[..L::WIDTH]),
            &NextState {
                advised: L::M::from_fn(|l| advised_next[l]),
                advised_value: L::F::from_fn(|l| advised_value[l]),
                fraction: self.fraction.value,
            },
        );
        let terminal = L::M::from_fn(|l| terminal[l]);
        let new = update(
            L::F::from_fn(|l| old[l]),
            self.alpha,
            target(reward, self.gamma, value, terminal),
        );
        // Whether the update changed the greedy action of a state on the last evaluation
        // path (only asked where it matters).
        let mut changed = 0u32;
        if watched != 0 {
            let updated: [L::F; N_ACTIONS] = std::array::from_fn(|a| {
                L::F::select(chosen.equal(L::U::splat(a as u64)), new, q[a])
            });
            let after = greedy_first::<L, N_ACTIONS>(&updated);
            // One lane that followed advice has no greedy action from the policy.
            let before = if L::WIDTH == 1 && choice.follow.any() {
                greedy_first::<L, N_ACTIONS>(&q)
            } else {
                choice.first
            };
            changed = (!before.equal(after)).bits() & watched;
        }
        let (steps, returns) = if all {
            (&mut held.steps, &mut held.returns)
        } else {
            (&mut self.steps, &mut self.returns)
        };
        *steps = steps.add(L::U::splat(1));
        *returns = *returns + reward;
        let ended = terminal | steps.greater(self.last_step);
        let mut new_values = [0.0; GROUP_LANES];
        new.store(&mut new_values[..L::WIDTH]);
        for (l, lane) in self.lanes[..L::WIDTH].iter_mut().enumerate() {
            let s = states[l];
            debug_assert!(s < lane.q.len());
            // SAFETY: s is a state.
            let here = unsafe { lane.q.get_unchecked_mut(s) };
            here[action[l] as usize & 3] = new_values[l];
            if changed >> l & 1 != 0 {
                lane.cache
                    .as_mut()
                    .expect("a watched lane has a cache")
                    .dirty = true;
                lane.watch.fill(0);
            }
            states[l] = next[l];
        }
        ended.bits()
    }
}
