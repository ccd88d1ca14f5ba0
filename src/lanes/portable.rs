//! `N` lanes as fixed-size arrays. Every operation is straight-line code over the array, which
//! the compiler turns into vector instructions for the instruction set of the function it is
//! inlined into ([`super::dispatch`]).

use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

use super::{Lanes, Mask, Real, Word};

/// `N` values at a time: [`Floats`], [`Bits`] and [`Masks`].
#[derive(Debug, Clone, Copy)]
pub struct Wide<const N: usize>;

impl<const N: usize> Lanes for Wide<N> {
    const WIDTH: usize = N;
    type M = Masks<N>;
    type F = Floats<N>;
    type U = Bits<N>;
    #[inline(always)]
    fn mask_word(mask: Masks<N>) -> Bits<N> {
        Bits(mask.0)
    }
    #[inline(always)]
    fn integer(f: Floats<N>) -> Bits<N> {
        // The magic-number conversion (no vector instruction converts f64 to i64 before
        // AVX-512): an integer x with |x| < 2⁵¹ added to 1.5·2⁵² lands, exactly, on the float
        // whose bits are those of 1.5·2⁵² plus x.
        // A NaN is taken to 0, as `as i64` takes it.
        const MAGIC: f64 = 6_755_399_441_055_744.0;
        Bits(f.0.map(|x| {
            let word = (x + MAGIC).to_bits().wrapping_sub(MAGIC.to_bits());
            if x.is_nan() { 0 } else { word }
        }))
    }
    #[inline(always)]
    fn to_bits(f: Floats<N>) -> Bits<N> {
        Bits(f.0.map(f64::to_bits))
    }
    #[inline(always)]
    fn from_bits(u: Bits<N>) -> Floats<N> {
        Floats(u.0.map(f64::from_bits))
    }
}

/// `N` `f64`s.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(align(32))]
pub struct Floats<const N: usize>(pub [f64; N]);

/// `N` `u64`s.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(align(32))]
pub struct Bits<const N: usize>(pub [u64; N]);

/// `N` truth values as a vector unit keeps them: all bits set (true) or clear.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(align(32))]
pub struct Masks<const N: usize>([u64; N]);

#[inline(always)]
fn all_bits(b: bool) -> u64 {
    0u64.wrapping_sub(u64::from(b))
}

macro_rules! float_ops {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl<const N: usize> $trait for Floats<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                Floats(std::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
    )*};
}
float_ops!(Add add +, Sub sub -, Mul mul *, Div div /);

impl<const N: usize> Neg for Floats<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Floats(self.0.map(|v| -v))
    }
}

macro_rules! mask_ops {
    ($($trait:ident $method:ident $op:tt),*) => {$(
        impl<const N: usize> $trait for Masks<N> {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                Masks(std::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
    )*};
}
mask_ops!(BitAnd bitand &, BitOr bitor |, BitXor bitxor ^);

impl<const N: usize> Not for Masks<N> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Masks(self.0.map(|m| !m))
    }
}

impl<const N: usize> Mask for Masks<N> {
    const WIDTH: usize = N;
    #[inline(always)]
    fn splat(b: bool) -> Self {
        Masks([all_bits(b); N])
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        Masks(std::array::from_fn(|i| all_bits(f(i))))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |a, &m| a | m) != 0
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.0.iter().fold(u64::MAX, |a, &m| a & m) == u64::MAX
    }
    #[inline(always)]
    fn bits(self) -> u32 {
        self.0
            .iter()
            .enumerate()
            .fold(0, |bits, (i, &m)| bits | (((m >> 63) as u32) << i))
    }
}

impl<const N: usize> Floats<N> {
    #[inline(always)]
    fn compare(self, o: Self, f: impl Fn(f64, f64) -> bool) -> Masks<N> {
        Masks(std::array::from_fn(|i| all_bits(f(self.0[i], o.0[i]))))
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Floats(self.0.map(f))
    }
}

impl<const N: usize> Real for Floats<N> {
    type Mask = Masks<N>;
    const WIDTH: usize = N;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Floats([v; N])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Floats(std::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        out.copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn less(self, o: Self) -> Masks<N> {
        self.compare(o, |a, b| a < b)
    }
    #[inline(always)]
    fn less_eq(self, o: Self) -> Masks<N> {
        self.compare(o, |a, b| a <= b)
    }
    #[inline(always)]
    fn greater(self, o: Self) -> Masks<N> {
        self.compare(o, |a, b| a > b)
    }
    #[inline(always)]
    fn greater_eq(self, o: Self) -> Masks<N> {
        self.compare(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn equal(self, o: Self) -> Masks<N> {
        self.compare(o, |a, b| a == b)
    }
    #[inline(always)]
    fn select(m: Masks<N>, yes: Self, no: Self) -> Self {
        Floats(std::array::from_fn(|i| {
            f64::from_bits((m.0[i] & yes.0[i].to_bits()) | (!m.0[i] & no.0[i].to_bits()))
        }))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        Self::select(self.greater(o), self, o)
    }
    #[inline(always)]
    fn floor(self) -> Self {
        self.map(f64::floor)
    }
    #[inline(always)]
    fn round(self) -> Self {
        // `f64::round` halves away from zero, as the scalar `Real::round` (tested bit for bit),
        // and has a vector form wherever SSE4.1 or NEON is there.
        self.map(f64::round)
    }
    #[inline(always)]
    fn trunc(self) -> Self {
        self.map(f64::trunc)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
}

impl<const N: usize> Bits<N> {
    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(u64, u64) -> u64) -> Self {
        Bits(std::array::from_fn(|i| f(self.0[i], o.0[i])))
    }
}

impl<const N: usize> Word for Bits<N> {
    type Mask = Masks<N>;
    const WIDTH: usize = N;
    #[inline(always)]
    fn splat(v: u64) -> Self {
        Bits([v; N])
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> u64) -> Self {
        Bits(std::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> u64 {
        self.0[i]
    }
    #[inline(always)]
    fn store(self, out: &mut [u64]) {
        out.copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, u64::wrapping_add)
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, u64::wrapping_sub)
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        self.zip(o, |a, b| a ^ b)
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        self.zip(o, |a, b| a & b)
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        self.zip(o, |a, b| a | b)
    }
    #[inline(always)]
    fn shl<const K: u32>(self) -> Self {
        Bits(self.0.map(|v| v << K))
    }
    #[inline(always)]
    fn shr<const K: u32>(self) -> Self {
        Bits(self.0.map(|v| v >> K))
    }
    #[inline(always)]
    fn mul_lo32(self, o: Self) -> Self {
        self.zip(o, |a, b| (a & 0xFFFF_FFFF) * (b & 0xFFFF_FFFF))
    }
    #[inline(always)]
    fn equal(self, o: Self) -> Masks<N> {
        Masks(std::array::from_fn(|i| all_bits(self.0[i] == o.0[i])))
    }
    #[inline(always)]
    fn greater(self, o: Self) -> Masks<N> {
        Masks(std::array::from_fn(|i| {
            all_bits((self.0[i] as i64) > (o.0[i] as i64))
        }))
    }
    #[inline(always)]
    fn select(m: Masks<N>, yes: Self, no: Self) -> Self {
        Bits(std::array::from_fn(|i| {
            (m.0[i] & yes.0[i]) | (!m.0[i] & no.0[i])
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_are_all_bits_and_count_their_lanes() {
        let m = Floats([1.0, 2.0, 3.0, 4.0]).less(Floats::splat(2.5));
        assert_eq!(m.bits(), 0b0011);
        assert!(m.any() && !m.all());
        assert_eq!(
            Bits::select(m, Bits::splat(7), Bits::splat(0)).0,
            [7, 7, 0, 0]
        );
        assert_eq!((!m).bits(), 0b1100);
    }

    #[test]
    fn integral_floats_become_their_words() {
        let x = Floats([
            0.0,
            -0.0,
            3.0,
            -7.0,
            2_251_799_813_685_247.0,
            -2e15,
            f64::NAN,
            -1.0,
        ]);
        let expected = x.0.map(|v| v as i64 as u64);
        assert_eq!(Wide::<8>::integer(x).0, expected);
    }

    #[test]
    fn words_compare_below_two_to_the_63_and_multiply_low_halves() {
        let a = Bits([3, u64::from(u32::MAX), 1 << 40, 0]);
        let b = Bits([2, u64::from(u32::MAX), 5, 0]);
        assert_eq!(a.greater(b).bits(), 0b0101);
        assert_eq!(
            a.mul_lo32(b).0[1],
            u64::from(u32::MAX) * u64::from(u32::MAX)
        );
        assert_eq!(a.mul_lo32(b).0[2], 0, "the high half is ignored");
    }
}
