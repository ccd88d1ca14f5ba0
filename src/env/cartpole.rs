//! The nonlinear cart-pole with friction (paper §4.2, docs/method.md §3).
//!
//! The paper's printed equation has four typos; this is Florian's (2007) corrected model, with
//! Barto, Sutton & Anderson's (1983) friction kept as an option. θ is measured from upright,
//! positive when the pole leans toward +x; hanging is θ = π. The integrator never wraps θ: only
//! observers ([`wrap_angle`]) do.

use super::trig::sin_cos;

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
}

/// sgn with sgn(0) = 0 (`f64::signum(0.0)` is 1, which would put friction on a cart at rest).
#[inline]
fn sgn(v: f64) -> f64 {
    // Without branches (the cart's velocity changes sign unpredictably): 1, −1 or 0 exactly.
    f64::from(i8::from(v > 0.0) - i8::from(v < 0.0))
}

/// Wraps an angle to [−π, π) for observing, discretising or control; in-range angles are
/// returned unchanged (bit for bit).
#[inline]
pub fn wrap_angle(theta: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if (-PI..PI).contains(&theta) {
        theta
    } else {
        let wrapped = theta - TAU * super::trig::floor((theta + PI) / TAU);
        // Rounding can land exactly on +π; fold it to the left end of the interval.
        if wrapped >= PI {
            wrapped - TAU
        } else {
            wrapped
        }
    }
}

impl CartPoleParams {
    /// Accelerations `(ẍ, θ̈)` at `state` under `force`.
    #[inline]
    pub fn accelerations(&self, state: &CartPoleState, force: f64) -> (f64, f64) {
        let (sin, cos) = sin_cos(state.theta);
        match self.friction {
            Friction::Florian => self.florian(state, force, sin, cos),
            Friction::Barto => self.barto(state, force, sin, cos),
        }
    }

    /// Florian's corrected equations, in docs/method.md §3's order of operations.
    #[inline]
    fn florian(&self, s: &CartPoleState, force: f64, sin: f64, cos: f64) -> (f64, f64) {
        let total_mass = self.cart_mass + self.pole_mass;
        let ml = self.pole_mass * self.pole_half_length;
        let g = self.gravity;
        let muc = self.cart_friction;
        let thd2 = s.theta_dot * s.theta_dot;
        let theta_acc = |sign: f64| {
            let temp = (force + ml * thd2 * (sin + muc * sign * cos)) / total_mass - muc * g * sign;
            (g * sin - cos * temp - self.pole_friction * s.theta_dot / ml)
                / (self.pole_half_length
                    * (4.0 / 3.0 - self.pole_mass * cos * (cos - muc * sign * sin) / total_mass))
        };
        // First assume N_c > 0, so sgn(N_c·ẋ) = sgn(ẋ); if the normal force comes out negative,
        // flip the sign and recompute.
        let mut sign = sgn(s.x_dot);
        let mut thdd = theta_acc(sign);
        let mut normal = total_mass * g - ml * (thdd * sin + thd2 * cos);
        if normal < 0.0 {
            sign = -sign;
            thdd = theta_acc(sign);
            normal = total_mass * g - ml * (thdd * sin + thd2 * cos);
        }
        let xdd = (force + ml * thd2 * sin - muc * normal * sgn(normal * s.x_dot)) / total_mass
            - ml * thdd * cos / total_mass;
        (xdd, thdd)
    }

    /// Barto et al.'s 1983 equations; with μ = 0 the same operations as [`Self::florian`].
    #[inline]
    fn barto(&self, s: &CartPoleState, force: f64, sin: f64, cos: f64) -> (f64, f64) {
        let total_mass = self.cart_mass + self.pole_mass;
        let ml = self.pole_mass * self.pole_half_length;
        let g = self.gravity;
        let thd2 = s.theta_dot * s.theta_dot;
        let friction = self.cart_friction * sgn(s.x_dot);
        let temp = (force + ml * thd2 * sin - friction) / total_mass;
        let thdd = (g * sin - cos * temp - self.pole_friction * s.theta_dot / ml)
            / (self.pole_half_length * (4.0 / 3.0 - self.pole_mass * cos * cos / total_mass));
        let xdd = (force + ml * thd2 * sin - friction) / total_mass - ml * thdd * cos / total_mass;
        (xdd, thdd)
    }

    /// Advances `state` by one time step under `force`.
    #[inline(always)]
    pub fn step(&self, state: &CartPoleState, force: f64) -> CartPoleState {
        let (xdd, thdd) = self.accelerations(state, force);
        let dt = self.dt;
        match self.integrator {
            Integrator::Euler => CartPoleState {
                x: state.x + dt * state.x_dot,
                x_dot: state.x_dot + dt * xdd,
                theta: state.theta + dt * state.theta_dot,
                theta_dot: state.theta_dot + dt * thdd,
            },
            Integrator::SemiImplicit => {
                let x_dot = state.x_dot + dt * xdd;
                let theta_dot = state.theta_dot + dt * thdd;
                CartPoleState {
                    x: state.x + dt * x_dot,
                    x_dot,
                    theta: state.theta + dt * theta_dot,
                    theta_dot,
                }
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
        assert_eq!(sgn(0.0), 0.0);
        assert_eq!(sgn(-0.0), 0.0);
        assert_eq!(sgn(-2.0), -1.0);
    }

    #[test]
    fn upright_rest_is_an_equilibrium() {
        let p = CartPoleParams::default();
        let s = p.step(&CartPoleState::default(), 0.0);
        assert_eq!(s, CartPoleState::default());
    }
}
