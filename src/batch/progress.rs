//! Observers of a batch (progress bars, logs), kept apart from the work itself.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::DesignStatus;

/// Told about a batch's progress; called from worker threads. Observers only watch: none can
/// change a result.
pub trait Observer: Sync {
    /// The batch has `total` designs (finished ones from a checkpoint included).
    fn started(&self, _total: usize) {}
    /// `designs` more are finished (a checkpoint's designs arrive as one call at the start).
    fn advanced(&self, _designs: usize) {}
    /// Design `index` (canonical order) was evaluated by this batch: its factor values, its
    /// outputs (NaN where it failed) and its status.
    fn evaluated(&self, _index: usize, _x: &[f64], _outputs: &[f64], _status: &DesignStatus) {}
    fn finished(&self) {}
}

/// Observes nothing.
pub struct Silent;
impl Observer for Silent {}

/// Several observers, each told everything in turn.
pub struct Observers<'a>(pub Vec<&'a dyn Observer>);

impl Observer for Observers<'_> {
    fn started(&self, total: usize) {
        self.0.iter().for_each(|o| o.started(total));
    }
    fn advanced(&self, designs: usize) {
        self.0.iter().for_each(|o| o.advanced(designs));
    }
    fn evaluated(&self, index: usize, x: &[f64], outputs: &[f64], status: &DesignStatus) {
        self.0
            .iter()
            .for_each(|o| o.evaluated(index, x, outputs, status));
    }
    fn finished(&self) {
        self.0.iter().for_each(|o| o.finished());
    }
}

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
