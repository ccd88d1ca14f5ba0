//! A fixed, portable `sin_cos` for the cart-pole integrator, written once over lanes.
//!
//! The platform libm is not guaranteed to give the same last bit on every machine (and glibc's
//! `sincos` is slow, benches/README.md). This is the classic
//! fdlibm construction: Cody–Waite reduction by π/2 in two parts, then the fdlibm minimax kernels
//! on [−π/4, π/4]. It is accurate to about one ulp for |x| < 2¹⁹·π/2 (far beyond any angle a
//! 1 000-step episode reaches) and gives identical bits everywhere, since Rust never contracts
//! `a * b + c` into an FMA on its own.

use crate::lanes::{Lanes, Real, Word};

// Constants as the bit patterns fdlibm prints beside them (so no decimal rounding can creep in).
// Reduction (e_rem_pio2.c): 2/π, and π/2 split into a 33-bit head and its tail.
const TWO_OVER_PI: f64 = f64::from_bits(0x3FE4_5F30_6DC9_C883);
const PIO2_HEAD: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
const PIO2_TAIL: f64 = f64::from_bits(0x3DD0_B461_1A62_6331);

// Minimax coefficients of fdlibm k_sin.c.
const S1: f64 = f64::from_bits(0xBFC5_5555_5555_5549);
const S2: f64 = f64::from_bits(0x3F81_1111_1110_F8A6);
const S3: f64 = f64::from_bits(0xBF2A_01A0_19C1_61D5);
const S4: f64 = f64::from_bits(0x3EC7_1DE3_57B1_FE7D);
const S5: f64 = f64::from_bits(0xBE5A_E5E6_8A2B_9CEB);
const S6: f64 = f64::from_bits(0x3DE5_D93A_5ACF_D57C);

// Minimax coefficients of fdlibm k_cos.c.
const C1: f64 = f64::from_bits(0x3FA5_5555_5555_554C);
const C2: f64 = f64::from_bits(0xBF56_C16C_16C1_5177);
const C3: f64 = f64::from_bits(0x3EFA_01A0_19CB_1590);
const C4: f64 = f64::from_bits(0xBE92_7E4F_809C_52AD);
const C5: f64 = f64::from_bits(0x3E21_EE9E_BDB4_B1C4);
const C6: f64 = f64::from_bits(0xBDA8_FAE9_BE88_38D4);

/// Sine and cosine of `x` (radians) in every lane, bit-identical on every platform and at every
/// width.
///
/// Beyond |x| ≈ 8·10⁵ the two-part reduction loses accuracy; the cart-pole never gets there
/// (its angle grows by at most a few hundred radians per episode), and the integrator keeps
/// working with the unwrapped angle as docs/method.md §3 requires.
#[inline(always)]
pub fn sin_cos<L: Lanes>(x: L::F) -> (L::F, L::F) {
    let n = quadrants(x).round();
    let (sin_r, cos_r) = kernel(reduce(x, n));
    // The quadrant q = n mod 4 (two's complement), without a branch (the swinging pole makes
    // one unpredictable): odd quadrants swap sin and cos; the sine is negated in quadrants 2
    // and 3, the cosine in 1 and 2. A negation is a flip of the sign bit, so the bits are
    // those of a `match` on q.
    let q = L::integer(n).and(L::U::splat(3));
    let swap = q.and(L::U::splat(1)).equal(L::U::splat(1));
    let (s, c) = (
        L::F::select(swap, cos_r, sin_r),
        L::F::select(swap, sin_r, cos_r),
    );
    let sin_sign = q.shr::<1>().shl::<63>();
    let cos_sign = q.xor(q.shr::<1>()).and(L::U::splat(1)).shl::<63>();
    (
        L::from_bits(L::to_bits(s).xor(sin_sign)),
        L::from_bits(L::to_bits(c).xor(cos_sign)),
    )
}

/// The Cody–Waite reduction: x − n·π/2 in two parts, for the multiple n = round(x·2/π).
#[inline(always)]
fn reduce<F: Real>(x: F, n: F) -> F {
    (x - n * F::splat(PIO2_HEAD)) - n * F::splat(PIO2_TAIL)
}

/// `x · 2/π`, the quotient [`reduce`] takes the rounded multiple of.
#[inline(always)]
fn quadrants<F: Real>(x: F) -> F {
    x * F::splat(TWO_OVER_PI)
}

/// The fdlibm kernels on the reduced argument r ∈ [−π/4, π/4]: (sin r, cos r).
#[inline(always)]
fn kernel<F: Real>(r: F) -> (F, F) {
    let c = F::splat;
    let z = r * r;
    let sin_poly = c(S2) + z * (c(S3) + z * (c(S4) + z * (c(S5) + z * c(S6))));
    let sin_r = r + (z * r) * (c(S1) + z * sin_poly);
    let cos_poly = z * (c(C1) + z * (c(C2) + z * (c(C3) + z * (c(C4) + z * (c(C5) + z * c(C6))))));
    let half_z = c(0.5) * z;
    let w = c(1.0) - half_z;
    let cos_r = w + (((c(1.0) - w) - half_z) + z * cos_poly);
    (sin_r, cos_r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::{Floats, Scalar, Wide};

    /// The implementation before the branch-free quadrant and the inline rounding.
    fn sin_cos_with_match(x: f64) -> (f64, f64) {
        let n = (x * TWO_OVER_PI).round();
        let r = (x - n * PIO2_HEAD) - n * PIO2_TAIL;
        let z = r * r;
        let sin_poly = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
        let sin_r = r + (z * r) * (S1 + z * sin_poly);
        let cos_poly = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
        let half_z = 0.5 * z;
        let w = 1.0 - half_z;
        let cos_r = w + (((1.0 - w) - half_z) + z * cos_poly);
        match (n as i64) & 3 {
            0 => (sin_r, cos_r),
            1 => (cos_r, -sin_r),
            2 => (-sin_r, -cos_r),
            _ => (-cos_r, sin_r),
        }
    }

    #[test]
    fn the_branch_free_version_gives_the_same_bits() {
        let mut x = -400.0f64;
        while x < 400.0 {
            let (a, b) = (sin_cos::<Scalar>(x), sin_cos_with_match(x));
            assert_eq!(
                (a.0.to_bits(), a.1.to_bits()),
                (b.0.to_bits(), b.1.to_bits()),
                "{x}"
            );
            x += 0.000_731;
        }
        for k in -2000..2000 {
            // Exact multiples of π/4 and their neighbours, where the quadrant changes.
            let m = f64::from(k) * std::f64::consts::FRAC_PI_4;
            for y in [
                m,
                f64::from_bits(m.to_bits() + 1),
                f64::from_bits(m.to_bits().wrapping_sub(1)),
            ] {
                let (a, b) = (sin_cos::<Scalar>(y), sin_cos_with_match(y));
                assert_eq!(
                    (a.0.to_bits(), a.1.to_bits()),
                    (b.0.to_bits(), b.1.to_bits()),
                    "{y}"
                );
            }
        }
    }

    /// Distance in units in the last place, against the platform libm (an independent
    /// implementation).
    fn ulps(a: f64, b: f64) -> f64 {
        let scale = f64::EPSILON * a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / scale
    }

    #[test]
    fn agrees_with_libm_within_two_ulps_over_the_swing() {
        let mut worst = 0.0f64;
        let mut worst_abs = 0.0f64;
        for i in 0..200_001 {
            let x = -20.0 + 40.0 * f64::from(i) / 200_000.0;
            let (s, c) = sin_cos::<Scalar>(x);
            // Near a zero of sin or cos the relative ulp count explodes for both libraries;
            // compare absolutely there.
            worst_abs = worst_abs.max((s - x.sin()).abs()).max((c - x.cos()).abs());
            if x.sin().abs() > 1e-3 {
                worst = worst.max(ulps(s, x.sin()));
            }
            if x.cos().abs() > 1e-3 {
                worst = worst.max(ulps(c, x.cos()));
            }
        }
        assert!(worst <= 2.0, "worst error {worst} ulps");
        assert!(
            worst_abs <= 4.0 * f64::EPSILON,
            "worst absolute error {worst_abs}"
        );
    }

    #[test]
    fn large_unwrapped_angles_stay_accurate() {
        for &x in &[100.0, 314.159, -987.654_321, 5_000.25] {
            let (s, c) = sin_cos::<Scalar>(x);
            assert!((s - f64::sin(x)).abs() < 1e-14, "sin({x})");
            assert!((c - f64::cos(x)).abs() < 1e-14, "cos({x})");
        }
    }

    #[test]
    fn lanes_give_the_scalar_bits() {
        let mut x = -500.0f64;
        while x < 500.0 {
            let v = Floats([x, -x, x * 0.5, x + 0.25]);
            let (s, c) = sin_cos::<Wide<4>>(v);
            for i in 0..4 {
                let (s1, c1) = sin_cos::<Scalar>(v.0[i]);
                assert_eq!(
                    (s.0[i].to_bits(), c.0[i].to_bits()),
                    (s1.to_bits(), c1.to_bits())
                );
            }
            x += 0.003_17;
        }
    }

    #[test]
    fn exact_values_at_special_points() {
        assert_eq!(sin_cos::<Scalar>(0.0), (0.0, 1.0));
        let (s, c) = sin_cos::<Scalar>(std::f64::consts::FRAC_PI_2);
        assert!((s - 1.0).abs() <= f64::EPSILON && c.abs() < 1e-16);
        let (s, c) = sin_cos::<Scalar>(std::f64::consts::PI);
        assert!(s.abs() < 1e-15 && (c + 1.0).abs() <= f64::EPSILON);
    }
}
