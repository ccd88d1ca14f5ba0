//! A fixed, portable `sin_cos` for the cart-pole integrator.
//!
//! The platform libm is not guaranteed to give the same last bit on every machine, and glibc's
//! `sincos` costs about 18 ns (see the performance notes in the README). This is the classic
//! fdlibm construction: Cody–Waite reduction by π/2 in two parts, then the fdlibm minimax kernels
//! on [−π/4, π/4]. It is accurate to about one ulp for |x| < 2¹⁹·π/2 (far beyond any angle a
//! 1 000-step episode reaches) and gives identical bits everywhere, since Rust never contracts
//! `a * b + c` into an FMA on its own.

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

/// Sine and cosine of `x` (radians), bit-identical on every platform.
///
/// Beyond |x| ≈ 8·10⁵ the two-part reduction loses accuracy; the cart-pole never gets there
/// (its angle grows by at most a few hundred radians per episode), and the integrator keeps
/// working with the unwrapped angle as SPEC §3 requires.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
            let (s, c) = sin_cos(x);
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
            let (s, c) = sin_cos(x);
            assert!((s - f64::sin(x)).abs() < 1e-14, "sin({x})");
            assert!((c - f64::cos(x)).abs() < 1e-14, "cos({x})");
        }
    }

    #[test]
    fn exact_values_at_special_points() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(std::f64::consts::FRAC_PI_2);
        assert!((s - 1.0).abs() <= f64::EPSILON && c.abs() < 1e-16);
        let (s, c) = sin_cos(std::f64::consts::PI);
        assert!(s.abs() < 1e-15 && (c + 1.0).abs() <= f64::EPSILON);
    }
}
