//! Observers of a batch (progress bars, logs), kept apart from the work itself.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Told about a batch's progress; called from worker threads.
pub trait Observer: Sync {
    fn started(&self, _total: usize) {}
    fn advanced(&self, _designs: usize) {}
    fn finished(&self) {}
}

/// Observes nothing.
pub struct Silent;
impl Observer for Silent {}

/// A progress bar on stderr with rate and ETA; draws nothing when stderr is not a terminal.
pub struct ProgressBarObserver {
    bar: ProgressBar,
}

impl ProgressBarObserver {
    pub fn new(label: &str) -> ProgressBarObserver {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} ({per_sec}, ETA {eta})",
            )
            .expect("a valid template"),
        );
        bar.set_prefix(label.to_string());
        ProgressBarObserver { bar }
    }
}

impl Observer for ProgressBarObserver {
    fn started(&self, total: usize) {
        self.bar.set_length(total as u64);
        self.bar.reset();
    }
    fn advanced(&self, designs: usize) {
        self.bar.inc(designs as u64);
    }
    fn finished(&self) {
        self.bar.finish_and_clear();
    }
}
