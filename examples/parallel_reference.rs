//! The machine's own 1 → N thread scaling, for comparison with `srl-sweep --jobs N`: loops
//! that share nothing between their threads, their iterations split evenly. Whatever these
//! lose at N threads is the machine's (frequency, shared caches, a hypervisor's other guests),
//! not srl's. Two kinds:
//!
//! - `latency`: one dependent chain (a xorshift generator updating a table of its own per
//!   thread, `WORKING_SET_BYTES` of it), bound by the latency of its loads.
//! - `throughput`: eight independent multiply chains, bound by the multiplier's throughput
//!   rather than by a chain's latency (it touches no table and ignores `WORKING_SET_BYTES`).
//!
//! Neither is srl's code: a grid-world training keeps more of a core busy (about three
//! instructions a cycle, nearly all its data in the first-level cache), and on a virtual
//! machine whose cores a host shares it slowed where both loops kept their speed
//! (benches/README.md, seventh part). `scripts/scaling.sh` therefore also runs srl itself as N
//! processes that share nothing.
//!
//! ```text
//! cargo run --release --example parallel_reference -- THREADS [ITERATIONS] [WORKING_SET_BYTES] [latency|throughput]
//! ```
//!
//! Prints the wall seconds. `scripts/scaling.sh` runs both kinds beside a sweep.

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

/// `iterations` rounds of eight independent 64-bit multiply-adds (linear congruential
/// generators): limited by the multiplier's throughput, not by any one chain's latency.
fn multiply(seed: u64, iterations: u64) -> u64 {
    let mut chains: [u64; 8] = std::array::from_fn(|k| seed.wrapping_add(k as u64));
    for _ in 0..iterations {
        for c in &mut chains {
            *c = c
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
        }
    }
    chains.iter().fold(0, |a, c| a ^ c)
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
    let throughput = match args.get(3).map(String::as_str) {
        None | Some("latency") => false,
        Some("throughput") => true,
        Some(other) => {
            eprintln!(
                "parallel_reference: argument 4 ({other:?}) is neither \"latency\" nor \"throughput\""
            );
            std::process::exit(2)
        }
    };
    let per_thread = iterations / threads;
    let start = Instant::now();
    let sum = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || {
                    if throughput {
                        multiply(t, per_thread)
                    } else {
                        spin(t, per_thread, words)
                    }
                })
            })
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
