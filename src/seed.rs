//! The reproducibility contract (docs/method.md §5).
//!
//! Every generator of a run is seeded from a value *derived* (never summed) from the master seed,
//! the replicate index and a stream identifier; the supervisor stream also mixes in a stable key of
//! the cell's parameters. The environment and exploration streams do **not** depend on the cell, so
//! replicate `k` of a supervised cell and of its unsupervised baseline start from the same draws
//! (common random numbers) and can be compared in pairs.
//!
//! Changing anything in this file changes every result: the values are pinned in tests, and a
//! change is a value-breaking change to be noted in the README.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The generator used everywhere: portable and value-stable across platforms and versions.
pub type SrlRng = Xoshiro256PlusPlus;

/// SplitMix64's finaliser (Steele, Lea & Flood 2014): a bijective avalanche of one 64-bit word.
pub const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Combines an accumulated seed with one more input, order-sensitively.
///
/// `mix(a, b)` is `splitmix64(a ^ splitmix64(b))`: both inputs pass through the avalanche, so
/// neighbouring replicates or streams give unrelated seeds (a sum would make
/// `(seed, replicate + 1)` collide with `(seed + 1, replicate)`).
pub const fn mix(accumulated: u64, input: u64) -> u64 {
    splitmix64(accumulated ^ splitmix64(input))
}

/// A stable 64-bit key of a text: FNV-1a followed by SplitMix64.
///
/// Used for the cell key (the canonical text of a cell's parameters). Unlike
/// `std::collections::hash_map::DefaultHasher`, its value is fixed forever.
pub fn stable_key(text: &str) -> u64 {
    let mut hash: u64 = 0xCBF2_9CE4_8422_2325;
    for byte in text.bytes() {
        hash ^= u64::from(byte);
        hash = hash.wrapping_mul(0x0000_0100_0000_01B3);
    }
    splitmix64(hash)
}

/// The independent random streams of one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Initial states and any randomness of the environment.
    Environment = 1,
    /// ε-tests, random actions and random tie-breaking of the learner.
    Exploration = 2,
    /// The supervisor-fraction coin (also keyed by the cell).
    Supervisor = 3,
    /// Start states of the periodic greedy evaluations (cart-pole balance).
    Evaluation = 4,
}

/// The seed of replicate `replicate` under `master`: the value reported in `runs.csv`.
pub const fn replicate_seed(master: u64, replicate: u64) -> u64 {
    mix(master, replicate)
}

/// The seeds of every stream of one run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSeeds {
    /// Seed of the replicate, from which the streams derive.
    pub replicate: u64,
    /// Environment stream (shared by all cells of a replicate).
    pub environment: u64,
    /// Exploration stream (shared by all cells of a replicate).
    pub exploration: u64,
    /// Supervisor stream (specific to the cell).
    pub supervisor: u64,
    /// Evaluation stream (shared by all cells of a replicate).
    pub evaluation: u64,
}

impl RunSeeds {
    /// Derives the seeds of replicate `replicate` of the cell whose stable key is `cell_key`.
    pub const fn derive(master: u64, replicate: u64, cell_key: u64) -> Self {
        let base = replicate_seed(master, replicate);
        RunSeeds {
            replicate: base,
            environment: mix(base, Stream::Environment as u64),
            exploration: mix(base, Stream::Exploration as u64),
            supervisor: mix(mix(base, Stream::Supervisor as u64), cell_key),
            evaluation: mix(base, Stream::Evaluation as u64),
        }
    }

    /// The generator of `stream` restarted for episode `episode`: `mix(stream seed, episode)`.
    /// With it, two runs of one replicate draw the same numbers at the start of every episode,
    /// however far apart the earlier episodes took them (an alternative pairing scheme).
    pub fn episode_rng(&self, stream: Stream, episode: u32) -> SrlRng {
        SrlRng::seed_from_u64(self.episode_seed(stream, episode))
    }

    /// The seed [`Self::episode_rng`] seeds its generator with.
    pub fn episode_seed(&self, stream: Stream, episode: u32) -> u64 {
        mix(self.rng_seed(stream), u64::from(episode))
    }

    /// The seed [`Self::rng`] seeds its generator with.
    pub fn rng_seed(&self, stream: Stream) -> u64 {
        match stream {
            Stream::Environment => self.environment,
            Stream::Exploration => self.exploration,
            Stream::Supervisor => self.supervisor,
            Stream::Evaluation => self.evaluation,
        }
    }

    /// Builds the generator of one stream.
    pub fn rng(&self, stream: Stream) -> SrlRng {
        SrlRng::seed_from_u64(self.rng_seed(stream))
    }
}

/// The four state words of `SrlRng::seed_from_u64(seed)` (xoshiro256++), for code that runs
/// the generator's arithmetic itself (the grid-world lanes): rand_xoshiro fills the 32-byte
/// seed with SplitMix64 words, little-endian, mapping an all-zero seed to SplitMix64(0)'s first
/// four words. Tested draw for draw against the crate.
pub fn xoshiro_state(seed: u64) -> [u64; 4] {
    use rand::Rng;
    let words = |seed| {
        let mut splitmix = rand_xoshiro::SplitMix64::seed_from_u64(seed);
        std::array::from_fn(|_| splitmix.next_u64())
    };
    let state: [u64; 4] = words(seed);
    if state == [0; 4] { words(0) } else { state }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xoshiro_state_is_the_crates_generator_draw_for_draw() {
        use rand::Rng;
        for seed in [0, 1, 7, u64::MAX, 0x9E37_79B9_7F4A_7C15, 123_456_789] {
            let mut crate_rng = SrlRng::seed_from_u64(seed);
            // xoshiro256++ by hand from the state words (Blackman and Vigna's reference code).
            let mut s = xoshiro_state(seed);
            for _ in 0..1000 {
                let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
                let t = s[1] << 17;
                s[2] ^= s[0];
                s[3] ^= s[1];
                s[1] ^= s[2];
                s[0] ^= s[3];
                s[2] ^= t;
                s[3] = s[3].rotate_left(45);
                assert_eq!(out, crate_rng.next_u64(), "seed {seed}");
            }
        }
    }

    #[test]
    fn splitmix64_matches_published_sequence() {
        // Reference: the SplitMix64 generator seeded with 0 (Vigna's splitmix64.c) outputs
        // 0xE220A8397B1DCDAF first; our finaliser applied to 0 is that first output.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        // Second output of the same generator = finaliser of the state 2 * golden gamma,
        // i.e. splitmix64(0x9E3779B97F4A7C15).
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn fnv1a_core_is_the_published_one() {
        // FNV-1a 64 of "a" is 0xAF63DC4C8601EC8C (Fowler/Noll/Vo test vectors).
        let mut hash: u64 = 0xCBF2_9CE4_8422_2325;
        hash ^= u64::from(b'a');
        hash = hash.wrapping_mul(0x0000_0100_0000_01B3);
        assert_eq!(hash, 0xAF63_DC4C_8601_EC8C);
        assert_eq!(stable_key("a"), splitmix64(0xAF63_DC4C_8601_EC8C));
    }

    #[test]
    fn derivation_is_not_a_sum() {
        let a = RunSeeds::derive(1, 2, 0);
        let b = RunSeeds::derive(2, 1, 0);
        assert_ne!(a.replicate, b.replicate);
        assert_ne!(a.environment, a.exploration);
    }

    #[test]
    fn baseline_and_supervised_share_environment_and_exploration() {
        let sup = RunSeeds::derive(20261213, 7, stable_key("supervised"));
        let base = RunSeeds::derive(20261213, 7, stable_key("baseline"));
        assert_eq!(sup.environment, base.environment);
        assert_eq!(sup.exploration, base.exploration);
        assert_eq!(sup.evaluation, base.evaluation);
        assert_ne!(sup.supervisor, base.supervisor);
    }

    /// Pinned values: if this test fails, every published result changes. Update only with a
    /// README note of the value-breaking change.
    #[test]
    fn derived_seeds_are_pinned() {
        let seeds = RunSeeds::derive(20261213, 0, stable_key("epsilon=0.1"));
        let pinned = [
            seeds.replicate,
            seeds.environment,
            seeds.exploration,
            seeds.supervisor,
        ];
        assert_eq!(pinned, PINNED);
    }

    const PINNED: [u64; 4] = [
        2523427321809807913,
        7366790098337747293,
        15020696929664543854,
        7889087189117369011,
    ];
}
