//! Random draws over lanes: xoshiro256++ (one generator per lane, each advancing only where
//! its lane draws), rand's `random_range` on `u32`, and the probability test of
//! [`Chance`](crate::agent::Chance). At width 1 each is the scalar draw of `rand` and
//! `rand_xoshiro`, draw for draw (tested below against the crates themselves).

use super::{Mask, Word};

/// One xoshiro256++ generator per lane (Blackman and Vigna), as four state words.
#[derive(Debug, Clone, Copy)]
pub struct Xoshiro<U> {
    s: [U; 4],
}

impl<U: Word> Xoshiro<U> {
    /// Generators at the state words `words(lane)`; see
    /// [`xoshiro_state`](crate::seed::xoshiro_state).
    #[inline(always)]
    pub fn from_states(mut words: impl FnMut(usize) -> [u64; 4]) -> Self {
        let mut s = [U::splat(0); 4];
        for lane in 0..U::WIDTH {
            let state = words(lane);
            for (w, word) in s.iter_mut().enumerate() {
                *word = U::from_fn(|l| if l == lane { state[w] } else { word.lane(l) });
            }
        }
        Xoshiro { s }
    }

    /// Lane `lane`'s generator restarted at the state words `words`.
    #[inline(always)]
    pub fn set_lane(&mut self, lane: usize, words: [u64; 4]) {
        for (w, word) in self.s.iter_mut().enumerate() {
            *word = U::from_fn(|l| if l == lane { words[w] } else { word.lane(l) });
        }
    }

    /// One output per lane; the state advances only in the lanes of `draw` (the outputs of
    /// the others are to be ignored).
    #[inline(always)]
    pub fn next_if(&mut self, draw: U::Mask) -> U {
        let [s0, s1, s2, s3] = self.s;
        // One lane: a branch (its outcome the run's, well predicted) instead of four selects.
        if U::WIDTH == 1 && !draw.any() {
            return s0.add(s3).rotl::<23, 41>().add(s0);
        }
        let out = s0.add(s3).rotl::<23, 41>().add(s0);
        let t = s1.shl::<17>();
        let n2 = s2.xor(s0);
        let n3 = s3.xor(s1);
        let n1 = s1.xor(n2);
        let n0 = s0.xor(n3);
        let n2 = n2.xor(t);
        let n3 = n3.rotl::<45, 19>();
        self.s = [
            U::select(draw, n0, s0),
            U::select(draw, n1, s1),
            U::select(draw, n2, s2),
            U::select(draw, n3, s3),
        ];
        out
    }
}

/// rand's `random_range(0..range)` on `u32` in the lanes of `draw`, from their draw `x` (an
/// output of `rng`): the high word of (x >> 32) · range, less a borrow from a second draw when
/// the low word falls in the biased zone (Canon's method as rand implements it: about 3 in 2³²
/// draws for a range of 3, never for 2 or 4). `range` is between 1 and 2³².
#[inline(always)]
pub fn below<U: Word>(x: U, range: U, draw: U::Mask, rng: &mut Xoshiro<U>) -> U {
    let product = x.shr::<32>().mul_lo32(range);
    let high = product.shr::<32>();
    let low = product.and(U::splat(u64::from(u32::MAX)));
    let zone = U::splat(1 << 32).sub(range);
    let biased = draw & low.greater(zone);
    if !biased.any() {
        return high;
    }
    let again = rng.next_if(biased);
    let extra = again.shr::<32>().mul_lo32(range).shr::<32>();
    let carry = low.add(extra).greater(U::splat(u64::from(u32::MAX)));
    // The carry is subtracted as the all-bits mask (−1) it is: high + 1 where it holds.
    high.sub(U::select(biased & carry, U::splat(u64::MAX), U::splat(0)))
}

/// `x >> 11 < threshold` lane by lane: the test of
/// [`Chance::sample`](crate::agent::Chance::sample) on the draw `x`.
#[inline(always)]
pub fn passes<U: Word>(x: U, threshold: U) -> U::Mask {
    threshold.greater(x.shr::<11>())
}

#[cfg(test)]
mod tests {
    use std::convert::Infallible;

    use rand::{Rng, RngExt, SeedableRng, TryRng};

    use super::*;
    use crate::lanes::{Bits, Masks};
    use crate::seed::{SrlRng, xoshiro_state};

    #[test]
    fn each_lane_is_the_crates_generator_and_advances_only_when_it_draws() {
        let seeds = [3u64, 0, 99, u64::MAX];
        let mut crates: Vec<SrlRng> = seeds.iter().map(|&s| SrlRng::seed_from_u64(s)).collect();
        let mut lanes = Xoshiro::<Bits<4>>::from_states(|l| xoshiro_state(seeds[l]));
        let mut one = Xoshiro::<u64>::from_states(|_| xoshiro_state(seeds[2]));
        let mut pick = SrlRng::seed_from_u64(1);
        for _ in 0..5_000 {
            let draws: [bool; 4] = std::array::from_fn(|_| pick.random::<bool>());
            let mask = Masks::<4>::from_fn(|l| draws[l]);
            let out = lanes.next_if(mask);
            for l in 0..4 {
                if draws[l] {
                    assert_eq!(out.0[l], crates[l].next_u64(), "lane {l}");
                }
            }
            if draws[2] {
                assert_eq!(one.next_if(true), out.0[2]);
            }
        }
    }

    /// A generator whose first output is `first`, then those of `rest`.
    struct Then {
        first: Option<u64>,
        rest: SrlRng,
    }

    impl TryRng for Then {
        type Error = Infallible;
        fn try_next_u32(&mut self) -> Result<u32, Infallible> {
            Ok((self.try_next_u64()? >> 32) as u32)
        }
        fn try_next_u64(&mut self) -> Result<u64, Infallible> {
            Ok(self
                .first
                .take()
                .unwrap_or_else(|| Rng::next_u64(&mut self.rest)))
        }
        fn try_fill_bytes(&mut self, _: &mut [u8]) -> Result<(), Infallible> {
            unreachable!("not drawn")
        }
    }

    #[test]
    fn a_range_draw_is_rands_biased_zone_included() {
        // High words whose product with 3 falls in the biased zone (the first two: low words
        // 2³² − 1 and 2³² − 2, above 2³² − 3), one at its edge (2³² − 3, not in it), and others.
        let highs = [0x5555_5555u64, 0xAAAA_AAAA, 0xFFFF_FFFF, 7, 0x5555_5554];
        let mut biased = 0;
        for (k, &h) in highs.iter().enumerate() {
            for range in [2u32, 3, 4] {
                for seed in 0..40u64 {
                    let x = h << 32 | (seed * 977 + k as u64);
                    let mut reference = Then {
                        first: Some(x),
                        rest: SrlRng::seed_from_u64(seed),
                    };
                    let expected = reference.random_range(0..range);
                    let after = Rng::next_u64(&mut reference);
                    // At width 1 and at width 4 (every lane the same).
                    let mut one = Xoshiro::<u64>::from_states(|_| xoshiro_state(seed));
                    let got = below(x, u64::from(range), true, &mut one);
                    assert_eq!(got, u64::from(expected), "x {x:#x}, range {range}");
                    assert_eq!(one.next_if(true), after, "the same draws");
                    let mut four = Xoshiro::<Bits<4>>::from_states(|_| xoshiro_state(seed));
                    let all = Mask::splat(true);
                    let got4 = below(
                        Bits::splat(x),
                        Bits::splat(u64::from(range)),
                        all,
                        &mut four,
                    );
                    assert_eq!(got4.0, [u64::from(expected); 4]);
                    assert_eq!(four.next_if(all).0, [after; 4]);
                    // rand drew a second number exactly in the biased zone.
                    let untouched = Rng::next_u64(&mut SrlRng::seed_from_u64(seed));
                    biased += u32::from(after != untouched);
                }
            }
        }
        assert_eq!(
            biased,
            2 * 40,
            "the biased zone was exercised, for range 3 only"
        );
    }

    #[test]
    fn the_probability_test_is_chances() {
        use crate::agent::Chance;
        let mut rng = SrlRng::seed_from_u64(4);
        for p in [0.0, 0.1, 0.5, 1.0] {
            let chance = Chance::new(p);
            for _ in 0..10_000 {
                let x = rng.next_u64();
                let mut replay = Then {
                    first: Some(x),
                    rest: SrlRng::seed_from_u64(0),
                };
                assert_eq!(
                    passes(x, chance.threshold()),
                    chance.sample(&mut replay),
                    "p = {p}"
                );
            }
        }
    }
}
