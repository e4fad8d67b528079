//! The terminal's progress bar and the ticker that shows, during a load
//! step, the Newton iteration and the cells done.

use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;

/// A bar over `total` load steps, `done` of them already done.
pub(crate) fn bar(total: usize, done: usize) -> ProgressBar {
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} step {pos}/{len} eta {eta} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(done as u64);
    bar
}

/// Runs `step` (load step `next`) while a ticker thread shows on `bar` the
/// Newton iteration and the cells done, from `counter` (cell evaluations so
/// far, `n_cells` per iteration).
pub(crate) fn with_ticker<T>(
    bar: &ProgressBar,
    counter: &AtomicU64,
    n_cells: u64,
    next: usize,
    step: impl FnOnce() -> T,
) -> T {
    let start = counter.load(Ordering::Relaxed);
    // The ticker waits on a channel, so that it ends as soon as the step
    // does (a plain sleep kept every step waiting up to its period).
    let (stop, ticks) = mpsc::channel::<()>();
    std::thread::scope(|sc| {
        let bar = bar.clone();
        sc.spawn(move || {
            let period = Duration::from_millis(200);
            while let Err(mpsc::RecvTimeoutError::Timeout) = ticks.recv_timeout(period) {
                let c = counter.load(Ordering::Relaxed) - start;
                bar.set_message(format!(
                    "load step {next}: Newton iteration {}, cells {}/{n_cells}",
                    c / n_cells + 1,
                    c % n_cells
                ));
            }
        });
        let r = step();
        drop(stop);
        r
    })
}
