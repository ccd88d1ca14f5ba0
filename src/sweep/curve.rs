//! Learning curves at bounded resolution, summarised exactly in memory that does not grow with
//! the number of runs or episodes.
//!
//! A run's curve is the *sum* of its per-episode values (integers: steps) over each block of
//! episodes, so every summary is exact integer arithmetic: the per-cell histogram of block sums
//! gives the mean, its t-interval and the type-7 quartiles of the block means whatever order the
//! runs arrive in (threads, shards, resumes).

use std::collections::BTreeMap;

use crate::stats::t_quantile;

pub use crate::world::curve::{CurveAccumulator, CurveLayout};

/// The distribution over runs of one block's mean, as curves.csv reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlockSummary {
    /// Runs.
    pub n: u64,
    /// Mean of the block means.
    pub mean: f64,
    /// Student-t interval of the mean at the requested level (NaN for n < 2).
    pub mean_lo: f64,
    /// Upper end.
    pub mean_hi: f64,
    /// Median (type 7).
    pub median: f64,
    /// First quartile (type 7).
    pub q1: f64,
    /// Third quartile (type 7).
    pub q3: f64,
}

/// The histogram of one block's sums over runs: the exact count of every distinct sum.
///
/// The counts live in an open-addressed table (linear probing, at most half full), so that
/// folding in a run costs a multiplication and a probe or two per block; a `BTreeMap` walked
/// scattered nodes instead, 7% of a grid sweep's CPU. A slot is a 32-bit sum and a 32-bit
/// count, 8 bytes: a sweep's tables are bigger than a core's cache (about 1500 per worker for
/// `sweeps/epsilon.toml`), and at 16 bytes a slot they took twice the memory traffic to fold
/// into and to merge. What does not fit a slot (a sum of 2³² or more, a count that would pass
/// 2³² − 1) is counted exactly in a side map, which real sweeps leave empty. The sums are put
/// in order only where order matters (the quantiles), once per summary.
#[derive(Debug, Clone, Default)]
pub struct BlockHistogram {
    /// Empty, or a power of two long.
    slots: Vec<Slot>,
    /// Distinct sums in `slots`.
    distinct: usize,
    /// Runs counted.
    n: u64,
    /// Counts that do not fit a slot, by sum; a sum's count is its slot's plus this.
    overflow: BTreeMap<u64, u64>,
}

/// A slot of a [`BlockHistogram`]'s table; a count of 0 marks a free slot.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    sum: u32,
    count: u32,
}

impl PartialEq for BlockHistogram {
    /// The same counts, whatever order they arrived in.
    fn eq(&self, other: &Self) -> bool {
        self.n == other.n && self.sorted() == other.sorted()
    }
}

impl BlockHistogram {
    /// Adds one run's block sum.
    pub fn add(&mut self, sum: u64) {
        self.add_count(sum, 1);
    }

    /// Merges another histogram into this one, keeping the larger table and adding the
    /// smaller into it (a worker's sums go into an empty collection for free).
    pub fn merge(&mut self, mut other: BlockHistogram) {
        if other.distinct > self.distinct {
            std::mem::swap(self, &mut other);
        }
        for slot in other.slots.iter().filter(|s| s.count > 0) {
            self.add_narrow(slot.sum, slot.count);
        }
        for (&sum, &count) in &other.overflow {
            self.add_count(sum, count);
        }
    }

    /// Runs counted.
    pub fn n(&self) -> u64 {
        self.n
    }

    /// Counts `count` (≥ 1) more runs whose sum is `sum`.
    fn add_count(&mut self, sum: u64, count: u64) {
        match (u32::try_from(sum), u32::try_from(count)) {
            (Ok(key), Ok(narrow)) => self.add_narrow(key, narrow),
            _ => {
                self.n += count;
                *self.overflow.entry(sum).or_default() += count;
            }
        }
    }

    /// Counts `count` (≥ 1) more runs whose sum is `key`, both of which fit a slot.
    #[inline]
    fn add_narrow(&mut self, key: u32, narrow: u32) {
        self.n += u64::from(narrow);
        if 2 * (self.distinct + 1) > self.slots.len() {
            self.grow();
        }
        let mask = self.slots.len() - 1;
        let mut i = Self::home(key, mask);
        loop {
            let slot = &mut self.slots[i];
            if slot.count == 0 {
                *slot = Slot {
                    sum: key,
                    count: narrow,
                };
                self.distinct += 1;
                return;
            }
            if slot.sum == key {
                match slot.count.checked_add(narrow) {
                    Some(total) => slot.count = total,
                    None => *self.overflow.entry(u64::from(key)).or_default() += u64::from(narrow),
                }
                return;
            }
            i = (i + 1) & mask;
        }
    }

    /// The first slot to probe for `sum` in a table of `mask + 1` slots (Fibonacci hashing:
    /// the high bits of the product, so that nearby sums spread out).
    fn home(sum: u32, mask: usize) -> usize {
        let bits = mask.count_ones();
        if bits == 0 {
            return 0;
        }
        (u64::from(sum).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> (64 - bits)) as usize
    }

    /// Doubles the table (8 slots at first) and puts every sum back.
    fn grow(&mut self) {
        let len = (self.slots.len() * 2).max(8);
        let old = std::mem::replace(&mut self.slots, vec![Slot::default(); len]);
        let mask = len - 1;
        for slot in old.into_iter().filter(|s| s.count > 0) {
            let mut i = Self::home(slot.sum, mask);
            while self.slots[i].count != 0 {
                i = (i + 1) & mask;
            }
            self.slots[i] = slot;
        }
    }

    /// The (sum, count) pairs held, in no particular order; a sum whose count overflowed its
    /// slot comes twice.
    fn pairs(&self) -> impl Iterator<Item = (u64, u64)> + '_ {
        let table = self
            .slots
            .iter()
            .filter(|s| s.count > 0)
            .map(|s| (u64::from(s.sum), u64::from(s.count)));
        table.chain(self.overflow.iter().map(|(&v, &c)| (v, c)))
    }

    /// The (sum, count) pairs in increasing order of the sum, each sum once.
    fn sorted(&self) -> Vec<(u64, u64)> {
        let mut pairs: Vec<(u64, u64)> = self.pairs().collect();
        pairs.sort_unstable_by_key(|&(v, _)| v);
        if !self.overflow.is_empty() {
            pairs.dedup_by(|next, kept| {
                let same = next.0 == kept.0;
                if same {
                    kept.1 += next.1;
                }
                same
            });
        }
        pairs
    }

    /// The k-th smallest of the `n` sums in `sorted` (0-based).
    fn nth(sorted: &[(u64, u64)], k: u64) -> u64 {
        let mut seen = 0;
        for &(v, c) in sorted {
            seen += c;
            if k < seen {
                return v;
            }
        }
        sorted.last().expect("a non-empty histogram").0
    }

    /// The type-7 p-quantile (numpy's default) of the `n` sums in `sorted`.
    fn quantile(sorted: &[(u64, u64)], n: u64, p: f64) -> f64 {
        let h = (n - 1) as f64 * p;
        let lo = h.floor() as u64;
        let (a, b) = (
            Self::nth(sorted, lo),
            Self::nth(sorted, (lo + 1).min(n - 1)),
        );
        a as f64 + (h - lo as f64) * (b as f64 - a as f64)
    }

    /// The summary of the block means (sums divided by `len` episodes), with a t-interval at
    /// `confidence`; `None` when empty.
    pub fn summary(&self, len: u32, confidence: f64) -> Option<BlockSummary> {
        let n = self.n();
        if n == 0 {
            return None;
        }
        let len = f64::from(len);
        let (mut s1, mut s2) = (0u128, 0u128);
        for (v, c) in self.pairs() {
            s1 += u128::from(v) * u128::from(c);
            s2 += u128::from(v) * u128::from(v) * u128::from(c);
        }
        let mean = s1 as f64 / n as f64 / len;
        let (mean_lo, mean_hi) = if n < 2 {
            (f64::NAN, f64::NAN)
        } else {
            // Sample variance of the sums, exactly: (n·Σv² − (Σv)²) / (n(n − 1)).
            let numerator = u128::from(n) * s2 - s1 * s1;
            if numerator == 0 {
                (mean, mean)
            } else {
                let variance = numerator as f64 / (n as f64 * (n - 1) as f64) / (len * len);
                let se = (variance / n as f64).sqrt();
                let t = t_quantile(0.5 + confidence / 2.0, (n - 1) as f64);
                (mean - t * se, mean + t * se)
            }
        };
        let sorted = self.sorted();
        Some(BlockSummary {
            n,
            mean,
            mean_lo,
            mean_hi,
            median: Self::quantile(&sorted, n, 0.5) / len,
            q1: Self::quantile(&sorted, n, 0.25) / len,
            q3: Self::quantile(&sorted, n, 0.75) / len,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_every_episode_once() {
        let l = CurveLayout::new(150, 200);
        assert_eq!((l.block, l.blocks), (1, 150));
        let l = CurveLayout::new(50_000, 200);
        assert_eq!((l.block, l.blocks), (250, 200));
        let l = CurveLayout::new(1001, 200);
        assert_eq!((l.block, l.blocks), (6, 167));
        assert_eq!(l.episodes_of(166), (997, 1001));
        assert_eq!(l.len_of(166), 5);
        // 500 evaluations every 100 episodes, scores of 10 starts, at 200 points.
        let e = CurveLayout::of_items(500, 200, 100, 10);
        assert_eq!((e.block, e.blocks), (3, 167));
        assert_eq!(e.episodes_of(0), (100, 300));
        assert_eq!(e.len_of(0), 30);
    }

    #[test]
    fn sums_are_per_block() {
        let mut a = CurveAccumulator::new(CurveLayout::new(5, 2));
        for v in [1, 2, 3, 10, 20] {
            a.push(v);
        }
        assert_eq!(a.finish(), vec![6, 30]);
    }

    #[test]
    fn summaries_match_numpy_and_scipy() {
        // Block means 1.5, 2, 4, 4, 10 (sums of 2 episodes: 3, 4, 8, 8, 20).
        // numpy: mean 4.3, quantile([.25, .5, .75]) = [2, 4, 4];
        // scipy.stats.t.interval(0.95, 4, loc=4.3, scale=sem) gives 4.3 ± t·sem.
        let mut h = BlockHistogram::default();
        for s in [8, 3, 20, 4, 8] {
            h.add(s);
        }
        let s = h.summary(2, 0.95).unwrap();
        assert_eq!(s.n, 5);
        assert!((s.mean - 4.3).abs() < 1e-12);
        assert_eq!((s.q1, s.median, s.q3), (2.0, 4.0, 4.0));
        // Sample variance of the means 45.8 / 4 = 11.45; sem = sqrt(11.45 / 5); t(0.975, 4) =
        // 2.7764451051977987.
        let half = 2.776_445_105_197_799 * (11.45f64 / 5.0).sqrt();
        assert!((s.mean_lo - (4.3 - half)).abs() < 1e-9, "{}", s.mean_lo);
        assert!((s.mean_hi - (4.3 + half)).abs() < 1e-9);
    }

    #[test]
    fn many_distinct_sums_are_counted_exactly() {
        use rand::{Rng, SeedableRng};
        // Narrow and wide sums, many repeated, through every growth of the table: the counts
        // are those of a plain sort of the raw sums, and so are the type-7 quartiles.
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut raw = Vec::new();
        let mut h = BlockHistogram::default();
        for i in 0..20_000u64 {
            let v = match i % 3 {
                0 => 18 + rng.next_u64() % 5,
                1 => rng.next_u64() % 100_000,
                _ => rng.next_u64() >> 1,
            };
            raw.push(v);
            h.add(v);
        }
        raw.sort_unstable();
        let mut counted: Vec<(u64, u64)> = Vec::new();
        for &v in &raw {
            match counted.last_mut() {
                Some((last, c)) if *last == v => *c += 1,
                _ => counted.push((v, 1)),
            }
        }
        assert_eq!(h.n(), raw.len() as u64);
        assert_eq!(h.sorted(), counted);
        let type7 = |p: f64| {
            let x = (raw.len() - 1) as f64 * p;
            let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
            raw[lo] as f64 + (x - lo as f64) * (raw[hi] as f64 - raw[lo] as f64)
        };
        let s = h.summary(1, 0.95).unwrap();
        assert_eq!(
            (s.q1, s.median, s.q3),
            (type7(0.25), type7(0.5), type7(0.75))
        );
    }

    #[test]
    fn counts_and_sums_beyond_32_bits_are_exact() {
        // Counts past 2³² − 1 (a slot's limit) and sums of 2³² and more go to the side map;
        // the totals, the order and the quartiles are those of the raw multiset.
        let big = u64::from(u32::MAX);
        let mut h = BlockHistogram::default();
        h.add_count(7, big - 1);
        h.add(7);
        h.add(7); // the slot would pass 2³² − 1: this one goes to the side map
        h.add_count(3, big + 5); // too big for a slot at once
        h.add(1 << 40);
        h.add(5);
        assert_eq!(h.n(), (big + 1) + (big + 5) + 2);
        assert_eq!(
            h.sorted(),
            vec![(3, big + 5), (5, 1), (7, big + 1), (1 << 40, 1)]
        );
        // n = 2³³ + 6 sums in order: 3 at ranks 0 ..= 2³² + 3, 5 at 2³² + 4, 7 at 2³² + 5 ..=
        // 2³³ + 4, 2⁴⁰ last. Type 7 puts q1 at rank (n − 1)/4 ≈ 2³¹ (a 3), the median at
        // 2³² + 2.5 (between two 3s), q3 at 3 · 2³¹ + 3.75 (between two 7s).
        let (sorted, n) = (h.sorted(), h.n());
        let quartiles = |p| BlockHistogram::quantile(&sorted, n, p);
        assert_eq!(
            (quartiles(0.25), quartiles(0.5), quartiles(0.75)),
            (3.0, 3.0, 7.0)
        );
        // One more 5 and one more large sum move the median to rank 2³² + 3.5: between the last 3 and
        // the first 5.
        let mut shifted = h.clone();
        shifted.add(5);
        shifted.add(1 << 41);
        let sorted = shifted.sorted();
        assert_eq!(BlockHistogram::quantile(&sorted, shifted.n(), 0.5), 4.0);
        // Merging splits nothing: the other way round gives the same counts.
        let mut other = BlockHistogram::default();
        other.add(5);
        other.merge(h.clone());
        let mut again = h.clone();
        again.add(5);
        assert_eq!(other, again);
        assert_eq!(other.sorted()[1], (5, 2));
    }

    #[test]
    fn order_of_arrival_does_not_matter() {
        let (mut a, mut b, mut c) = (
            BlockHistogram::default(),
            BlockHistogram::default(),
            BlockHistogram::default(),
        );
        for s in [5, 1, 9, 9, 2] {
            a.add(s);
        }
        for s in [9, 2, 5] {
            b.add(s);
        }
        for s in [1, 9] {
            c.add(s);
        }
        b.merge(c);
        assert_eq!(a, b);
        // Merged either way round, into an empty one or a fuller one: the same counts.
        let (mut d, mut e) = (BlockHistogram::default(), BlockHistogram::default());
        for s in [1, 9, 9, 2] {
            e.add(s);
        }
        d.add(5);
        d.merge(e.clone());
        let mut f = BlockHistogram::default();
        f.merge(d.clone());
        assert_eq!((a.clone(), a.clone()), (d, f));
        e.add(5);
        assert_eq!(a, e);
        assert_eq!(a.summary(3, 0.95), b.summary(3, 0.95));
    }
}
