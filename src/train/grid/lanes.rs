//! Several grid-world trainings at once, their steps in vector registers.
//!
//! The scalar step is bound by the number of instructions it issues and by its mispredicted
//! branches (the ε coin, the greedy comparisons), so interleaving scalar runs buys nothing (it
//! measured slower). Here [`GROUPS`] × 4 runs step together: each tick draws every lane's
//! numbers with xoshiro256++ computed four lanes to a 256-bit register (a generator advances
//! only in the lanes that draw, so each run consumes its streams exactly as the scalar run
//! does), finds the greedy action, its ties and the k-th tie without a branch, and computes the
//! targets and updates four at a time; only the table lookups stay scalar, and they are
//! unchecked: the world's tables are checked once, and each lane keeps what it looks up per
//! state (its run's advice, the states it watches) in tables of its own, one entry per state,
//! so that no lookup needs a bounds check or an `Option`. Each operation is
//! the scalar one, in the same order, with selects for branches (the maximum of a row is taken
//! as a tree, which can differ only in the sign of a zero that no result depends on; no fused
//! multiply-add), so every run's episodes, evaluations,
//! outcome and Q-table are bit for bit those of [`GridTraining::run_until`] (tested in
//! `tests/grid_lanes.rs`), whatever ran beside it.
//!
//! The episode's end (the greedy evaluation with its exact shortcuts, the convergence, the
//! callbacks) is the scalar code's. On a processor without AVX2 the runs are trained one after
//! the other by the scalar code itself.

use super::{
    Bootstrap, ConvergenceTracker, EvaluationCache, GridEpisode, GridOutcome, GridTraining, Watch,
};
use crate::env::gridworld::N_ACTIONS;
pub use crate::env::lanes::Isa;
use crate::seed::RunSeeds;
use crate::supervisor::NO_ADVICE;

/// A run for the lanes: the caller's id for it, its training and its seeds.
pub type GridLaneRun<'t, 'a> = (u64, &'t GridTraining<'a>, RunSeeds);

/// Groups of four lanes stepped per tick: two, so that two independent chains of loads hide
/// each other's latency.
pub const GROUPS: usize = 2;

/// What the lanes ask for and report while they run.
pub trait GridLaneControl<'t, 'a> {
    /// The next run to start, or `None` to start no more. Every run of one call of
    /// [`run_grid_lanes`] must be in the same world (the same [`GridWorld`](crate::env::gridworld::GridWorld)); the rest may
    /// differ (cells).
    fn next_run(&mut self) -> Option<GridLaneRun<'t, 'a>>;
    /// Whether the runs in flight are to be dropped (asked before every training episode).
    fn abandoned(&self) -> bool;
    /// Run `run` finished `episode` and the evaluation after it.
    fn episode(&mut self, run: u64, episode: &GridEpisode);
    /// Run `run` finished its budget with `outcome` and the Q-table `q` (its rows).
    fn finished(&mut self, run: u64, outcome: GridOutcome, q: &[[f64; N_ACTIONS]]);
}

/// Trains the runs `control` hands out until it hands out no more, in lanes on the fastest
/// instruction set there is. Returns `false` when abandoned (the runs in flight are dropped;
/// finished ones were reported).
pub fn run_grid_lanes<'t, 'a: 't>(control: &mut dyn GridLaneControl<'t, 'a>) -> bool {
    run_grid_lanes_on(Isa::best(), control)
}

/// [`run_grid_lanes`] on the instruction set `isa`: on [`Isa::Baseline`] the scalar code,
/// one run after the other.
///
/// # Panics
/// If this processor lacks `isa` (see [`Isa::available`]), or the runs are not all in one world.
pub fn run_grid_lanes_on<'t, 'a: 't>(isa: Isa, control: &mut dyn GridLaneControl<'t, 'a>) -> bool {
    assert!(
        Isa::available().contains(&isa),
        "this processor has no {isa:?}"
    );
    match isa {
        Isa::Baseline => run_scalar(control),
        // SAFETY: the processor has AVX2 (asserted above).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { avx2::run(control) },
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("x86-64 only"),
    }
}

/// The runs one after the other, by [`GridTraining::run_until`]'s own loop.
fn run_scalar<'t, 'a: 't>(control: &mut dyn GridLaneControl<'t, 'a>) -> bool {
    struct One<'c, 't, 'a> {
        control: &'c mut dyn GridLaneControl<'t, 'a>,
        run: u64,
    }
    impl Watch for One<'_, '_, '_> {
        fn abandoned(&self) -> bool {
            self.control.abandoned()
        }
        fn episode(&mut self, episode: &GridEpisode) {
            self.control.episode(self.run, episode)
        }
    }
    while let Some((run, training, seeds)) = control.next_run() {
        let mut one = One { control, run };
        let Some((outcome, q)) = training.run_watched(&seeds, &mut one) else {
            return false;
        };
        control.finished(run, outcome, q.rows());
    }
    true
}

/// Where one lane's run stands, beside what the vector registers hold.
struct Lane<'t, 'a> {
    /// The run: its id, training and seeds; `None` while the lane is idle.
    run: Option<GridLaneRun<'t, 'a>>,
    /// The training episode in progress (from 1).
    episode: u32,
    /// Its Q-table, one row per state.
    q: Vec<[f64; N_ACTIONS]>,
    /// The current state.
    state: usize,
    /// Advice as taken in this episode, one entry per state ([`NO_ADVICE`] where none is
    /// given: everywhere without a supervisor, with f = 0 or once withdrawn), and as
    /// bootstrapped ([`NO_ADVICE`] everywhere also under the plain-max rule). Both hold
    /// exactly one entry per state, so that the ticks read them without a bounds check.
    taken: Vec<u8>,
    bootstrapped: Vec<u8>,
    /// Whether any advice is taken in this episode, and which tables `taken` and
    /// `bootstrapped` were copied from (to copy again only when they change).
    advised: bool,
    copied: Option<(*const u8, usize, bool)>,
    convergence: ConvergenceTracker,
    total_steps: u64,
    cache: Option<EvaluationCache>,
    /// The states the ticks watch, as a bit set: the last evaluation path while the cache
    /// is clean (an update that changes a greedy action there makes it dirty), else none.
    watch: Vec<u64>,
}

impl<'t, 'a> Lane<'t, 'a> {
    fn idle(n_states: usize, start: usize) -> Self {
        Lane {
            run: None,
            episode: 0,
            q: vec![[0.0; N_ACTIONS]; n_states],
            state: start,
            taken: vec![NO_ADVICE; n_states],
            bootstrapped: vec![NO_ADVICE; n_states],
            advised: false,
            copied: None,
            convergence: ConvergenceTracker::default(),
            total_steps: 0,
            cache: None,
            watch: vec![0; n_states.div_ceil(64)],
        }
    }

    /// The advice tables of `training` in episode `episode`, as [`GridTraining::advised`]
    /// reads them (advice only when f > 0 and while it is given).
    fn set_advice(&mut self, training: &GridTraining<'a>, episode: u32) {
        let given = training.supervisor_fraction > 0.0 && training.advising(episode);
        let source = if given { training.advice } else { &[] };
        let consistent = given && training.bootstrap == Bootstrap::AdviceConsistent;
        let key = (source.as_ptr(), source.len(), consistent);
        if self.copied == Some(key) {
            return;
        }
        // An advice table shorter than the world advises only the states it holds.
        let fill = |table: &mut Vec<u8>, from: &[u8]| {
            let n = from.len().min(table.len());
            table[..n].copy_from_slice(&from[..n]);
            table[n..].fill(NO_ADVICE);
        };
        fill(&mut self.taken, source);
        fill(
            &mut self.bootstrapped,
            if consistent { source } else { &[] },
        );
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
    fn end_episode(
        &mut self,
        steps: u32,
        episode_return: f64,
        control: &mut dyn GridLaneControl<'t, 'a>,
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

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{GROUPS, GridLaneControl, Lane};
    use crate::agent::Chance;
    use crate::env::gridworld::{GridWorld, N_ACTIONS};
    use crate::seed::{Stream, xoshiro_state};
    use crate::supervisor::NO_ADVICE;
    use crate::train::grid::{ConvergenceTracker, EvaluationCache, Streams};

    /// Four lanes: the generators and parameters as vectors, the rest per lane.
    struct Group<'t, 'a> {
        /// xoshiro256++ state words of the exploration and supervisor streams.
        explore: [__m256i; 4],
        supervise: [__m256i; 4],
        /// Supervisor fraction f, and masks of the lanes with f ≥ 1 and with 0 < f < 1.
        f: __m256d,
        f_whole: __m256i,
        f_part: __m256i,
        /// Whether any lane's advice is taken with 0 < f < 1 (the supervisor coin is drawn).
        any_part: bool,
        /// The thresholds of the supervisor coin and of ε ([`Chance::threshold`]).
        coin: __m256i,
        epsilon: __m256i,
        alpha: __m256d,
        gamma: __m256d,
        /// Steps and return of each lane's episode so far, and its truncation less one (an
        /// idle lane's is 0: it starts over every step).
        steps: __m256i,
        returns: __m256d,
        last_step: __m256i,
        lanes: [Lane<'t, 'a>; 4],
    }

    /// Every lane of `mask` (all bits of a 64-bit element) gets `b`, the others keep `a`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn select(a: __m256i, b: __m256i, mask: __m256i) -> __m256i {
        _mm256_blendv_epi8(a, b, mask)
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn rotl<const L: i32, const R: i32>(x: __m256i) -> __m256i {
        _mm256_or_si256(_mm256_slli_epi64::<L>(x), _mm256_srli_epi64::<R>(x))
    }

    /// One xoshiro256++ output per lane; the state advances only in the lanes of `draw` (the
    /// outputs of the others are to be ignored).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn next_if(state: &mut [__m256i; 4], draw: __m256i) -> __m256i {
        let [s0, s1, s2, s3] = *state;
        let out = _mm256_add_epi64(rotl::<23, 41>(_mm256_add_epi64(s0, s3)), s0);
        let t = _mm256_slli_epi64::<17>(s1);
        let n2 = _mm256_xor_si256(s2, s0);
        let n3 = _mm256_xor_si256(s3, s1);
        let n1 = _mm256_xor_si256(s1, n2);
        let n0 = _mm256_xor_si256(s0, n3);
        let n2 = _mm256_xor_si256(n2, t);
        let n3 = rotl::<45, 19>(n3);
        *state = [
            select(s0, n0, draw),
            select(s1, n1, draw),
            select(s2, n2, draw),
            select(s3, n3, draw),
        ];
        out
    }

    /// rand's `random_range(0..range)` on `u32` in the lanes of `draw`, from their draw `x`:
    /// the high word of (x >> 32) · range, plus a carry from a second draw (from `state`) when
    /// the low word falls in the biased zone (Canon's method; about 3 in 2³² draws for a
    /// range of 3, never for 2 or 4).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn below(x: __m256i, range: __m256i, draw: __m256i, state: &mut [__m256i; 4]) -> __m256i {
        let product = _mm256_mul_epu32(_mm256_srli_epi64::<32>(x), range);
        let high = _mm256_srli_epi64::<32>(product);
        let low = _mm256_and_si256(product, _mm256_set1_epi64x(u32::MAX as i64));
        let zone = _mm256_sub_epi64(_mm256_set1_epi64x(1 << 32), range);
        let biased = _mm256_and_si256(draw, _mm256_cmpgt_epi64(low, zone));
        if lane_bits(biased) == 0 {
            return high;
        }
        let again = next_if(state, biased);
        let extra =
            _mm256_srli_epi64::<32>(_mm256_mul_epu32(_mm256_srli_epi64::<32>(again), range));
        let carry = _mm256_cmpgt_epi64(
            _mm256_add_epi64(low, extra),
            _mm256_set1_epi64x(u32::MAX as i64),
        );
        _mm256_sub_epi64(high, _mm256_and_si256(biased, carry))
    }

    /// The four rows as four columns: `c[a]` holds Q(s, a) of every lane.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn transpose(r: [__m256d; 4]) -> [__m256d; 4] {
        let t0 = _mm256_unpacklo_pd(r[0], r[1]);
        let t1 = _mm256_unpackhi_pd(r[0], r[1]);
        let t2 = _mm256_unpacklo_pd(r[2], r[3]);
        let t3 = _mm256_unpackhi_pd(r[2], r[3]);
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    }

    /// max Q(s, ·) per lane, as a tree (two levels instead of the scalar fold's three: it is on
    /// the tick's critical path, 9.9 → 9.3 ns). It equals the scalar
    /// [`QTable::max`](crate::agent::QTable::max) but possibly in the sign of a zero (a row holding
    /// both −0 and +0), which no result can tell: the maximum is only compared for equality
    /// (−0 == +0) or enters a target r + γ·V, and r + γ·(±0) is r for every reward (none is −0),
    /// as f·Q + (1 − f)·(±0) is f·Q + 0 up to the same sign.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn row_max(c: &[__m256d; 4]) -> __m256d {
        _mm256_max_pd(_mm256_max_pd(c[1], c[0]), _mm256_max_pd(c[3], c[2]))
    }

    /// Per lane, whether each action's value equals `best` (all bits set where it does).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn equal(c: &[__m256d; 4], best: __m256d) -> [__m256i; 4] {
        c.map(|v| _mm256_castpd_si256(_mm256_cmp_pd::<_CMP_EQ_OQ>(v, best)))
    }

    /// The first action whose value equals the row's maximum: the greedy action with ties
    /// broken by lowest index ([`greedy_first`](crate::agent::greedy_first)).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn first_of(e: &[__m256i; 4]) -> __m256i {
        let mut pick = _mm256_set1_epi64x(3);
        for a in (0..3).rev() {
            pick = select(pick, _mm256_set1_epi64x(a as i64), e[a]);
        }
        pick
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn lane_bits(mask: __m256i) -> u32 {
        _mm256_movemask_pd(_mm256_castsi256_pd(mask)) as u32
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn to_array_i(v: __m256i) -> [i64; 4] {
        let mut out = [0i64; 4];
        // SAFETY: `out` has room for the four 64-bit lanes.
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), v) };
        out
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn to_array_d(v: __m256d) -> [f64; 4] {
        let mut out = [0.0; 4];
        // SAFETY: `out` has room for the four lanes.
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
        out
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn load_row(row: &[f64; 4]) -> __m256d {
        // SAFETY: a row is four readable f64.
        unsafe { _mm256_loadu_pd(row.as_ptr()) }
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn from_i(v: [i64; 4]) -> __m256i {
        _mm256_set_epi64x(v[3], v[2], v[1], v[0])
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn from_d(v: [f64; 4]) -> __m256d {
        _mm256_set_pd(v[3], v[2], v[1], v[0])
    }

    /// Lane `l` of `v` set to `x`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn set_lane_i(v: __m256i, l: usize, x: i64) -> __m256i {
        let mut a = to_array_i(v);
        a[l] = x;
        from_i(a)
    }

    #[target_feature(enable = "avx2")]
    #[inline]
    fn set_lane_d(v: __m256d, l: usize, x: f64) -> __m256d {
        let mut a = to_array_d(v);
        a[l] = x;
        from_d(a)
    }

    /// The world's transition and reward tables, checked once so that the ticks can index them
    /// (and the lanes' Q-tables) without a bounds check each: every state a lane ever holds is
    /// the start or an entry of `next_state`, all below `n_states`, which is the number of rows
    /// of every lane's Q-table.
    struct Tables<'w> {
        next_state: &'w [u32],
        reward: &'w [f64],
        goal: usize,
    }

    impl<'w> Tables<'w> {
        fn new(world: &'w GridWorld) -> Self {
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
    unsafe fn row(q: &[[f64; 4]], s: usize) -> &[f64; 4] {
        debug_assert!(s < q.len());
        // SAFETY: the caller's.
        unsafe { q.get_unchecked(s) }
    }

    /// [`row`], to write.
    ///
    /// # Safety
    /// `s < q.len()`.
    #[inline(always)]
    unsafe fn row_mut(q: &mut [[f64; 4]], s: usize) -> &mut [f64; 4] {
        debug_assert!(s < q.len());
        // SAFETY: the caller's.
        unsafe { q.get_unchecked_mut(s) }
    }

    /// All bits set in lane `l` only.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn lane_mask(l: usize) -> __m256i {
        let lanes = _mm256_set_epi64x(3, 2, 1, 0);
        _mm256_cmpeq_epi64(lanes, _mm256_set1_epi64x(l as i64))
    }

    /// An all-bits mask from a flag.
    fn mask(b: bool) -> i64 {
        -i64::from(b)
    }

    impl<'t, 'a> Group<'t, 'a> {
        #[target_feature(enable = "avx2")]
        fn new(world: &GridWorld) -> Self {
            let zero = _mm256_setzero_si256();
            Group {
                explore: [zero; 4],
                supervise: [zero; 4],
                f: _mm256_setzero_pd(),
                f_whole: zero,
                f_part: zero,
                any_part: false,
                coin: zero,
                epsilon: zero,
                alpha: _mm256_setzero_pd(),
                gamma: _mm256_setzero_pd(),
                steps: zero,
                returns: _mm256_setzero_pd(),
                last_step: zero,
                lanes: std::array::from_fn(|_| Lane::idle(world.n_states(), world.start())),
            }
        }

        /// Seeds lane `l`'s generators with the state words of `explore` and `supervise`.
        #[target_feature(enable = "avx2")]
        fn seed(&mut self, l: usize, explore: u64, supervise: u64) {
            let (e, s) = (xoshiro_state(explore), xoshiro_state(supervise));
            for w in 0..4 {
                self.explore[w] = set_lane_i(self.explore[w], l, e[w] as i64);
                self.supervise[w] = set_lane_i(self.supervise[w], l, s[w] as i64);
            }
        }

        /// Recomputes whether any lane draws the supervisor coin.
        #[target_feature(enable = "avx2")]
        fn refresh_part(&mut self) {
            let part = lane_bits(self.f_part);
            self.any_part = (0..4).any(|l| part >> l & 1 != 0 && self.lanes[l].advised);
        }

        /// Starts `run` in lane `l` (idle). Returns `false` when abandoned.
        #[target_feature(enable = "avx2")]
        fn start(
            &mut self,
            l: usize,
            run: super::GridLaneRun<'t, 'a>,
            control: &mut dyn GridLaneControl<'t, 'a>,
        ) -> bool {
            let (id, t, seeds) = run;
            let lane = &mut self.lanes[l];
            lane.q.fill([t.agent.q_init; 4]);
            lane.convergence = ConvergenceTracker::default();
            lane.total_steps = 0;
            lane.cache = t
                .evaluation_shortcuts
                .then(|| EvaluationCache::new(t.world.n_states()));
            lane.sync_watch();
            self.last_step = set_lane_i(self.last_step, l, i64::from(t.max_steps) - 1);
            let f = t.supervisor_fraction;
            self.f = set_lane_d(self.f, l, f);
            self.f_whole = set_lane_i(self.f_whole, l, mask(f >= 1.0));
            self.f_part = set_lane_i(self.f_part, l, mask(f > 0.0 && f < 1.0));
            self.coin = set_lane_i(self.coin, l, Chance::new(f).threshold() as i64);
            let epsilon = Chance::new(t.agent.epsilon).threshold();
            self.epsilon = set_lane_i(self.epsilon, l, epsilon as i64);
            self.alpha = set_lane_d(self.alpha, l, t.agent.alpha);
            self.gamma = set_lane_d(self.gamma, l, t.agent.gamma);
            self.seed(
                l,
                seeds.rng_seed(Stream::Exploration),
                seeds.rng_seed(Stream::Supervisor),
            );
            self.lanes[l].run = Some((id, t, seeds));
            if t.episodes == 0 {
                let lane = &mut self.lanes[l];
                control.finished(id, lane.convergence.outcome(0), &lane.q);
                lane.run = None;
                self.idle(l);
                return true;
            }
            self.begin(l, 1, control)
        }

        /// Lane `l` (its run finished) stepping idle: it starts over every step.
        #[target_feature(enable = "avx2")]
        fn idle(&mut self, l: usize) {
            self.last_step = set_lane_i(self.last_step, l, 0);
            self.refresh_part();
        }

        /// The steps and return of lane `l`'s episode so far.
        #[target_feature(enable = "avx2")]
        fn so_far(&self, l: usize) -> (u32, f64) {
            (
                to_array_i(self.steps)[l] as u32,
                to_array_d(self.returns)[l],
            )
        }

        /// Begins training episode `episode` in lane `l`. Returns `false` when abandoned.
        #[target_feature(enable = "avx2")]
        fn begin(
            &mut self,
            l: usize,
            episode: u32,
            control: &mut dyn GridLaneControl<'t, 'a>,
        ) -> bool {
            if control.abandoned() {
                return false;
            }
            let (_, t, seeds) = self.lanes[l].run.expect("an active lane");
            let lane = &mut self.lanes[l];
            let advised_before = lane.advised;
            lane.episode = episode;
            lane.set_advice(t, episode);
            lane.state = t.world.start();
            let advised_now = lane.advised;
            // Zero lane l's steps and return.
            let others = _mm256_xor_si256(lane_mask(l), _mm256_set1_epi64x(-1));
            self.steps = _mm256_and_si256(self.steps, others);
            self.returns = _mm256_and_pd(self.returns, _mm256_castsi256_pd(others));
            if t.streams == Streams::PerEpisode {
                self.seed(
                    l,
                    seeds.episode_seed(Stream::Exploration, episode),
                    seeds.episode_seed(Stream::Supervisor, episode),
                );
            }
            if episode == 1 || advised_before != advised_now {
                self.refresh_part();
            }
            true
        }

        /// One step of every lane ([`GridLearner::episode_of`](crate::train::grid::GridLearner)'s
        /// loop body, lane by lane); returns the lanes whose episode ended, as bits.
        #[target_feature(enable = "avx2")]
        #[inline]
        fn tick(&mut self, tables: &Tables<'_>) -> u32 {
            let ones = _mm256_set1_epi64x(-1);
            let mut advice = [0i64; 4];
            let mut rows = [_mm256_setzero_pd(); 4];
            let mut watched = 0u32;
            for (l, lane) in self.lanes.iter().enumerate() {
                let s = lane.state;
                // SAFETY: every state is below n_states (`Tables`), the rows of every lane's
                // table and the entries of its advice tables and watch set.
                unsafe {
                    advice[l] = i64::from(*lane.taken.get_unchecked(s));
                    rows[l] = load_row(row(&lane.q, s));
                    let word = *lane.watch.get_unchecked(s / 64);
                    watched |= ((word >> (s % 64)) as u32 & 1) << l;
                }
            }
            // Override advice: at a waypoint the advised action with probability f.
            let advice = from_i(advice);
            let advised = _mm256_andnot_si256(
                _mm256_cmpeq_epi64(advice, _mm256_set1_epi64x(i64::from(NO_ADVICE))),
                ones,
            );
            let follow = if self.any_part {
                let coin = next_if(&mut self.supervise, _mm256_and_si256(advised, self.f_part));
                let heads = _mm256_cmpgt_epi64(self.coin, _mm256_srli_epi64::<11>(coin));
                _mm256_and_si256(advised, _mm256_or_si256(self.f_whole, heads))
            } else {
                // No lane has 0 < f < 1, and advice is taken only where f > 0: f ≥ 1.
                advised
            };
            // ε-greedy: the ε draw, then a second draw for the random action or a tie.
            let greedy_lanes = _mm256_andnot_si256(follow, ones);
            let x1 = next_if(&mut self.explore, greedy_lanes);
            let explore = _mm256_and_si256(
                greedy_lanes,
                _mm256_cmpgt_epi64(self.epsilon, _mm256_srli_epi64::<11>(x1)),
            );
            let c = transpose(rows);
            let e = equal(&c, row_max(&c));
            let ties = _mm256_sub_epi64(
                _mm256_setzero_si256(),
                _mm256_add_epi64(_mm256_add_epi64(e[0], e[1]), _mm256_add_epi64(e[2], e[3])),
            );
            let tied = _mm256_cmpgt_epi64(ties, _mm256_set1_epi64x(1));
            let second = _mm256_and_si256(greedy_lanes, _mm256_or_si256(explore, tied));
            let range = select(ties, _mm256_set1_epi64x(N_ACTIONS as i64), explore);
            // rand's `random_range(0..range)` on u32: the high word of (x >> 32) · range, with
            // a second draw when the low word falls in the biased zone.
            let x2 = next_if(&mut self.explore, second);
            let high = below(x2, range, second, &mut self.explore);
            // The k-th tied action in index order (k = 0 without a tie).
            let k = _mm256_and_si256(_mm256_andnot_si256(explore, second), high);
            let mut before = _mm256_setzero_si256();
            let mut greedy = _mm256_setzero_si256();
            for (a, &tie) in e.iter().enumerate() {
                let hit = _mm256_and_si256(tie, _mm256_cmpeq_epi64(before, k));
                greedy = select(greedy, _mm256_set1_epi64x(a as i64), hit);
                before = _mm256_sub_epi64(before, tie);
            }
            let action = select(select(greedy, high, explore), advice, follow);
            let action = to_array_i(action);

            // The transition and the values the target needs, lane by lane.
            let mut r = [0.0; 4];
            let mut next_rows = [_mm256_setzero_pd(); 4];
            let mut advised_value = [0.0; 4];
            let mut bootstrap = [0i64; 4];
            let mut old = [0.0; 4];
            let mut terminal = [0i64; 4];
            let mut next = [0usize; 4];
            for (l, lane) in self.lanes.iter().enumerate() {
                let (s, a) = (lane.state, action[l] as usize & 3);
                // SAFETY: s is a state (below n_states), and so is the state it leads to.
                let (n, reward) = unsafe { tables.step(s, a) };
                next[l] = n;
                r[l] = reward;
                terminal[l] = mask(n == tables.goal);
                // SAFETY: as above.
                let (here, there) = unsafe { (row(&lane.q, s), row(&lane.q, n)) };
                next_rows[l] = load_row(there);
                // SAFETY: as above.
                let b = unsafe { *lane.bootstrapped.get_unchecked(n) };
                bootstrap[l] = mask(b != NO_ADVICE);
                advised_value[l] = there[usize::from(b) % 4];
                old[l] = here[a];
            }
            let (r, old, terminal) = (from_d(r), from_d(old), from_i(terminal));
            let m = row_max(&transpose(next_rows));
            // Advice-consistent bootstrap: V(s′) = f·Q(s′, advice) + (1 − f)·max Q(s′).
            let consistent = _mm256_add_pd(
                _mm256_mul_pd(self.f, from_d(advised_value)),
                _mm256_mul_pd(_mm256_sub_pd(_mm256_set1_pd(1.0), self.f), m),
            );
            let value = _mm256_blendv_pd(m, consistent, _mm256_castsi256_pd(from_i(bootstrap)));
            let target = _mm256_blendv_pd(
                _mm256_add_pd(r, _mm256_mul_pd(self.gamma, value)),
                r,
                _mm256_castsi256_pd(terminal),
            );
            let new = _mm256_add_pd(old, _mm256_mul_pd(self.alpha, _mm256_sub_pd(target, old)));
            // Whether the update changed the greedy action of a state on the last evaluation
            // path (only asked where it matters).
            let mut changed = 0u32;
            if watched != 0 {
                let chosen = from_i(action);
                let updated: [__m256d; 4] = std::array::from_fn(|a| {
                    let here = _mm256_cmpeq_epi64(chosen, _mm256_set1_epi64x(a as i64));
                    _mm256_blendv_pd(c[a], new, _mm256_castsi256_pd(here))
                });
                let after = first_of(&equal(&updated, row_max(&updated)));
                let differs = _mm256_andnot_si256(_mm256_cmpeq_epi64(first_of(&e), after), ones);
                changed = lane_bits(differs) & watched;
            }
            let new = to_array_d(new);
            self.steps = _mm256_add_epi64(self.steps, _mm256_set1_epi64x(1));
            self.returns = _mm256_add_pd(self.returns, r);
            let ended = _mm256_or_si256(terminal, _mm256_cmpgt_epi64(self.steps, self.last_step));
            for (l, lane) in self.lanes.iter_mut().enumerate() {
                let s = lane.state;
                // SAFETY: s is a state.
                let row = unsafe { row_mut(&mut lane.q, s) };
                row[action[l] as usize & 3] = new[l];
                if changed >> l & 1 != 0 {
                    lane.cache
                        .as_mut()
                        .expect("a watched lane has a cache")
                        .dirty = true;
                    lane.watch.fill(0);
                }
                lane.state = next[l];
            }
            lane_bits(ended)
        }
    }

    /// [`below`] in every lane from draw `x` with the generator at `state`: lane 0's value and
    /// the generator's next output after it (for the tests).
    #[cfg(test)]
    #[target_feature(enable = "avx2")]
    pub(super) fn below_on_lanes(x: u64, range: u32, state: [u64; 4]) -> (u32, u64) {
        let mut lanes = state.map(|w| _mm256_set1_epi64x(w as i64));
        let all = _mm256_set1_epi64x(-1);
        let v = below(
            _mm256_set1_epi64x(x as i64),
            _mm256_set1_epi64x(i64::from(range)),
            all,
            &mut lanes,
        );
        let next = next_if(&mut lanes, all);
        (to_array_i(v)[0] as u32, to_array_i(next)[0] as u64)
    }

    /// [`super::run_grid_lanes`] on AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) fn run<'t, 'a: 't>(control: &mut dyn GridLaneControl<'t, 'a>) -> bool {
        let Some(first) = control.next_run() else {
            return true;
        };
        let world = first.1.world;
        let tables = Tables::new(world);
        let mut groups: [Group<'t, 'a>; GROUPS] = std::array::from_fn(|_| Group::new(world));
        let mut pending = Some(first);
        let mut exhausted = false;
        loop {
            // Every idle lane takes the next run.
            for group in groups.iter_mut() {
                for l in 0..4 {
                    while group.lanes[l].run.is_none() && !exhausted {
                        let Some(run) = pending.take().or_else(|| control.next_run()) else {
                            exhausted = true;
                            break;
                        };
                        assert!(
                            std::ptr::eq(run.1.world, world),
                            "the runs of one set of lanes share their world"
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
            for group in groups.iter_mut() {
                let ended = group.tick(&tables);
                if ended == 0 {
                    continue;
                }
                for l in 0..4 {
                    if ended >> l & 1 == 0 {
                        continue;
                    }
                    if group.lanes[l].run.is_none() {
                        // An idle lane steps on its own rows; start it over.
                        group.lanes[l].state = world.start();
                        group.steps = set_lane_i(group.steps, l, 0);
                        continue;
                    }
                    let (steps, episode_return) = group.so_far(l);
                    let lane = &mut group.lanes[l];
                    if lane.end_episode(steps, episode_return, control) {
                        let episode = lane.episode + 1;
                        if !group.begin(l, episode, control) {
                            return false;
                        }
                    } else {
                        group.idle(l);
                    }
                }
            }
        }
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use std::convert::Infallible;

    use rand::{RngExt, SeedableRng, TryRng};

    use super::avx2::below_on_lanes;
    use crate::seed::{SrlRng, xoshiro_state};

    /// A generator whose first output is `first`, then those of `rest`.
    struct Then {
        first: Option<u64>,
        rest: SrlRng,
    }

    impl TryRng for Then {
        type Error = Infallible;
        fn try_next_u32(&mut self) -> Result<u32, Infallible> {
            Ok((self.try_next_u64()? >> 32) as u32)
        }
        fn try_next_u64(&mut self) -> Result<u64, Infallible> {
            Ok(self
                .first
                .take()
                .unwrap_or_else(|| rand::Rng::next_u64(&mut self.rest)))
        }
        fn try_fill_bytes(&mut self, _: &mut [u8]) -> Result<(), Infallible> {
            unreachable!("not drawn")
        }
    }

    #[test]
    fn a_range_draw_in_lanes_is_rands_biased_zone_included() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // High words whose product with 3 falls in the biased zone (the first two: low words
        // 2³² − 1 and 2³² − 2, above 2³² − 3), one at its edge (2³² − 3, not in it), and others.
        let highs = [0x5555_5555u64, 0xAAAA_AAAA, 0xFFFF_FFFF, 7, 0x5555_5554];
        let mut biased = 0;
        for (k, &h) in highs.iter().enumerate() {
            for range in [2u32, 3, 4] {
                for seed in 0..40u64 {
                    let x = h << 32 | (seed * 977 + k as u64);
                    let mut reference = Then {
                        first: Some(x),
                        rest: SrlRng::seed_from_u64(seed),
                    };
                    let expected = reference.random_range(0..range);
                    let after = rand::Rng::next_u64(&mut reference);
                    // SAFETY: the processor has AVX2 (checked above).
                    let (got, next) = unsafe { below_on_lanes(x, range, xoshiro_state(seed)) };
                    assert_eq!(got, expected, "x {x:#x}, range {range}");
                    assert_eq!(next, after, "x {x:#x}, range {range}: the same draws");
                    // rand drew a second number exactly in the biased zone.
                    let untouched = rand::Rng::next_u64(&mut SrlRng::seed_from_u64(seed));
                    biased += u32::from(after != untouched);
                }
            }
        }
        assert_eq!(
            biased,
            2 * 40,
            "the biased zone was exercised, for range 3 only"
        );
    }
}
