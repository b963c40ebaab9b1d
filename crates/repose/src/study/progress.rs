//! What a batch shows while it runs, the same for the local and the Slurm runner: a progress bar
//! on a terminal, a line per run otherwise.

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::format::sig;

/// A batch's progress: the bar (hidden unless progress is shown on a terminal), whether to print
/// lines instead, and the clock of the batch.
pub struct BatchProgress<'a> {
    /// The bar; hidden off a terminal or without progress.
    pub bar: ProgressBar,
    /// Whether to print a line per event (progress asked for, stderr not a terminal).
    pub lines: bool,
    /// Runs to do in this batch.
    pub total: usize,
    /// When the batch started.
    pub started: Instant,
    response: &'a str,
}

impl<'a> BatchProgress<'a> {
    /// The progress of a batch of `total` runs to do whose response is `response`; shown when
    /// `progress`.
    pub fn new(progress: bool, total: usize, response: &'a str) -> Self {
        let terminal = progress && std::io::stderr().is_terminal();
        let bar = if terminal {
            let bar =
                ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template(
                    "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} runs, ETA {eta}  {msg}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        } else {
            ProgressBar::hidden()
        };
        BatchProgress {
            bar,
            lines: progress && !terminal,
            total,
            started: Instant::now(),
            response,
        }
    }

    /// Seconds since the batch started.
    pub fn elapsed(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// A run's response for its line: ` (angle_of_repose_deg = 24.10)`, or nothing.
    pub fn response_words(&self, response: Option<f64>) -> String {
        response.map_or(String::new(), |v| {
            format!(" ({} = {})", self.response, sig(v))
        })
    }
}

/// The bar's message: `3 queued (Priority), 2 running, 0 not ok` (`reasons` in brackets when
/// there are any).
pub fn counts(queued: usize, reasons: &[String], running: usize, not_ok: usize) -> String {
    format!(
        "{queued} queued{}, {running} running, {not_ok} not ok",
        if reasons.is_empty() {
            String::new()
        } else {
            format!(" ({})", reasons.join(", "))
        }
    )
}
