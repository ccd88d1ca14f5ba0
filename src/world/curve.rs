//! A run's learning curve at bounded resolution: its per-episode values summed over blocks of
//! episodes (integers, so every summary over runs is exact; `sweep::curve` holds those).

/// Block layout of a curve: its `items` (training episodes, or evaluations) split into blocks
/// of `block` consecutive items.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CurveLayout {
    /// Items per block (the last block may be shorter).
    pub block: u32,
    /// Number of blocks (≤ `curve_points`).
    pub blocks: u32,
    /// Items in the budget.
    pub items: u32,
    /// Episodes per item (1, or the evaluation period).
    pub episodes_per_item: u32,
    /// What one item's value is divided by to give the curve's value (1, or the evaluation's
    /// number of starts for a score).
    pub divisor: u32,
}

impl CurveLayout {
    /// The layout of a per-episode curve over `episodes` at no more than `curve_points` blocks.
    pub fn new(episodes: u32, curve_points: u32) -> Self {
        CurveLayout::of_items(episodes, curve_points, 1, 1)
    }

    /// The layout of `items` values, item i at episode i·`episodes_per_item`, each divided by
    /// `divisor`.
    pub fn of_items(items: u32, curve_points: u32, episodes_per_item: u32, divisor: u32) -> Self {
        let block = items.div_ceil(curve_points.max(1)).max(1);
        CurveLayout {
            block,
            blocks: items.div_ceil(block),
            items,
            episodes_per_item,
            divisor,
        }
    }

    /// First and last item (1-based, inclusive) of block `b`.
    fn items_of(&self, b: u32) -> (u32, u32) {
        let first = b * self.block + 1;
        (first, ((b + 1) * self.block).min(self.items))
    }

    /// First and last episode (1-based, inclusive) of block `b`: for evaluations, the episodes
    /// after which the block's first and last evaluation ran.
    pub fn episodes_of(&self, b: u32) -> (u32, u32) {
        let (first, last) = self.items_of(b);
        let k = self.episodes_per_item;
        if k == 1 {
            (first, last)
        } else {
            (first * k, last * k)
        }
    }

    /// What block `b`'s sum is divided by to give its mean: its items × the divisor.
    pub fn len_of(&self, b: u32) -> u32 {
        let (first, last) = self.items_of(b);
        (last + 1 - first) * self.divisor
    }
}

/// Accumulates one run's per-episode values into block sums.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveAccumulator {
    layout: CurveLayout,
    sums: Vec<u64>,
    sum: u64,
    count: u32,
}

impl CurveAccumulator {
    /// An empty accumulator.
    pub fn new(layout: CurveLayout) -> Self {
        CurveAccumulator {
            layout,
            sums: Vec::with_capacity(layout.blocks as usize),
            sum: 0,
            count: 0,
        }
    }

    /// Adds the next episode's value.
    #[inline]
    pub fn push(&mut self, value: u32) {
        self.sum += u64::from(value);
        self.count += 1;
        if self.count == self.layout.block {
            self.flush();
        }
    }

    fn flush(&mut self) {
        if self.count > 0 {
            self.sums.push(self.sum);
            self.sum = 0;
            self.count = 0;
        }
    }

    /// The block sums (a final partial block included).
    pub fn finish(mut self) -> Vec<u64> {
        self.flush();
        self.sums
    }
}

/// What the runs in a world's lanes carry while they run (their curves), by run id: as many
/// entries as there are lanes, so a search of a short list (made after every episode).
#[derive(Debug)]
pub struct InFlight<T> {
    runs: Vec<(u64, T)>,
}

impl<T> Default for InFlight<T> {
    fn default() -> Self {
        InFlight { runs: Vec::new() }
    }
}

impl<T> InFlight<T> {
    /// Run `run` started, carrying `value`.
    pub fn start(&mut self, run: u64, value: T) {
        self.runs.push((run, value));
    }

    /// What run `run` carries.
    ///
    /// # Panics
    /// If `run` was not started (or has finished).
    pub fn get_mut(&mut self, run: u64) -> &mut T {
        let (_, value) = self
            .runs
            .iter_mut()
            .find(|(id, _)| *id == run)
            .expect("a started run");
        value
    }

    /// Run `run` finished: what it carried.
    ///
    /// # Panics
    /// If `run` was not started (or has finished).
    pub fn finish(&mut self, run: u64) -> T {
        let at = self
            .runs
            .iter()
            .position(|(id, _)| *id == run)
            .expect("a started run");
        self.runs.swap_remove(at).1
    }
}
