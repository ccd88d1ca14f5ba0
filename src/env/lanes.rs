//! The cart-pole physics and box index over several independent states at once.
//!
//! The scalar step is bound by its own latency and by the number of instructions per state, not
//! by any one unit, so interleaving scalar runs buys nothing; doing the same arithmetic on
//! [`LANES`] states in one vector instruction does. Every function here performs, lane by lane,
//! exactly the IEEE operations of its scalar counterpart ([`CartPoleParams::step`],
//! [`Boxes::index`], [`sin_cos`](super::trig::sin_cos)) in the same order, with branches replaced
//! by selects, and parts no lane needs skipped: the results are the same bits (`tests/lanes.rs`
//! compares them over hundreds of thousands of states, on every instruction set the processor
//! has).
//!
//! The arithmetic is written on a small lane type ([`V`]) whose every operation is straight-line
//! code over a fixed-size array, which the compiler turns into vector instructions for whatever
//! the target offers; [`crate::train::lanes`] runs it from a copy compiled for AVX2 when the
//! processor has it ([`Isa`]).

use super::boxes::Boxes;
use super::cartpole::{CartPoleParams, CartPoleState, Friction, Integrator};
use super::trig;

/// How many states advance at once: eight `f64`, two AVX2 registers, so two independent chains
/// hide each other's latency. Measured on whole swing-up trainings: 8 lanes take 19% less CPU
/// than 4, and 16 lanes (their eight Q-tables and registers no longer fit) 85% more.
pub const LANES: usize = 8;

/// The instruction sets a set of lanes can run on; every one gives the same bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64, NEON on aarch64).
    Baseline,
    /// x86-64 with AVX2: the lanes in two 256-bit registers. (AVX-512, one register for all
    /// eight, measured 12% slower per step than AVX2 on an AVX-512 Xeon, so it is not offered.)
    Avx2,
}

impl Isa {
    /// Every instruction set this processor has, the fastest last.
    pub fn available() -> Vec<Isa> {
        let mut isas = vec![Isa::Baseline];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                isas.push(Isa::Avx2);
            }
        }
        isas
    }

    /// The fastest instruction set this processor has.
    pub fn best() -> Isa {
        *Isa::available()
            .last()
            .expect("the baseline is always there")
    }
}

/// One step of every lane and the boxes they land in, on the instruction set `isa` (what the
/// lane trainings do each tick; for tests and benchmarks).
///
/// # Panics
/// If this processor lacks `isa`.
pub fn step_and_index_on(
    isa: Isa,
    params: &CartPoleParams,
    boxes: &Boxes,
    s: &mut LaneStates,
    force: &Lane,
) -> [usize; LANES] {
    assert!(
        Isa::available().contains(&isa),
        "this processor has no {isa:?}"
    );
    #[inline(always)]
    fn body(
        params: &CartPoleParams,
        boxes: &Boxes,
        s: &mut LaneStates,
        force: &Lane,
    ) -> [usize; LANES] {
        step(params, s, force);
        index(boxes, s)
    }
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn avx2(
        params: &CartPoleParams,
        boxes: &Boxes,
        s: &mut LaneStates,
        force: &Lane,
    ) -> [usize; LANES] {
        body(params, boxes, s, force)
    }
    match isa {
        Isa::Baseline => body(params, boxes, s, force),
        // SAFETY: the processor has the instruction set (asserted above).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { avx2(params, boxes, s, force) },
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("x86-64 only"),
    }
}

/// One value per lane.
pub type Lane = [f64; LANES];

/// [`LANES`] cart-pole states, component by component (structure of arrays).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaneStates {
    /// Cart positions (m).
    pub x: Lane,
    /// Cart velocities (m/s).
    pub x_dot: Lane,
    /// Pole angles (rad), unwrapped.
    pub theta: Lane,
    /// Pole angular velocities (rad/s).
    pub theta_dot: Lane,
}

impl LaneStates {
    /// The state of lane `i`.
    #[inline(always)]
    pub fn get(&self, i: usize) -> CartPoleState {
        CartPoleState::new(self.x[i], self.x_dot[i], self.theta[i], self.theta_dot[i])
    }

    /// Sets lane `i` to `s`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, s: &CartPoleState) {
        self.x[i] = s.x;
        self.x_dot[i] = s.x_dot;
        self.theta[i] = s.theta;
        self.theta_dot[i] = s.theta_dot;
    }
}

/// One `f64` per lane, with the arithmetic done lane by lane (straight-line code the compiler
/// turns into vector instructions).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(align(32))]
pub struct V(pub Lane);

/// One comparison result per lane, as a vector unit keeps it: all bits set (true) or clear.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(align(32))]
pub struct M([u64; LANES]);

macro_rules! lanewise {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl std::ops::$trait for V {
            type Output = V;
            #[inline(always)]
            fn $method(self, o: V) -> V {
                V(std::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
        impl std::ops::$trait<f64> for V {
            type Output = V;
            #[inline(always)]
            fn $method(self, o: f64) -> V {
                self.$method(V::splat(o))
            }
        }
        impl std::ops::$trait<V> for f64 {
            type Output = V;
            #[inline(always)]
            fn $method(self, o: V) -> V {
                V::splat(self).$method(o)
            }
        }
    )*};
}
lanewise!(Add add +, Sub sub -, Mul mul *, Div div /);

impl std::ops::Neg for V {
    type Output = V;
    #[inline(always)]
    fn neg(self) -> V {
        self.map(|v| -v)
    }
}

impl V {
    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: f64) -> V {
        V([v; LANES])
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> V {
        V(std::array::from_fn(|i| f(self.0[i])))
    }

    #[inline(always)]
    fn cmp(self, o: V, f: impl Fn(f64, f64) -> bool) -> M {
        M(std::array::from_fn(|i| {
            if f(self.0[i], o.0[i]) { u64::MAX } else { 0 }
        }))
    }

    #[inline(always)]
    fn lt(self, o: V) -> M {
        self.cmp(o, |a, b| a < b)
    }

    #[inline(always)]
    fn le(self, o: V) -> M {
        self.cmp(o, |a, b| a <= b)
    }

    #[inline(always)]
    fn ge(self, o: V) -> M {
        self.cmp(o, |a, b| a >= b)
    }

    #[inline(always)]
    fn eq(self, o: V) -> M {
        self.cmp(o, |a, b| a == b)
    }
}

impl M {
    /// `a` where the mask holds, `b` elsewhere.
    #[inline(always)]
    fn select(self, a: V, b: V) -> V {
        let m = self.0;
        V(std::array::from_fn(|i| {
            f64::from_bits((m[i] & a.0[i].to_bits()) | (!m[i] & b.0[i].to_bits()))
        }))
    }

    #[inline(always)]
    fn or(self, o: M) -> M {
        M(std::array::from_fn(|i| self.0[i] | o.0[i]))
    }

    #[inline(always)]
    fn and(self, o: M) -> M {
        M(std::array::from_fn(|i| self.0[i] & o.0[i]))
    }

    #[inline(always)]
    fn all(self) -> bool {
        self.0.iter().fold(u64::MAX, |a, &b| a & b) == u64::MAX
    }

    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |a, &b| a | b) != 0
    }
}

/// sgn with sgn(0) = 0 (the scalar `sgn` of the cart-pole): 1, −1 or +0.
#[inline(always)]
fn sgn(v: V) -> V {
    let zero = V::splat(0.0);
    v.lt(zero).select(V::splat(-1.0), zero) + zero.lt(v).select(V::splat(1.0), zero)
}

/// [`trig::sin_cos`] of every lane: the same reduction and kernels; the quadrant is taken from
/// the rounded multiple n as n − 4·⌊n/4⌋ (exact for an integral n) instead of an integer cast,
/// which has no vector form before AVX-512, and the signs are applied by selects.
#[inline(always)]
pub fn sin_cos(x: V) -> (V, V) {
    // `f64::round` is `round_half_away` (tested bit for bit in `trig`), and has a vector form
    // wherever SSE4.1 or NEON is there.
    let n = x.map(|x| trig::quadrants(x).round());
    let mut sin_r = V::splat(0.0);
    let mut cos_r = V::splat(0.0);
    for i in 0..LANES {
        (sin_r.0[i], cos_r.0[i]) = trig::kernel(trig::reduce(x.0[i], n.0[i]));
    }
    let q = n - 4.0 * (n * 0.25).map(f64::floor);
    let (one, two, three) = (V::splat(1.0), V::splat(2.0), V::splat(3.0));
    let swap = q.eq(one).or(q.eq(three));
    let (s, c) = (swap.select(cos_r, sin_r), swap.select(sin_r, cos_r));
    let sin = q.ge(two).select(-s, s);
    let cos = q.eq(one).or(q.eq(two)).select(-c, c);
    (sin, cos)
}

/// [`CartPoleParams::step`] for every lane, each under its own force.
#[inline(always)]
pub fn step(params: &CartPoleParams, s: &mut LaneStates, force: &Lane) {
    let (x, x_dot, theta, theta_dot) = (V(s.x), V(s.x_dot), V(s.theta), V(s.theta_dot));
    let (sin, cos) = sin_cos(theta);
    let force = V(*force);
    let (xdd, thdd) = match params.friction {
        Friction::Florian => florian(params, x_dot, theta_dot, force, sin, cos),
        Friction::Barto => barto(params, x_dot, theta_dot, force, sin, cos),
    };
    let dt = params.dt;
    let next = match params.integrator {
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
    };
    [s.x, s.x_dot, s.theta, s.theta_dot] = next.map(|v| v.0);
}

/// The force-independent parts of Florian's equations, shared by both signs of the normal force.
#[derive(Clone, Copy)]
struct Florian {
    total_mass: f64,
    ml: f64,
    g: f64,
    muc: f64,
    l: f64,
    mp: f64,
    thd2: V,
    /// μ_p·θ̇/(m_p·l).
    pole: V,
    force: V,
    sin: V,
    cos: V,
}

impl Florian {
    /// θ̈ under the sign `sign` of N_c·ẋ (the scalar closure `theta_acc`).
    #[inline(always)]
    fn theta_acc(&self, sign: V) -> V {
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
            / (l * (4.0 / 3.0 - mp * cos * (cos - muc * sign * sin) / total_mass))
    }

    /// The normal force N_c under θ̈ = `thdd`.
    #[inline(always)]
    fn normal(&self, thdd: V) -> V {
        self.total_mass * self.g - self.ml * (thdd * self.sin + self.thd2 * self.cos)
    }
}

/// The scalar `florian`, lane by lane; the second evaluation (normal force negative) is done
/// for every lane when any lane needs it, and kept only where it was needed.
#[inline(always)]
fn florian(p: &CartPoleParams, x_dot: V, theta_dot: V, force: V, sin: V, cos: V) -> (V, V) {
    let ml = p.pole_mass * p.pole_half_length;
    let f = Florian {
        total_mass: p.cart_mass + p.pole_mass,
        ml,
        g: p.gravity,
        muc: p.cart_friction,
        l: p.pole_half_length,
        mp: p.pole_mass,
        thd2: theta_dot * theta_dot,
        pole: p.pole_friction * theta_dot / ml,
        force,
        sin,
        cos,
    };
    let sign = sgn(x_dot);
    let mut thdd = f.theta_acc(sign);
    let mut normal = f.normal(thdd);
    let negative = normal.lt(V::splat(0.0));
    if negative.any() {
        let thdd_flipped = f.theta_acc(-sign);
        thdd = negative.select(thdd_flipped, thdd);
        normal = negative.select(f.normal(thdd_flipped), normal);
    }
    let xdd = (force + ml * f.thd2 * sin - f.muc * normal * sgn(normal * x_dot)) / f.total_mass
        - ml * thdd * cos / f.total_mass;
    (xdd, thdd)
}

/// The scalar `barto`, lane by lane.
#[inline(always)]
fn barto(p: &CartPoleParams, x_dot: V, theta_dot: V, force: V, sin: V, cos: V) -> (V, V) {
    let total_mass = p.cart_mass + p.pole_mass;
    let ml = p.pole_mass * p.pole_half_length;
    let g = p.gravity;
    let thd2 = theta_dot * theta_dot;
    let friction = p.cart_friction * sgn(x_dot);
    let temp = (force + ml * thd2 * sin - friction) / total_mass;
    let thdd = (g * sin - cos * temp - p.pole_friction * theta_dot / ml)
        / (p.pole_half_length * (4.0 / 3.0 - p.pole_mass * cos * cos / total_mass));
    let xdd = (force + ml * thd2 * sin - friction) / total_mass - ml * thdd * cos / total_mass;
    (xdd, thdd)
}

/// Number of edges ≤ value, lane by lane (the scalar `bin`), as an exact small float.
#[inline(always)]
fn bins(edges: &[f64], v: V) -> V {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    edges.iter().fold(zero, |count, &e| {
        count + V::splat(e).le(v).select(one, zero)
    })
}

/// [`Boxes::index`] of every lane. The index arithmetic is done in floats (exact: every
/// intermediate is an integer far below 2⁵³) and converted once at the end.
#[inline(always)]
pub fn index(boxes: &Boxes, s: &LaneStates) -> [usize; LANES] {
    use std::f64::consts::{PI, TAU};
    let (x, x_dot, t, theta_dot) = (V(s.x), V(s.x_dot), V(s.theta), V(s.theta_dot));
    let in_range = V::splat(-PI).le(t).and(t.lt(V::splat(PI)));
    // Each part is computed only when some lane needs it (it is selected lane by lane).
    let theta = if in_range.all() {
        t
    } else {
        let wrapped = t - TAU * ((t + PI) / TAU).map(f64::floor);
        let wrapped = wrapped.ge(V::splat(PI)).select(wrapped - TAU, wrapped);
        in_range.select(t, wrapped)
    };
    let layout = boxes.layout();
    let upright = theta.map(f64::abs).le(V::splat(layout.upright_limit));
    let n = |e: &[f64]| (e.len() + 1) as f64;
    let zero = V::splat(0.0);
    let balance = if upright.any() {
        let [bx, bxd, bth, bthd] = layout.balance;
        ((bins(bx, x) * n(bxd) + bins(bxd, x_dot)) * n(bth) + bins(bth, theta)) * n(bthd)
            + bins(bthd, theta_dot)
    } else {
        zero
    };
    let swingup = if upright.all() {
        zero
    } else {
        let [sx, sxd, sthd] = layout.swingup;
        let theta_bins = layout.theta_bins as f64;
        let psi = theta.map(f64::to_degrees);
        let psi = psi.lt(zero).select(psi + 360.0, psi);
        // `as usize` truncates and takes negatives (and NaN) to 0: trunc, then max with 0.
        let sth = ((psi - super::boxes::UPRIGHT_LIMIT_DEG) / layout.theta_width)
            .map(|v| v.trunc().max(0.0).min(theta_bins - 1.0));
        layout.n_balance as f64
            + ((bins(sx, x) * n(sxd) + bins(sxd, x_dot)) * theta_bins + sth) * n(sthd)
            + bins(sthd, theta_dot)
    };
    upright
        .select(balance, swingup)
        .0
        .map(|v| v as i32 as usize)
}
