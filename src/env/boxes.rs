//! The "boxes" discretisation of the cart-pole state (docs/method.md §3).
//!
//! One agent, one table: the balancing boxes (|θ| ≤ 15°) come first, then the swing-up boxes.
//! Edges are left-closed: the bin index of a value is the number of edges ≤ value, so values past
//! the outer edges fall in the outer bins. The defaults give 270 + 12 705 = 12 975 states.

use super::cartpole::{CartPoleState, wrap, wrap_angle};
use crate::lanes::{Lanes, Mask, Real, Scalar, Word};

/// Half width of the balancing region and of the LQ supervisor's region: 15°.
pub const UPRIGHT_LIMIT_DEG: f64 = 15.0;

/// Bin edges of one region, in the units a user writes them in (m, m/s, degrees, degrees/s or
/// rad/s as documented per field).
#[derive(Debug, Clone, PartialEq)]
pub struct BalanceEdges {
    /// Cart position edges (m).
    pub x: Vec<f64>,
    /// Cart velocity edges (m/s).
    pub x_dot: Vec<f64>,
    /// Pole angle edges (degrees).
    pub theta_deg: Vec<f64>,
    /// Pole angular velocity edges (degrees/s).
    pub theta_dot_deg: Vec<f64>,
}

/// Bin edges of the swing-up region (|θ| > 15°).
#[derive(Debug, Clone, PartialEq)]
pub struct SwingUpEdges {
    /// Cart position edges (m).
    pub x: Vec<f64>,
    /// Cart velocity edges (m/s).
    pub x_dot: Vec<f64>,
    /// Number of equal angle bins over the 330° outside the balancing region.
    pub theta_bins: usize,
    /// Pole angular velocity edges (rad/s).
    pub theta_dot: Vec<f64>,
}

/// The named box layouts a spec can choose (`[cartpole] boxes`, or the `boxes` axis).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, PartialOrd, Ord, Hash)]
pub enum BoxesPreset {
    /// The paper's 270 balancing boxes (docs/method.md §3).
    #[default]
    Default,
    /// Finer balancing boxes (630): the 75°/s impulse and a fast swing-through, and a cart at
    /// 0.6 m/s and one at 1.35 m/s, fall in different boxes (docs/method.md §3, "Finer boxes").
    Fine,
}
crate::named!(BoxesPreset, "box layout", { Default => "default", Fine => "fine" });

impl BalanceEdges {
    /// The balancing edges of `preset`.
    pub fn preset(preset: BoxesPreset) -> Self {
        match preset {
            BoxesPreset::Default => BalanceEdges::default(),
            BoxesPreset::Fine => BalanceEdges {
                x: vec![-0.8, 0.8],
                x_dot: vec![-1.0, -0.5, 0.5, 1.0],
                theta_deg: vec![-6.0, -1.0, 0.0, 1.0, 6.0],
                theta_dot_deg: vec![-100.0, -50.0, -15.0, 15.0, 50.0, 100.0],
            },
        }
    }
}

impl Default for BalanceEdges {
    fn default() -> Self {
        BalanceEdges {
            x: vec![-0.8, 0.8],
            x_dot: vec![-0.5, 0.5],
            theta_deg: vec![-6.0, -1.0, 0.0, 1.0, 6.0],
            theta_dot_deg: vec![-50.0, -15.0, 15.0, 50.0],
        }
    }
}

impl Default for SwingUpEdges {
    fn default() -> Self {
        SwingUpEdges {
            x: vec![-1.5, -0.5, 0.5, 1.5],
            x_dot: vec![-3.0, -1.5, -0.5, 0.5, 1.5, 3.0],
            theta_bins: 33,
            theta_dot: vec![-6.0, -4.0, -2.5, -1.5, -0.5, 0.5, 1.5, 2.5, 4.0, 6.0],
        }
    }
}

/// The discretiser: maps a continuous state to one of [`Boxes::n_states`] indices.
#[derive(Debug, Clone, PartialEq)]
pub struct Boxes {
    // Edges converted to SI (radians) once, so `index` does no unit conversion per step.
    balance: [Vec<f64>; 4],
    swingup: [Vec<f64>; 3],
    swingup_theta_bins: usize,
    upright_limit: f64,
    n_balance: usize,
    n_states: usize,
}

/// Why a set of edges was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct EdgeError {
    /// The offending field, e.g. `balance.theta_deg`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

fn check_edges(field: &str, edges: &[f64]) -> Result<(), EdgeError> {
    if edges.iter().any(|e| !e.is_finite()) {
        return Err(EdgeError {
            field: field.into(),
            message: "edges must be finite numbers".into(),
        });
    }
    if edges.windows(2).any(|w| w[0] >= w[1]) {
        return Err(EdgeError {
            field: field.into(),
            message: "edges must be strictly increasing".into(),
        });
    }
    Ok(())
}

/// Number of edges ≤ value in every lane: the left-closed bin index (each mask subtracted as
/// the all-bits word it is, −1 where it holds).
#[inline(always)]
fn bins<L: Lanes>(edges: &[f64], v: L::F) -> L::U {
    edges.iter().fold(L::U::splat(0), |count, &e| {
        count.sub(L::mask_word(L::F::splat(e).less_eq(v)))
    })
}

/// Degrees per radian, as `f64::to_degrees` multiplies by it (the division is correctly
/// rounded, so this is the same constant).
const DEGREES_PER_RADIAN: f64 = 180.0 / std::f64::consts::PI;

impl Boxes {
    /// Builds the discretiser, checking that every edge list is strictly increasing.
    pub fn new(balance: &BalanceEdges, swingup: &SwingUpEdges) -> Result<Self, EdgeError> {
        check_edges("balance.x", &balance.x)?;
        check_edges("balance.x_dot", &balance.x_dot)?;
        check_edges("balance.theta_deg", &balance.theta_deg)?;
        check_edges("balance.theta_dot_deg", &balance.theta_dot_deg)?;
        check_edges("swingup.x", &swingup.x)?;
        check_edges("swingup.x_dot", &swingup.x_dot)?;
        check_edges("swingup.theta_dot", &swingup.theta_dot)?;
        if swingup.theta_bins == 0 {
            return Err(EdgeError {
                field: "swingup.theta_bins".into(),
                message: "needs at least one bin".into(),
            });
        }
        let deg = |v: &[f64]| v.iter().map(|d| d.to_radians()).collect::<Vec<_>>();
        let balance = [
            balance.x.clone(),
            balance.x_dot.clone(),
            deg(&balance.theta_deg),
            deg(&balance.theta_dot_deg),
        ];
        let swingup_edges = [
            swingup.x.clone(),
            swingup.x_dot.clone(),
            swingup.theta_dot.clone(),
        ];
        let n_balance = balance.iter().map(|e| e.len() + 1).product();
        let n_swingup = (swingup.x.len() + 1)
            * (swingup.x_dot.len() + 1)
            * swingup.theta_bins
            * (swingup.theta_dot.len() + 1);
        Ok(Boxes {
            balance,
            swingup: swingup_edges,
            swingup_theta_bins: swingup.theta_bins,
            upright_limit: UPRIGHT_LIMIT_DEG.to_radians(),
            n_balance,
            n_states: n_balance + n_swingup,
        })
    }

    /// The paper's boxes: 270 balancing + 12 705 swing-up states.
    pub fn paper() -> Self {
        Boxes::new(&BalanceEdges::default(), &SwingUpEdges::default())
            .expect("the default edges are valid")
    }

    /// Width in degrees of one swing-up angle bin.
    #[inline(always)]
    fn theta_width(&self) -> f64 {
        (360.0 - 2.0 * UPRIGHT_LIMIT_DEG) / self.swingup_theta_bins as f64
    }

    /// Total number of discrete states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of balancing states (they come first).
    #[inline]
    pub fn n_balance_states(&self) -> usize {
        self.n_balance
    }

    /// Whether `state` is in the upright region U (|θ| ≤ 15° after wrapping).
    #[inline]
    pub fn is_upright(&self, state: &CartPoleState) -> bool {
        wrap_angle(state.theta).abs() <= self.upright_limit
    }

    /// The discrete state of `state`.
    #[inline(always)]
    pub fn index(&self, state: &CartPoleState) -> usize {
        self.index_of::<Scalar>(state.to_array()) as usize
    }

    /// The discrete state of every lane's `[x, ẋ, θ, θ̇]`, in integer arithmetic; each part
    /// is computed only when some lane needs it (it is selected lane by lane).
    #[inline(always)]
    pub fn index_of<L: Lanes>(&self, [x, x_dot, t, theta_dot]: [L::F; 4]) -> L::U {
        let theta = wrap(t);
        let upright = theta.abs().less_eq(L::F::splat(self.upright_limit));
        // index · (edges + 1) + bin: the next component's place in the mixed-radix index.
        let place = |index: L::U, e: &[f64], bin: L::U| {
            index.mul_lo32(L::U::splat((e.len() + 1) as u64)).add(bin)
        };
        let zero = L::U::splat(0);
        let balance = if upright.any() {
            let [bx, bxd, bth, bthd] = &self.balance;
            let i = place(bins::<L>(bx, x), bxd, bins::<L>(bxd, x_dot));
            let i = place(i, bth, bins::<L>(bth, theta));
            place(i, bthd, bins::<L>(bthd, theta_dot))
        } else {
            zero
        };
        let swingup = if upright.all() {
            zero
        } else {
            let [sx, sxd, sthd] = &self.swingup;
            // ψ = θ mod 360° lies in (15°, 345°); the bins split that 330° span evenly.
            let psi = theta * L::F::splat(DEGREES_PER_RADIAN);
            let psi = L::F::select(psi.less(L::F::splat(0.0)), psi + L::F::splat(360.0), psi);
            // Truncated toward zero, negatives (and NaN) taken to 0, at most the last bin.
            let bin = L::integer(
                ((psi - L::F::splat(UPRIGHT_LIMIT_DEG)) / L::F::splat(self.theta_width())).trunc(),
            );
            let last = L::U::splat(self.swingup_theta_bins as u64 - 1);
            let bin = L::U::select(zero.greater(bin), zero, bin);
            let bin = L::U::select(bin.greater(last), last, bin);
            let i = place(bins::<L>(sx, x), sxd, bins::<L>(sxd, x_dot));
            let i = i
                .mul_lo32(L::U::splat(self.swingup_theta_bins as u64))
                .add(bin);
            L::U::splat(self.n_balance as u64).add(place(i, sthd, bins::<L>(sthd, theta_dot)))
        };
        L::U::select(upright, balance, swingup)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_boxes_count_12975_states() {
        let b = Boxes::paper();
        assert_eq!(b.n_balance_states(), 270);
        assert_eq!(b.n_states(), 270 + 12_705);
    }

    #[test]
    fn fine_boxes_count_630_balancing_states() {
        let b = Boxes::new(
            &BalanceEdges::preset(BoxesPreset::Fine),
            &SwingUpEdges::default(),
        )
        .unwrap();
        assert_eq!(b.n_balance_states(), 3 * 5 * 6 * 7);
        assert_eq!(b.n_states(), 630 + 12_705);
        // The 75°/s impulse and a 150°/s swing-through no longer share a box.
        let s = |v: f64| CartPoleState::new(0.0, 0.0, 0.0, v.to_radians());
        assert_ne!(b.index(&s(75.0)), b.index(&s(150.0)));
        assert_eq!(
            Boxes::paper().index(&s(75.0)),
            Boxes::paper().index(&s(150.0))
        );
    }

    #[test]
    fn edges_are_left_closed() {
        let bin = |v| bins::<Scalar>(&[-0.8, 0.8], v);
        assert_eq!(bin(-0.8), 1);
        assert_eq!(bin(-0.800_000_1), 0);
        assert_eq!(bin(0.8), 2);
        assert_eq!(bin(100.0), 2);
    }

    #[test]
    fn degrees_are_those_of_to_degrees() {
        let mut x = -400.0f64;
        while x < 400.0 {
            assert_eq!(
                (x * DEGREES_PER_RADIAN).to_bits(),
                x.to_degrees().to_bits(),
                "{x}"
            );
            x += 0.000_913;
        }
    }

    #[test]
    fn hanging_is_the_centre_theta_bin() {
        let b = Boxes::paper();
        let hanging = CartPoleState::hanging();
        // x bin 2 (of 5), ẋ bin 3 (of 7), θ bin 16 (of 33), θ̇ bin 5 (of 11).
        let expected = 270 + ((2 * 7 + 3) * 33 + 16) * 11 + 5;
        assert_eq!(b.index(&hanging), expected);
        // The same state one full turn later maps to the same box.
        let turned =
            CartPoleState::new(0.0, 0.0, std::f64::consts::PI + std::f64::consts::TAU, 0.0);
        assert_eq!(b.index(&turned), expected);
    }

    #[test]
    fn upright_rest_is_a_balancing_box() {
        let b = Boxes::paper();
        let i = b.index(&CartPoleState::default());
        // x bin 1, ẋ bin 1, θ bin 3 (0 ≤ 0 < 1°), θ̇ bin 2.
        assert_eq!(i, ((3 + 1) * 6 + 3) * 5 + 2);
        assert!(i < 270);
    }

    #[test]
    fn every_index_is_in_range() {
        let b = Boxes::paper();
        for k in 0..10_000 {
            let t = f64::from(k);
            let s = CartPoleState::new(
                (t * 0.37).sin() * 3.0,
                (t * 0.11).cos() * 5.0,
                t * 0.013 - 60.0,
                (t * 0.07).sin() * 9.0,
            );
            assert!(b.index(&s) < b.n_states());
        }
    }

    #[test]
    fn unsorted_edges_are_refused() {
        let e = BalanceEdges {
            x: vec![0.8, -0.8],
            ..BalanceEdges::default()
        };
        let err = Boxes::new(&e, &SwingUpEdges::default()).unwrap_err();
        assert_eq!(err.field, "balance.x");
    }
}
