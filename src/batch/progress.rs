//! Observers of a batch (progress bars, logs), kept apart from the work itself.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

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

/// Progress on stderr: a bar with rate and ETA on a terminal; elsewhere (CI logs, Slurm) one
/// line every [`LOG_INTERVAL`] with done/total, rate and ETA ([`LogLines`]).
pub struct ProgressBarObserver {
    inner: Progress,
}

enum Progress {
    Bar(ProgressBar),
    Lines(LogLines),
}

/// How often [`LogLines`] writes a line.
pub const LOG_INTERVAL: Duration = Duration::from_secs(5);

impl ProgressBarObserver {
    pub fn new(label: &str) -> ProgressBarObserver {
        if !std::io::stderr().is_terminal() {
            return ProgressBarObserver {
                inner: Progress::Lines(LogLines::new(
                    label,
                    LOG_INTERVAL,
                    Box::new(std::io::stderr()),
                )),
            };
        }
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} ({per_sec}, ETA {eta})",
            )
            .expect("a valid template"),
        );
        bar.set_prefix(label.to_string());
        ProgressBarObserver {
            inner: Progress::Bar(bar),
        }
    }
}

impl Observer for ProgressBarObserver {
    fn started(&self, total: usize) {
        match &self.inner {
            Progress::Bar(bar) => {
                bar.set_length(total as u64);
                bar.reset();
            }
            Progress::Lines(l) => l.started(total),
        }
    }
    fn advanced(&self, designs: usize) {
        match &self.inner {
            Progress::Bar(bar) => bar.inc(designs as u64),
            Progress::Lines(l) => l.advanced(designs),
        }
    }
    fn finished(&self) {
        match &self.inner {
            Progress::Bar(bar) => bar.finish_and_clear(),
            Progress::Lines(l) => l.finished(),
        }
    }
}

/// Progress as log lines: at most one every `interval`, each `flexsa: <label>: done/total
/// designs (p %), r designs/s, ETA s`, and one when the batch ends. The rate counts only the
/// designs this batch evaluated (a checkpoint's designs arrive in the first call, before the
/// clock starts).
pub struct LogLines {
    label: String,
    interval: Duration,
    state: Mutex<LogState>,
}

struct LogState {
    out: Box<dyn Write + Send>,
    total: usize,
    done: usize,
    /// Designs done and time at the first call (the rate's origin).
    origin: Option<(usize, Instant)>,
    last_line: Instant,
}

impl LogLines {
    pub fn new(label: &str, interval: Duration, out: Box<dyn Write + Send>) -> LogLines {
        LogLines {
            label: label.to_string(),
            interval,
            state: Mutex::new(LogState {
                out,
                total: 0,
                done: 0,
                origin: None,
                last_line: Instant::now(),
            }),
        }
    }

    fn line(&self, s: &mut LogState, now: Instant) {
        let (done0, t0) = s.origin.unwrap_or((s.done, now));
        let elapsed = now.duration_since(t0).as_secs_f64();
        let rate = if elapsed > 0.0 {
            (s.done - done0) as f64 / elapsed
        } else {
            0.0
        };
        let eta = if rate > 0.0 {
            format!("{:.0} s", (s.total - s.done.min(s.total)) as f64 / rate)
        } else {
            "unknown".into()
        };
        let pct = if s.total > 0 {
            100.0 * s.done as f64 / s.total as f64
        } else {
            100.0
        };
        let _ = writeln!(
            s.out,
            "flexsa: {}: {}/{} designs ({pct:.0} %), {rate:.1} designs/s, ETA {eta}",
            self.label, s.done, s.total
        );
        s.last_line = now;
    }
}

impl Observer for LogLines {
    fn started(&self, total: usize) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        s.total = total;
        s.done = 0;
        s.origin = None;
        s.last_line = Instant::now();
    }
    fn advanced(&self, designs: usize) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        s.done += designs;
        let now = Instant::now();
        if s.origin.is_none() {
            s.origin = Some((s.done, now));
            s.last_line = now;
            return;
        }
        if now.duration_since(s.last_line) >= self.interval {
            self.line(&mut s, now);
        }
    }
    fn finished(&self) {
        let mut s = self.state.lock().unwrap_or_else(|e| e.into_inner());
        self.line(&mut s, Instant::now());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// A writer the test can read back.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// Truth: the counts fed in. Lines appear only once the interval has passed, carry
    /// done/total, and the last line says every design is done.
    #[test]
    fn log_lines_every_interval_with_counts() {
        let buf = Shared::default();
        let log = LogLines::new("s", Duration::from_millis(40), Box::new(buf.clone()));
        log.started(10);
        log.advanced(4); // a checkpoint: the rate's origin
        log.advanced(1);
        assert!(
            buf.0.lock().unwrap().is_empty(),
            "no line before the interval"
        );
        std::thread::sleep(Duration::from_millis(60));
        log.advanced(1);
        log.finished();
        let text = String::from_utf8(buf.0.lock().unwrap().clone()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2, "{text}");
        assert!(
            lines[0].starts_with("flexsa: s: 6/10 designs (60 %), "),
            "{text}"
        );
        assert!(lines[0].contains("designs/s, ETA "), "{text}");
        assert!(!lines[0].contains("ETA unknown"), "{text}");
        assert!(lines[1].starts_with("flexsa: s: 6/10 designs"), "{text}");
    }
}
