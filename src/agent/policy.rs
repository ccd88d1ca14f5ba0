//! The behaviour policy, written once over lanes (docs/method.md §2): advice, then ε-greedy with
//! ties broken uniformly at random; and the greedy policy of evaluations, ties broken by lowest
//! index.
//!
//! Every function takes the action values of one state per lane as *columns* — `q[a]` holds
//! Q(s, a) of every lane — and draws from the lanes' own generators, each advancing only where
//! its lane draws, so every run consumes its streams exactly as a run alone does.

use crate::lanes::rng::{Xoshiro, below, passes};
use crate::lanes::{Lanes, Mask, Real, Word};

/// How advice enters the choice (docs/method.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AdviceMode {
    /// In an advised state the advised action is taken with probability f, before the ε test
    /// (waypoints).
    Override,
    /// On an exploration step in an advised state the advised action is taken with probability
    /// f, instead of a uniformly random one (the LQ supervisor).
    Explore,
}

/// The supervisor-fraction coin in every lane: f ≥ 1 follows without a draw, 0 < f < 1 draws
/// from the supervisor stream, f = 0 never follows.
#[derive(Debug, Clone, Copy)]
pub struct Fraction<L: Lanes> {
    /// f per lane.
    pub value: L::F,
    /// Lanes with f ≥ 1.
    pub whole: L::M,
    /// Lanes with 0 < f < 1.
    pub part: L::M,
    /// The coin's threshold ([`Chance::threshold`](super::Chance::threshold)) per lane.
    pub coin: L::U,
}

impl<L: Lanes> Fraction<L> {
    /// The coin of fraction `f(lane)` in every lane.
    #[inline(always)]
    pub fn new(mut f: impl FnMut(usize) -> f64) -> Self {
        let values: Vec<f64> = (0..L::WIDTH).map(&mut f).collect();
        Fraction {
            value: L::F::from_fn(|l| values[l]),
            whole: L::M::from_fn(|l| values[l] >= 1.0),
            part: L::M::from_fn(|l| values[l] > 0.0 && values[l] < 1.0),
            coin: L::U::from_fn(|l| super::Chance::new(values[l]).threshold()),
        }
    }

    /// Lane `l` set to fraction `f`.
    #[inline(always)]
    pub fn set_lane(&mut self, l: usize, f: f64) {
        self.value = self.value.with_lane(l, f);
        self.whole = self.whole.with_lane(l, f >= 1.0);
        self.part = self.part.with_lane(l, f > 0.0 && f < 1.0);
        self.coin = self.coin.with_lane(l, super::Chance::new(f).threshold());
    }

    /// Whether the advice reaches the agent in the lanes of `offered`, drawing the coin from
    /// `supervise` where 0 < f < 1 (and only there).
    #[inline(always)]
    pub fn follows(&self, offered: L::M, supervise: &mut Xoshiro<L::U>) -> L::M {
        let draw = offered & self.part;
        let mut follow = offered & self.whole;
        // Drawing nowhere leaves the generators as they are, so the draw may be skipped: at
        // width 1 where nothing is drawn, across lanes where no lane has 0 < f < 1 (a test
        // that changes only with the runs, where one on `draw` would mispredict).
        let skip = if L::WIDTH == 1 { draw } else { self.part };
        if skip.any() {
            let x = supervise.next_if(draw);
            follow = follow | (draw & passes(x, self.coin));
        }
        follow
    }
}

/// How one lane (width 1) finds its greedy action; across lanes every lane selects.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OneLane {
    /// By selects, as the lanes do: faster where the next state does not wait for the
    /// action's value (the cart-pole, whose next state comes from the physics).
    Selects,
    /// By branches, the running comparison: faster where the next state is looked up by the
    /// action (the grid world), since a predicted branch lets the processor run ahead to it.
    Branches,
}

/// What the behaviour policy chose in every lane.
#[derive(Debug, Clone, Copy)]
pub struct Choice<L: Lanes> {
    /// The action where the advice is not followed.
    pub action: L::U,
    /// Lanes where the advised action is to be taken instead (the caller knows it).
    pub follow: L::M,
    /// The greedy action with ties broken by lowest index (what an evaluation would take);
    /// with [`OneLane::Branches`] at width 1 where the advice is followed, none (the number
    /// of actions): the comparison is skipped then ([`greedy_first`] gives it).
    pub first: L::U,
}

impl<L: Lanes> Choice<L> {
    /// The action taken: `advice` where it is followed.
    #[inline(always)]
    pub fn taken(self, advice: L::U) -> L::U {
        L::U::select(self.follow, advice, self.action)
    }
}

/// max Q(s, ·) in every lane: a tree for four actions (two levels on the critical path
/// instead of three), a chain otherwise. The maximum may differ from a running comparison in
/// the sign of a zero (a row holding both −0 and +0), which no result can tell: it is only
/// compared for equality (−0 == +0) or enters a target r + γ·V, and r + γ·(±0) is r for every
/// reward (none is −0), as f·Q + (1 − f)·(±0) is f·Q + 0 up to the same sign.
#[inline(always)]
pub fn row_max<F: Real, const A: usize>(q: &[F; A]) -> F {
    if A == 4 {
        q[1].max(q[0]).max(q[3].max(q[2]))
    } else {
        q[1..].iter().fold(q[0], |m, &v| v.max(m))
    }
}

/// Per action, the lanes where its value equals the row's maximum.
#[inline(always)]
fn maxima<F: Real, const A: usize>(q: &[F; A]) -> [F::Mask; A] {
    let best = row_max(q);
    q.map(|v| v.equal(best))
}

/// The first action whose value is a maximum: the greedy action with ties broken by lowest
/// index (evaluation, docs/method.md §2).
#[inline(always)]
pub fn greedy_first<L: Lanes, const A: usize>(q: &[L::F; A]) -> L::U {
    first_of::<L, A>(&maxima(q))
}

#[inline(always)]
fn first_of<L: Lanes, const A: usize>(hits: &[L::M; A]) -> L::U {
    let mut pick = L::U::splat(A as u64 - 1);
    for a in (0..A - 1).rev() {
        pick = L::U::select(hits[a], L::U::splat(a as u64), pick);
    }
    pick
}

/// The behaviour policy in the `active` lanes (docs/method.md §2; the others draw nothing and
/// their action is to be ignored): in `advised` lanes the advice as `mode` lets it in, then ε-greedy — with probability ε (`epsilon`, a
/// [`Chance::threshold`](super::Chance::threshold)) a uniformly random action, else the greedy
/// one with ties broken uniformly. The draws are those of the scalar code: the coin where it is
/// needed (from `supervise`), the ε test, then one range draw (from `explore`) for the random
/// action or when there is a tie, with rand's second draw in its biased zone.
#[inline(always)]
#[allow(
    clippy::too_many_arguments,
    reason = "the policy's inputs, each a lane vector"
)]
pub fn choose<L: Lanes, const A: usize>(
    q: &[L::F; A],
    active: L::M,
    advised: L::M,
    mode: AdviceMode,
    greedy: OneLane,
    fraction: &Fraction<L>,
    epsilon: L::U,
    explore: &mut Xoshiro<L::U>,
    supervise: &mut Xoshiro<L::U>,
) -> Choice<L> {
    let (exploring, follow) = match mode {
        AdviceMode::Override => {
            let follow = fraction.follows(active & advised, supervise);
            let choosing = active.and_not(follow);
            let x = explore.next_if(choosing);
            (choosing & passes(x, epsilon), follow)
        }
        AdviceMode::Explore => {
            let x = explore.next_if(active);
            let exploring = active & passes(x, epsilon);
            (exploring, fraction.follows(exploring & advised, supervise))
        }
    };
    if L::WIDTH == 1 && greedy == OneLane::Branches {
        return choose_one::<L, A>(q, active, exploring, follow, explore);
    }
    let hits = maxima(q);
    // Each mask subtracted as the all-bits word (−1) it is counts it.
    let ties = hits
        .iter()
        .fold(L::U::splat(0), |n, &hit| n.sub(L::mask_word(hit)));
    let greedy = active.and_not(exploring | follow);
    let tied = greedy & ties.greater(L::U::splat(1));
    let random = exploring.and_not(follow);
    let second = random | tied;
    // At width 1 most steps are greedy without a tie: then nothing more is drawn, and the
    // action is the first maximum. (Across lanes the test would mispredict every other tick,
    // and drawing nowhere changes nothing.)
    let first = first_of::<L, A>(&hits);
    if L::WIDTH == 1 && !second.any() {
        return Choice {
            action: first,
            follow,
            first,
        };
    }
    let range = L::U::select(exploring, L::U::splat(A as u64), ties);
    let x = explore.next_if(second);
    let drawn = below(x, range, second, explore);
    // The k-th tied action in index order (k = 0 without a tie: the first maximum).
    let k = L::U::select(tied, drawn, L::U::splat(0));
    let mut before = L::U::splat(0);
    let mut kth = L::U::splat(0);
    for (a, &hit) in hits.iter().enumerate() {
        let here = hit & before.equal(k);
        kth = L::U::select(here, L::U::splat(a as u64), kth);
        before = before.sub(L::mask_word(hit));
    }
    Choice {
        action: L::U::select(random, drawn, kth),
        follow,
        first,
    }
}

/// [`choose`] for one lane with [`OneLane::Branches`], once the advice and the ε draw are
/// settled: the same draws and the same action, with branches where the lanes select. The
/// greedy action is the running comparison (the first maximum, as [`greedy_first`] for the
/// values a Q-table holds); its branches predict well and let the processor run ahead to the
/// next state, where selects put every comparison on the path from one state to the next
/// (benches/README.md, "Seams"). Tested against rand's draws below.
#[inline(always)]
fn choose_one<L: Lanes, const A: usize>(
    q: &[L::F; A],
    active: L::M,
    exploring: L::M,
    follow: L::M,
    explore: &mut Xoshiro<L::U>,
) -> Choice<L> {
    if follow.any() {
        // The advice is taken: nothing more is drawn, and the action is the advice's.
        let none = L::U::splat(A as u64);
        return Choice {
            action: none,
            follow,
            first: none,
        };
    }
    let (mut pick, mut best, mut ties) = (0, q[0].lane(0), 1u32);
    for (a, v) in q.iter().enumerate().skip(1) {
        let v = v.lane(0);
        if v > best {
            (pick, best, ties) = (a, v, 1);
        } else if v == best {
            ties += 1;
        }
    }
    let first = L::U::splat(pick as u64);
    let random = exploring.and_not(follow).any();
    let tied = ties > 1 && active.and_not(exploring | follow).any();
    if !(random || tied) {
        return Choice {
            action: first,
            follow,
            first,
        };
    }
    let range = if random { A as u64 } else { u64::from(ties) };
    let all = L::M::splat(true);
    let x = explore.next_if(all);
    let drawn = below(x, L::U::splat(range), all, explore);
    if random {
        return Choice {
            action: drawn,
            follow,
            first,
        };
    }
    // The k-th tied action in index order.
    let (mut k, mut kth) = (drawn.lane(0), pick);
    for (a, v) in q.iter().enumerate() {
        if v.lane(0) == best {
            if k == 0 {
                kth = a;
                break;
            }
            k -= 1;
        }
    }
    Choice {
        action: L::U::splat(kth as u64),
        follow,
        first,
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, RngExt, SeedableRng};

    use super::*;
    use crate::agent::Chance;
    use crate::lanes::{Scalar, Wide};
    use crate::seed::{SrlRng, xoshiro_state};

    /// The policy as it was written before the lanes, with rand's own draws: the override
    /// rule, then ε-greedy with a running comparison and rand's `random_range` for the tie.
    fn reference(
        row: &[f64; 4],
        advice: Option<usize>,
        f: f64,
        epsilon: f64,
        explore: &mut SrlRng,
        supervise: &mut SrlRng,
    ) -> usize {
        if let Some(a) = advice {
            let follows = f >= 1.0 || (f > 0.0 && Chance::new(f).sample(supervise));
            if follows {
                return a;
            }
        }
        if Chance::new(epsilon).sample(explore) {
            return explore.random_range(0..4u32) as usize;
        }
        let mut pick = 0;
        let mut ties = 1u32;
        for a in 1..4 {
            if row[a] > row[pick] {
                pick = a;
                ties = 1;
            } else if row[a] == row[pick] {
                ties += 1;
            }
        }
        if ties == 1 {
            return pick;
        }
        let mut k = explore.random_range(0..ties);
        for (a, &v) in row.iter().enumerate() {
            if v == row[pick] {
                if k == 0 {
                    return a;
                }
                k -= 1;
            }
        }
        unreachable!()
    }

    #[test]
    fn the_override_policy_is_rands_draw_for_draw_at_width_1_and_4() {
        // Values from a small set, so ties of every shape occur, signed zeros included.
        let values = [-1.0, -0.0, 0.0, 0.5, 2.0];
        let mut pick = SrlRng::seed_from_u64(4);
        for (f, epsilon) in [(0.0, 0.1), (1.0, 0.1), (0.4, 0.3), (0.0, 1.0)] {
            let seeds: [u64; 4] = std::array::from_fn(|l| 10 * l as u64 + 1);
            let mut explore: Vec<SrlRng> =
                seeds.iter().map(|&s| SrlRng::seed_from_u64(s)).collect();
            let mut supervise: Vec<SrlRng> = seeds
                .iter()
                .map(|&s| SrlRng::seed_from_u64(s + 5))
                .collect();
            // One generator pair per way of one lane (selects, branches).
            let mut e1 = [0; 2].map(|_| Xoshiro::<u64>::from_states(|_| xoshiro_state(seeds[0])));
            let mut s1 =
                [0; 2].map(|_| Xoshiro::<u64>::from_states(|_| xoshiro_state(seeds[0] + 5)));
            let mut e4 = Xoshiro::from_states(|l| xoshiro_state(seeds[l]));
            let mut s4 = Xoshiro::from_states(|l| xoshiro_state(seeds[l] + 5));
            let one = Fraction::<Scalar>::new(|_| f);
            let four = Fraction::<Wide<4>>::new(|_| f);
            let eps = Chance::new(epsilon).threshold();
            for _ in 0..50_000 {
                let rows: [[f64; 4]; 4] = std::array::from_fn(|_| {
                    std::array::from_fn(|_| values[pick.random_range(0..5usize)])
                });
                let advice: [Option<usize>; 4] = std::array::from_fn(|_| {
                    (pick.random_range(0..3u32) == 0).then(|| pick.random_range(0..4usize))
                });
                // Lanes 1–3 sometimes sit out: they draw nothing (lane 0 always chooses, as
                // the width-1 policy beside it does).
                let active: [bool; 4] =
                    std::array::from_fn(|l| l == 0 || pick.random_range(0..4) > 0);
                let expected: Vec<Option<usize>> = (0..4)
                    .map(|l| {
                        active[l].then(|| {
                            reference(
                                &rows[l],
                                advice[l],
                                f,
                                epsilon,
                                &mut explore[l],
                                &mut supervise[l],
                            )
                        })
                    })
                    .collect();
                let cols: [<Wide<4> as Lanes>::F; 4] =
                    std::array::from_fn(|a| Real::from_fn(|l| rows[l][a]));
                let advised = Mask::from_fn(|l| advice[l].is_some());
                let adv = Word::from_fn(|l| advice[l].unwrap_or(0) as u64);
                let c = choose::<Wide<4>, 4>(
                    &cols,
                    Mask::from_fn(|l| active[l]),
                    advised,
                    AdviceMode::Override,
                    OneLane::Selects,
                    &four,
                    Word::splat(eps),
                    &mut e4,
                    &mut s4,
                );
                let taken = c.taken(adv);
                let taken1 = [OneLane::Selects, OneLane::Branches].map(|greedy| {
                    let i = greedy as usize;
                    choose::<Scalar, 4>(
                        &rows[0],
                        true,
                        advice[0].is_some(),
                        AdviceMode::Override,
                        greedy,
                        &one,
                        eps,
                        &mut e1[i],
                        &mut s1[i],
                    )
                    .taken(advice[0].unwrap_or(0) as u64)
                });
                for l in 0..4 {
                    if let Some(expected) = expected[l] {
                        assert_eq!(
                            taken.lane(l) as usize,
                            expected,
                            "{:?} {:?}",
                            rows[l],
                            advice[l]
                        );
                    }
                }
                for one in taken1 {
                    assert_eq!(Some(one as usize), expected[0]);
                }
            }
            // The same draws were made.
            let (e, s) = (e4.next_if(Mask::splat(true)), s4.next_if(Mask::splat(true)));
            let (e0, s0) = (explore[0].clone(), supervise[0].clone());
            for l in 0..4 {
                assert_eq!(e.lane(l), explore[l].next_u64());
                assert_eq!(s.lane(l), supervise[l].next_u64());
            }
            for (e1, s1) in e1.iter_mut().zip(s1.iter_mut()) {
                assert_eq!(e1.next_if(true), e0.clone().next_u64());
                assert_eq!(s1.next_if(true), s0.clone().next_u64());
            }
        }
    }

    #[test]
    fn the_explore_policy_is_the_lq_rule_draw_for_draw() {
        let values = [-1.0, 0.0, 0.25];
        let mut pick = SrlRng::seed_from_u64(8);
        for f in [0.0, 0.5, 1.0] {
            let mut explore = SrlRng::seed_from_u64(2);
            let mut supervise = SrlRng::seed_from_u64(3);
            // One generator pair per way of one lane (selects, branches).
            let mut e1 = [0; 2].map(|_| Xoshiro::<u64>::from_states(|_| xoshiro_state(2)));
            let mut s1 = [0; 2].map(|_| Xoshiro::<u64>::from_states(|_| xoshiro_state(3)));
            let fraction = Fraction::<Scalar>::new(|_| f);
            let eps = Chance::new(0.3);
            for _ in 0..50_000 {
                let row: [f64; 3] = std::array::from_fn(|_| values[pick.random_range(0..3usize)]);
                let advised = pick.random::<bool>();
                let lq = pick.random_range(0..3u64);
                // The cart-pole's rule: the ε test first; on exploration in an advised state
                // the coin, then the LQ's action or a random one; else greedy, random ties.
                let expected = if eps.sample(&mut explore) {
                    let follows =
                        advised && (f >= 1.0 || (f > 0.0 && Chance::new(f).sample(&mut supervise)));
                    if follows {
                        lq
                    } else {
                        u64::from(explore.random_range(0..3u32))
                    }
                } else {
                    let best = row[1..]
                        .iter()
                        .fold(row[0], |m, &v| if v > m { v } else { m });
                    let ties: u32 = row.iter().map(|&v| u32::from(v == best)).sum();
                    let mut k = if ties > 1 {
                        explore.random_range(0..ties)
                    } else {
                        0
                    };
                    let mut action = 0;
                    for (a, &v) in row.iter().enumerate() {
                        if v == best {
                            if k == 0 {
                                action = a as u64;
                                break;
                            }
                            k -= 1;
                        }
                    }
                    action
                };
                for greedy in [OneLane::Selects, OneLane::Branches] {
                    let i = greedy as usize;
                    let c = choose::<Scalar, 3>(
                        &row,
                        true,
                        advised,
                        AdviceMode::Explore,
                        greedy,
                        &fraction,
                        eps.threshold(),
                        &mut e1[i],
                        &mut s1[i],
                    );
                    assert_eq!(
                        c.taken(lq),
                        expected,
                        "{row:?} advised {advised} {greedy:?}"
                    );
                }
            }
            let (e, s) = (explore.next_u64(), supervise.next_u64());
            for (e1, s1) in e1.iter_mut().zip(s1.iter_mut()) {
                assert_eq!(e1.next_if(true), e);
                assert_eq!(s1.next_if(true), s);
            }
        }
    }

    #[test]
    fn evaluation_breaks_ties_by_lowest_index() {
        assert_eq!(greedy_first::<Scalar, 4>(&[0.0, -1.0, 0.0, 0.0]), 0);
        assert_eq!(greedy_first::<Scalar, 4>(&[-2.0, -1.0, -0.0, 0.0]), 2);
        assert_eq!(greedy_first::<Scalar, 3>(&[-2.0, -1.0, -1.5]), 1);
    }
}
