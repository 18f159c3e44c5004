//! Progress bars on stderr (indicatif; hidden when stderr is not a terminal, and with
//! `--quiet`).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use ridesim_solver::{Flow, Observer, ObserverError, StepSample};

/// A bar of `len` items on stderr, hidden with `--quiet`.
pub fn bar(len: u64) -> ProgressBar {
    if crate::out::quiet() {
        ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::hidden())
    } else {
        ProgressBar::new(len)
    }
}

/// A bar over the steps of a drive (an observer).
pub struct Progress {
    bar: ProgressBar,
    every: u64,
}

impl Progress {
    /// A bar over `steps` steps.
    pub fn steps(steps: u64, what: &str) -> Self {
        let bar = bar(steps);
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:40}] {percent}% {per_sec} eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_message(what.to_string());
        Progress {
            bar,
            every: (steps / 200).max(1000),
        }
    }

    /// A bar over the runs of a study.
    pub fn runs(runs: u64) -> ProgressBar {
        let bar = bar(runs);
        bar.set_style(
            ProgressStyle::with_template(
                "compare [{bar:40}] {pos}/{len} runs, {per_sec}, eta {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar
    }

    /// Ends the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Observer for Progress {
    fn observe(&mut self, s: &StepSample) -> Result<Flow, ObserverError> {
        if s.step.is_multiple_of(self.every) {
            self.bar.set_position(s.step);
        }
        Ok(Flow::Continue)
    }
}
