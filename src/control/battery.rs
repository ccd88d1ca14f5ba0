//! The final battery (docs/method.md §4): the same tests for any controller — a learned greedy policy or
//! an LQ variant — so they compare on equal terms.
//!
//! * balance from 50 starts with θ evenly spaced over ±5°, steps survived of 2 000 (median);
//! * the 75°/s impulse test of docs/method.md §3 (failure, catch time, recovery at 2° and 5°);
//! * impulse tolerance at both signs: the largest θ̇₀ on 5, 10, … 300 °/s such that the
//!   controller survives 500 steps from (0, 0, 0, θ̇₀) and from every smaller impulse on the grid;
//! * swing-up from hanging: steps in U (|θ| ≤ 15°) of 1 000.

use crate::env::boxes::UPRIGHT_LIMIT_DEG;
use crate::env::cartpole::{CartPoleParams, CartPoleState, wrap_angle};

use super::recovery::{FALL_DEG, RECOVERY_STEPS, Recovery, run_recovery, simulate};

/// Starts of the balance test.
pub const BALANCE_STARTS: usize = 50;
/// Half width of the balance test's start angles (degrees).
pub const BALANCE_START_DEG: f64 = 5.0;
/// Steps of the balance test.
pub const BALANCE_TEST_STEPS: usize = 2_000;
/// The impulse grid of the tolerance test (degrees per second).
pub const TOLERANCE_STEP_DEG: u32 = 5;
/// The largest impulse tried.
pub const TOLERANCE_MAX_DEG: u32 = 300;
/// Steps of the swing-up test.
pub const SWINGUP_TEST_STEPS: usize = 1_000;

/// What the battery found.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Battery {
    /// Median over the 50 starts of the steps survived (of 2 000).
    pub balance_steps: f64,
    /// The 75°/s impulse test.
    pub impulse: Recovery,
    /// Impulse tolerance toward +θ (°/s; 0 when 5°/s already fails).
    pub tolerance_pos: u32,
    /// Impulse tolerance toward −θ (°/s).
    pub tolerance_neg: u32,
    /// Steps in U of 1 000 from hanging.
    pub swingup_steps_upright: u32,
}

/// `n` values evenly spaced over [−half, +half] (both ends included; the centre for n = 1).
pub fn evenly_spaced(n: usize, half: f64) -> Vec<f64> {
    match n {
        0 => Vec::new(),
        1 => vec![0.0],
        _ => (0..n)
            .map(|i| -half + 2.0 * half * i as f64 / (n - 1) as f64)
            .collect(),
    }
}

/// Steps survived (|θ| ≤ 15°, on the track) from `init`, at most `steps`.
fn survived(
    params: &CartPoleParams,
    init: CartPoleState,
    steps: usize,
    policy: &impl Fn(&CartPoleState) -> f64,
) -> usize {
    let fall = FALL_DEG.to_radians();
    let mut alive = 0;
    simulate(params, init, steps, |k, s| {
        if k > 0 {
            if params.off_track(s) || wrap_angle(s.theta).abs() > fall {
                return None;
            }
            alive = k;
        }
        Some(policy(s))
    });
    alive
}

/// The median of the steps survived from the 50 balance starts.
pub fn balance_test(params: &CartPoleParams, policy: &impl Fn(&CartPoleState) -> f64) -> f64 {
    let mut steps: Vec<usize> = evenly_spaced(BALANCE_STARTS, BALANCE_START_DEG.to_radians())
        .into_iter()
        .map(|theta| {
            survived(
                params,
                CartPoleState::new(0.0, 0.0, theta, 0.0),
                BALANCE_TEST_STEPS,
                policy,
            )
        })
        .collect();
    steps.sort_unstable();
    let n = steps.len();
    (steps[(n - 1) / 2] + steps[n / 2]) as f64 / 2.0
}

/// The impulse tolerance toward `sign` (±1).
pub fn tolerance(
    params: &CartPoleParams,
    sign: f64,
    policy: &impl Fn(&CartPoleState) -> f64,
) -> u32 {
    let mut tolerated = 0;
    for v in (TOLERANCE_STEP_DEG..=TOLERANCE_MAX_DEG).step_by(TOLERANCE_STEP_DEG as usize) {
        let init = CartPoleState::new(0.0, 0.0, 0.0, sign * f64::from(v).to_radians());
        if survived(params, init, RECOVERY_STEPS, policy) < RECOVERY_STEPS {
            break;
        }
        tolerated = v;
    }
    tolerated
}

/// Steps in U of the first 1 000 from hanging (the run ends when the cart leaves the track).
pub fn swingup_test(params: &CartPoleParams, policy: &impl Fn(&CartPoleState) -> f64) -> u32 {
    let limit = UPRIGHT_LIMIT_DEG.to_radians();
    let mut upright = 0;
    simulate(
        params,
        CartPoleState::hanging(),
        SWINGUP_TEST_STEPS,
        |k, s| {
            if k > 0 {
                if params.off_track(s) {
                    return None;
                }
                upright += u32::from(wrap_angle(s.theta).abs() <= limit);
            }
            Some(policy(s))
        },
    );
    upright
}

/// Every test of the battery.
pub fn battery(params: &CartPoleParams, policy: impl Fn(&CartPoleState) -> f64) -> Battery {
    Battery {
        balance_steps: balance_test(params, &policy),
        impulse: run_recovery(params, &policy, |_, _, _| {}),
        tolerance_pos: tolerance(params, 1.0, &policy),
        tolerance_neg: tolerance(params, -1.0, &policy),
        swingup_steps_upright: swingup_test(params, &policy),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_are_evenly_spaced_with_both_ends() {
        assert_eq!(evenly_spaced(3, 5.0), vec![-5.0, 0.0, 5.0]);
        assert_eq!(evenly_spaced(1, 5.0), vec![0.0]);
        assert_eq!(evenly_spaced(50, 1.0).len(), 50);
    }

    #[test]
    fn doing_nothing_survives_only_the_upright_start_of_the_balance_test() {
        let p = CartPoleParams::default();
        let zero = |_: &CartPoleState| 0.0;
        // Every start but none is exactly upright (50 is even): the pole falls from each, so
        // the median is well short of the 2 000 steps.
        let median = balance_test(&p, &zero);
        assert!(median < 200.0, "{median}");
        assert_eq!(tolerance(&p, 1.0, &zero), 0);
    }
}
