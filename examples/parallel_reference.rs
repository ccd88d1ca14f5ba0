//! The machine's own 1 → N thread scaling, for comparison with `srl-sweep --jobs N`: a loop
//! that shares nothing between its threads (a xorshift generator updating a table of its own
//! per thread), its iterations split evenly. Whatever this loses at N threads is the machine's
//! (frequency, shared caches, a hypervisor's other guests), not srl's.
//!
//! ```text
//! cargo run --release --example parallel_reference -- THREADS [ITERATIONS] [WORKING_SET_BYTES]
//! ```
//!
//! Prints the wall seconds. `scripts/scaling.sh` runs it beside a sweep.

use std::time::Instant;

/// `iterations` steps over a table of `words` counters; returns a checksum so that the work
/// cannot be optimised away.
fn spin(seed: u64, iterations: u64, words: usize) -> u64 {
    let mut table = vec![0u32; words.max(1)];
    let mut x = 0x9E37_79B9_7F4A_7C15 ^ seed;
    let mut sum = 0u64;
    for _ in 0..iterations {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let k = (x >> 20) as usize % table.len();
        table[k] = table[k].wrapping_add(x as u32);
        sum = sum.wrapping_add(u64::from(table[(k * 7) % table.len()]));
    }
    sum
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: u64| -> u64 {
        args.get(i).map_or(default, |a| {
            a.parse().unwrap_or_else(|_| {
                eprintln!(
                    "parallel_reference: argument {} ({a:?}) is not a whole number",
                    i + 1
                );
                std::process::exit(2)
            })
        })
    };
    let threads = arg(0, 1).max(1);
    let iterations = arg(1, 200_000_000);
    let words = (arg(2, 65_536) / 4) as usize;
    let per_thread = iterations / threads;
    let start = Instant::now();
    let sum = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|t| scope.spawn(move || spin(t, per_thread, words)))
            .collect();
        workers
            .into_iter()
            .map(|w| w.join().expect("a worker"))
            .fold(0u64, u64::wrapping_add)
    });
    let wall = start.elapsed().as_secs_f64();
    // The checksum goes to stderr: stdout is the number the script reads.
    eprintln!("checksum {sum}");
    println!("{wall:.4}");
}
