//! The tabular learner (docs/method.md §1–2): its hyperparameters, the flat Q-table, the
//! behaviour policy ([`policy`]) and the learning rule ([`rule`]), the last two written once over
//! lanes.

pub mod policy;
pub mod rule;

use rand::Rng;

use crate::lanes::Scalar;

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

/// The greedy action of one row, ties broken by lowest index (evaluation).
#[inline]
pub fn greedy_first<const A: usize>(row: &[f64; A]) -> usize {
    policy::greedy_first::<Scalar, A>(row) as usize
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

    /// A table of these rows.
    pub fn from_rows(rows: Vec<[f64; A]>) -> Self {
        QTable { rows }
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

    /// Every row, state by state.
    pub fn rows(&self) -> &[[f64; A]] {
        &self.rows
    }

    /// The greedy action, ties broken by lowest index (evaluation).
    #[inline]
    pub fn greedy_first(&self, state: usize) -> usize {
        greedy_first(&self.rows[state])
    }

    /// Every row, to write.
    #[inline]
    pub fn rows_mut(&mut self) -> &mut [[f64; A]] {
        &mut self.rows
    }

    /// Sets Q(state, action).
    #[inline]
    pub fn set(&mut self, state: usize, action: usize, value: f64) {
        self.rows[state][action] = value;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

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
}
