//! Tabular Q-learning (docs/method.md §1): a flat Q-table, ε-greedy choice and the update rule.

use rand::{Rng, RngExt};

/// Learning hyperparameters of one agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentParams {
    /// Learning rate α ∈ (0, 1]: 1.0 for the deterministic grid world, 0.2 for the cart-pole.
    pub alpha: f64,
    /// Discount factor γ ∈ [0, 1] (the paper's λ), default 0.95.
    pub gamma: f64,
    /// Exploration probability ε ∈ [0, 1], default 0.1.
    pub epsilon: f64,
    /// Initial value of every Q entry, default 0.
    pub q_init: f64,
}

impl AgentParams {
    /// The grid-world defaults: α = 1, γ = 0.95, ε = 0.1, Q₀ = 0.
    pub const GRIDWORLD: AgentParams = AgentParams {
        alpha: 1.0,
        gamma: 0.95,
        epsilon: 0.1,
        q_init: 0.0,
    };
    /// The cart-pole defaults: α = 0.2 (boxes alias states), γ = 0.95, ε = 0.1, Q₀ = 0.
    pub const CARTPOLE: AgentParams = AgentParams {
        alpha: 0.2,
        gamma: 0.95,
        epsilon: 0.1,
        q_init: 0.0,
    };
}

/// A probability test that gives, bit for bit, the same answer as `rng.random::<f64>() < p`
/// from the same single `next_u64` draw, without the integer-to-float conversion.
///
/// rand's `f64` sample is `(next_u64 >> 11) · 2⁻⁵³`; for an integer x, x·2⁻⁵³ < p exactly when
/// x < ⌈p·2⁵³⌉ (scaling by a power of two is exact).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Chance {
    threshold: u64,
}

impl Chance {
    /// The test for probability `p` ∈ [0, 1].
    pub fn new(p: f64) -> Self {
        const TWO_53: f64 = 9_007_199_254_740_992.0;
        Chance {
            threshold: (p.clamp(0.0, 1.0) * TWO_53).ceil() as u64,
        }
    }

    /// The test as an integer: a draw x passes when `x >> 11` is below it.
    pub fn threshold(self) -> u64 {
        self.threshold
    }

    /// One draw: true with probability p.
    #[inline]
    pub fn sample<R: Rng + ?Sized>(self, rng: &mut R) -> bool {
        (rng.next_u64() >> 11) < self.threshold
    }
}

/// The larger of two Q-values: one `maxsd`, where `f64::max` adds a NaN check to every
/// comparison. The two differ only for a NaN (a Q-table holds none: its rewards and initial
/// value are finite) and in which zero they return for −0 and +0, which no target can tell
/// apart (r + γ·(±0) is the same float for every finite r but −0, which no reward is).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

/// The k-th of the `ties` actions whose value is `best`, in index order, for a uniform k drawn
/// from `rng`.
#[inline]
fn tie_break<R: Rng + ?Sized, const A: usize>(
    row: &[f64; A],
    best: f64,
    ties: u32,
    rng: &mut R,
) -> usize {
    let mut k = rng.random_range(0..ties);
    for (a, &v) in row.iter().enumerate() {
        if v == best {
            if k == 0 {
                return a;
            }
            k -= 1;
        }
    }
    unreachable!("the k-th tie exists")
}

/// The greedy action of one row, ties broken by lowest index (evaluation).
#[inline]
pub fn greedy_first<const A: usize>(row: &[f64; A]) -> usize {
    let mut pick = 0;
    for a in 1..A {
        if row[a] > row[pick] {
            pick = a;
        }
    }
    pick
}

/// A Q-table with `A` actions per state, stored as one contiguous row per state.
#[derive(Debug, Clone, PartialEq)]
pub struct QTable<const A: usize> {
    rows: Vec<[f64; A]>,
}

impl<const A: usize> QTable<A> {
    /// A table of `n_states` rows, every entry `init`.
    pub fn new(n_states: usize, init: f64) -> Self {
        QTable {
            rows: vec![[init; A]; n_states],
        }
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.rows.len()
    }

    /// The values of every action in `state`.
    #[inline]
    pub fn row(&self, state: usize) -> &[f64; A] {
        &self.rows[state]
    }

    /// Q(state, action).
    #[inline]
    pub fn get(&self, state: usize, action: usize) -> f64 {
        self.rows[state][action]
    }

    /// max_a Q(state, a).
    #[inline]
    pub fn max(&self, state: usize) -> f64 {
        let row = &self.rows[state];
        row[1..].iter().fold(row[0], |m, &v| larger(m, v))
    }

    /// Every row, state by state.
    pub fn rows(&self) -> &[[f64; A]] {
        &self.rows
    }

    /// The greedy action, ties broken by lowest index (evaluation).
    #[inline]
    pub fn greedy_first(&self, state: usize) -> usize {
        greedy_first(&self.rows[state])
    }

    /// The greedy action, ties broken uniformly at random (training). Draws from `rng` only when
    /// there is a tie; the k-th tied action in index order is taken for a uniform k.
    #[inline]
    pub fn greedy_random<R: Rng + ?Sized>(&self, state: usize, rng: &mut R) -> usize {
        let row = &self.rows[state];
        let mut pick = 0;
        let mut ties = 1u32;
        for a in 1..A {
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
        tie_break(row, row[pick], ties, rng)
    }

    /// [`Self::greedy_random`] without branches when there is no tie: the largest value m, how
    /// many values equal it, and the first index that holds it. For the finite values a Q-table
    /// holds this is the same action and the same draws (tested). Faster where the choice is
    /// off the critical path (the cart-pole lanes: 39 → 33 ns per step), slower where it is on
    /// it and the branches predict well (the grid world: 15 → 18 ns), so both exist.
    #[inline]
    pub fn greedy_random_flat<R: Rng + ?Sized>(&self, state: usize, rng: &mut R) -> usize {
        let row = &self.rows[state];
        let best = row[1..].iter().fold(row[0], |m, &v| larger(m, v));
        let ties: u32 = row.iter().map(|&v| u32::from(v == best)).sum();
        if ties == 1 {
            let mut pick = A - 1;
            for a in (0..A - 1).rev() {
                pick = if row[a] == best { a } else { pick };
            }
            return pick;
        }
        tie_break(row, best, ties, rng)
    }

    /// The ε-greedy choice: with probability ε (`explore`) a uniformly random action, else
    /// [`Self::greedy_random`].
    #[inline]
    pub fn epsilon_greedy<R: Rng + ?Sized>(
        &self,
        state: usize,
        explore: Chance,
        rng: &mut R,
    ) -> usize {
        if explore.sample(rng) {
            // Through the u32 sampler: the values rand gives a small usize range, inlined.
            rng.random_range(0..A as u32) as usize
        } else {
            self.greedy_random(state, rng)
        }
    }

    /// The Q-learning update Q(s,a) ← Q(s,a) + α·(target − Q(s,a)), where
    /// target = r + γ·V(s′) (or r at termination).
    #[inline]
    pub fn update(&mut self, state: usize, action: usize, target: f64, alpha: f64) {
        let q = &mut self.rows[state][action];
        *q += alpha * (target - *q);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    #[test]
    fn the_branch_free_greedy_choice_is_the_running_comparison() {
        // Values from a small set, so ties of every shape occur, signed zeros included.
        let values = [-1.0, -0.0, 0.0, 0.5, 2.0];
        let mut a = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut b = a.clone();
        let mut pick = Xoshiro256PlusPlus::seed_from_u64(4);
        for _ in 0..200_000 {
            let r3: [f64; 3] = std::array::from_fn(|_| values[pick.random_range(0..5usize)]);
            let r4: [f64; 4] = std::array::from_fn(|_| values[pick.random_range(0..5usize)]);
            let (q3, q4) = (QTable { rows: vec![r3] }, QTable { rows: vec![r4] });
            assert_eq!(
                q3.greedy_random_flat(0, &mut a),
                q3.greedy_random(0, &mut b),
                "{r3:?}"
            );
            assert_eq!(
                q4.greedy_random_flat(0, &mut a),
                q4.greedy_random(0, &mut b),
                "{r4:?}"
            );
        }
        assert_eq!(a.next_u64(), b.next_u64(), "the same draws were made");
    }

    #[test]
    fn small_ranges_draw_the_same_as_u32_as_as_usize() {
        let mut a = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut b = a.clone();
        for _ in 0..100_000 {
            let x: usize = a.random_range(0..4usize);
            let y = b.random_range(0..4u32) as usize;
            assert_eq!(x, y);
            let x: usize = a.random_range(0..3usize);
            let y = b.random_range(0..3u32) as usize;
            assert_eq!(x, y);
        }
    }

    #[test]
    fn one_update_worked_by_hand() {
        // Q = 0 everywhere, α = 0.5, γ = 0.5 (exact in binary); s′ has values (−2, −1, −3, −4).
        // target = −1 + 0.5·max(−2, −1, −3, −4) = −1.5; Q(s,a) = 0 + 0.5·(−1.5 − 0) = −0.75.
        let mut q = QTable::<4>::new(2, 0.0);
        for (a, v) in [-2.0, -1.0, -3.0, -4.0].into_iter().enumerate() {
            q.update(1, a, v, 1.0);
        }
        let target = -1.0 + 0.5 * q.max(1);
        q.update(0, 2, target, 0.5);
        assert_eq!(q.get(0, 2), -0.75);
        // A second identical update halves the remaining gap: −0.75 + 0.5·(−1.5 + 0.75).
        q.update(0, 2, target, 0.5);
        assert_eq!(q.get(0, 2), -1.125);
    }

    #[test]
    fn ties_are_broken_uniformly_in_training_and_lowest_first_in_evaluation() {
        let mut q = QTable::<4>::new(1, 0.0);
        q.update(0, 1, -1.0, 1.0); // actions 0, 2, 3 tie at 0
        assert_eq!(q.greedy_first(0), 0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let mut counts = [0u32; 4];
        for _ in 0..30_000 {
            counts[q.greedy_random(0, &mut rng)] += 1;
        }
        assert_eq!(counts[1], 0);
        for &c in &[counts[0], counts[2], counts[3]] {
            // Each of the three ties gets 10 000 ± 5σ (σ ≈ 82).
            assert!((9_590..=10_410).contains(&c), "{counts:?}");
        }
    }

    #[test]
    fn chance_matches_the_float_comparison_draw_for_draw() {
        for p in [0.0, 1e-9, 0.05, 0.1, 1.0 / 3.0, 0.5, 0.999_999, 1.0] {
            let mut a = Xoshiro256PlusPlus::seed_from_u64(9);
            let mut b = a.clone();
            let chance = Chance::new(p);
            for _ in 0..20_000 {
                assert_eq!(chance.sample(&mut a), b.random::<f64>() < p, "p = {p}");
            }
        }
    }

    #[test]
    fn epsilon_one_is_uniform_and_zero_is_greedy() {
        let mut q = QTable::<3>::new(1, 0.0);
        q.update(0, 2, 1.0, 1.0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
        assert!((0..1000).all(|_| q.epsilon_greedy(0, Chance::new(0.0), &mut rng) == 2));
        let picks_of_0 = (0..30_000)
            .filter(|_| q.epsilon_greedy(0, Chance::new(1.0), &mut rng) == 0)
            .count();
        assert!((9_590..=10_410).contains(&picks_of_0));
    }
}
