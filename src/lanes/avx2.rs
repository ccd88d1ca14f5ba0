//! x86-64 with AVX2: the lane traits for four lanes to a 256-bit register, each operation its
//! instruction, written out.
//!
//! A measured specialisation (benches/README.md): where a kernel's lanes are loaded one by
//! one from tables (the grid world's tick: each lane's row of its own Q-table), the compiler
//! keeps [`Wide<4>`](super::Wide)'s arrays in scalar registers and the tick costs twice as
//! much. The operations are those of the portable arrays, bit for bit (tested below against
//! them, and end to end in `tests/grid_lanes.rs`). This is the only file with intrinsics.
//!
//! The types are private: they exist only inside [`super::dispatch`]'s AVX2 function, where
//! the processor is known to have AVX2.

#![allow(
    unsafe_op_in_unsafe_fn,
    reason = "every intrinsic here needs AVX2, which the one caller (dispatch) has checked"
)]

use std::arch::x86_64::*;
use std::ops::{Add, BitAnd, BitOr, BitXor, Div, Mul, Neg, Not, Sub};

use super::{Lanes, Mask, Real, Word};

/// Four lanes on AVX2.
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx2;

/// Four `f64`.
#[derive(Debug, Clone, Copy)]
#[repr(transparent)]
pub(super) struct F4(__m256d);

/// Four `u64`.
#[derive(Debug, Clone, Copy)]
#[repr(transparent)]
pub(super) struct U4(__m256i);

/// Four truth values, all bits set or clear.
#[derive(Debug, Clone, Copy)]
#[repr(transparent)]
pub(super) struct M4(__m256i);

// SAFETY (every `unsafe` block below): these types are built and used only inside the AVX2
// function of `dispatch`, on a processor that has AVX2; the loads and stores go through
// arrays of the right size.

impl Lanes for Avx2 {
    const WIDTH: usize = 4;
    type M = M4;
    type F = F4;
    type U = U4;
    #[inline(always)]
    fn mask_word(mask: M4) -> U4 {
        U4(mask.0)
    }
    #[inline(always)]
    fn integer(f: F4) -> U4 {
        const MAGIC: f64 = 6_755_399_441_055_744.0;
        unsafe {
            let m = _mm256_set1_pd(MAGIC);
            let word = _mm256_sub_epi64(
                _mm256_castpd_si256(_mm256_add_pd(f.0, m)),
                _mm256_castpd_si256(m),
            );
            let nan = _mm256_castpd_si256(_mm256_cmp_pd::<_CMP_UNORD_Q>(f.0, f.0));
            U4(_mm256_andnot_si256(nan, word))
        }
    }
    #[inline(always)]
    fn to_bits(f: F4) -> U4 {
        unsafe { U4(_mm256_castpd_si256(f.0)) }
    }
    #[inline(always)]
    fn from_bits(u: U4) -> F4 {
        unsafe { F4(_mm256_castsi256_pd(u.0)) }
    }
    #[inline(always)]
    fn columns<const A: usize>(rows: &[&[f64; A]]) -> [F4; A] {
        if A != 4 {
            return std::array::from_fn(|a| F4::from_fn(|l| rows[l][a]));
        }
        assert!(rows.len() == 4, "one row per lane");
        // Four loads and the transpose of a 4 × 4 block.
        unsafe {
            let r: [__m256d; 4] = std::array::from_fn(|l| _mm256_loadu_pd(rows[l].as_ptr()));
            let t0 = _mm256_unpacklo_pd(r[0], r[1]);
            let t1 = _mm256_unpackhi_pd(r[0], r[1]);
            let t2 = _mm256_unpacklo_pd(r[2], r[3]);
            let t3 = _mm256_unpackhi_pd(r[2], r[3]);
            let c = [
                _mm256_permute2f128_pd::<0x20>(t0, t2),
                _mm256_permute2f128_pd::<0x20>(t1, t3),
                _mm256_permute2f128_pd::<0x31>(t0, t2),
                _mm256_permute2f128_pd::<0x31>(t1, t3),
            ];
            std::array::from_fn(|a| F4(c[a % 4]))
        }
    }
}

macro_rules! binary {
    ($type:ident, $($trait:ident $method:ident $intrinsic:ident),*) => {$(
        impl $trait for $type {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                unsafe { $type($intrinsic(self.0, o.0)) }
            }
        }
    )*};
}
binary!(F4, Add add _mm256_add_pd, Sub sub _mm256_sub_pd, Mul mul _mm256_mul_pd, Div div _mm256_div_pd);
binary!(M4, BitAnd bitand _mm256_and_si256, BitOr bitor _mm256_or_si256, BitXor bitxor _mm256_xor_si256);

impl Neg for F4 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        unsafe { F4(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))) }
    }
}

impl Not for M4 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        unsafe { M4(_mm256_xor_si256(self.0, _mm256_set1_epi64x(-1))) }
    }
}

impl Mask for M4 {
    const WIDTH: usize = 4;
    #[inline(always)]
    fn splat(b: bool) -> Self {
        unsafe { M4(_mm256_set1_epi64x(-i64::from(b))) }
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> bool) -> Self {
        let l: [i64; 4] = std::array::from_fn(|i| -i64::from(f(i)));
        unsafe { M4(_mm256_set_epi64x(l[3], l[2], l[1], l[0])) }
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.bits() >> i & 1 != 0
    }
    #[inline(always)]
    fn any(self) -> bool {
        unsafe { _mm256_testz_si256(self.0, self.0) == 0 }
    }
    #[inline(always)]
    fn all(self) -> bool {
        self.bits() == 0b1111
    }
    #[inline(always)]
    fn bits(self) -> u32 {
        unsafe { _mm256_movemask_pd(_mm256_castsi256_pd(self.0)) as u32 }
    }
    #[inline(always)]
    fn and_not(self, other: Self) -> Self {
        unsafe { M4(_mm256_andnot_si256(other.0, self.0)) }
    }
}

impl F4 {
    #[inline(always)]
    fn compare<const P: i32>(self, o: Self) -> M4 {
        unsafe { M4(_mm256_castpd_si256(_mm256_cmp_pd::<P>(self.0, o.0))) }
    }

    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        let mut out = [0.0; 4];
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
        out
    }
}

impl Real for F4 {
    type Mask = M4;
    const WIDTH: usize = 4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        unsafe { F4(_mm256_set1_pd(v)) }
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        // Built in registers: a load of four separate stores would wait for all of them.
        let l: [f64; 4] = std::array::from_fn(&mut f);
        unsafe { F4(_mm256_set_pd(l[3], l[2], l[1], l[0])) }
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn store(self, out: &mut [f64]) {
        assert!(out.len() == 4, "one element per lane");
        unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
    }
    #[inline(always)]
    fn less(self, o: Self) -> M4 {
        self.compare::<_CMP_LT_OQ>(o)
    }
    #[inline(always)]
    fn less_eq(self, o: Self) -> M4 {
        self.compare::<_CMP_LE_OQ>(o)
    }
    #[inline(always)]
    fn greater(self, o: Self) -> M4 {
        self.compare::<_CMP_GT_OQ>(o)
    }
    #[inline(always)]
    fn greater_eq(self, o: Self) -> M4 {
        self.compare::<_CMP_GE_OQ>(o)
    }
    #[inline(always)]
    fn equal(self, o: Self) -> M4 {
        self.compare::<_CMP_EQ_OQ>(o)
    }
    #[inline(always)]
    fn select(m: M4, yes: Self, no: Self) -> Self {
        unsafe { F4(_mm256_blendv_pd(no.0, yes.0, _mm256_castsi256_pd(m.0))) }
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // `maxpd` returns its first operand where it is greater, else the second.
        unsafe { F4(_mm256_max_pd(self.0, o.0)) }
    }
    #[inline(always)]
    fn floor(self) -> Self {
        unsafe {
            F4(_mm256_round_pd::<
                { _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC },
            >(self.0))
        }
    }
    #[inline(always)]
    fn round(self) -> Self {
        // Halves away from zero, as the scalar `Real::round`: truncate, step away from zero
        // where the dropped fraction is at least ½ (exact), and keep the sign of x.
        let t = self.trunc();
        let fraction = self - t;
        let one = F4::splat(1.0);
        let zero = F4::splat(0.0);
        let up = F4::select(fraction.greater_eq(F4::splat(0.5)), one, zero);
        let down = F4::select(fraction.less_eq(F4::splat(-0.5)), one, zero);
        let r = t + up - down;
        unsafe {
            let sign = _mm256_set1_pd(-0.0);
            F4(_mm256_or_pd(
                _mm256_andnot_pd(sign, r.0),
                _mm256_and_pd(sign, self.0),
            ))
        }
    }
    #[inline(always)]
    fn trunc(self) -> Self {
        unsafe { F4(_mm256_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(self.0)) }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        unsafe { F4(_mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0)) }
    }
}

impl U4 {
    #[inline(always)]
    fn to_array(self) -> [u64; 4] {
        let mut out = [0u64; 4];
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), self.0) };
        out
    }
}

impl Word for U4 {
    type Mask = M4;
    const WIDTH: usize = 4;
    #[inline(always)]
    fn splat(v: u64) -> Self {
        unsafe { U4(_mm256_set1_epi64x(v as i64)) }
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> u64) -> Self {
        let l: [u64; 4] = std::array::from_fn(&mut f);
        unsafe {
            U4(_mm256_set_epi64x(
                l[3] as i64,
                l[2] as i64,
                l[1] as i64,
                l[0] as i64,
            ))
        }
    }
    #[inline(always)]
    fn lane(self, i: usize) -> u64 {
        self.to_array()[i]
    }
    #[inline(always)]
    fn store(self, out: &mut [u64]) {
        assert!(out.len() == 4, "one element per lane");
        unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), self.0) };
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        unsafe { U4(_mm256_add_epi64(self.0, o.0)) }
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        unsafe { U4(_mm256_sub_epi64(self.0, o.0)) }
    }
    #[inline(always)]
    fn xor(self, o: Self) -> Self {
        unsafe { U4(_mm256_xor_si256(self.0, o.0)) }
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        unsafe { U4(_mm256_and_si256(self.0, o.0)) }
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        unsafe { U4(_mm256_or_si256(self.0, o.0)) }
    }
    #[inline(always)]
    fn shl<const K: u32>(self) -> Self {
        // The count as a register (a constant after inlining, so an immediate shift).
        unsafe { U4(_mm256_sll_epi64(self.0, _mm_cvtsi32_si128(K as i32))) }
    }
    #[inline(always)]
    fn shr<const K: u32>(self) -> Self {
        unsafe { U4(_mm256_srl_epi64(self.0, _mm_cvtsi32_si128(K as i32))) }
    }
    #[inline(always)]
    fn mul_lo32(self, o: Self) -> Self {
        unsafe { U4(_mm256_mul_epu32(self.0, o.0)) }
    }
    #[inline(always)]
    fn equal(self, o: Self) -> M4 {
        unsafe { M4(_mm256_cmpeq_epi64(self.0, o.0)) }
    }
    #[inline(always)]
    fn greater(self, o: Self) -> M4 {
        unsafe { M4(_mm256_cmpgt_epi64(self.0, o.0)) }
    }
    #[inline(always)]
    fn select(m: M4, yes: Self, no: Self) -> Self {
        unsafe { U4(_mm256_blendv_epi8(no.0, yes.0, m.0)) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::policy::{AdviceMode, Fraction, OneLane, choose};
    use crate::lanes::rng::{Xoshiro, below};
    use crate::lanes::{Floats, Masks, Wide};
    use rand::{RngExt, SeedableRng};

    type P = Wide<4>;

    fn f4(v: [f64; 4]) -> F4 {
        F4::from_fn(|i| v[i])
    }

    /// Every operation against the portable arrays, on values of every kind (signed zeros,
    /// halves, NaN, large).
    #[target_feature(enable = "avx2")]
    fn operations_match() {
        let values = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -2.5,
            0.49999999999999994,
            3.7,
            -3.7,
            1e15 + 0.5,
            7.0,
            f64::NAN,
            -1e300,
            2.0,
            0.25,
            -0.75,
        ];
        let mut rng = crate::seed::SrlRng::seed_from_u64(1);
        for _ in 0..20_000 {
            let a: [f64; 4] = std::array::from_fn(|_| values[rng.random_range(0..values.len())]);
            let b: [f64; 4] = std::array::from_fn(|_| values[rng.random_range(0..values.len())]);
            let (x, y) = (f4(a), f4(b));
            let (p, q) = (Floats(a), Floats(b));
            let same = |h: F4, p: Floats<4>| {
                assert_eq!(
                    h.to_array().map(f64::to_bits),
                    p.0.map(f64::to_bits),
                    "{a:?} {b:?}"
                )
            };
            same(x + y, p + q);
            same(x - y, p - q);
            same(x * y, p * q);
            same(x / y, p / q);
            same(-x, -p);
            same(x.max(y), p.max(q));
            same(x.abs(), p.abs());
            same(x.floor(), p.floor());
            same(x.round(), p.round());
            same(x.trunc(), p.trunc());
            assert_eq!(x.less(y).bits(), p.less(q).bits());
            assert_eq!(x.less_eq(y).bits(), p.less_eq(q).bits());
            assert_eq!(x.greater(y).bits(), p.greater(q).bits());
            assert_eq!(x.greater_eq(y).bits(), p.greater_eq(q).bits());
            assert_eq!(x.equal(y).bits(), p.equal(q).bits());
            same(F4::select(x.less(y), x, y), Floats::select(p.less(q), p, q));
            let whole = a.map(|v| {
                if v.is_nan() || v.abs() >= 2e15 {
                    v
                } else {
                    v.round()
                }
            });
            assert_eq!(
                Avx2::integer(f4(whole)).to_array(),
                P::integer(Floats(whole)).0,
                "{whole:?}"
            );
            let wa: [u64; 4] =
                std::array::from_fn(|_| rng.random::<u64>() >> rng.random_range(0..64));
            let wb: [u64; 4] =
                std::array::from_fn(|_| rng.random::<u64>() >> rng.random_range(1..64));
            let (u, v) = (U4::from_fn(|i| wa[i]), U4::from_fn(|i| wb[i]));
            let (s, t) = (crate::lanes::Bits(wa), crate::lanes::Bits(wb));
            assert_eq!(u.add(v).to_array(), s.add(t).0);
            assert_eq!(u.sub(v).to_array(), s.sub(t).0);
            assert_eq!(u.mul_lo32(v).to_array(), s.mul_lo32(t).0);
            assert_eq!(u.shl::<17>().to_array(), s.shl::<17>().0);
            assert_eq!(u.shr::<11>().to_array(), s.shr::<11>().0);
            assert_eq!(u.rotl::<23, 41>().to_array(), s.rotl::<23, 41>().0);
            assert_eq!(u.greater(v).bits(), s.greater(t).bits());
            assert_eq!(u.equal(u).bits(), 0b1111);
            let m = u.greater(v);
            let n: Masks<4> = s.greater(t);
            assert_eq!(
                U4::select(m, u, v).to_array(),
                crate::lanes::Bits::select(n, s, t).0
            );
            assert_eq!((m & !x.less(y)).bits(), (n & !p.less(q)).bits());
            assert_eq!(m.and_not(x.less(y)).bits(), n.and_not(p.less(q)).bits());
            assert_eq!(m.any(), n.any());
            assert_eq!(m.all(), n.all());
        }
    }

    /// The policy and the range draw through both, draw for draw.
    #[target_feature(enable = "avx2")]
    fn the_policy_matches() {
        let values = [-1.0, -0.0, 0.0, 0.5];
        let mut rng = crate::seed::SrlRng::seed_from_u64(2);
        let state = |l: usize| crate::seed::xoshiro_state(l as u64 + 3);
        let (mut e1, mut s1) = (
            Xoshiro::<U4>::from_states(state),
            Xoshiro::<U4>::from_states(|l| state(l + 9)),
        );
        let (mut e2, mut s2) = (
            Xoshiro::<crate::lanes::Bits<4>>::from_states(state),
            Xoshiro::<crate::lanes::Bits<4>>::from_states(|l| state(l + 9)),
        );
        let f = [0.0, 0.3, 1.0, 0.7];
        let (h, p) = (
            Fraction::<Avx2>::new(|l| f[l]),
            Fraction::<P>::new(|l| f[l]),
        );
        for _ in 0..50_000 {
            let rows: [[f64; 4]; 4] =
                std::array::from_fn(|_| std::array::from_fn(|_| values[rng.random_range(0..4)]));
            let advised: [bool; 4] = std::array::from_fn(|_| rng.random::<bool>());
            let active: [bool; 4] = std::array::from_fn(|_| rng.random_range(0..4) > 0);
            let eps = crate::agent::Chance::new(0.2).threshold();
            for mode in [AdviceMode::Override, AdviceMode::Explore] {
                let a = choose::<Avx2, 4>(
                    &Avx2::columns(&rows.each_ref()),
                    M4::from_fn(|l| active[l]),
                    M4::from_fn(|l| advised[l]),
                    mode,
                    OneLane::Selects,
                    &h,
                    U4::splat(eps),
                    &mut e1,
                    &mut s1,
                );
                let b = choose::<P, 4>(
                    &P::columns(&rows.each_ref()),
                    Masks::from_fn(|l| active[l]),
                    Masks::from_fn(|l| advised[l]),
                    mode,
                    OneLane::Selects,
                    &p,
                    crate::lanes::Bits::splat(eps),
                    &mut e2,
                    &mut s2,
                );
                assert_eq!(a.action.to_array(), b.action.0);
                assert_eq!(a.follow.bits(), b.follow.bits());
            }
            let x: [u64; 4] = std::array::from_fn(|_| rng.random());
            let all = M4::splat(true);
            let hb = below(U4::from_fn(|i| x[i]), U4::splat(3), all, &mut e1);
            let pb = below(
                crate::lanes::Bits(x),
                crate::lanes::Bits::splat(3),
                Mask::splat(true),
                &mut e2,
            );
            assert_eq!(hb.to_array(), pb.0);
        }
    }

    #[test]
    fn the_specialisation_is_the_portable_lanes_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return;
        }
        // SAFETY: the processor has AVX2 (checked above).
        unsafe {
            operations_match();
            the_policy_matches();
        }
    }
}
