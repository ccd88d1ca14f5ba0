//! Perturbation recovery (paper Fig. 8, docs/method.md §3).
//!
//! From (0, 0, 0, +75°/s) a controller runs for 500 steps. It fails if the cart leaves the track
//! or |θ| exceeds 15° at any step. Recovery steps is the smallest n with |θ_k| ≤ band for every
//! k in [n, 500]; it is censored ("never") when the last state is outside the band.

use crate::env::cartpole::{CartPoleParams, CartPoleState, wrap_angle};

/// The impulse given to the upright pole, in degrees per second.
pub const IMPULSE_DEG_PER_S: f64 = 75.0;
/// Steps a recovery test runs.
pub const RECOVERY_STEPS: usize = 500;
/// The two bands reported, in degrees.
pub const BANDS_DEG: [f64; 2] = [2.0, 5.0];
/// Beyond this angle the pole has fallen (degrees).
pub const FALL_DEG: f64 = 15.0;

/// The state right after the impulse.
pub fn impulse_state() -> CartPoleState {
    CartPoleState::new(0.0, 0.0, 0.0, IMPULSE_DEG_PER_S.to_radians())
}

/// Consecutive steps within 2° that make a catch (what the paper's "30 iterations" describes).
pub const CATCH_STEPS: u32 = 25;

/// The outcome of one recovery test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Recovery {
    /// The cart left the track or the pole passed 15°.
    pub failed: bool,
    /// Catch time: the first step n with |θ| ≤ 2° for the 25 steps n … n + 24; `None` when
    /// there is none before the end or a failure (censored).
    pub catch: Option<u32>,
    /// Recovery steps at the 2° band; `None` = never (censored).
    pub steps_2deg: Option<u32>,
    /// Recovery steps at the 5° band; `None` = never (censored).
    pub steps_5deg: Option<u32>,
}

/// Follows a trajectory state by state and reports its recovery.
#[derive(Debug, Clone)]
pub struct RecoveryTracker {
    bands: [f64; 2],
    fall: f64,
    track_limit: f64,
    // Index of the last state seen outside each band, if any.
    last_outside: [Option<u32>; 2],
    // Consecutive states within the 2° band, ending at the last one seen.
    in_band: u32,
    catch: Option<u32>,
    seen: u32,
    failed: bool,
}

impl RecoveryTracker {
    /// A tracker for a cart on a track of half length `track_limit`.
    pub fn new(track_limit: f64) -> Self {
        RecoveryTracker {
            bands: BANDS_DEG.map(f64::to_radians),
            fall: FALL_DEG.to_radians(),
            track_limit,
            last_outside: [None; 2],
            in_band: 0,
            catch: None,
            seen: 0,
            failed: false,
        }
    }

    /// Records state k (k = 0 is the start). Returns false once the run has failed.
    pub fn observe(&mut self, s: &CartPoleState) -> bool {
        let theta = wrap_angle(s.theta).abs();
        let k = self.seen;
        self.seen += 1;
        for (band, last) in self.bands.iter().zip(self.last_outside.iter_mut()) {
            if theta > *band {
                *last = Some(k);
            }
        }
        if s.x.abs() > self.track_limit || theta > self.fall {
            self.failed = true;
        }
        self.in_band = if theta <= self.bands[0] {
            self.in_band + 1
        } else {
            0
        };
        if self.in_band == CATCH_STEPS && self.catch.is_none() && !self.failed {
            self.catch = Some(k + 1 - CATCH_STEPS);
        }
        !self.failed
    }

    /// The recovery of the states observed so far (the last one is the final state).
    pub fn finish(&self) -> Recovery {
        let last = self.seen.saturating_sub(1);
        let steps = |outside: Option<u32>| match outside {
            _ if self.failed || self.seen == 0 => None,
            None => Some(0),
            Some(k) if k == last => None,
            Some(k) => Some(k + 1),
        };
        Recovery {
            failed: self.failed,
            catch: self.catch,
            steps_2deg: steps(self.last_outside[0]),
            steps_5deg: steps(self.last_outside[1]),
        }
    }
}

/// Steps the cart-pole from `init` for at most `steps` steps: the one simulation loop of the
/// program outside training. Before each step, `control(k, state)` sees state k and returns the
/// force to apply, or `None` to stop there; the last state (k = `steps`) is shown too and its
/// answer ignored. Returns the last state reached.
pub fn simulate(
    params: &CartPoleParams,
    init: CartPoleState,
    steps: usize,
    mut control: impl FnMut(usize, &CartPoleState) -> Option<f64>,
) -> CartPoleState {
    let mut state = init;
    for k in 0..=steps {
        match control(k, &state) {
            Some(force) if k < steps => state = params.step(&state, force),
            _ => break,
        }
    }
    state
}

/// Runs `policy` (state → force) from the impulse state for 500 steps, stopping early on failure.
/// `on_step(k, state, force)` sees every state and the force then applied (`NaN` after the last).
pub fn run_recovery(
    params: &CartPoleParams,
    mut policy: impl FnMut(&CartPoleState) -> f64,
    mut on_step: impl FnMut(usize, &CartPoleState, f64),
) -> Recovery {
    let mut tracker = RecoveryTracker::new(params.track_limit);
    simulate(params, impulse_state(), RECOVERY_STEPS, |k, state| {
        let alive = tracker.observe(state);
        if !alive || k == RECOVERY_STEPS {
            on_step(k, state, f64::NAN);
            return None;
        }
        let force = policy(state);
        on_step(k, state, force);
        Some(force)
    });
    tracker.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track(thetas_deg: &[f64]) -> Recovery {
        let mut t = RecoveryTracker::new(2.0);
        for &d in thetas_deg {
            t.observe(&CartPoleState::new(0.0, 0.0, d.to_radians(), 0.0));
        }
        t.finish()
    }

    #[test]
    fn recovery_is_the_first_step_of_the_final_in_band_stretch() {
        // Out of the 2° band at k = 1, 2 and 4; in the band from k = 5 on.
        let r = track(&[0.0, 3.0, 4.0, 1.0, 2.5, 1.0, 0.5, 0.1]);
        assert_eq!(r.steps_2deg, Some(5));
        assert_eq!(r.steps_5deg, Some(0));
        assert!(!r.failed);
    }

    #[test]
    fn ending_outside_the_band_is_never() {
        let r = track(&[0.0, 1.0, 3.0]);
        assert_eq!(r.steps_2deg, None);
        assert_eq!(r.steps_5deg, Some(0));
    }

    #[test]
    fn a_catch_is_25_steps_within_2_degrees() {
        let mut thetas = vec![0.0, 5.0, 3.0];
        thetas.extend(std::iter::repeat_n(1.0, 24));
        assert_eq!(
            track(&thetas).catch,
            None,
            "24 steps in the band are not a catch"
        );
        thetas.push(1.5);
        assert_eq!(track(&thetas).catch, Some(3));
    }

    #[test]
    fn falling_past_15_degrees_fails() {
        let r = track(&[0.0, 10.0, 16.0]);
        assert!(r.failed);
        assert_eq!((r.steps_2deg, r.steps_5deg), (None, None));
    }
}
