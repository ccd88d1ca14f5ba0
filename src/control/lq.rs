//! Discrete LQ design for the cart-pole about upright (docs/method.md §3).
//!
//! Linearise about θ = 0 (the Coulomb term dropped, pole friction kept), discretise with
//! A_d = I + A·dt and B_d = B·dt, solve the discrete algebraic Riccati equation by plain
//! iteration, and form K = (R + B_dᵀPB_d)⁻¹B_dᵀPA_d, so that u = −K·s.

use nalgebra::{Matrix4, RowVector4, Vector4};

use crate::env::cartpole::{CartPoleParams, CartPoleState, wrap_angle};

/// State and control weights of the quadratic cost Σ sᵀQs + R·u².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqWeights {
    /// Diagonal of Q for (x, ẋ, θ, θ̇).
    pub q_diag: [f64; 4],
    /// Control weight R.
    pub r: f64,
}

impl Default for LqWeights {
    /// Bryson's rule: 1/(max value)² with 2 m, 2 m/s, 15° and 2 rad/s, and 10 N for the force.
    fn default() -> Self {
        let theta_max = 15f64.to_radians();
        LqWeights {
            q_diag: [0.25, 0.25, 1.0 / (theta_max * theta_max), 0.25],
            r: 0.01,
        }
    }
}

/// Why a design was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LqError {
    /// A weight is negative, zero where it must be positive, or not a number.
    #[error("lq.{field}: {message}")]
    Weights {
        /// `q_diag` or `r`.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The Riccati iteration did not settle.
    #[error(
        "the discrete Riccati iteration did not converge in {iterations} iterations (last relative change {change:.3e}); check the [lq] weights and the [cartpole] parameters"
    )]
    NoConvergence {
        /// Iterations run.
        iterations: usize,
        /// Relative change of P at the last iteration.
        change: f64,
    },
    /// The iteration settled on a gain that does not stabilise the linear model.
    #[error(
        "the LQ gain does not stabilise the linearised cart-pole (largest closed-loop |eigenvalue| {0:.6} ≥ 1); give the angle a positive weight"
    )]
    Unstable(f64),
}

/// The result of a design: every intermediate a control engineer would want to check.
#[derive(Debug, Clone, PartialEq)]
pub struct LqDesign {
    /// Continuous-time A of the linearised model.
    pub a: Matrix4<f64>,
    /// Continuous-time B.
    pub b: Vector4<f64>,
    /// Euler-discretised A_d = I + A·dt.
    pub a_d: Matrix4<f64>,
    /// Euler-discretised B_d = B·dt.
    pub b_d: Vector4<f64>,
    /// The weights used.
    pub weights: LqWeights,
    /// Riccati solution P.
    pub p: Matrix4<f64>,
    /// Gain K (u = −K·s).
    pub k: RowVector4<f64>,
    /// Eigenvalues of A_d − B_d·K as (re, im), sorted by modulus then real part then imaginary part
    /// (descending imaginary part within a conjugate pair).
    pub closed_loop_eigenvalues: Vec<(f64, f64)>,
    /// Largest closed-loop |eigenvalue| (< 1 for a stabilising gain).
    pub max_abs_eigenvalue: f64,
    /// Riccati iterations used.
    pub iterations: usize,
}

/// Most Riccati iterations before giving up.
pub const MAX_RICCATI_ITERATIONS: usize = 1_000_000;
/// Relative change of P (max-norm) at which the iteration is considered converged.
pub const RICCATI_TOLERANCE: f64 = 1e-14;

/// The linearised continuous-time model (A, B) about upright rest.
///
/// From Florian's θ̈ and ẍ with the Coulomb term dropped: with d = l·(4/3 − m_p/M),
/// θ̈ ≈ (g·θ − F/M − μ_p·θ̇/(m_p·l)) / d and ẍ ≈ F/M − (m_p·l/M)·θ̈.
pub fn linearise(p: &CartPoleParams) -> (Matrix4<f64>, Vector4<f64>) {
    let total_mass = p.cart_mass + p.pole_mass;
    let ml = p.pole_mass * p.pole_half_length;
    let d = p.pole_half_length * (4.0 / 3.0 - p.pole_mass / total_mass);
    let th_theta = p.gravity / d;
    let th_thetadot = -p.pole_friction / (ml * d);
    let th_force = -1.0 / (total_mass * d);
    let r = ml / total_mass;
    let a = Matrix4::new(
        0.0,
        1.0,
        0.0,
        0.0, //
        0.0,
        0.0,
        -r * th_theta,
        -r * th_thetadot, //
        0.0,
        0.0,
        0.0,
        1.0, //
        0.0,
        0.0,
        th_theta,
        th_thetadot,
    );
    let b = Vector4::new(0.0, 1.0 / total_mass - r * th_force, 0.0, th_force);
    (a, b)
}

/// Designs the LQ regulator for `params` with `weights`.
pub fn design(params: &CartPoleParams, weights: &LqWeights) -> Result<LqDesign, LqError> {
    if let Some(q) = weights.q_diag.iter().find(|q| !q.is_finite() || **q < 0.0) {
        return Err(LqError::Weights {
            field: "q_diag",
            message: format!(
                "Q must be positive semidefinite: every diagonal entry ≥ 0, found {q}"
            ),
        });
    }
    if !(weights.r.is_finite() && weights.r > 0.0) {
        return Err(LqError::Weights {
            field: "r",
            message: format!("R must be positive definite (> 0), found {}", weights.r),
        });
    }
    let (a, b) = linearise(params);
    let a_d = Matrix4::identity() + a * params.dt;
    let b_d = b * params.dt;
    let q = Matrix4::from_diagonal(&Vector4::from(weights.q_diag));
    let r = weights.r;

    let mut p = q;
    let mut iterations = 0;
    let mut change = f64::INFINITY;
    while iterations < MAX_RICCATI_ITERATIONS {
        iterations += 1;
        let pb = p * b_d;
        let s = r + (b_d.transpose() * pb)[0];
        let bpa = b_d.transpose() * p * a_d;
        let next = q + a_d.transpose() * p * a_d - (a_d.transpose() * pb) * bpa / s;
        let next = (next + next.transpose()) * 0.5;
        let scale = next.amax().max(f64::MIN_POSITIVE);
        change = (next - p).amax() / scale;
        p = next;
        if !change.is_finite() {
            break;
        }
        if change < RICCATI_TOLERANCE {
            break;
        }
    }
    // `change` may be NaN after a blow-up; only a finite small change counts as converged.
    if change.is_nan() || change >= RICCATI_TOLERANCE {
        return Err(LqError::NoConvergence { iterations, change });
    }
    let s = r + (b_d.transpose() * p * b_d)[0];
    let k: RowVector4<f64> = b_d.transpose() * p * a_d / s;
    let closed = a_d - b_d * k;
    let mut eig: Vec<(f64, f64)> = closed
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect();
    eig.sort_by(|x, y| {
        let mx = x.0.hypot(x.1);
        let my = y.0.hypot(y.1);
        mx.total_cmp(&my)
            .then(x.0.total_cmp(&y.0))
            .then(y.1.total_cmp(&x.1))
    });
    let max_abs = eig.iter().map(|z| z.0.hypot(z.1)).fold(0.0, f64::max);
    if max_abs >= 1.0 {
        return Err(LqError::Unstable(max_abs));
    }
    Ok(LqDesign {
        a,
        b,
        a_d,
        b_d,
        weights: *weights,
        p,
        k,
        closed_loop_eigenvalues: eig,
        max_abs_eigenvalue: max_abs,
        iterations,
    })
}

/// How the LQ command becomes a force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LqVariant {
    /// u = −K·s as is (the paper's LQ, which asks for far more than 10 N).
    Unclamped,
    /// u clamped to ±force magnitude.
    Clamped,
    /// The available action nearest to u: +F if u > F/2, −F if u < −F/2, else 0.
    Nearest,
}

/// The state-feedback law u = −K·s, with θ wrapped to [−π, π).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqController {
    /// Gain K.
    pub k: [f64; 4],
    /// Force magnitude of the actions (N), for clamping and the nearest action.
    pub force_magnitude: f64,
}

impl LqController {
    /// The controller of a design.
    pub fn new(design: &LqDesign, force_magnitude: f64) -> Self {
        LqController {
            k: [design.k[0], design.k[1], design.k[2], design.k[3]],
            force_magnitude,
        }
    }

    /// The raw command u = −K·s.
    #[inline]
    pub fn command(&self, s: &CartPoleState) -> f64 {
        let theta = wrap_angle(s.theta);
        -(self.k[0] * s.x + self.k[1] * s.x_dot + self.k[2] * theta + self.k[3] * s.theta_dot)
    }

    /// The action index (0: −F, 1: 0, 2: +F) nearest to `u`.
    #[inline]
    pub fn nearest_action(&self, u: f64) -> usize {
        let half = 0.5 * self.force_magnitude;
        if u > half {
            2
        } else if u < -half {
            0
        } else {
            1
        }
    }

    /// The force of `variant` at `s`.
    pub fn force(&self, s: &CartPoleState, variant: LqVariant) -> f64 {
        let u = self.command(s);
        match variant {
            LqVariant::Unclamped => u,
            LqVariant::Clamped => u.clamp(-self.force_magnitude, self.force_magnitude),
            LqVariant::Nearest => {
                crate::env::cartpole::forces(self.force_magnitude)[self.nearest_action(u)]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_or_zero_weights_are_refused() {
        let p = CartPoleParams::default();
        let w = LqWeights {
            r: 0.0,
            ..LqWeights::default()
        };
        assert!(matches!(
            design(&p, &w),
            Err(LqError::Weights { field: "r", .. })
        ));
        let mut w = LqWeights::default();
        w.q_diag[2] = -1.0;
        assert!(matches!(
            design(&p, &w),
            Err(LqError::Weights {
                field: "q_diag",
                ..
            })
        ));
    }

    #[test]
    fn zero_state_weight_does_not_stabilise() {
        let p = CartPoleParams::default();
        let w = LqWeights {
            q_diag: [0.0; 4],
            r: 1.0,
        };
        assert!(matches!(design(&p, &w), Err(LqError::Unstable(_))));
    }

    #[test]
    fn nearest_action_thresholds_at_half_force() {
        let c = LqController {
            k: [0.0; 4],
            force_magnitude: 10.0,
        };
        assert_eq!(c.nearest_action(5.0), 1);
        assert_eq!(c.nearest_action(5.01), 2);
        assert_eq!(c.nearest_action(-5.01), 0);
    }
}
