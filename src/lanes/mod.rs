//! Lanes: arithmetic written once over one value or several at a time.
//!
//! The cart-pole physics, its box index, the portable `sin_cos`, the learner's ε-greedy choice
//! with its ties, the bootstrap target and the update are each written once, generic over the
//! traits of this module, and instantiated at width 1 (plain `f64`, `u64` and `bool`:
//! [`Scalar`]) and at a lane width ([`Wide`]: fixed-size arrays whose straight-line arithmetic
//! the compiler turns into vector instructions for whatever the target offers), in the manner
//! of rapier/parry's code generic over `SimdReal`.
//!
//! Every operation is the IEEE operation of its scalar counterpart, lane by lane, with branches
//! replaced by selects: a run's bits never depend on the width it was computed at, nor on the
//! instruction set (`tests/lanes.rs`, `tests/grid_lanes.rs`).
//!
//! * [`Mask`]: one truth value per lane; [`Real`]: one `f64` per lane; [`Word`]: one `u64` per
//!   lane; [`Lanes`] bundles the three of one width.
//! * [`Isa`] and [`dispatch`]: the one place that picks an instruction set. A [`Kernel`] is
//!   compiled once per instruction set and run on the fastest the processor has (or the one
//!   `SRL_ISA` names).
//! * [`rng`]: xoshiro256++ and rand's range draw over lanes.

use std::fmt::Debug;
use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

#[cfg(target_arch = "x86_64")]
mod avx2;
mod portable;
pub mod rng;
mod scalar;

pub use portable::{Bits, Floats, Masks, Wide};
pub use scalar::Scalar;

/// One truth value per lane.
pub trait Mask:
    Copy
    + Debug
    + BitAnd<Output = Self>
    + BitOr<Output = Self>
    + BitXor<Output = Self>
    + Not<Output = Self>
{
    /// How many lanes.
    const WIDTH: usize;
    /// Every lane `b`.
    fn splat(b: bool) -> Self;
    /// Lane `i` from `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> bool) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> bool;
    /// `self` with lane `i` set to `b`.
    #[inline(always)]
    fn with_lane(self, i: usize, b: bool) -> Self {
        let lane = Self::from_fn(|l| l == i);
        (self & !lane) | (lane & Self::splat(b))
    }
    /// Whether any lane holds.
    fn any(self) -> bool;
    /// Whether every lane holds.
    fn all(self) -> bool;
    /// Bit `i` set where lane `i` holds.
    fn bits(self) -> u32;
    /// `self & !other`.
    #[inline(always)]
    fn and_not(self, other: Self) -> Self {
        self & !other
    }
}

/// One `f64` per lane, with IEEE arithmetic lane by lane.
///
/// Methods are named apart from `PartialOrd`'s (`less`, not `lt`), so that nothing reads as a
/// comparison of whole values.
pub trait Real:
    Copy
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The lanes' truth values.
    type Mask: Mask;
    /// How many lanes.
    const WIDTH: usize;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lane `i` from `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> f64;
    /// Every lane, into `out` (one element per lane).
    fn store(self, out: &mut [f64]);
    /// `self` with lane `i` set to `v`.
    #[inline(always)]
    fn with_lane(self, i: usize, v: f64) -> Self {
        Self::select(Self::Mask::from_fn(|l| l == i), Self::splat(v), self)
    }
    /// `self < other`, lane by lane.
    fn less(self, other: Self) -> Self::Mask;
    /// `self <= other`.
    fn less_eq(self, other: Self) -> Self::Mask;
    /// `self > other`.
    fn greater(self, other: Self) -> Self::Mask;
    /// `self >= other`.
    fn greater_eq(self, other: Self) -> Self::Mask;
    /// `self == other` (so −0 equals +0, and NaN nothing).
    fn equal(self, other: Self) -> Self::Mask;
    /// `yes` where `mask` holds, `no` elsewhere.
    fn select(mask: Self::Mask, yes: Self, no: Self) -> Self;
    /// `if self > other { self } else { other }`, lane by lane: one `maxpd`. It differs from
    /// `f64::max` only for a NaN and in which zero it returns for −0 and +0.
    fn max(self, other: Self) -> Self;
    /// The largest integer ≤ each lane. This and the two below are exact for magnitudes below
    /// 2⁵¹ (beyond, and for NaN, the result is unspecified: at width 1 they go through an
    /// integer, since baseline x86-64 has no rounding instruction).
    fn floor(self) -> Self;
    /// Each lane rounded to the nearest integer, halves away from zero (`f64::round`).
    fn round(self) -> Self;
    /// Each lane with its fraction dropped (`f64::trunc`).
    fn trunc(self) -> Self;
    /// Each lane's magnitude.
    fn abs(self) -> Self;
}

/// One `u64` per lane: wrapping integer arithmetic and bit operations.
pub trait Word: Copy + Debug {
    /// The lanes' truth values.
    type Mask: Mask;
    /// How many lanes.
    const WIDTH: usize;
    /// Every lane `v`.
    fn splat(v: u64) -> Self;
    /// Lane `i` from `f(i)`.
    fn from_fn(f: impl FnMut(usize) -> u64) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> u64;
    /// Every lane, into `out` (one element per lane).
    fn store(self, out: &mut [u64]);
    /// `self` with lane `i` set to `v`.
    #[inline(always)]
    fn with_lane(self, i: usize, v: u64) -> Self {
        Self::select(Self::Mask::from_fn(|l| l == i), Self::splat(v), self)
    }
    /// `self + other`, wrapping.
    fn add(self, other: Self) -> Self;
    /// `self − other`, wrapping.
    fn sub(self, other: Self) -> Self;
    /// `self ^ other`.
    fn xor(self, other: Self) -> Self;
    /// `self & other`.
    fn and(self, other: Self) -> Self;
    /// `self | other`.
    fn or(self, other: Self) -> Self;
    /// `self << K`.
    fn shl<const K: u32>(self) -> Self;
    /// `self >> K`.
    fn shr<const K: u32>(self) -> Self;
    /// The low 32 bits of each lane times the low 32 bits of the other's, as 64 bits.
    fn mul_lo32(self, other: Self) -> Self;
    /// `self == other`.
    fn equal(self, other: Self) -> Self::Mask;
    /// `self > other` for lanes below 2⁶³ (a signed comparison, one instruction where the
    /// vector unit has no unsigned one).
    fn greater(self, other: Self) -> Self::Mask;
    /// `yes` where `mask` holds, `no` elsewhere.
    fn select(mask: Self::Mask, yes: Self, no: Self) -> Self;
    /// `self` rotated left by `L` bits (`R` = 64 − `L`).
    #[inline(always)]
    fn rotl<const L: u32, const R: u32>(self) -> Self {
        self.shl::<L>().or(self.shr::<R>())
    }
}

/// The three lane types of one width.
pub trait Lanes: Copy + Debug + 'static {
    /// How many values each holds.
    const WIDTH: usize;
    /// Truth values.
    type M: Mask;
    /// `f64`s.
    type F: Real<Mask = Self::M>;
    /// `u64`s.
    type U: Word<Mask = Self::M>;
    /// All bits of each lane where `mask` holds, none elsewhere (the word a vector unit keeps
    /// a mask as): subtracting it counts the lanes that hold.
    fn mask_word(mask: Self::M) -> Self::U;
    /// Each lane, an integral float of magnitude below 2⁵¹, as a two's-complement word (`x as
    /// i64 as u64`); a NaN gives 0, other values an unspecified word.
    fn integer(f: Self::F) -> Self::U;
    /// The bits of each lane (`f64::to_bits`).
    fn to_bits(f: Self::F) -> Self::U;
    /// Each lane from its bits (`f64::from_bits`).
    fn from_bits(u: Self::U) -> Self::F;
    /// Rows of tables, one per lane (`rows.len()` is the width), as columns: `c[a]` holds
    /// `rows[lane][a]` of every lane. The rows are read where they are (a copy first would put
    /// a store and a load on the path from a state to its action).
    #[inline(always)]
    fn columns<const A: usize>(rows: &[&[f64; A]]) -> [Self::F; A] {
        std::array::from_fn(|a| Self::F::from_fn(|l| rows[l][a]))
    }
}

/// 1 where `mask` holds, 0 elsewhere.
#[inline(always)]
pub fn ones<U: Word>(mask: U::Mask) -> U {
    U::select(mask, U::splat(1), U::splat(0))
}

/// The instruction sets a kernel can be compiled for; every one gives the same bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64, NEON on aarch64).
    Baseline,
    /// x86-64 with AVX2: four `f64` or `u64` to a 256-bit register. (AVX-512 is not offered:
    /// it measured slower per cart-pole step than AVX2, benches/README.md.)
    Avx2,
}

/// The environment variable that restricts the instruction sets: `SRL_ISA=baseline` runs
/// every kernel on the baseline, as on a processor without AVX2 (for tests and comparisons).
pub const ISA_VARIABLE: &str = "SRL_ISA";

impl Isa {
    /// Every instruction set this processor has and `SRL_ISA` allows, the fastest last.
    pub fn available() -> Vec<Isa> {
        let mut isas = vec![Isa::Baseline];
        if std::env::var(ISA_VARIABLE).is_ok_and(|v| v.eq_ignore_ascii_case("baseline")) {
            return isas;
        }
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                isas.push(Isa::Avx2);
            }
        }
        isas
    }

    /// The fastest instruction set there is.
    pub fn best() -> Isa {
        *Isa::available()
            .last()
            .expect("the baseline is always there")
    }
}

/// Code compiled once per instruction set: [`Kernel::run`] is inlined into one function per
/// instruction set, so everything it calls with `#[inline(always)]` (the lane arithmetic above
/// all) is compiled for that instruction set.
pub trait Kernel {
    /// What it returns.
    type Output;
    /// The kernel, given `L`: four lanes as this instruction set does them best (on AVX2 the
    /// specialisation of `avx2.rs`, elsewhere [`Wide<4>`]). A kernel may use [`Wide`] of another
    /// width instead; it is compiled for the instruction set all the same. Implementations mark
    /// it `#[inline(always)]`.
    fn run<L: Lanes>(self) -> Self::Output;
}

/// Runs `kernel` on the instruction set `isa`: the one place where an instruction set is
/// chosen.
///
/// # Panics
/// If this processor lacks `isa` (see [`Isa::available`]).
pub fn dispatch<K: Kernel>(isa: Isa, kernel: K) -> K::Output {
    assert!(
        Isa::available().contains(&isa),
        "this processor has no {isa:?} (or {ISA_VARIABLE} rules it out)"
    );
    match isa {
        Isa::Baseline => kernel.run::<BaselineLanes>(),
        // SAFETY: the processor has AVX2 (asserted above).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { on_avx2::<avx2::Avx2, K>(kernel) },
        #[cfg(not(target_arch = "x86_64"))]
        Isa::Avx2 => unreachable!("offered on x86-64 only"),
    }
}

/// The lane type of the baseline instruction set. On x86-64 (SSE2) one lane: SSE2 has no
/// 64-bit integer compare or blend, so portable lanes of four measured slower there than one
/// lane at a time (benches/README.md); elsewhere (NEON) the portable lanes of four.
#[cfg(target_arch = "x86_64")]
type BaselineLanes = Scalar;
#[cfg(not(target_arch = "x86_64"))]
type BaselineLanes = Wide<4>;

/// Which lane code a kernel runs on an instruction set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Code {
    /// What sweeps run ([`dispatch`]): the AVX2 specialisation, or the baseline's lane type.
    Chosen,
    /// The portable lanes of four ([`Wide<4>`]), compiled for the instruction set: what the
    /// choices are measured against (benches) and tested against (the equivalence tests run
    /// both).
    Portable,
}

impl Code {
    /// Both, the chosen code first.
    pub const ALL: [Code; 2] = [Code::Chosen, Code::Portable];
}

/// [`dispatch`] or [`dispatch_portable`], as `code` says.
pub fn dispatch_code<K: Kernel>(isa: Isa, code: Code, kernel: K) -> K::Output {
    match code {
        Code::Chosen => dispatch(isa, kernel),
        Code::Portable => dispatch_portable(isa, kernel),
    }
}

/// [`dispatch`] with the portable [`Wide<4>`] on every instruction set, the AVX2
/// specialisation and the baseline's choice left out.
///
/// # Panics
/// If this processor lacks `isa`.
pub fn dispatch_portable<K: Kernel>(isa: Isa, kernel: K) -> K::Output {
    assert!(
        Isa::available().contains(&isa),
        "this processor has no {isa:?} (or {ISA_VARIABLE} rules it out)"
    );
    match isa {
        Isa::Baseline => kernel.run::<Wide<4>>(),
        // SAFETY: the processor has AVX2 (asserted above).
        #[cfg(target_arch = "x86_64")]
        Isa::Avx2 => unsafe { on_avx2::<Wide<4>, K>(kernel) },
        #[cfg(not(target_arch = "x86_64"))]
        Isa::Avx2 => unreachable!("offered on x86-64 only"),
    }
}

/// [`Kernel::run`] compiled for AVX2. (No FMA: Rust never fuses a multiply and an add on its
/// own, so the bits do not change.)
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn on_avx2<L: Lanes, K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<L>()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sum of each lane's square over a range, at the width of `F`.
    #[inline(always)]
    fn squares<F: Real>(n: u32) -> Vec<f64> {
        let mut sum = F::splat(0.0);
        for k in 0..n {
            let x = F::from_fn(|i| f64::from(k) + i as f64 * 0.5);
            sum = sum + x * x;
        }
        (0..F::WIDTH).map(|i| sum.lane(i)).collect()
    }

    struct Squares(u32);

    impl Kernel for Squares {
        type Output = Vec<f64>;
        #[inline(always)]
        fn run<L: Lanes>(self) -> Vec<f64> {
            squares::<L::F>(self.0)
        }
    }

    #[test]
    fn a_kernel_gives_the_same_bits_at_every_width_and_instruction_set() {
        let one = squares::<f64>(100);
        for isa in Isa::available() {
            let wide = dispatch(isa, Squares(100));
            assert_eq!(wide[0].to_bits(), one[0].to_bits(), "{isa:?}");
            for (lane, &value) in wide.iter().enumerate() {
                let expected: f64 = (0..100)
                    .map(|k| (f64::from(k) + lane as f64 * 0.5).powi(2))
                    .sum();
                assert_eq!(value, expected, "{isa:?} lane {lane}");
            }
        }
    }
}
