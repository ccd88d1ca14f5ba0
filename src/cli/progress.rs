//! Progress while a sweep runs: a bar on a terminal, a plain line every 5 s otherwise.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::sweep::Progress;

/// Draws the progress of `total` runs.
pub struct ProgressDisplay {
    total: u64,
    started: Instant,
    bar: Option<indicatif::ProgressBar>,
    last_line: Mutex<Instant>,
}

impl ProgressDisplay {
    /// A display, or `None` when quiet or there is nothing to do.
    pub fn new(quiet: bool, total: u64) -> Option<Self> {
        if quiet || total == 0 {
            return None;
        }
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = indicatif::ProgressBar::new(total);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40.cyan/blue} {pos}/{len} runs  ETA {eta}  {msg}",
                )
                .expect("valid template"),
            );
            bar
        });
        Some(ProgressDisplay {
            total,
            started: Instant::now(),
            bar,
            last_line: Mutex::new(Instant::now()),
        })
    }

    /// Shows `p`.
    pub fn update(&self, p: Progress) {
        let elapsed = self.started.elapsed().as_secs_f64().max(1e-9);
        let rate = p.done as f64 / elapsed;
        if let Some(bar) = &self.bar {
            bar.set_position(p.done);
            bar.set_message(format!(
                "{rate:.0} runs/s, {:.1} M env steps/s",
                p.env_steps as f64 / elapsed / 1e6
            ));
            return;
        }
        let Ok(mut last) = self.last_line.try_lock() else {
            return;
        };
        if last.elapsed() >= Duration::from_secs(5) {
            *last = Instant::now();
            let eta = if rate > 0.0 {
                (self.total - p.done) as f64 / rate
            } else {
                f64::INFINITY
            };
            eprintln!(
                "{}/{} runs, {rate:.1} runs/s, ETA {eta:.0} s",
                p.done, self.total
            );
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
