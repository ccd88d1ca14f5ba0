//! Width 1: the lane traits for plain `f64`, `u64` and `bool`, so that code written over lanes
//! is also the scalar code.

use super::{Lanes, Mask, Real, Word};

/// One value at a time: `f64`, `u64` and `bool`.
#[derive(Debug, Clone, Copy)]
pub struct Scalar;

impl Lanes for Scalar {
    const WIDTH: usize = 1;
    type M = bool;
    type F = f64;
    type U = u64;
    #[inline(always)]
    fn mask_word(mask: bool) -> u64 {
        0u64.wrapping_sub(u64::from(mask))
    }
    #[inline(always)]
    fn integer(f: f64) -> u64 {
        f as i64 as u64
    }
    #[inline(always)]
    fn to_bits(f: f64) -> u64 {
        f.to_bits()
    }
    #[inline(always)]
    fn from_bits(u: u64) -> f64 {
        f64::from_bits(u)
    }
}

impl Mask for bool {
    const WIDTH: usize = 1;
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _: usize) -> bool {
        self
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
    #[inline(always)]
    fn bits(self) -> u32 {
        u32::from(self)
    }
}

impl Real for f64 {
    type Mask = bool;
    const WIDTH: usize = 1;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        out[0] = self;
    }
    #[inline(always)]
    fn less(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn less_eq(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn greater(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn greater_eq(self, other: Self) -> bool {
        self >= other
    }
    #[inline(always)]
    fn equal(self, other: Self) -> bool {
        self == other
    }
    #[inline(always)]
    fn select(mask: bool, yes: Self, no: Self) -> Self {
        if mask { yes } else { no }
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        if self > other { self } else { other }
    }
    #[inline(always)]
    fn floor(self) -> Self {
        // Through an integer, not the out-of-line libm call of baseline x86-64 (no SSE4.1
        // `roundsd`): exact for |x| < 2⁶³, and −0.0 comes out as 0.0, which no caller can tell.
        let t = (self as i64) as f64;
        if self < t { t - 1.0 } else { t }
    }
    #[inline(always)]
    fn round(self) -> Self {
        // As `floor`: truncate through an integer, then step away from zero when the dropped
        // fraction is at least ½; round(−0.3) is −0.0, so the sign of x is kept.
        let t = (self as i64) as f64;
        let fraction = self - t; // exact: t and x share their leading bits
        let r = if fraction >= 0.5 {
            t + 1.0
        } else if fraction <= -0.5 {
            t - 1.0
        } else {
            t
        };
        r.copysign(self)
    }
    #[inline(always)]
    fn trunc(self) -> Self {
        // As `floor`, through an integer; the sign of a zero is kept.
        ((self as i64) as f64).copysign(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
}

impl Word for u64 {
    type Mask = bool;
    const WIDTH: usize = 1;
    #[inline(always)]
    fn splat(v: u64) -> Self {
        v
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> u64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _: usize) -> u64 {
        self
    }
    #[inline(always)]
    fn store(self, out: &mut [u64]) {
        out[0] = self;
    }
    #[inline(always)]
    fn add(self, other: Self) -> Self {
        self.wrapping_add(other)
    }
    #[inline(always)]
    fn sub(self, other: Self) -> Self {
        self.wrapping_sub(other)
    }
    #[inline(always)]
    fn xor(self, other: Self) -> Self {
        self ^ other
    }
    #[inline(always)]
    fn and(self, other: Self) -> Self {
        self & other
    }
    #[inline(always)]
    fn or(self, other: Self) -> Self {
        self | other
    }
    #[inline(always)]
    fn shl<const K: u32>(self) -> Self {
        self << K
    }
    #[inline(always)]
    fn shr<const K: u32>(self) -> Self {
        self >> K
    }
    #[inline(always)]
    fn mul_lo32(self, other: Self) -> Self {
        (self & 0xFFFF_FFFF) * (other & 0xFFFF_FFFF)
    }
    #[inline(always)]
    fn equal(self, other: Self) -> bool {
        self == other
    }
    #[inline(always)]
    fn greater(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn select(mask: bool, yes: Self, no: Self) -> Self {
        if mask { yes } else { no }
    }
    #[inline(always)]
    fn rotl<const L: u32, const R: u32>(self) -> Self {
        self.rotate_left(L)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inline_round_and_floor_agree_with_std() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            1e15 + 0.5,
            -1e15 - 0.5,
        ];
        let mut x = -1000.0f64;
        while x < 1000.0 {
            values.push(x);
            x += 0.0137;
        }
        for v in values {
            assert_eq!(Real::round(v).to_bits(), v.round().to_bits(), "round {v}");
            assert_eq!(Real::floor(v), v.floor(), "floor {v}");
            assert_eq!(Real::trunc(v).to_bits(), v.trunc().to_bits(), "trunc {v}");
        }
    }

    #[test]
    fn the_maximum_is_maxpds() {
        assert_eq!(Real::max(1.0, 2.0), 2.0);
        assert_eq!(Real::max(-0.0f64, 0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(Real::max(0.0f64, -0.0).to_bits(), (-0.0f64).to_bits());
        assert!(
            Real::max(1.0, f64::NAN).is_nan(),
            "the second operand on NaN"
        );
    }
}
