//! The learning rule: how the value of the next state enters the target, and the update,
//! each written once over lanes and called by every training loop (the grid world's and the
//! cart-pole's, one run alone and many in lanes). docs/method.md §1 and SPEC §7 define them.
//!
//! A new tabular rule of this kind (one table, the next state's value from its row) is a type
//! implementing [`Rule`], a variant of [`RuleName`] with its name and one arm in [`with_rule`],
//! all in this file: every training is generic over its rule, so the new type runs in the scalar
//! loops and in the lanes alike, and every world reaches it through [`with_rule`].
//! docs/extending.md lists the files.

use crate::lanes::{Lanes, Mask, Real};

use super::policy::row_max;

/// What the value of the next state s′ may depend on besides its action values.
#[derive(Debug, Clone, Copy)]
pub struct NextState<L: Lanes> {
    /// Lanes where s′ is advised in override mode (a waypoint while advice is given).
    pub advised: L::M,
    /// Q(s′, advice(s′)) where it is.
    pub advised_value: L::F,
    /// The supervisor fraction f.
    pub fraction: L::F,
}

impl<L: Lanes> NextState<L> {
    /// A next state with no advice (explore mode, or no supervisor).
    #[inline(always)]
    pub fn unadvised() -> Self {
        NextState {
            advised: L::M::splat(false),
            advised_value: L::F::splat(0.0),
            fraction: L::F::splat(0.0),
        }
    }
}

/// A tabular learning rule: the value V(s′) the target r + γ·V(s′) bootstraps on.
pub trait Rule: Copy + std::fmt::Debug + PartialEq + Send + Sync + 'static {
    /// V(s′) in every lane, from the action values of s′ (`next[a]` holds Q(s′, a) of every
    /// lane) and its advice.
    fn value<L: Lanes, const A: usize>(&self, next: &[L::F; A], s: &NextState<L>) -> L::F;
}

/// The target of a transition with reward `reward` into a state of value `value`: r + γ·V, or
/// r alone where the transition ends the episode (truncation bootstraps, termination does not).
#[inline(always)]
pub fn target<F: Real>(reward: F, gamma: F, value: F, terminal: F::Mask) -> F {
    F::select(terminal, reward, reward + gamma * value)
}

/// The update Q(s, a) ← Q(s, a) + α·(target − Q(s, a)): the new value of `old`.
#[inline(always)]
pub fn update<F: Real>(old: F, alpha: F, target: F) -> F {
    old + alpha * (target - old)
}

/// How the value of an advised next state is bootstrapped in override mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Bootstrap {
    /// V(s′) = f·Q(s′, advice) + (1 − f)·max Q(s′) at advised s′ (docs/method.md §1, the
    /// default).
    #[default]
    AdviceConsistent,
    /// V(s′) = max Q(s′) everywhere: the naive rule, kept to demonstrate the waypoint trap
    /// (untried actions at a waypoint keep Q = 0 and lure the agent into circling).
    PlainMax,
}

crate::named!(Bootstrap, "bootstrap rule", {
    AdviceConsistent => "advice-consistent",
    PlainMax => "plain-max",
});

/// Q-learning (Watkins 1989): V(s′) = max Q(s′, ·), with the advice-consistent mixture at
/// advised states unless the bootstrap rule is the plain maximum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct QLearning {
    /// The bootstrap at advised next states.
    pub bootstrap: Bootstrap,
}

impl Rule for QLearning {
    #[inline(always)]
    fn value<L: Lanes, const A: usize>(&self, next: &[L::F; A], s: &NextState<L>) -> L::F {
        let max = row_max(next);
        // Without advice at s′ the value is the maximum (tested at width 1 only: across lanes
        // the test would mispredict, and the mixture is selected lane by lane anyway).
        if self.bootstrap == Bootstrap::PlainMax || (L::WIDTH == 1 && !s.advised.any()) {
            return max;
        }
        // Advice-consistent bootstrap: V(s′) = f·Q(s′, advice) + (1 − f)·max Q(s′).
        let f = s.fraction;
        let consistent = f * s.advised_value + (L::F::splat(1.0) - f) * max;
        L::F::select(s.advised, consistent, max)
    }
}

/// The learning rules a spec can name (`[agent] rule`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RuleName {
    /// Q-learning ([`QLearning`]), with the spec's bootstrap rule.
    #[default]
    Q,
}

crate::named!(RuleName, "learning rule", {
    Q => "q",
});

/// Code generic over the learning rule, handed the rule a spec names by [`with_rule`] (a world
/// preparing its trainings).
pub trait WithRule {
    /// What it makes of the rule.
    type Output;
    /// Its work with `rule`.
    fn with<R: Rule>(self, rule: R) -> Self::Output;
}

/// Hands `user` the rule called `name`, with the spec's bootstrap rule at advised states: the
/// one place a rule's name becomes its type.
pub fn with_rule<U: WithRule>(name: RuleName, bootstrap: Bootstrap, user: U) -> U::Output {
    match name {
        RuleName::Q => user.with(QLearning { bootstrap }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::{Floats, Masks, Scalar, Wide};

    #[test]
    fn one_update_worked_by_hand() {
        // α = 0.5, γ = 0.5 (exact in binary); s′ has values (−2, −1, −3, −4):
        // target = −1 + 0.5·max = −1.5; Q(s, a) = 0 + 0.5·(−1.5 − 0) = −0.75, then
        // −0.75 + 0.5·(−1.5 + 0.75) = −1.125.
        let q = QLearning::default();
        let v = q.value::<Scalar, 4>(&[-2.0, -1.0, -3.0, -4.0], &NextState::unadvised());
        let t = target(-1.0, 0.5, v, false);
        assert_eq!(t, -1.5);
        assert_eq!(update(0.0, 0.5, t), -0.75);
        assert_eq!(update(-0.75, 0.5, t), -1.125);
        assert_eq!(
            target(-100.0, 0.5, v, true),
            -100.0,
            "no bootstrap at termination"
        );
    }

    #[test]
    fn advised_next_states_mix_the_advice_in_unless_the_rule_is_the_plain_max() {
        // f = 0.25: V = 0.25·Q(s′, adv) + 0.75·max = 0.25·(−4) + 0.75·(−1) = −1.75.
        let next = [-2.0, -1.0, -3.0, -4.0].map(|v| Floats::<2>([v, v]));
        let s = NextState::<Wide<2>> {
            advised: Masks::from_fn(|l| l == 0),
            advised_value: Floats([-4.0, -4.0]),
            fraction: Floats([0.25, 0.25]),
        };
        assert_eq!(QLearning::default().value(&next, &s).0, [-1.75, -1.0]);
        let plain = QLearning {
            bootstrap: Bootstrap::PlainMax,
        };
        assert_eq!(plain.value(&next, &s).0, [-1.0, -1.0]);
    }
}
