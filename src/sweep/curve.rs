//! Learning curves at bounded resolution: memory does not grow with the number of episodes.

/// Block layout of a curve: `episodes` split into blocks of `block` consecutive episodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CurveLayout {
    /// Episodes per block (the last block may be shorter).
    pub block: u32,
    /// Number of blocks (≤ `curve_points`).
    pub blocks: u32,
    /// Episodes in the budget.
    pub episodes: u32,
}

impl CurveLayout {
    /// The layout for `episodes` at no more than `curve_points` blocks.
    pub fn new(episodes: u32, curve_points: u32) -> Self {
        let block = episodes.div_ceil(curve_points.max(1)).max(1);
        CurveLayout {
            block,
            blocks: episodes.div_ceil(block),
            episodes,
        }
    }

    /// First and last episode (1-based, inclusive) of block `b`.
    pub fn episodes_of(&self, b: u32) -> (u32, u32) {
        let first = b * self.block + 1;
        (first, ((b + 1) * self.block).min(self.episodes))
    }
}

/// Accumulates one run's per-episode values into block means.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveAccumulator {
    layout: CurveLayout,
    means: Vec<f64>,
    sum: f64,
    count: u32,
}

impl CurveAccumulator {
    /// An empty accumulator.
    pub fn new(layout: CurveLayout) -> Self {
        CurveAccumulator {
            layout,
            means: Vec::with_capacity(layout.blocks as usize),
            sum: 0.0,
            count: 0,
        }
    }

    /// Adds the next episode's value.
    #[inline]
    pub fn push(&mut self, value: f64) {
        self.sum += value;
        self.count += 1;
        if self.count == self.layout.block {
            self.flush();
        }
    }

    fn flush(&mut self) {
        if self.count > 0 {
            self.means.push(self.sum / f64::from(self.count));
            self.sum = 0.0;
            self.count = 0;
        }
    }

    /// The block means (a final partial block included).
    pub fn finish(mut self) -> Vec<f64> {
        self.flush();
        self.means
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
    }

    #[test]
    fn means_are_per_block() {
        let mut a = CurveAccumulator::new(CurveLayout::new(5, 2));
        for v in [1.0, 2.0, 3.0, 10.0, 20.0] {
            a.push(v);
        }
        assert_eq!(a.finish(), vec![2.0, 15.0]);
    }
}
