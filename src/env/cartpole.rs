//! The nonlinear cart-pole with friction (paper §4.2, docs/method.md §3).
//!
//! The paper's printed equation has four typos; this is Florian's (2007) corrected model, with
//! Barto, Sutton & Anderson's (1983) friction kept as an option. θ is measured from upright,
//! positive when the pole leans toward +x; hanging is θ = π. The integrator never wraps θ: only
//! observers ([`wrap_angle`]) do.

use super::trig::sin_cos;
use crate::lanes::{Lanes, Mask, Real, Scalar};

/// Cart mass m_c in kg (paper §4.2).
pub const CART_MASS: f64 = 1.0;
/// Pole mass m_p in kg (paper §4.2).
pub const POLE_MASS: f64 = 0.1;
/// Half length of the pole l in m (paper §4.2).
pub const POLE_HALF_LENGTH: f64 = 0.5;
/// Gravity g in m/s² (paper §4.2).
pub const GRAVITY: f64 = 9.8;
/// Coefficient of friction of the cart on the track μ_c (paper §4.2).
pub const CART_FRICTION: f64 = 0.0005;
/// Coefficient of friction of the pole on the cart μ_p (paper §4.2).
pub const POLE_FRICTION: f64 = 0.000_002;
/// Integration time step in s (paper §4.2).
pub const TIME_STEP: f64 = 0.02;
/// Magnitude of the bang-bang forces in N: the actions are −10, 0 and +10 N.
pub const FORCE_MAGNITUDE: f64 = 10.0;
/// Half length of the track in m: |x| > 2.0 is off the track (the paper's L = 4.0 m).
pub const TRACK_LIMIT: f64 = 2.0;

/// The three forces available to the learner, in action-index order.
pub const fn forces(magnitude: f64) -> [f64; 3] {
    [-magnitude, 0.0, magnitude]
}

/// Which friction model the dynamics use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Friction {
    /// Florian (2007): Coulomb friction proportional to the normal force N_c (default).
    #[default]
    Florian,
    /// Barto et al. (1983): `−μ_c·sgn(ẋ)` in newtons.
    Barto,
}

crate::named!(Friction, "friction model", { Florian => "florian", Barto => "barto" });

/// How a step advances the state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Integrator {
    /// Explicit Euler: all four components advanced with the old derivatives (default).
    #[default]
    Euler,
    /// Semi-implicit Euler: velocities first, positions with the new velocities.
    SemiImplicit,
}

crate::named!(Integrator, "integrator", { Euler => "euler", SemiImplicit => "semi-implicit" });

/// Physical parameters of the cart-pole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartPoleParams {
    /// Cart mass m_c (kg).
    pub cart_mass: f64,
    /// Pole mass m_p (kg).
    pub pole_mass: f64,
    /// Half length of the pole l (m).
    pub pole_half_length: f64,
    /// Gravity g (m/s²).
    pub gravity: f64,
    /// Cart-on-track friction μ_c.
    pub cart_friction: f64,
    /// Pole-on-cart friction μ_p.
    pub pole_friction: f64,
    /// Time step (s).
    pub dt: f64,
    /// Force magnitude of the actions (N).
    pub force_magnitude: f64,
    /// Track half length (m).
    pub track_limit: f64,
    /// Friction model.
    pub friction: Friction,
    /// Integrator.
    pub integrator: Integrator,
}

impl Default for CartPoleParams {
    fn default() -> Self {
        CartPoleParams {
            cart_mass: CART_MASS,
            pole_mass: POLE_MASS,
            pole_half_length: POLE_HALF_LENGTH,
            gravity: GRAVITY,
            cart_friction: CART_FRICTION,
            pole_friction: POLE_FRICTION,
            dt: TIME_STEP,
            force_magnitude: FORCE_MAGNITUDE,
            track_limit: TRACK_LIMIT,
            friction: Friction::Florian,
            integrator: Integrator::Euler,
        }
    }
}

/// The state `(x, ẋ, θ, θ̇)` in SI units and radians.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CartPoleState {
    /// Cart position (m).
    pub x: f64,
    /// Cart velocity (m/s).
    pub x_dot: f64,
    /// Pole angle from upright (rad), never wrapped by the integrator.
    pub theta: f64,
    /// Pole angular velocity (rad/s).
    pub theta_dot: f64,
}

impl CartPoleState {
    /// A state from its four components.
    pub const fn new(x: f64, x_dot: f64, theta: f64, theta_dot: f64) -> Self {
        CartPoleState {
            x,
            x_dot,
            theta,
            theta_dot,
        }
    }

    /// The hanging rest state (0, 0, π, 0): the swing-up start.
    pub const fn hanging() -> Self {
        CartPoleState::new(0.0, 0.0, std::f64::consts::PI, 0.0)
    }

    /// The components as an array `[x, ẋ, θ, θ̇]`.
    pub const fn to_array(self) -> [f64; 4] {
        [self.x, self.x_dot, self.theta, self.theta_dot]
    }

    /// The state of the array `[x, ẋ, θ, θ̇]`.
    pub const fn from_array([x, x_dot, theta, theta_dot]: [f64; 4]) -> Self {
        CartPoleState::new(x, x_dot, theta, theta_dot)
    }
}

/// The parts of Florian's equations that do not depend on the sign of the normal force.
#[derive(Clone, Copy)]
struct Florian<F> {
    total_mass: F,
    ml: F,
    g: F,
    muc: F,
    l: F,
    mp: F,
    thd2: F,
    /// μ_p·θ̇/(m_p·l).
    pole: F,
    force: F,
    sin: F,
    cos: F,
}

impl<F: Real> Florian<F> {
    #[inline(always)]
    fn new(p: &CartPoleParams, theta_dot: F, force: F, sin: F, cos: F) -> Self {
        let c = F::splat;
        let ml = c(p.pole_mass * p.pole_half_length);
        Florian {
            total_mass: c(p.cart_mass + p.pole_mass),
            ml,
            g: c(p.gravity),
            muc: c(p.cart_friction),
            l: c(p.pole_half_length),
            mp: c(p.pole_mass),
            thd2: theta_dot * theta_dot,
            pole: c(p.pole_friction) * theta_dot / ml,
            force,
            sin,
            cos,
        }
    }

    /// θ̈ under the sign `sign` of N_c·ẋ.
    #[inline(always)]
    fn theta_acc(&self, sign: F) -> F {
        let Florian {
            total_mass,
            ml,
            g,
            muc,
            l,
            mp,
            thd2,
            pole,
            force,
            sin,
            cos,
        } = *self;
        let temp = (force + ml * thd2 * (sin + muc * sign * cos)) / total_mass - muc * g * sign;
        (g * sin - cos * temp - pole)
            / (l * (F::splat(4.0 / 3.0) - mp * cos * (cos - muc * sign * sin) / total_mass))
    }

    /// The normal force N_c under θ̈ = `thdd`.
    #[inline(always)]
    fn normal(&self, thdd: F) -> F {
        self.total_mass * self.g - self.ml * (thdd * self.sin + self.thd2 * self.cos)
    }
}

/// sgn with sgn(0) = 0 in every lane (`f64::signum(0.0)` is 1, which would put friction on a
/// cart at rest): 1, −1 or +0 exactly, without a branch (the cart's velocity changes sign
/// unpredictably).
#[inline(always)]
pub fn sgn<F: Real>(v: F) -> F {
    let zero = F::splat(0.0);
    F::select(v.less(zero), F::splat(-1.0), zero) + F::select(zero.less(v), F::splat(1.0), zero)
}

/// Wraps an angle to [−π, π) for observing, discretising or control; in-range angles are
/// returned unchanged (bit for bit).
#[inline(always)]
pub fn wrap_angle(theta: f64) -> f64 {
    wrap(theta)
}

/// [`wrap_angle`] in every lane; the fold is computed only when some lane needs it.
#[inline(always)]
pub fn wrap<F: Real>(theta: F) -> F {
    use std::f64::consts::{PI, TAU};
    let in_range = F::splat(-PI).less_eq(theta) & theta.less(F::splat(PI));
    if in_range.all() {
        return theta;
    }
    let wrapped = theta - F::splat(TAU) * ((theta + F::splat(PI)) / F::splat(TAU)).floor();
    // Rounding can land exactly on +π; fold it to the left end of the interval.
    let wrapped = F::select(
        wrapped.greater_eq(F::splat(PI)),
        wrapped - F::splat(TAU),
        wrapped,
    );
    F::select(in_range, theta, wrapped)
}

impl CartPoleParams {
    /// Accelerations `(ẍ, θ̈)` at `state` under `force`.
    #[inline]
    pub fn accelerations(&self, state: &CartPoleState, force: f64) -> (f64, f64) {
        let (sin, cos) = sin_cos::<Scalar>(state.theta);
        self.accelerations_in(state.x_dot, state.theta_dot, force, sin, cos)
    }

    /// Accelerations `(ẍ, θ̈)` in every lane, from ẋ, θ̇, the force and the sine and cosine of θ.
    #[inline(always)]
    pub fn accelerations_in<F: Real>(
        &self,
        x_dot: F,
        theta_dot: F,
        force: F,
        sin: F,
        cos: F,
    ) -> (F, F) {
        match self.friction {
            Friction::Florian => self.florian(x_dot, theta_dot, force, sin, cos),
            Friction::Barto => self.barto(x_dot, theta_dot, force, sin, cos),
        }
    }

    /// Florian's corrected equations, in docs/method.md §3's order of operations.
    #[inline(always)]
    fn florian<F: Real>(&self, x_dot: F, theta_dot: F, force: F, sin: F, cos: F) -> (F, F) {
        let f = Florian::new(self, theta_dot, force, sin, cos);
        // First assume N_c > 0, so sgn(N_c·ẋ) = sgn(ẋ); where the normal force comes out
        // negative, flip the sign and recompute (in every lane when any lane needs it, kept
        // only where it was needed).
        let sign = sgn(x_dot);
        let mut thdd = f.theta_acc(sign);
        let mut n = f.normal(thdd);
        let negative = n.less(F::splat(0.0));
        if negative.any() {
            let flipped = f.theta_acc(-sign);
            thdd = F::select(negative, flipped, thdd);
            n = F::select(negative, f.normal(flipped), n);
        }
        let Florian {
            total_mass,
            ml,
            muc,
            thd2,
            ..
        } = f;
        let xdd = (force + ml * thd2 * sin - muc * n * sgn(n * x_dot)) / total_mass
            - ml * thdd * cos / total_mass;
        (xdd, thdd)
    }

    /// Barto et al.'s 1983 equations; with μ = 0 the same operations as [`Self::florian`].
    #[inline(always)]
    fn barto<F: Real>(&self, x_dot: F, theta_dot: F, force: F, sin: F, cos: F) -> (F, F) {
        let c = F::splat;
        let total_mass = c(self.cart_mass + self.pole_mass);
        let ml = c(self.pole_mass * self.pole_half_length);
        let g = c(self.gravity);
        let thd2 = theta_dot * theta_dot;
        let friction = c(self.cart_friction) * sgn(x_dot);
        let temp = (force + ml * thd2 * sin - friction) / total_mass;
        let thdd = (g * sin - cos * temp - c(self.pole_friction) * theta_dot / ml)
            / (c(self.pole_half_length)
                * (c(4.0 / 3.0) - c(self.pole_mass) * cos * cos / total_mass));
        let xdd = (force + ml * thd2 * sin - friction) / total_mass - ml * thdd * cos / total_mass;
        (xdd, thdd)
    }

    /// Advances `state` by one time step under `force`.
    #[inline(always)]
    pub fn step(&self, state: &CartPoleState, force: f64) -> CartPoleState {
        CartPoleState::from_array(self.advance::<Scalar>(state.to_array(), force))
    }

    /// [`Self::step`] in every lane, each under its own force: the state as `[x, ẋ, θ, θ̇]`.
    #[inline(always)]
    pub fn advance<L: Lanes>(
        &self,
        [x, x_dot, theta, theta_dot]: [L::F; 4],
        force: L::F,
    ) -> [L::F; 4] {
        let (sin, cos) = sin_cos::<L>(theta);
        let (xdd, thdd) = self.accelerations_in(x_dot, theta_dot, force, sin, cos);
        let dt = L::F::splat(self.dt);
        match self.integrator {
            Integrator::Euler => [
                x + dt * x_dot,
                x_dot + dt * xdd,
                theta + dt * theta_dot,
                theta_dot + dt * thdd,
            ],
            Integrator::SemiImplicit => {
                let x_dot = x_dot + dt * xdd;
                let theta_dot = theta_dot + dt * thdd;
                [x + dt * x_dot, x_dot, theta + dt * theta_dot, theta_dot]
            }
        }
    }

    /// Whether the cart has left the track (terminal in every task).
    #[inline]
    pub fn off_track(&self, state: &CartPoleState) -> bool {
        state.x.abs() > self.track_limit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_keeps_in_range_angles_and_folds_others() {
        use std::f64::consts::PI;
        assert_eq!(wrap_angle(0.3), 0.3);
        assert_eq!(wrap_angle(-PI), -PI);
        assert_eq!(wrap_angle(PI), -PI);
        assert!((wrap_angle(3.0 * PI + 0.25) - (-PI + 0.25)).abs() < 1e-12);
        assert!((wrap_angle(-0.5 - 4.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn sgn_of_zero_is_zero() {
        assert_eq!(sgn(0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(sgn(-0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(sgn(-2.0), -1.0);
        assert_eq!(sgn(1e-300), 1.0);
    }

    #[test]
    fn upright_rest_is_an_equilibrium() {
        let p = CartPoleParams::default();
        let s = p.step(&CartPoleState::default(), 0.0);
        assert_eq!(s, CartPoleState::default());
    }
}
